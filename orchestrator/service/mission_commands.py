"""Commands on a mission and a robot from the HTTP API: each one input event, written once, or refused.

A mission command (an order added) is appended to the mission's stream at the version
its check read, so a command racing the mission's end is refused rather than written
after it; an `Idempotency-Key` becomes the command id and a repeat returns the first
position. A robot's service change is a `RobotServiceChanged` on the world stream; a
return to service answers the robot's open `reboot` help requests. Pure log work: the
routes are in `app.py`.
"""

from __future__ import annotations

from dataclasses import dataclass

from orchestrator.errors import ConcurrencyError, OrchestratorError
from orchestrator.events import Event, RobotServiceChanged
from orchestrator.mission.planning_world import planning_world
from orchestrator.mission.state import MissionOrder, MissionState
from orchestrator.planning import WorldState
from orchestrator.runtime.fleet_index import world_at
from orchestrator.store import ANY_VERSION, EventStore, NewEvent, RecordedEvent
from orchestrator.vocabulary import END_EVENT_TYPES, REBOOT, WORLD_STREAM, mission_stream

#: Times a command re-checks its mission when the stream moved under it (its worker ticked).
_ATTEMPTS = 50


class MissionNotFound(OrchestratorError):
    """No mission of that id in the log."""


class MissionStateConflict(OrchestratorError):
    """The mission's state forbids the command (it has ended, or is not in the state the command needs)."""


class CommandReused(OrchestratorError):
    """The Idempotency-Key was used before for a different command."""


@dataclass(frozen=True, slots=True)
class Recorded:
    position: int
    created: bool


def mission_command(
    store: EventStore, mission_id: str, event: Event, kind: str, idempotency_key: str | None = None
) -> Recorded:
    """Append `event` to the open mission `mission_id`; `kind` names the command in its command id."""
    stream = mission_stream(mission_id)
    command_id = None if idempotency_key is None else f"{kind}:{mission_id}:{idempotency_key}"
    for _ in range(_ATTEMPTS):
        records = store.read_stream(stream, decode=False)
        if not records:
            raise MissionNotFound(f"no mission {mission_id!r}")
        if command_id is not None:
            mine = next((r for r in records if r.command_id == command_id), None)
            if mine is not None:
                if mine.event_type != type(event).event_type:
                    raise CommandReused(idempotency_key or "")
                return Recorded(mine.position, False)
        ended = next((r for r in records if r.event_type in END_EVENT_TYPES), None)
        if ended is not None:
            raise MissionStateConflict(f"mission {mission_id!r} has ended ({ended.event_type})")
        try:
            (position,) = store.append(stream, [NewEvent(event)], len(records), command_id, correlation_id=None)
            return Recorded(position, True)
        except ConcurrencyError:
            continue  # the mission moved on (a tick): check it again
    raise MissionStateConflict(f"mission {mission_id!r} kept changing; try again")


def open_reboot_requests(records: list[RecordedEvent], robot: str, answered: set[str]) -> tuple[str, ...]:
    """Ids of `reboot` help requests of the robot's missions not yet answered, in log order."""
    out = []
    robots: dict[str, str] = {}
    for r in records:
        if r.event_type in ("GoalAccepted", "TaskAssigned", "TaskReassigned"):
            robots[r.stream_id] = r.payload["robot"]
        elif (
            r.event_type == "HelpRequested"
            and robots.get(r.stream_id) == robot
            and REBOOT in r.payload.get("options", ())
            and r.payload["request_id"] not in answered
        ):
            out.append(r.payload["request_id"])
    return tuple(out)


def written_plan_world(store: EventStore, view) -> WorldState:
    """The planning world a written plan must run in: the log's world now, the mission's robot where it
    stands, its orders not yet delivered (`view`: the mission's `MissionView`)."""
    world = world_at(store, robot=view.robot)
    robot = world.robot(view.robot)
    orders = {o["order_id"]: MissionOrder.from_payload(o) for o in view.orders}
    state = MissionState(
        view.mission_id,
        view.robot,
        orders=orders,
        delivered=list(view.delivered),
        docked=robot.docked,
        carrying=list(world.carried_by(view.robot)),
    )
    return planning_world(world, state)


def change_service(store: EventStore, event: RobotServiceChanged, idempotency_key: str | None = None) -> Recorded:
    """Record a robot's service change on the world stream (a repeated key returns the first)."""
    command_id = None if idempotency_key is None else f"service:{event.robot}:{idempotency_key}"
    before = store.last_position()
    (position,) = store.append(WORLD_STREAM, [NewEvent(event)], ANY_VERSION, command_id, correlation_id=None)
    return Recorded(position, position > before)


__all__ = [
    "CommandReused",
    "MissionNotFound",
    "MissionStateConflict",
    "Recorded",
    "change_service",
    "mission_command",
    "open_reboot_requests",
    "written_plan_world",
]
