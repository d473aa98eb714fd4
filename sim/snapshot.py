"""The fleet snapshot: the whole state of a running simulation as one versioned JSON object.

`take(fleet)` gathers every part's state (scheduler with its queue and RNGs, world
edits, robots with their paths' recipes and MPC warm starts, operators, inventory,
jobs, faults to come, outages, the pose sampler's last states) under a `schema`
number and a `digest` of the content; `restore` checks both and that the scenario
and map are the ones the snapshot was taken on, then rebuilds a Fleet that goes on
exactly as the original would have. What is not stored comes from the scenario:
the map, people (a function of sim time), locations, operators' specs. Parts read
their own fields (`state` / `load_state`); this module is the envelope and the order.
"""

from __future__ import annotations

import hashlib
import json
import zlib
from collections.abc import Iterable
from dataclasses import asdict
from typing import TYPE_CHECKING, Any

from sim.faults import Fault
from sim.gridmap import OccupancyGrid
from sim.jobs import HELD, NAVIGATE, OPERATOR, Job
from sim.robot import RobotParams
from sim.shapes import Rect
from sim.specs import Scenario
from sim.statecodec import Reader, SnapshotError
from sim.trace import TraceWriter

if TYPE_CHECKING:
    from sim.fleet import Fleet

SCHEMA = 2  # bump with any change to what a snapshot holds or means; add an upgrade for the old one
#: Schema 1 had no robots stepping aside or held for a spot (`stepping_aside`, `idle_since`, `held`): it
#: reads as none, every robot idle for long.
READS = (1, SCHEMA)


def canonical_json(value: Any) -> str:
    """The one text of a JSON value the digest is taken over (sorted keys, no spaces, no NaN)."""
    return json.dumps(value, sort_keys=True, separators=(",", ":"), allow_nan=False)


def _digest(body: dict[str, Any]) -> str:
    return hashlib.sha256(canonical_json(body).encode("utf-8")).hexdigest()


def seal(body: dict[str, Any]) -> dict[str, Any]:
    """A snapshot of `body`: the schema number, then the body, and a digest of both."""
    sealed = {"schema": SCHEMA, **body}
    try:
        sealed["digest"] = _digest(sealed)
    except (TypeError, ValueError) as exc:  # a part wrote something that is not JSON data
        raise ValueError(f"the fleet's state is not JSON data: {exc}") from None
    return sealed


def open_snapshot(snapshot: Any) -> Reader:
    """A Reader over a snapshot whose schema this code reads and whose digest matches its content."""
    if not isinstance(snapshot, dict):
        raise SnapshotError(f"snapshot: expected a JSON object, got {type(snapshot).__name__}")
    if "schema" not in snapshot:
        raise SnapshotError("snapshot: missing field 'schema' (not a fleet snapshot?)")
    schema = snapshot["schema"]
    if schema not in READS or isinstance(schema, bool):
        raise SnapshotError(
            f"snapshot.schema: this simulator reads schemas {', '.join(map(str, READS))}, the snapshot has "
            f"schema {schema!r}; "
            "restore it with the code version that took it"
        )
    if not isinstance(snapshot.get("digest"), str):
        raise SnapshotError("snapshot: missing field 'digest'")
    body = {k: v for k, v in snapshot.items() if k != "digest"}
    try:
        actual = _digest(body)
    except (TypeError, ValueError) as exc:
        raise SnapshotError(f"snapshot: not JSON data ({exc})") from None
    if actual != snapshot["digest"]:
        raise SnapshotError(
            f"snapshot.digest: the content does not match its digest (it was changed or damaged after it "
            f"was taken): recorded {snapshot['digest'][:16]}..., content {actual[:16]}..."
        )
    return Reader(snapshot)


