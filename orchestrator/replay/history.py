"""One mission's slice of the log, split into what entered it (inputs) and what it decided.

The split follows DESIGN "Determinism contract": inputs are the policy, the goal,
new orders, world and robot observations and operator answers; everything else a
mission's runner appended (correlation id = mission id) is a decision. Robot action
results and planner outputs are decisions of their nodes that carry an input; the
recorded adapter and planner (`recorded.py`) read them back. Pure data, no I/O.
"""

from __future__ import annotations

from collections.abc import Collection, Iterable, Sequence
from dataclasses import dataclass, field

from orchestrator.errors import ConfigurationError
from orchestrator.events import (
    GoalAccepted,
    MissionHalted,
    OperatorResponded,
    PolicyConfigured,
    SimulationStarted,
)
from orchestrator.knowledge.world import WorldModel
from orchestrator.mission.context import WORLD_STREAM
from orchestrator.mission.runner import ScheduledInput
from orchestrator.mission.state import MissionOrder
from orchestrator.store import RecordedEvent

#: Event types that enter a mission's log from outside its decisions.
INPUT_TYPES = frozenset(
    {
        "PolicyConfigured",
        "GoalAccepted",
        "OrderAdded",
        "ObservationRecorded",
        "InventoryChanged",
        "OperatorResponded",
        "WorldLoaded",
        "SimulationStarted",
    }
)
#: Inputs the runner appends itself when it starts (not fed back as ScheduledInput).
_START_TYPES = frozenset({"PolicyConfigured", "GoalAccepted", "SimulationStarted"})
#: Payload fields that hold wall-clock readings; never part of a comparison.
WALL_CLOCK_FIELDS = frozenset({"wall_time"})
#: Payload fields that describe the machine a run happened on (SimulationStarted.numerics): kept
#: in the log and its exports, never compared when a re-run is checked against a log.
MACHINE_FIELDS = frozenset({"numerics"})


@dataclass(frozen=True, slots=True)
class TimedInput:
    """A recorded input and the log position it came from."""

    position: int
    scheduled: ScheduledInput


@dataclass
class MissionHistory:
    """What the log holds of one mission (see module docstring)."""

    mission_id: str
    robot: str
    policy: PolicyConfigured
    orders: tuple[MissionOrder, ...]
    simulation: SimulationStarted | None
    first_position: int
    last_position: int
    inputs: list[TimedInput] = field(default_factory=list)
    decisions: list[RecordedEvent] = field(default_factory=list)
    #: Positions this mission's replay re-creates (its own events and the answers it was fed).
    covered: set[int] = field(default_factory=set)

    @property
    def halts(self) -> list[tuple[float, MissionHalted]]:
        """Where the mission was halted between ticks (sim time, marker): a re-run halts there too."""
        return [(r.sim_time or 0.0, r.event) for r in self.decisions if isinstance(r.event, MissionHalted)]


def mission_ids(records: Iterable[RecordedEvent]) -> list[str]:
    """Missions in order of their first event (streams `mission-<id>`)."""
    seen: dict[str, None] = {}
    for r in records:
        if r.stream_id.startswith("mission-"):
            seen.setdefault(r.stream_id.removeprefix("mission-"), None)
    return list(seen)


def mission_history(records: Sequence[RecordedEvent], mission_id: str) -> MissionHistory:
    """Split the log (`records`, decoded, in position order) into the mission's inputs and decisions.

    An operator's answer appended from outside the runner (CLI, HTTP: no correlation
    id) is fed at the sim time of the mission's next event, the tick that read it.
    Raises ConfigurationError for a mission the log does not hold or whose goal is missing.
    """
    stream = f"mission-{mission_id}"
    own = [r for r in records if r.correlation_id == mission_id or r.stream_id == stream]
    return history_of(mission_id, own, outside_answers(records))


def index_missions(records: Sequence[RecordedEvent]) -> dict[str, list[RecordedEvent]]:
    """Each mission's own events (its stream, and what its runner appended elsewhere), in one pass."""
    own: dict[str, list[RecordedEvent]] = {}
    for r in records:
        if r.stream_id.startswith("mission-"):
            own.setdefault(r.stream_id.removeprefix("mission-"), []).append(r)
        elif r.correlation_id is not None:
            own.setdefault(r.correlation_id, []).append(r)
    return own


def outside_answers(records: Sequence[RecordedEvent]) -> list[RecordedEvent]:
    """Operator answers appended to the world stream from outside any mission's runner."""
    return [
        r
        for r in records
        if r.stream_id == WORLD_STREAM and r.correlation_id is None and isinstance(r.event, OperatorResponded)
    ]


def history_of(mission_id: str, own: list[RecordedEvent], answers: Sequence[RecordedEvent]) -> MissionHistory:
    """The MissionHistory of a mission's own events and the log's outside answers (see mission_history)."""
    if not own:
        raise ConfigurationError(f"no mission {mission_id!r} in the log")
    policy = next((r.event for r in own if isinstance(r.event, PolicyConfigured)), None)
    goal = next((r.event for r in own if isinstance(r.event, GoalAccepted)), None)
    if policy is None or goal is None:
        missing = "PolicyConfigured" if policy is None else "GoalAccepted"
        raise ConfigurationError(f"mission {mission_id!r}: the log holds no {missing}, nothing to replay")
    simulation = next((r.event for r in own if isinstance(r.event, SimulationStarted)), None)
    history = MissionHistory(
        mission_id=mission_id,
        robot=goal.robot,
        policy=policy,
        orders=tuple(MissionOrder.from_payload(dict(o)) for o in goal.orders),
        simulation=simulation,
        first_position=own[0].position,
        last_position=own[-1].position,
        covered={r.position for r in own},
    )
    started: set[str] = set()
    for r in own:
        if r.event_type in _START_TYPES and r.event_type not in started:
            started.add(r.event_type)
            continue
        if r.event_type in INPUT_TYPES:
            history.inputs.append(TimedInput(r.position, ScheduledInput(r.sim_time or 0.0, r.stream_id, r.event)))
        else:
            history.decisions.append(r)
    _add_outside_answers(history, answers, own)
    return history


def _add_outside_answers(history: MissionHistory, answers: Sequence[RecordedEvent], own: list[RecordedEvent]) -> None:
    times = [(r.position, r.sim_time or 0.0) for r in own]
    k = 0
    for r in answers:
        if not (history.first_position < r.position < history.last_position):
            continue
        while times[k][0] < r.position:
            k += 1
        # The runner feeds a ScheduledInput through the world stream, so it is seen once.
        history.inputs.append(TimedInput(r.position, ScheduledInput(times[k][1], WORLD_STREAM, r.event)))
        history.covered.add(r.position)
    history.inputs.sort(key=lambda i: (i.scheduled.at, i.position))


def world_streams(stream_id: str) -> bool:
    """Streams a WorldModel folds (`WorldModel.from_store`)."""
    return stream_id == WORLD_STREAM or stream_id.startswith("robot-")


def fold_world(model: WorldModel | None, records: Iterable[RecordedEvent], skip: Collection[int] = ()) -> WorldModel:
    """Fold world and robot events of `records` into `model` (a new one if None), except `skip`."""
    model = WorldModel() if model is None else model
    for r in records:
        if world_streams(r.stream_id) and r.position not in skip:
            model.apply(r.event, r.position)
    return model


__all__ = [
    "INPUT_TYPES", "MACHINE_FIELDS", "WALL_CLOCK_FIELDS", "MissionHistory", "TimedInput", "fold_world", "history_of",
    "index_missions", "mission_history", "mission_ids", "outside_answers", "world_streams",
]  # fmt: skip
