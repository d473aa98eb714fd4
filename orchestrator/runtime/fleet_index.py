"""A worker's index of the log: each robot's world model, the dispatcher's book, the unfinished missions.

A worker folds every record it reads into its index (`FleetIndex.fold`): a new
mission's world model is a copy of its robot's, the dispatcher decides on the book,
and the mission index says which goals are eligible. Folding the whole log when a
worker starts would grow with the log's age, so the world's owner checkpoints the
index (`store.checkpoints`, name `fleet-index`) every few thousand positions, and a
worker that starts restores the newest checkpoint and folds only what came after.

A checkpoint holds exactly what folding the log from its start to the checkpoint's
position gives (`encode`; a test holds a restored index to the full fold): the world
models as their facts (each robot's as its difference from the world stream's
model), the book's robots and unfinished missions, and the index's unfinished
missions. Finished missions are left out: no decision of either reads them.
"""

from __future__ import annotations

import zlib
from collections.abc import Callable, Iterator
from dataclasses import dataclass
from typing import Any, TypeVar

import orjson

from orchestrator.dispatch.assign import DispatchPolicy
from orchestrator.dispatch.book import FleetBook, MissionEntry, RobotEntry
from orchestrator.errors import OrchestratorError
from orchestrator.events import GoalAccepted
from orchestrator.knowledge.world import WorldModel
from orchestrator.log import get_logger
from orchestrator.store import EventStore, RecordedEvent
from orchestrator.store.checkpoints import CheckpointTable, checkpoint_table
from orchestrator.vocabulary import (
    DISPATCH_EVENT_TYPES,
    END_EVENT_TYPES,
    WORLD_STREAM,
    mission_of_stream,
    robot_stream,
    world_model_stream,
)

log = get_logger("runtime.fleet_index")
T = TypeVar("T")

#: The checkpoint name of a worker's index; `FORMAT` changes whenever what is encoded does.
CHECKPOINT = "fleet-index"
FORMAT = 1


class CheckpointUnreadable(OrchestratorError):
    """A checkpoint this code cannot restore (another format, or damaged): fold the log instead."""


class RobotWorlds:
    """One world model per robot (the world stream and that robot's reports), folded as the log grows.

    A new mission's world model is a copy of its robot's; folding once for every robot
    instead of once per mission keeps a mission's start cheap whatever the log's age.
    """

    def __init__(self, base: WorldModel | None = None, models: dict[str, WorldModel] | None = None) -> None:
        self.base = base or WorldModel()  # the world stream alone: for robots first seen later
        self.models: dict[str, WorldModel] = models or {}

    def fold(self, records: list[RecordedEvent]) -> None:
        for r in records:
            if r.stream_id == WORLD_STREAM:
                self.base.apply(r.event, r.position)
                for model in self.models.values():
                    model.apply(r.event, r.position)
            elif r.stream_id.startswith("robot-"):
                robot = r.stream_id.removeprefix("robot-")
                model = self.models.get(robot)
                if model is None:
                    model = self.models[robot] = self.base.copy()
                model.apply(r.event, r.position)

    def world(self, robot: str) -> WorldModel:
        """The robot's world model itself (the world stream's for a robot not reported on yet)."""
        return self.models.get(robot) or self.base

    def copy(self, robot: str) -> WorldModel:
        model = self.models.get(robot)
        if model is None:
            model = self.models[robot] = self.base.copy()
        return model.copy()


@dataclass(slots=True)
class KnownMission:
    """What the worker's scan of the log learned about one mission."""

    goal_position: int = 0
    robot: str = ""
    finished: bool = False
    started: bool = False


