"""Event histories the knowledge tests fold: case study 4.1 on the lab world."""

from __future__ import annotations

from orchestrator import events as ev
from orchestrator.store import ANY_VERSION, EventStore, NewEvent


def append_case_41(
    store: EventStore,
    mission: str = "m1",
    robot: str = "idmind",
    t0: float = 0.0,
    ticks: int = 3,
    complete: bool = True,
) -> None:
    """A case-study-4.1 history: box_1 not found at warehouse_1, fetched from workstation_2."""
    plan1 = (
        ("undock", robot),
        ("move_base", robot, "dock", "warehouse_1"),
        ("wait_until_loading", robot, "warehouse_1", "box_1"),
    )
    plan2 = (("undock", robot), ("move_base", robot, "dock", "workstation_2"))
    stream = f"mission-{mission}"

    def put(stream_id: str, t: float, *events: ev.Event) -> None:
        store.append(stream_id, [NewEvent(e, sim_time=t) for e in events], ANY_VERSION, correlation_id=mission)

    put(
        stream,
        t0 + 1.0,
        ev.GoalAccepted(
            mission,
            robot,
            (
                {
                    "order_id": f"{mission}-o1",
                    "component_type": "box",
                    "component": "box_1",
                    "destination": "workstation_1",
                    "quantity": 1,
                    "priority": "High",
                    "time_constraint": "Tight",
                },
            ),
        ),
    )
    put(stream, t0 + 1.5, ev.PlanProduced(mission, "p1", plan1, 3.0, "fast-downward", "24.06", 0.1, "h1"))
    put(stream, t0 + 2.0, ev.TreeDispatched(mission, "p1", "<root/>"))
    for i in range(ticks):
        put(stream, t0 + 2.1 + i * 0.1, ev.TreeTicked(mission, i + 1, 0, (("root", "IDLE", "RUNNING"),)))
    put(stream, t0 + 3.0, ev.ActionStarted(mission, robot, "undock", (robot,)))
    put(stream, t0 + 4.0, ev.ActionFinished(mission, robot, "undock", (robot,), "SUCCESS"))
    put(
        stream,
        t0 + 5.0,
        ev.FailureDetected(
            mission,
            "f1",
            "plan_monitor",
            ("move_base", robot, "dock", "warehouse_1"),
            "box_1 not at warehouse_1",
            "ObjectNotFound",
        ),
    )
    put("world", t0 + 5.0, ev.InventoryChanged("box_1", "box", None, "warehouse_1"))
    put(
        stream,
        t0 + 5.5,
        ev.FailureDiagnosed(
            mission,
            "f1",
            "ObjectNotFound",
            ("InaccurateInventory",),
            "task impossible, an equivalent task exists",
            "High",
            "Tight",
            "Available",
        ),
    )
    put(
        stream,
        t0 + 6.0,
        ev.RecoveryDecided(
            mission, "f1", "ChangeForEquivalentTask", "table1-rule1", details={"chosen": "workstation_2"}
        ),
    )
    put(stream, t0 + 7.0, ev.PlanProduced(mission, "p2", plan2, 2.0, "fast-downward", "24.06", 0.1, "h2"))
    put(stream, t0 + 7.0, ev.PlanAdapted(mission, "p1", "p2", "f1", "ObjectNotFound"))
    if complete:
        put(stream, t0 + 20.0, ev.MissionCompleted(mission, ("box_ws2_01",)))
