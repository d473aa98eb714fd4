"""A plan split into per-robot branches keeps its cross-robot orderings in every interleaving (issue 13)."""

import re
import xml.etree.ElementTree as ET

import pytest

from orchestrator.bt import RUNNING, SUCCESS, Registry, load_tree, tree_nodes_model
from orchestrator.planning.actions import ACTION_PORTS, SET_STEP_DONE, SET_STEP_PENDING, WAIT_FOR_STEP
from orchestrator.planning.bt_export import plan_to_bt_xml, plan_waits
from orchestrator.planning.bt_nodes import register_plan_actions, register_plan_feasible
from orchestrator.planning.manager import build_problem, check_task, make_plan
from orchestrator.planning.orderings import cross_robot_waits, step_dependencies
from orchestrator.planning.outcomes import PlanFound
from orchestrator.planning.problem import ROADS
from orchestrator.planning.synthetic import synthetic_world
from orchestrator.planning.validate import StepAccess, check_plan
from orchestrator.planning.world import HIGH_PRIORITY, Component, Order, Robot
from tests.planning.planning_lab import lab_world

ORDERING_NODES = (SET_STEP_PENDING, SET_STEP_DONE, WAIT_FOR_STEP)


def two_robots_with_a_priority():
    """amr_a brings the HighPriority cylinder, amr_b the box, which must not be unloaded first."""
    return lab_world(
        robots=(Robot("amr_a", "dock"), Robot("amr_b", "dock")),
        components=(Component("cylinder_1", "cylinder", "warehouse_2"), Component("box_1", "box", "warehouse_1")),
        orders=(
            Order("o_low", "workstation_1", component="box_1"),
            Order("o_high", "workstation_2", component="cylinder_1", priority=HIGH_PRIORITY),
        ),
        name="priority_across_robots",
    )


class Scheduler:
    """Plan actions that run until the scheduler lets exactly one of them finish per tick."""

    def __init__(self) -> None:
        self.running: dict[str, tuple[str, ...]] = {}
        self.finish: str | None = None
        self.timeline: list[tuple[str, tuple[str, ...]]] = []  # ("start" | "end", action)

    def start(self, node):
        action = (node.id, *(node.get_input(port) for _, port in ACTION_PORTS[node.id]))
        self.running[node.path] = action
        self.timeline.append(("start", action))
        return RUNNING

    def poll(self, node):
        if node.path != self.finish:
            return RUNNING
        self.timeline.append(("end", self.running.pop(node.path)))
        self.finish = None
        return SUCCESS

    def order(self, event: str) -> tuple[tuple[str, ...], ...]:
        """The actions in the order they started or ended."""
        return tuple(action for kind, action in self.timeline if kind == event)

    def before(self, first: tuple[str, tuple[str, ...]], then: tuple[str, tuple[str, ...]]) -> bool:
        return self.timeline.index(first) < self.timeline.index(then)


def _run(xml: str, choices: list[int], *, rounds: int = 1):
    """Tick the tree, finishing the `choices[k]`-th running action (by path) at decision k (0 after
    the list ends); returns the scheduler and how many actions could finish at each decision."""
    scheduler = Scheduler()
    registry = Registry()
    register_plan_actions(registry, scheduler.start, scheduler.poll)
    register_plan_feasible(registry, lambda node: True)
    tree = load_tree(xml, registry)
    branching: list[int] = []
    for _ in range(rounds):  # a later round re-runs the completed tree from its start
        tree.tick()
        while tree.status is RUNNING:
            running = sorted(scheduler.running)
            assert running, "deadlock: the tree waits but no action runs"
            pick = choices[len(branching)] if len(branching) < len(choices) else 0
            branching.append(len(running))
            scheduler.finish = running[pick]
            tree.tick()
        assert tree.status is SUCCESS
    return scheduler, branching


def every_interleaving(xml: str, **kwargs):
    """The scheduler of every run: each order in which the running actions may finish."""
    stack: list[list[int]] = [[]]
    while stack:
        prefix = stack.pop()
        scheduler, branching = _run(xml, prefix, **kwargs)
        yield scheduler
        full = prefix + [0] * (len(branching) - len(prefix))
        for decision in range(len(prefix), len(branching)):
            stack.extend(full[:decision] + [alt] for alt in range(1, branching[decision]))


