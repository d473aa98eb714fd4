import json

from sim.inventory import Inventory
from sim.kernel import Scheduler
from sim.operators import LOAD, UNLOAD, Operator, Request
from sim.scenario import OperatorSpec
from sim.statecodec import Reader

ITEMS = [
    ("box_1", "box", "warehouse_1"),
    ("box_2", "box", "warehouse_1"),
    ("box_3", "box", "warehouse_1"),
    ("cyl_1", "Cylinder", "warehouse_2"),
]


class Listener:
    """Collects (time, outcome) per request key, as the fleet's on_done would hear them."""

    def __init__(self):
        self.sched = None
        self.done = {}

    def __call__(self, request, outcome):
        self.done.setdefault(request.key, []).append((self.sched.now, outcome))


def make(seed=1, **spec):
    sched = Scheduler(seed)
    inv = Inventory(ITEMS, {"box_9": "box"})
    listener = Listener()
    listener.sched = sched
    op = Operator(OperatorSpec(name="op", location="warehouse_1", **spec), sched, inv, listener)
    op.listener = listener
    return sched, inv, op


def request(op, kind=LOAD, component="box_1", quantity=1, robot="r1"):
    req = Request(kind, robot, component, quantity, ticket=len(op.listener.done) + 1)
    op.submit(req)
    return req, op.listener.done.setdefault(req.key, [])


def test_loading_moves_the_named_component_onto_the_robot_after_a_drawn_time():
    sched, inv, op = make(load_time=(10.0, 20.0))
    _, done = request(op)
    sched.run_until(100.0)
    ((t, outcome),) = done
    assert 10.0 <= t <= 20.0
    assert outcome.failure_kind is None and outcome.components == ("box_1",)
    assert inv.holder_of("box_1") == "r1" and outcome.changes[0].previous == "warehouse_1"


def test_same_seed_same_timing_and_different_seeds_differ():
    def timing(seed):
        sched, _, op = make(seed)
        _, done = request(op)
        sched.run_until(1000.0)
        return done[0][0]

    assert timing(3) == timing(3)
    assert len({timing(s) for s in range(5)}) == 5


def test_missing_component_is_object_not_found_and_same_type_substitutes():
    sched, _inv, op = make()
    _, missing = request(op, component="cyl_1")
    _, substitute = request(op, component="box_9")  # catalogued box, not present: take another box
    sched.run_until(1000.0)
    assert missing[0][1].failure_kind == "ObjectNotFound"
    assert substitute[0][1].failure_kind is None and substitute[0][1].components == ("box_1",)


def test_fewer_than_asked_is_a_stockout_with_what_there_is():
    sched, inv, op = make()
    _, done = request(op, component="box", quantity=5)
    sched.run_until(1000.0)
    outcome = done[0][1]
    assert outcome.failure_kind == "Stockouts" and len(outcome.components) == 3
    assert inv.count("r1") == 3


def test_partial_load_and_refusal():
    sched, inv, op = make(partial_probability=1.0)
    _, done = request(op, component="box", quantity=3)
    sched.run_until(1000.0)
    outcome = done[0][1]
    assert outcome.failure_kind is None and 1 <= len(outcome.components) < 3 and "partial" in outcome.detail

    sched, inv, op = make(refuse_probability=1.0)
    _, done = request(op)
    sched.run_until(1000.0)
    assert done[0][1].failure_kind == "HumanRobotInteractionFailures"
    assert inv.holder_of("box_1") == "warehouse_1"


def test_requests_are_served_one_after_another():
    sched, _, op = make(load_time=(10.0, 10.0))
    _, first = request(op, robot="r1")
    _, second = request(op, component="box_2", robot="r2")
    sched.run_until(100.0)
    assert (first[0][0], second[0][0]) == (10.0, 20.0)


def test_absent_operator_makes_the_robot_wait_then_give_up():
    sched, _, op = make(load_time=(10.0, 10.0), patience=60.0)
    op.leave(30.0)
    _, served = request(op)
    sched.run_until(100.0)
    assert served[0][0] == 40.0 and served[0][1].failure_kind is None

    sched, _, op = make(load_time=(10.0, 10.0), patience=60.0)
    op.leave(None)
    _, abandoned = request(op)
    sched.run_until(100.0)
    assert abandoned == [(60.0, abandoned[0][1])]
    assert abandoned[0][1].failure_kind == "HumanRobotInteractionFailures"


def test_leaving_mid_service_restarts_it_on_return_and_withdraw_cancels():
    sched, inv, op = make(load_time=(10.0, 10.0))
    _, done = request(op)
    sched.run_until(5.0)
    op.leave(20.0)
    sched.run_until(100.0)
    assert done[0][0] == 35.0

    sched, inv, op = make(load_time=(10.0, 10.0))
    req, done = request(op)
    sched.run_until(5.0)
    op.withdraw(req.robot, req.ticket)
    sched.run_until(100.0)
    assert done == [] and inv.holder_of("box_1") == "warehouse_1" and not op.busy


def test_a_restored_operator_serves_its_queue_with_the_same_draws_and_timers():
    def build(seed=4):
        sched, inv, op = make(seed, load_time=(10.0, 30.0), patience=50.0)
        return sched, inv, op

    sched, inv, op = build()
    request(op, robot="r1")
    request(op, component="box_2", robot="r2")
    request(op, component="box_3", robot="r3")
    sched.run_until(5.0)
    op.leave(30.0)  # the served request goes back to the queue; patience timers start
    sched.run_until(12.0)
    state = json.loads(json.dumps({"op": op.state(), "sched": sched.snapshot(), "inv": inv.state()}))
    assert len(state["op"]["queue"]) == 3 and not state["op"]["present"]
    sched2, inv2, op2 = build()
    inv2.load_state(Reader(state["inv"]))
    sched2.restore(Reader(state["sched"]))
    op2.load_state(Reader(state["op"]))
    for s in (sched, sched2):
        s.run_until(500.0)
    assert op2.listener.done == {k: v for k, v in op.listener.done.items() if v}
    assert [inv.holder_of(c) for c in ("box_1", "box_2", "box_3")] == ["r1", "r2", "r3"]
    assert inv2.counts() == inv.counts() and op2.state() == op.state()


def test_unloading_needs_the_component_on_the_robot():
    sched, inv, op = make()
    inv.move("cyl_1", "r1")
    _, ok = request(op, kind=UNLOAD, component="Cylinder")
    _, missing = request(op, kind=UNLOAD, component="box_1", robot="r2")
    sched.run_until(1000.0)
    assert ok[0][1].failure_kind is None and inv.holder_of("cyl_1") == "warehouse_1"
    assert missing[0][1].failure_kind == "ObjectNotFound" and "r2 carries no box_1" in missing[0][1].detail


def test_inventory_counts_and_empty_shelf():
    inv = Inventory(ITEMS)
    assert inv.counts() == {"warehouse_1": {"box": 3}, "warehouse_2": {"Cylinder": 1}}
    changes = inv.empty("warehouse_1")
    assert [c.component for c in changes] == ["box_1", "box_2", "box_3"]
    assert all(c.location is None for c in changes) and inv.count("warehouse_1") == 0
