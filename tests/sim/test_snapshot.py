"""Fleet snapshots: restoring at any point and continuing gives exactly the uninterrupted run's future.

Each scenario runs once with a RecordingAdapter that snapshots every 0.7 s of sim time
(through a JSON text round trip) and logs every call. Snapshots are restored into fresh
fleets that get the same later calls up to the next restored snapshot (every one, or
every 2nd or 3rd where a run is long): their trace records and their snapshot there must
equal the original's. From a few snapshots the restored fleet runs to the end and must
give the same trace and final snapshot.
"""

import dataclasses
import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from orchestrator import fmath
from orchestrator.robot import ActionStatus
from sim.adapter import SimAdapter
from sim.driver import OrderDriver, ScriptDriver
from sim.faults import FAULT_TYPES
from sim.fleet import Fleet
from sim.gridmap import OccupancyGrid
from sim.mpc import LtvMpc, MpcParams
from sim.pathplan import plan_path
from sim.refpath import RefPath
from sim.scenario import load_scenario
from sim.shapes import Rect
from sim.snapshot import SCHEMA, canonical_json
from sim.specs import PersonSpec
from sim.statecodec import Reader, SnapshotError
from sim.trace import TraceWriter
from sim.warehouse import drop_locations, generate_warehouse, pick_locations
from tests.sim.simkit import fault, niche_scenario
from tests.sim.snapkit import RecordingAdapter, canonical, records, replay, restore

EVERY = 0.7


@dataclasses.dataclass
class Run:
    scenario: object
    grid: object
    adapter: RecordingAdapter

    @property
    def trace(self):
        return self.adapter.fleet.trace

    def fleet_states(self):
        return [(at, json.loads(text)["fleet"]) for at, text, _, _ in self.adapter.snapshots]


def record(scenario, seed, drive, grid=None):
    adapter = RecordingAdapter(Fleet(scenario, seed, trace=TraceWriter(), grid=grid), every=EVERY)
    drive(adapter)
    return Run(scenario, grid, adapter)


def check_restores(run, stride=1, full=3, grid_for_restore="same"):
    """Snapshots 0, stride, 2 stride, ... restore and go on identically to the next of them (so the
    checked continuations cover the whole run); `full` of them go on to the end. Returns the fleet
    states that were restored, (time, state) pairs."""
    original = run.adapter
    grid = run.grid if grid_for_restore == "same" else None
    snaps = original.snapshots
    assert len(snaps) >= 10
    starts = list(range(0, len(snaps) - 1, stride))
    for i in starts:
        at, text, call, trace_len = snaps[i]
        restored = restore(run.scenario, text, grid)
        assert canonical(json.dumps(restored.snapshot())) == canonical(text), f"snapshot {i} (t={at}) re-taken"
        j = min(i + stride, len(snaps) - 1)
        _, next_text, _, next_trace_len = snaps[j]
        replay(restored, original.calls[call:], until_snapshot=j)
        assert records(restored.fleet.trace) == records(original.fleet.trace, trace_len, next_trace_len), (i, at)
        assert canonical(json.dumps(restored.snapshot())) == canonical(next_text), f"from snapshot {i} (t={at})"
    final = canonical(json.dumps(original.snapshot()))
    for i in np.linspace(0, len(snaps) - 1, full).astype(int).tolist():
        at, text, call, trace_len = snaps[i]
        restored = restore(run.scenario, text, grid)
        replay(restored, original.calls[call:])
        assert records(restored.fleet.trace) == records(original.fleet.trace, trace_len), f"from snapshot {i} (t={at})"
        assert canonical(json.dumps(restored.snapshot())) == final, f"from snapshot {i} (t={at}) to the end"
    return [(snaps[i][0], json.loads(snaps[i][1])["fleet"]) for i in starts]


def meddle(adapter, driver, until, every):
    """Run `driver` and halt a robot's running action every `every` s (the driver goes on from there:
    a halted drive home makes its dock drive back first)."""
    t = 0.0
    while t < until:
        t = min(until, t + every)
        driver.run(t)
        running = sorted(n for n, job in adapter.fleet.jobs.items() if not job.result.done)
        if running:
            adapter.halt(adapter.fleet.jobs[running[0]].handle)