def _without_ordering_nodes(xml: str) -> str:
    """The tree as bt_export wrote it before issue 13: the same branches, no waits."""
    return re.sub(rf"\s*<(?:{'|'.join(ORDERING_NODES)}) [^>]*/>", "", xml)


HIGH_UNLOAD = ("wait_until_unload", "workstation_2", "cylinder_1", "amr_a")
LOW_UNLOAD = ("wait_until_unload", "workstation_1", "box_1", "amr_b")


def _valid(parsed, actions) -> bool:
    return check_plan(parsed.domain, parsed.problem, actions).valid


def _execution_valid(parsed, run: Scheduler) -> bool:
    """VAL's check of what the robots did: an action takes effect when it ends, and its precondition
    holds in the world its finished predecessors left both when it starts and when it ends; the
    actions in the order they finished reach the goal."""
    finished: list[tuple[str, ...]] = []
    for kind, action in run.timeline:
        if not check_plan(parsed.domain, parsed.problem, [*finished, action], reach_goal=False).valid:
            return False
        if kind == "end":
            finished.append(action)
    return _valid(parsed, finished)


def _priority_kept(scheduler: Scheduler) -> bool:
    """The box's unload started only once the cylinder's unload had finished."""
    return scheduler.before(("end", HIGH_UNLOAD), ("start", LOW_UNLOAD))


@pytest.fixture(scope="module")
def priority_plan():
    world = two_robots_with_a_priority()
    task, outcome = make_plan(world)
    assert isinstance(outcome, PlanFound)
    assert HIGH_UNLOAD in outcome.actions and LOW_UNLOAD in outcome.actions, "the test needs a split plan"
    return world, check_task(task), outcome.actions


def test_every_interleaving_of_the_split_plan_keeps_the_priority_and_is_valid(priority_plan):
    world, parsed, actions = priority_plan
    xml = plan_to_bt_xml(actions, world)
    runs = list(every_interleaving(xml))
    assert len(runs) > 20  # the two robots really interleave
    assert len({run.order("end") for run in runs}) == len(runs)  # each run a different order
    for run in runs:
        assert _priority_kept(run), run.timeline
        assert sorted(run.order("end")) == sorted(actions)
        assert _execution_valid(parsed, run)


def test_without_the_waits_some_interleavings_break_the_priority_and_val_says_so(priority_plan):
    world, parsed, actions = priority_plan
    runs = list(every_interleaving(_without_ordering_nodes(plan_to_bt_xml(actions, world))))
    broken = [run for run in runs if not _priority_kept(run)]
    assert broken and len(broken) < len(runs)
    assert not any(_execution_valid(parsed, run) for run in broken)
    assert all(_execution_valid(parsed, run) for run in runs if _priority_kept(run))


def test_the_waiting_step_waits_for_the_other_robots_step_and_nothing_else(priority_plan):
    world, _, actions = priority_plan
    tree = ET.fromstring(plan_to_bt_xml(actions, world))
    sequence = tree.find("BehaviorTree/ReactiveSequence/Sequence")
    high = actions.index(HIGH_UNLOAD)
    entry = f"{{step_{high}_done}}"
    assert [(el.tag, el.attrib) for el in sequence][:1] == [(SET_STEP_PENDING, {"done": entry})]
    branches = {branch[0].attrib["r"]: [el.tag for el in branch] for branch in sequence.find("Parallel")}
    low_branch = next(el for el in sequence.find("Parallel") if el[0].attrib["r"] == "amr_b")
    tags = [el.tag for el in low_branch]
    wait = tags.index(WAIT_FOR_STEP)
    assert low_branch[wait].attrib == {"done": entry} and low_branch[wait + 1].attrib["o"] == "box_1"
    assert branches["amr_a"].count(SET_STEP_DONE) == 1 and tags.count(WAIT_FOR_STEP) == 1