def identity(scenario: Scenario, grid: OccupancyGrid) -> dict[str, Any]:
    """What must be the same for a snapshot to be restored: scenario and robot names, and
    checksums of the map and of the places, operators, items and people the state refers to."""
    h, w = grid.shape
    locations = scenario.locations.items()
    return {
        "name": scenario.name,
        "robots": [r.name for r in scenario.robots],
        "map": {
            "cells": [h, w],
            "resolution": grid.resolution,
            "origin": list(grid.origin),
            "crc32": zlib.crc32(grid.state.tobytes()),
        },
        "locations_crc32": _crc(repr((n, loc.kind, loc.pose.x, loc.pose.y, loc.pose.theta)) for n, loc in locations),
        "operators_crc32": _crc(
            repr(
                (
                    o.name,
                    o.location,
                    o.load_time,
                    o.unload_time,
                    o.refuse_probability,
                    o.partial_probability,
                    o.patience,
                )
            )
            for o in scenario.operators
        ),
        "items_crc32": _crc(
            [f"{i.id}\t{i.type}\t{i.location}" for i in scenario.items]
            + [f"{c}\t{t}" for c, t in sorted(scenario.catalogue.items())]
        ),
        "people_crc32": _crc(repr((p.name, p.waypoints, p.speed, p.start, p.radius, p.loop)) for p in scenario.people),
        "walls": sorted(scenario.walls),
    }


def _crc(lines: Iterable[str]) -> int:
    """CRC-32 of lines of text (reprs of tuples of plain values: exact floats, the same in every process)."""
    return zlib.crc32("\n".join(lines).encode("utf-8"))


def check_identity(recorded: Reader, own: dict[str, Any]) -> None:
    """SnapshotError naming each part of the scenario or map that differs from the snapshot's."""
    if not isinstance(recorded.value, dict):
        raise recorded.error("expected an object")
    differ = [key for key in own if recorded.value.get(key) != own[key]]
    if differ:
        raise recorded.error(
            f"the snapshot was taken on scenario {recorded.value.get('name')!r} with robots "
            f"{recorded.value.get('robots')}; the scenario given ({own['name']!r}) differs in: {', '.join(differ)}"
        )


def take(fleet: Fleet) -> dict[str, Any]:
    """The snapshot of a fleet (between calls, not from inside an event)."""
    default = RobotParams()
    body = {
        "scenario": fleet._identity(),
        "scheduler": fleet.sched.snapshot(),
        "robot_params": {k: v for k, v in asdict(fleet.robot_params).items() if v != getattr(default, k)},
        "world": fleet.world.state(),
        "walls": {name: rect.as_list() for name, rect in fleet.walls.items()},
        "inventory": fleet.inventory.state(),
        "operators": {o.name: o.state() for o in fleet.operators.values()},
        "robots": {name: robot.state() for name, robot in fleet.robots.items()},
        "jobs": {name: job.state() for name, job in fleet.jobs.items()},
        "network_down_until": dict(fleet.network_down_until),
        "software_failed": sorted(fleet.software_failed),
        "moving": list(fleet._moving),
        "stepping_aside": sorted(fleet.stepping_aside),
        "held": sorted(fleet.held),
        "idle_since": {name: fleet.idle_since[name] for name in sorted(fleet.idle_since)},
        "control_steps": fleet.control_steps,
        "tick": None if fleet._tick is None else fleet._tick.seq,
        "last_pose": {name: list(state) for name, state in fleet._last_pose.items()},
    }
    return seal(body)