def all_faults_lab():
    return (
        fault(15.0, "drop_localisation", "idmind"),
        fault(60.0, "close_corridor", "corridor_warehouse_1"),
        fault(70.0, "place_obstacle", "crate", rect=[5.6, 4.6, 6.0, 5.0]),
        fault(84.0, "network_outage", "idmind", duration=0.3),  # longer: three failures in a row retire the robot
        fault(100.0, "operator_absent", "operator_workstation_2", duration=40.0),
        fault(110.0, "operator_absent", "operator_workstation_3", duration=40.0),
        fault(140.0, "move_wall", "cardboard_warehouse_1", rect=[9.4, 3.0, 10.8, 3.4]),
        fault(150.0, "empty_shelf", "workstation_3"),
        fault(170.0, "open_corridor", "corridor_warehouse_1"),
        fault(180.0, "software_crash", "idmind"),
        fault(200.0, "remove_obstacle", "crate"),
        fault(280.0, "drain_battery", "idmind", level=0.2),
        fault(288.0, "network_outage", "idmind", duration=10.0),
    )


@pytest.fixture(scope="module")
def lab_run():
    scenario = dataclasses.replace(load_scenario("lab"), faults=all_faults_lab())
    grid = OccupancyGrid.load(scenario.map_file)

    def drive(adapter):
        driver = OrderDriver(
            adapter, ["workstation_2", "workstation_3"], ["workstation_1", "warehouse_1"], rate=1 / 30.0, seed=4
        )
        meddle(adapter, driver, 305.0, every=29.0)

    return record(scenario, 4, drive, grid)


def test_lab_with_every_fault_kind_halts_and_preemptions_continues_identically_from_its_snapshots(lab_run):
    kinds = {r.data["type"] for r in lab_run.trace.records if r.kind == "fault"}
    assert kinds == set(FAULT_TYPES)
    halted = [r for r in lab_run.trace.records if r.kind == "action_finished" and r.data["status"] == "HALTED"]
    assert len(halted) >= 5
    seen = set()
    for at, s in check_restores(lab_run, stride=2):
        job = s["jobs"].get("idmind")
        if job and job["phase"]:
            seen.add((job["phase"], job["then"]))
        if any(t > at for t in s["network_down_until"].values()):
            seen.add("outage")
        if any(not o["present"] and o["queue"] for o in s["operators"].values()):
            seen.add("waiting for an absent operator")
        if s["software_failed"]:
            seen.add("crashed")
    assert {
        ("navigate", None),
        ("navigate", "dock"),
        ("operator", None),
        ("timer", "dock"),
        ("timer", "undock"),
    } <= seen
    assert {("timer", "relocalise"), ("timer", "restart_software"), "outage", "waiting for an absent operator"} <= seen
    assert "crashed" in seen


@pytest.mark.parametrize("name", ["case_4_1", "case_4_2"])
def test_case_study_scenarios_continue_identically_from_every_snapshot(name):
    scenario = load_scenario(name)
    run = record(scenario, 3, lambda adapter: ScriptDriver(adapter, scenario.scripts).run(scenario.duration))
    assert any(r.kind == "action_finished" for r in run.trace.records)
    check_restores(run, full=2, grid_for_restore=None)


def test_a_held_robot_stepping_aside_continues_identically_from_its_snapshots(tmp_path):
    # x waits in the corridor for `east`, where z stands docked (a docked robot never steps aside); a must
    # pass x to reach east_2, so after 5 s x, held all that time, steps into the niche with its move held.
    scenario = niche_scenario(tmp_path, [("a", "west"), ("x", "lane"), ("z", "east")], east="dock")

    def drive(adapter):
        held = adapter.start("move_base", {"r": "x", "source": "lane", "destination": "east"})
        adapter.advance(0.5)
        passing = adapter.start("move_base", {"r": "a", "source": "west", "destination": "east_2"})
        while not adapter.poll(passing).done and adapter.now() < 90.0:
            adapter.advance(0.1)
        assert adapter.poll(passing).status is ActionStatus.SUCCESS
        assert not adapter.poll(held).done  # still waiting for z to leave east

    run = record(scenario, 1, drive)
    (aside,) = [r for r in run.trace.records if r.kind == "step_aside"]
    assert aside.data["robot"] == "x" and aside.data["making_way_for"] == "a"
    held_aside = [at for at, state in run.fleet_states() if "x" in state["stepping_aside"] and "x" in state["held"]]
    assert held_aside  # a snapshot was taken while x stepped aside with its move held
    check_restores(run, full=2, grid_for_restore=None)


