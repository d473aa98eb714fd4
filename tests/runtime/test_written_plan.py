"""A plan written by a person replaces the planner's, is run, and replays; a bad one is refused with its step."""

from __future__ import annotations

from orchestrator.events import PlanProduced, PlanSubmitted, TreeDispatched
from orchestrator.knowledge.world import WorldModel
from orchestrator.mission.planning_world import planning_world
from orchestrator.mission.state import MissionOrder, MissionState
from orchestrator.planning.written import check_written_plan
from orchestrator.replay.memlog import MemoryLog
from orchestrator.replay.verify import verify
from orchestrator.runtime.cases import BOX_ORDER, CaseStudy, run_case
from orchestrator.runtime.scripts import ScheduledInput
from orchestrator.vocabulary import HUMAN_PLANNER, mission_stream

# Not the planner's plan: the robot passes by its dock on the way from warehouse_1 to workstation_1.
DETOUR = (
    ("undock", "idmind"),
    ("move_base", "dock", "warehouse_1", "idmind"),
    ("wait_until_loading", "warehouse_1", "box_1", "idmind"),
    ("move_base", "warehouse_1", "dock", "idmind"),
    ("move_base", "dock", "workstation_1", "idmind"),
    ("wait_until_unload", "workstation_1", "box_1", "idmind"),
    ("dock", "idmind"),
)
TEXT = "\n".join(f"({' '.join(a)})" for a in DETOUR)


def _lab_world():
    order = MissionOrder("o1", "workstation_1", "box", "box_1")
    return planning_world(WorldModel.lab(), MissionState("m", "idmind", orders={"o1": order}))


def test_a_written_plan_is_checked_step_by_step():
    world = _lab_world()
    assert check_written_plan(TEXT, world).error is None
    skipped = check_written_plan(TEXT.replace("(undock idmind)\n", ""), world).error
    assert skipped == "step 1 (move_base dock warehouse_1 idmind): precondition does not hold"
    short = check_written_plan("\n".join(TEXT.splitlines()[:4]), world).error
    assert short.startswith("the plan does not reach the goal")
    assert "box_9" in check_written_plan(TEXT.replace("box_1", "box_9"), world).error
    assert check_written_plan("(undock", world).error.startswith("<plan>:")


def test_a_submitted_plan_replaces_the_planners_runs_and_replays():
    case = CaseStudy(
        name="written plan",
        scenario="lab",
        mission_id="w1",
        robot="idmind",
        orders=(BOX_ORDER,),
        inputs=(ScheduledInput(0.0, mission_stream("w1"), PlanSubmitted("w1", DETOUR, TEXT, "ana")),),
    )
    store = MemoryLog()
    end = run_case(case, store)
    assert end.outcome == "completed" and end.delivered == ("order_1",)
    plans = [r.event for r in store.read_all() if isinstance(r.event, PlanProduced)]
    assert [(p.planner, p.actions) for p in plans] == [(HUMAN_PLANNER, DETOUR)]
    assert sum(isinstance(r.event, TreeDispatched) for r in store.read_all()) == len(plans)
    (report,) = verify(store, "w1")
    assert report.identical, report.describe()
