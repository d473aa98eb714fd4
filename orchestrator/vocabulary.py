"""The names replay depends on, defined once: streams, who an input is for, planner labels, halt reasons.

A string here copied into a second module is a replay bug waiting for an edit:
import it instead. Which events end a stream and which are inputs are properties
of the event classes (`Event.ends_stream`, `Event.is_input` in
`orchestrator.events`); this module answers the questions callers ask about a
recorded event. Whose input an event is follows from its stream: the world's
facts are every mission's, a robot's reports its missions', a mission stream's
inputs that mission's.
"""

from __future__ import annotations

from orchestrator.events import end_event_types, event_class

WORLD_STREAM = "world"
SYSTEM_STREAM = "system"
#: The simulator's own record: its start, clock anchors and snapshots (the world host writes it).
SIMULATION_STREAM = "simulation"
MISSION_PREFIX = "mission-"
ROBOT_PREFIX = "robot-"

#: The planner name of the mission's own plan repair (no planner was asked): a decision, not an input.
REPAIR_PLANNER = "amrorch-plan-repair"
#: The planner name of a plan a person wrote (PlanSubmitted): a decision re-derived from that input.
HUMAN_PLANNER = "human"
#: ActionFinished.detail of an action the mission halted while it ran; the world reads it as a cancel.
HALTED_BY_MISSION = "halted by the mission"
#: ActionFinished.detail prefixes of a move a robot or a person blocked (`sim/robot.py`): they move on,
#: so the destination is not cut off.
BLOCKED_BY_MOVABLE = ("blocked by robot ", "blocked by person ")
#: The one option of the help request an aborted mission leaves (AbortMission): its robot's return to
#: service answers it, and it stays open until then.
REBOOT = "reboot"

END_EVENT_TYPES = end_event_types()
#: The dispatcher's decisions on a mission stream: they give the mission its robot before it starts and
#: are re-derived by the dispatcher's replay (`orchestrator.dispatch.verify`), never by the mission's.
DISPATCH_EVENT_TYPES = frozenset({"TaskAssigned", "TaskReassigned"})


def mission_stream(mission_id: str) -> str:
    return MISSION_PREFIX + mission_id


def robot_stream(robot: str) -> str:
    return ROBOT_PREFIX + robot


def mission_of_stream(stream_id: str) -> str | None:
    """The mission id of a `mission-<id>` stream, else None."""
    return stream_id[len(MISSION_PREFIX) :] if stream_id.startswith(MISSION_PREFIX) else None


def robot_of_stream(stream_id: str) -> str | None:
    """The robot of a `robot-<name>` stream, else None."""
    return stream_id[len(ROBOT_PREFIX) :] if stream_id.startswith(ROBOT_PREFIX) else None


def is_input(event_type: str) -> bool:
    """Whether events of this type enter the log from outside every decision (`Event.is_input`):
    replay feeds them, never re-derives them. An unknown type is not an input."""
    cls = event_class(event_type)
    return cls is not None and cls.is_input


def world_model_stream(stream_id: str) -> bool:
    """Streams a WorldModel folds: the world's facts and every robot's reports."""
    return stream_id == WORLD_STREAM or stream_id.startswith(ROBOT_PREFIX)


__all__ = [
    "DISPATCH_EVENT_TYPES",
    "END_EVENT_TYPES",
    "HALTED_BY_MISSION",
    "HUMAN_PLANNER",
    "MISSION_PREFIX",
    "REBOOT",
    "REPAIR_PLANNER",
    "ROBOT_PREFIX",
    "SIMULATION_STREAM",
    "SYSTEM_STREAM",
    "WORLD_STREAM",
    "is_input",
    "mission_of_stream",
    "mission_stream",
    "robot_of_stream",
    "robot_stream",
    "world_model_stream",
]