def busy_warehouse(robots=6):
    grid, scenario = generate_warehouse(robots)
    people = (
        PersonSpec("ann", ((12.0, 15.5), (50.0, 15.5)), speed=0.8, loop=True),
        PersonSpec("bob", ((18.0, 2.0), (18.0, 28.0)), speed=0.6, start=20.0, loop=True),
    )
    faults = (
        fault(20.0, "operator_absent", "operator_pick_1_1w", duration=60.0),
        fault(30.0, "close_corridor", "aisle_2"),
        fault(35.0, "empty_shelf", "pick_2_1w"),
        fault(40.0, "place_obstacle", "crate", rect=[26.8, 15.0, 27.4, 15.6]),
        fault(45.0, "drop_localisation", "amr_02"),
        fault(50.0, "move_wall", "board", rect=[16.5, 5.0, 18.5, 5.4]),
        fault(60.0, "network_outage", "amr_03", duration=15.0),
        fault(75.0, "software_crash", "amr_04"),
        fault(80.0, "drain_battery", "amr_05", level=0.2),
        fault(90.0, "open_corridor", "aisle_2"),
        fault(100.0, "remove_obstacle", "crate"),
    )
    scenario = dataclasses.replace(
        scenario,
        people=people,
        faults=faults,
        corridors={"aisle_2": Rect(20.2, 10.0, 22.8, 10.6)},
        walls={"board": Rect(30.0, 4.4, 31.0, 4.8)},
    )
    return grid, scenario


@pytest.mark.slow
def test_warehouse_with_people_and_faults_continues_identically_from_its_snapshots():
    grid, scenario = busy_warehouse()

    def drive(adapter):
        OrderDriver(adapter, pick_locations(scenario), drop_locations(scenario), rate=6 / 60.0, seed=5).run(130.0)

    run = record(scenario, 5, drive, grid)
    assert {r.data["type"] for r in run.trace.records if r.kind == "fault"} == set(FAULT_TYPES)
    seen = set()
    for at, s in check_restores(run, stride=3, full=2):
        if len(s["moving"]) >= 3:
            seen.add("several navigating")
        if any(j["phase"] == "operator" for j in s["jobs"].values()):
            seen.add("operator wait")
        if any(t > at for t in s["network_down_until"].values()):
            seen.add("outage")
        for r in s["robots"].values():
            if r["blocker"] and r["blocker"][0] == "robot" and r["mode"] in ("stop", "wait"):
                seen.add("yielding to a robot")
    assert seen == {"several navigating", "operator wait", "outage", "yielding to a robot"}