class FleetIndex:
    """See the module docstring. `book` is the dispatcher's (a `DispatchDesk`'s), folded here too."""

    def __init__(self, book: FleetBook, position: int = 0) -> None:
        self.book = book
        self.worlds = RobotWorlds()
        self.known: dict[str, KnownMission] = {}
        #: The last position folded.
        self.position = position

    def fold(self, records: list[RecordedEvent]) -> None:
        """Take in records read after `position`, in position order."""
        if not records:
            return
        self.worlds.fold(records)
        self.book.fold(records)
        for r in records:
            mission_id = mission_of_stream(r.stream_id)
            if mission_id is None:
                continue
            known = self.known.setdefault(mission_id, KnownMission())
            if r.event_type == "GoalAccepted" and isinstance(r.event, GoalAccepted):
                known.goal_position, known.robot = r.position, r.event.robot
            elif r.event_type in DISPATCH_EVENT_TYPES:
                known.robot = r.payload["robot"]
            elif r.event_type == "TreeTicked":
                known.started = True
            elif r.event_type in END_EVENT_TYPES:
                known.finished = True
        self.position = max(self.position, records[-1].position)

    # -- checkpoints ------------------------------------------------------------------

    def encode(self) -> bytes:
        """The index as a checkpoint's payload (compressed JSON; see the module docstring)."""
        base = _lines(self.worlds.base.facts())
        book = self.book
        payload = {
            "format": FORMAT,
            "position": self.position,
            "base": {"position": self.worlds.base.position, "facts": "".join(sorted(base))},
            "robots": {name: _difference(model, base) for name, model in sorted(self.worlds.models.items())},
            "book": {
                "position": book.position,
                "world": _difference(book.world, base),
                "robots": [[r.name, r.in_service, r.battery, r.why_out] for _, r in sorted(book.robots.items())],
                "missions": [
                    [m.mission_id, m.goal_position, m.robot, m.orders, m.dispatched, m.started]
                    for _, m in sorted(book.missions.items())
                    if not m.finished
                ],
            },
            "known": [
                [mission_id, k.goal_position, k.robot, k.started]
                for mission_id, k in sorted(self.known.items())
                if not k.finished
            ],
        }
        return zlib.compress(orjson.dumps(payload), 6)

    @classmethod
    def decode(cls, data: bytes, policy: DispatchPolicy | None = None) -> FleetIndex:
        """The index a checkpoint holds, its book deciding by `policy` (not in the checkpoint: configured).

        Raises CheckpointUnreadable for another format or a damaged payload.
        """

        def build(payload: dict[str, Any], base: set[str]) -> FleetIndex:
            index = cls(_book(payload["book"], base, policy), int(payload["position"]))
            index.worlds = RobotWorlds(
                _base_world(payload), {name: _rebuilt(diff, base) for name, diff in payload["robots"].items()}
            )
            index.known = {k[0]: KnownMission(int(k[1]), str(k[2]), False, bool(k[3])) for k in payload["known"]}
            return index

        return _read(data, build)


def robot_world(data: bytes, robot: str) -> WorldModel:
    """One robot's world model as a checkpoint holds it (the world stream's for a robot not in it)."""

    def build(payload: dict[str, Any], base: set[str]) -> WorldModel:
        diff = payload["robots"].get(robot)
        return _base_world(payload) if diff is None else _rebuilt(diff, base)

    return _read(data, build)


def book_of(data: bytes, policy: DispatchPolicy | None = None) -> FleetBook:
    """The dispatcher's book as a checkpoint holds it, deciding by `policy`."""
    return _read(data, lambda payload, base: _book(payload["book"], base, policy))


def current_book(store: EventStore, policy: DispatchPolicy | None = None) -> FleetBook | None:
    """The book of the newest readable index checkpoint (folded to its position: fold the log after it);
    None without one."""
    table = checkpoint_table(store)
    found = next(readable_checkpoints(table, store.last_position(), lambda d: book_of(d, policy)), None)
    return None if found is None else found[1]


def fleet_world(data: bytes) -> WorldModel:
    """The world stream and every robot's reports as a checkpoint holds them (the dispatcher's world)."""
    return _read(data, lambda payload, base: _rebuilt(payload["book"]["world"], base))


def readable_checkpoints(
    table: CheckpointTable | None, at_most: int, read: Callable[[bytes], T], **context: Any
) -> Iterator[tuple[int, T]]:
    """Each index checkpoint at or before `at_most`, newest first, as its position and what `read` makes
    of it; the ones it cannot read are logged (`index.checkpoint_refused`, with `context`) and passed over."""
    if table is None:
        return
    for position in table.positions(CHECKPOINT, at_most):
        data = table.get(CHECKPOINT, position)
        if data is None:  # pruned meanwhile
            continue
        try:
            value = read(data)
        except CheckpointUnreadable as exc:
            log.warning("index.checkpoint_refused", position=position, error=str(exc), **context)
            continue
        yield position, value