def test_a_re_run_of_the_completed_tree_waits_again(priority_plan):
    world, _, actions = priority_plan
    xml = plan_to_bt_xml(actions, world)
    # choice 0 finishes amr_b's (first branch's) action whenever it can: it reaches its wait early
    run, _ = _run(xml, [], rounds=2)
    first = Scheduler()
    first.timeline = run.timeline[: len(run.timeline) // 2]
    assert _priority_kept(first) and _priority_kept(_second_half(run))
    # the reset is what keeps the second round waiting
    stale, _ = _run(re.sub(rf"\s*<{SET_STEP_PENDING} [^>]*/>", "", xml), [], rounds=2)
    assert not _priority_kept(_second_half(stale))


def _second_half(run: Scheduler) -> Scheduler:
    later = Scheduler()
    later.timeline = run.timeline[len(run.timeline) // 2 :]
    return later


def test_a_hand_over_between_robots_is_kept_in_order():
    world = lab_world(
        robots=(Robot("amr_a", "dock"), Robot("amr_b", "workstation_1", docked=False)),
        components=(Component("box_1", "box", "warehouse_1"),),
        orders=(Order("o1", "workstation_3", component="box_1"),),
        dock_at_end=False,
    )
    plan = (
        ("undock", "amr_a"),
        ("move_base", "dock", "warehouse_1", "amr_a"),
        ("wait_until_loading", "warehouse_1", "box_1", "amr_a"),
        ("move_base", "warehouse_1", "workstation_2", "amr_a"),
        ("wait_until_unload", "workstation_2", "box_1", "amr_a"),
        ("move_base", "workstation_1", "workstation_2", "amr_b"),
        ("wait_until_loading", "workstation_2", "box_1", "amr_b"),
        ("move_base", "workstation_2", "workstation_3", "amr_b"),
        ("wait_until_unload", "workstation_3", "box_1", "amr_b"),
    )
    parsed = check_task(build_problem(world, moves=ROADS))  # the hand-over place is no order's
    assert _valid(parsed, plan)
    assert plan_waits(plan, world) == {6: (4,)}
    runs = list(every_interleaving(plan_to_bt_xml(plan, world)))
    assert len(runs) > 1
    for run in runs:
        assert run.before(("end", plan[4]), ("start", plan[6]))
        assert _execution_valid(parsed, run)


def test_independent_robot_shares_get_no_waits():
    world = synthetic_world(3, 6, 10)
    _, outcome = make_plan(world)
    xml = plan_to_bt_xml(outcome.actions, world)
    assert not any(node in xml for node in ORDERING_NODES)


def test_a_wait_implied_through_a_third_robot_is_not_repeated():
    # c's step 2 needs a's step 0 and b's step 1; b's step 1 already waited for a's step 0
    dependencies = (frozenset(), frozenset({0}), frozenset({0, 1}))
    assert cross_robot_waits(["a", "b", "c"], dependencies) == {1: (0,), 2: (1,)}
    # a robot's own earlier steps are its branch's order, never a wait
    assert cross_robot_waits(["a", "a", "b"], (frozenset(), frozenset({0}), frozenset({1}))) == {2: (1,)}


def test_steps_interfere_on_read_after_write_write_after_read_and_write_after_write():
    p, q = ("p", "x"), ("q", "x")
    accesses = (
        StepAccess(frozenset(), frozenset({p})),  # 0 writes p
        StepAccess(frozenset({p}), frozenset()),  # 1 reads p: after 0
        StepAccess(frozenset(), frozenset({q})),  # 2 independent
        StepAccess(frozenset(), frozenset({p})),  # 3 writes p: after 0 (write) and 1 (read)
        StepAccess(frozenset({("*", "q")}), frozenset()),  # 4 scans q: after 2
        StepAccess(frozenset(), frozenset({("q", "y")})),  # 5 writes a q atom: after the scan 4
    )
    assert step_dependencies(accesses) == (
        frozenset(),
        frozenset({0}),
        frozenset(),
        frozenset({0, 1}),
        frozenset({2}),
        frozenset({4}),
    )


def test_the_ordering_nodes_are_in_the_registry_model_for_groot():
    registry = Registry()
    register_plan_actions(registry, lambda node: SUCCESS)
    model = ET.fromstring(tree_nodes_model(registry)).find("TreeNodesModel")
    found = {el.attrib["ID"]: el for el in model}
    for node in ORDERING_NODES:
        assert found[node].tag == "Action"
    assert found[SET_STEP_DONE].find("output_port").attrib["name"] == "done"
    assert found[WAIT_FOR_STEP].find("input_port").attrib["name"] == "done"