def test_a_snapshot_is_plain_json_data_and_restores_in_another_process(lab_run, tmp_path):
    def walk(value, path="snapshot"):
        kind = type(value)
        assert kind in (str, int, float, bool, type(None), list, dict), (path, kind)
        if kind is dict:
            for key, item in value.items():
                assert type(key) is str, path
                walk(item, f"{path}.{key}")
        elif kind is list:
            for i, item in enumerate(value):
                walk(item, f"{path}[{i}]")

    original = lab_run.adapter
    _, text, call, trace_len = original.snapshots[len(original.snapshots) // 2]
    walk(json.loads(text))
    walk(original.fleet.snapshot())
    assert json.loads(text)["fleet"]["schema"] == SCHEMA

    def encode(c):
        return [c[0], *(dataclasses.asdict(a) if hasattr(a, "args") else a for a in c[1:])]

    job = {
        "scenario_faults": [f.as_data() for f in lab_run.scenario.faults],
        "snapshot": text,
        "calls": [encode(c) for c in original.calls[call:]],
    }
    (tmp_path / "job.json").write_text(json.dumps(job))
    child = Path(__file__).with_name("restore_child.py")
    done = subprocess.run(
        [sys.executable, str(child), str(tmp_path / "job.json"), str(tmp_path / "out.json")],
        capture_output=True,
        text=True,
        cwd=Path(__file__).resolve().parents[2],
    )
    assert done.returncode == 0, done.stderr
    out = json.loads((tmp_path / "out.json").read_text())
    assert [tuple(r) for r in out["records"]] == records(original.fleet.trace, trace_len)
    assert canonical(out["snapshot"]) == canonical(json.dumps(original.snapshot()))


def test_the_reference_path_rebuilt_from_its_recipe_is_bit_identical():
    scenario = load_scenario("lab")
    grid = OccupancyGrid.load(scenario.map_file)
    check = grid.inflated(0.35)
    paths = []
    for a, b in (("dock", "warehouse_1"), ("warehouse_1", "workstation_1"), ("workstation_1", "warehouse_2")):
        pa, pb = scenario.locations[a].pose, scenario.locations[b].pose
        points = plan_path(grid.inflated(0.4), (pa.x, pa.y), (pb.x, pb.y))
        paths.append(RefPath(points, v_max=1.0, w_max=1.5, a_max=0.64, v_start=0.0, check=check))
    # A corner too tight for any fillet stays sharp (radius None); a repeated point is dropped.
    paths.append(RefPath([(0, 0), (2, 0), (2, 0), (2.05, 0), (2.05, 1)], v_max=0.8, w_max=1.0, a_max=0.5, v_start=0.3))
    radii = [r for p in paths for r in p.recipe()["radii"]]
    assert {0.35, 1.0, None} <= set(radii)
    for path in paths:
        recipe = json.loads(json.dumps(path.recipe()))
        assert len(json.dumps(recipe)) < 1000 < 16 * len(path)  # far smaller than the samples
        rebuilt = RefPath.from_recipe(RefPath.read_recipe(Reader(recipe)))
        for field in ("x", "y", "s", "theta", "kappa", "v", "t"):
            assert getattr(rebuilt, field).tobytes() == getattr(path, field).tobytes(), field
        for tau in (0.0, 3.3, path.duration):
            assert all(
                p.tobytes() == q.tobytes() for p, q in zip(path.window(tau, 20, 0.1), rebuilt.window(tau, 20, 0.1))
            )


@pytest.mark.parametrize("max_iter, kick", [(200, 0.0), (25, 1.0)])
def test_the_mpc_continues_bit_identically_after_restores_along_a_route(max_iter, kick):
    """With few iterations and the robot knocked sideways now and then, runs of solves fail: OSQP then
    goes on from iterates it does not expose, which the warm state re-makes by replaying them."""
    params = MpcParams(max_iter=max_iter)
    path = RefPath([(0, 0), (4, 0), (4, 3), (8, 3), (8, -2)], v_max=1.0, w_max=1.5, a_max=0.64)
    mpc = LtvMpc(params)
    x, y, th, v, w, tau = 0.0, 0.1, 0.2, 0.0, 0.0, 0.0
    inputs, outputs, states = [], [], []
    for k in range(300):
        if k % 40 == 20:
            y, th = y + kick, th - kick
        ref = path.window(tau, params.horizon, params.dt)
        states.append(json.dumps(mpc.warm_state()))
        inputs.append(((x, y, th), ref, (v, w)))
        res = mpc.control((x, y, th), ref, (v, w))
        outputs.append((res.v, res.w, res.ok))
        v, w = max(0.0, min(1.0, res.v)), max(-1.5, min(1.5, res.w))
        s, c = fmath.sincos(th)
        x, y, th, tau = x + v * 0.1 * c, y + v * 0.1 * s, th + w * 0.1, tau + 0.1
    failed = sum(1 for o in outputs if not o[2])
    assert (failed == 0) if kick == 0 else (20 < failed < 150)
    for k in range(0, len(inputs), 5):
        restored = LtvMpc.restored(params, LtvMpc.read_warm_state(Reader(json.loads(states[k])), params))
        for j in range(k, min(len(inputs), k + 40)):
            res = restored.control(*inputs[j])
            assert (res.v, res.w, res.ok) == outputs[j], (k, j)
            if j + 1 < len(states):
                assert json.dumps(restored.warm_state()) == states[j + 1], (k, j)


@pytest.fixture(scope="module")
def lab_snapshot(lab_run):
    return json.loads(lab_run.adapter.snapshots[40][1])["fleet"]


def resealed(snapshot, change):
    """A copy of `snapshot` changed by `change`, with a digest that matches again."""
    body = json.loads(json.dumps(snapshot))
    del body["digest"]
    change(body)
    import hashlib

    body["digest"] = hashlib.sha256(canonical_json(body).encode()).hexdigest()
    return body


@pytest.mark.parametrize(
    "change, message",
    [
        (
            lambda s: s.update(schema=3),
            r"snapshot.schema: this simulator reads schemas 1, 2, the snapshot has schema 3",
        ),
        (lambda s: s.update(stepping_aside=["idmind"]), r"snapshot.stepping_aside\[0\]: 'idmind' is not a robot"),
        (lambda s: s.update(idle_since={"ghost": 1.0}), r"snapshot.idle_since.ghost: unknown robot 'ghost'"),
        (lambda s: s.pop("schema"), r"missing field 'schema'"),
        (lambda s: s["robots"]["idmind"].pop("pose"), r"snapshot.robots.idmind: missing field 'pose'"),
        (lambda s: s["robots"]["idmind"].update(v="fast"), r"snapshot.robots.idmind.v: expected a finite number"),
        (lambda s: s["robots"]["idmind"].update(mode="fly"), r"snapshot.robots.idmind.mode: expected one of"),
        (lambda s: s["scheduler"]["queue"][0].__setitem__(2, "fleet:nope"), r"no event handler named 'fleet:nope'"),
        (lambda s: s["jobs"]["idmind"].update(phase="timer", timer=None), r"snapshot.jobs.idmind"),
        (lambda s: s["inventory"].update(workstation_1={"gone": ["box_9"], "added": []}), r"box_9 did not start"),
        (lambda s: s["scenario"].update(name="elsewhere"), r"the scenario given \('lab'\) differs in: name"),
        (lambda s: s["scenario"]["map"].update(crc32=1), r"differs in: map"),
        (lambda s: s["robots"].pop("idmind"), r"snapshot.robots: names \[\], the scenario has the robots \['idmind'\]"),
        (
            lambda s: s["scheduler"]["queue"][0].__setitem__(0, -5.0),
            r"queue\[0\]\[0\]: the entry is due at t=-5.0, before",
        ),
    ],
)
def test_a_snapshot_of_another_schema_or_a_malformed_one_is_a_clear_error(lab_run, lab_snapshot, change, message):
    with pytest.raises(SnapshotError, match=message):
        Fleet.restore(lab_run.scenario, resealed(lab_snapshot, change), grid=lab_run.grid)


def test_a_schema_1_snapshot_reads_as_no_robot_stepping_aside_and_continues_the_same(lab_run, lab_snapshot):
    def older(s):
        s.update(schema=1)
        del s["stepping_aside"], s["idle_since"]

    old = Fleet.restore(lab_run.scenario, resealed(lab_snapshot, older), grid=lab_run.grid)
    new = Fleet.restore(lab_run.scenario, lab_snapshot, grid=lab_run.grid)
    assert old.stepping_aside == set() and old.idle_since == {}
    for fleet in (old, new):
        fleet.run_until(fleet.now + 30.0)
    assert old.snapshot()["robots"] == new.snapshot()["robots"]


def test_a_damaged_snapshot_or_one_for_another_scenario_is_refused(lab_run, lab_snapshot):
    damaged = json.loads(json.dumps(lab_snapshot))
    damaged["robots"]["idmind"]["battery"][0] = 0.5
    with pytest.raises(SnapshotError, match="snapshot.digest: the content does not match its digest"):
        Fleet.restore(lab_run.scenario, damaged, grid=lab_run.grid)
    with pytest.raises(SnapshotError, match="expected a JSON object"):
        Fleet.restore(lab_run.scenario, "{}", grid=lab_run.grid)
    other = load_scenario("case_4_1")
    with pytest.raises(SnapshotError, match=r"the scenario given \('case_4_1'\) differs in: name, items_crc32"):
        Fleet.restore(other, lab_snapshot)
    with_mpc = next(s for _, s in lab_run.fleet_states() if s["robots"]["idmind"]["mpc"] is not None)

    def cut_warm_start(s):
        warm = s["robots"]["idmind"]["mpc"]["warm"] = {"x": "AAAA", "y": "!!"}
        return warm

    with pytest.raises(SnapshotError, match=r"snapshot.robots.idmind.mpc.warm.x: holds 3 bytes"):
        Fleet.restore(lab_run.scenario, resealed(with_mpc, cut_warm_start), grid=lab_run.grid)
    adapter_snapshot = json.loads(lab_run.adapter.snapshots[40][1])
    adapter_snapshot["next_handle"] = 1
    with pytest.raises(SnapshotError, match=r"snapshot.next_handle: must be >= \d+, got 1"):
        SimAdapter.restore(lab_run.scenario, adapter_snapshot, grid=lab_run.grid)