def world_at(store: EventStore, position: int | None = None, robot: str | None = None, **context: Any) -> WorldModel:
    """What `WorldModel.from_store(store, position, robots=(robot,))` gives (every robot's reports when
    `robot` is None; the newest position when `position` is None), from the newest readable index
    checkpoint at or before `position` and the log after it; from the log's start without one."""
    last = store.last_position() if position is None else position
    table = checkpoint_table(store)
    if robot is None:
        read, folds = fleet_world, world_model_stream
    else:
        own = robot_stream(robot)
        read, folds = (lambda data: robot_world(data, robot)), (lambda stream: stream in (WORLD_STREAM, own))
    for at, world in readable_checkpoints(table, last, read, **context):
        for r in store.read_all(at + 1, limit=last - at) if last > at else ():
            if r.position <= last and folds(r.stream_id):
                world.apply(r.event, r.position)
        return world
    return WorldModel.from_store(store, last, robots=None if robot is None else (robot,))


#: What reading a damaged payload raises (pyoxigraph's parser raises SyntaxError).
_DAMAGE = (KeyError, IndexError, TypeError, ValueError, AttributeError, SyntaxError)


def _read(data: bytes, build: Callable[[dict[str, Any], set[str]], T]) -> T:
    """What `build` makes of a checkpoint's payload and its world stream's facts (one a line);
    CheckpointUnreadable for another format or a damaged payload."""
    try:
        payload = orjson.loads(zlib.decompress(data))
    except (zlib.error, orjson.JSONDecodeError) as exc:
        raise CheckpointUnreadable(f"damaged: {type(exc).__name__}: {exc}") from None
    found = payload.get("format") if isinstance(payload, dict) else None
    if found != FORMAT:
        raise CheckpointUnreadable(f"format {found!r}, this code reads {FORMAT}")
    try:
        return build(payload, _lines(payload["base"]["facts"].encode()))
    except _DAMAGE as exc:
        raise CheckpointUnreadable(f"damaged: {type(exc).__name__}: {exc}") from None


def _base_world(payload: dict[str, Any]) -> WorldModel:
    return WorldModel.from_facts(payload["base"]["facts"].encode(), int(payload["base"]["position"]))


def _book(saved: dict[str, Any], base: set[str], policy: DispatchPolicy | None) -> FleetBook:
    return FleetBook(
        policy or DispatchPolicy(),
        world=_rebuilt(saved["world"], base),
        position=int(saved["position"]),
        robots={r[0]: RobotEntry(r[0], bool(r[1]), float(r[2]), str(r[3])) for r in saved["robots"]},
        missions={
            m[0]: MissionEntry(m[0], int(m[1]), str(m[2]), list(m[3]), bool(m[4]), bool(m[5]))
            for m in saved["missions"]
        },
    )


def _lines(ntriples: bytes) -> set[str]:
    # One fact a line: N-Triples is line-based, and the models never hold blank nodes (`world_delta`).
    return set(ntriples.decode().splitlines(keepends=True))


def _difference(model: WorldModel, base: set[str]) -> dict[str, Any]:
    facts = _lines(model.facts())
    # Sorted: the same index always encodes to the same bytes.
    return {"position": model.position, "add": "".join(sorted(facts - base)), "remove": "".join(sorted(base - facts))}


def _rebuilt(diff: dict[str, Any], base: set[str]) -> WorldModel:
    facts = (base - _lines(diff["remove"].encode())) | _lines(diff["add"].encode())
    return WorldModel.from_facts("".join(facts).encode(), int(diff["position"]))


__all__ = [
    "CHECKPOINT",
    "CheckpointUnreadable",
    "FleetIndex",
    "KnownMission",
    "RobotWorlds",
    "book_of",
    "current_book",
    "fleet_world",
    "readable_checkpoints",
    "robot_world",
    "world_at",
]