def restore(
    cls: type[Fleet],
    scenario: Scenario,
    snapshot: Any,
    *,
    grid: OccupancyGrid | None = None,
    trace: TraceWriter | None = None,
) -> Fleet:
    """The fleet of `snapshot`, rebuilt on `scenario` (see Fleet.restore)."""
    r = open_snapshot(snapshot)
    fleet = cls.__new__(cls)
    fleet._build(scenario, r["scheduler"]["seed"].int(), trace, grid, _robot_params(r["robot_params"]))
    check_identity(r["scenario"], fleet._identity())
    fleet.world.load_state(r["world"])
    walls = r["walls"]
    if sorted(k for k, _ in walls.items()) != sorted(scenario.walls):
        raise walls.error(f"expected the scenario's walls {sorted(scenario.walls)}")
    fleet.walls = {name: Rect(*(v.number() for v in rect.list(4))) for name, rect in walls.items()}
    fleet.inventory.load_state(r["inventory"])
    sched = fleet.sched
    sched.restore(r["scheduler"])
    for entry in sched.entries():
        if entry.handler == "fleet:fault":  # read now what the event will read then
            Fault.from_data(Reader(entry.args[0], f"snapshot.scheduler.queue[seq {entry.seq}].args[0]"))
    _load_each(r["operators"], fleet.operator_by_name, "operator", lambda op, st: op.load_state(st))
    _load_each(r["robots"], fleet.robots, "robot", lambda robot, st: robot.load_state(st))
    fleet.jobs = {}
    for name, st in r["jobs"].items():
        if name not in fleet.robots:
            raise st.error(f"a job of unknown robot {name!r}")
        job = fleet.jobs[name] = Job.from_state(st, sched)
        if job.handle.robot != name or (
            job.phase == OPERATOR and dict(job.handle.args).get("l") not in fleet.operators
        ):
            raise st["handle"].error(f"is not a job robot {name} can be running")
    fleet.network_down_until = {name: t.float() for name, t in r["network_down_until"].items()}
    fleet.software_failed = set(r["software_failed"].strs())
    fleet._moving = {}
    for item in r["moving"].list():
        job = fleet.jobs.get(item.str())
        if job is None or job.phase != NAVIGATE:
            raise item.error(f"{item.value!r} has no navigating job")
        fleet._moving[item.str()] = job
    upgraded = r["schema"].int() == 1
    fleet.held = {}
    for item in [] if upgraded else r["held"].list():
        job = fleet.jobs.get(item.str())
        if job is None or job.phase != HELD:
            raise item.error(f"{item.value!r} has no held job")
        fleet.held[item.str()] = job
    fleet.stepping_aside = set()
    for item in [] if upgraded else r["stepping_aside"].list():
        name = item.str()
        job = fleet.jobs.get(name)
        # It waits for nothing else: no running job, or a move held for its destination (`Fleet._may_step_aside`).
        busy = job is not None and not job.result.done and fleet.held.get(name) is not job
        if name not in fleet.robots or not fleet.robots[name].navigating or busy:
            raise item.error(f"{item.value!r} is not a robot navigating with no job or a held move")
        fleet.stepping_aside.add(name)
    fleet.idle_since = {}
    for name, t in [] if upgraded else r["idle_since"].items():
        if name not in fleet.robots:
            raise t.error(f"unknown robot {name!r}")
        fleet.idle_since[name] = t.float()
    fleet.control_steps = r["control_steps"].int(min_value=0)
    tick = r["tick"].opt_int(min_value=0)
    fleet._tick = None if tick is None else sched.pending(tick)
    fleet._last_pose = {}
    for name, st in r["last_pose"].items():
        values = st.list(6)
        fleet._last_pose[name] = (*(v.float() for v in values[:4]), values[4].bool(), values[5].bool())
    return fleet


def _robot_params(r: Reader) -> RobotParams:
    known = set(asdict(RobotParams()))
    for key, value in r.items():
        if key not in known:
            raise value.error(f"unknown robot parameter (known: {', '.join(sorted(known))})")
    try:
        return RobotParams(**{key: value.number() for key, value in r.items()})
    except ValueError as exc:
        raise r.error(str(exc)) from None


def _load_each(r: Reader, parts: dict, what: str, load) -> None:
    """Load the state of every part named in `r` into `parts`; both must name the same ones."""
    names = [name for name, _ in r.items()]
    if sorted(names) != sorted(parts):
        raise r.error(f"names {sorted(names)}, the scenario has the {what}s {sorted(parts)}")
    for name, st in r.items():
        load(parts[name], st)
