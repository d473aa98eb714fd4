"""`amrorch demo`: an end-to-end run on a fresh SQLite database, printed as a short audit.

Until the missions of case study 4.1 run through the simulator (issue 6), the demo
appends a recorded delivery mission, reads it back, folds it into mission state
and prints what happened.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path

import sqlalchemy as sa

from orchestrator.events import (
    ActionFinished,
    ActionStarted,
    Event,
    GoalAccepted,
    MissionCompleted,
    PlanProduced,
    PolicyConfigured,
    TreeDispatched,
)
from orchestrator.store import NO_STREAM, NewEvent, open_store

_FIG6_PLAN = (
    ("undock", "idmind"),
    ("move_base", "idmind", "dock", "warehouse_1"),
    ("wait_until_loading", "idmind", "warehouse_1", "box_1"),
    ("move_base", "idmind", "warehouse_1", "workstation_1"),
    ("wait_until_unload", "idmind", "workstation_1", "box_1"),
    ("dock", "idmind"),
)


@dataclass
class MissionSummary:
    """Mission state folded from its stream."""

    mission_id: str = ""
    robot: str = ""
    orders: int = 0
    plan: tuple[tuple[str, ...], ...] = ()
    actions_done: list[str] = field(default_factory=list)
    delivered: tuple[str, ...] = ()
    state: str = "new"


def evolve(state: MissionSummary, event: Event) -> MissionSummary:
    """Fold one event into the summary."""
    if isinstance(event, GoalAccepted):
        state.mission_id, state.robot, state.orders, state.state = (
            event.mission_id, event.robot, len(event.orders), "accepted")
    elif isinstance(event, PlanProduced):
        state.plan, state.state = event.actions, "planned"
    elif isinstance(event, TreeDispatched):
        state.state = "running"
    elif isinstance(event, ActionFinished) and event.status == "SUCCESS":
        state.actions_done.append(event.action)
    elif isinstance(event, MissionCompleted):
        state.delivered, state.state = event.delivered, "completed"
    return state


def _demo_events() -> list[NewEvent]:
    events: list[NewEvent] = [
        NewEvent(GoalAccepted("demo", "idmind", ({
            "order_id": "o1", "component_type": "box", "component": "box_1",
            "destination": "workstation_1", "quantity": 1,
            "priority": "LowPriority", "time_constraint": "FlexibleSchedule"},)), 0.0),
        NewEvent(PlanProduced("demo", "demo-p1", _FIG6_PLAN, 6.0, "recorded", "-", 0.0, "-"), 0.1),
        NewEvent(TreeDispatched("demo", "demo-p1", "<root BTCPP_format=\"4\"/>"), 0.2),
    ]
    t = 0.2
    for action in _FIG6_PLAN:
        t += 1.0
        events.append(NewEvent(ActionStarted("demo", "idmind", action[0], action[1:]), t))
        t += 9.0
        events.append(NewEvent(ActionFinished("demo", "idmind", action[0], action[1:], "SUCCESS"), t))
    events.append(NewEvent(MissionCompleted("demo", ("box_1",)), t))
    return events


def run_demo(url: str, echo: Callable[[str], None] = print) -> MissionSummary:
    """Append the demo mission to a fresh database at `url`, replay it and print a summary."""
    parsed = sa.make_url(url)
    if parsed.get_backend_name() == "sqlite" and parsed.database:
        for suffix in ("", "-wal", "-shm"):
            Path(parsed.database + suffix).unlink(missing_ok=True)
    with open_store(url) as store:
        store.append("system", [PolicyConfigured()], NO_STREAM, sim_time=0.0)
        positions = store.append(
            "mission-demo", _demo_events(), NO_STREAM, command_id="demo-1", correlation_id="demo"
        )
        again = store.append(
            "mission-demo", _demo_events(), NO_STREAM, command_id="demo-1", correlation_id="demo"
        )
        assert again == positions, "idempotent append returned other positions"
        state = MissionSummary()
        for recorded in store.read_stream("mission-demo"):
            assert recorded.event is not None
            state = evolve(state, recorded.event)
            echo(f"t={recorded.sim_time:7.1f}  #{recorded.position:<3} {recorded.event_type}")
        stats = store.stats()
    echo("")
    echo(f"mission {state.mission_id}: {state.state}; robot {state.robot}; "
         f"{len(state.actions_done)}/{len(state.plan)} actions; delivered {', '.join(state.delivered)}")
    echo(f"log: {stats.events} events in {stats.streams} streams at {store.url_for_display}")
    return state
