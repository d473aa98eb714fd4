"""The simulator behind the robot action interface (`orchestrator.robot.RobotAdapter`).

`SimAdapter(fleet)` checks each call (action, ports, robot and location names)
and turns it into a fleet job; `advance` / `run_until` move the simulation on,
so the orchestrator's ticks and the simulator stay in lockstep. `snapshot` /
`SimAdapter.restore` carry the fleet's snapshot and the handle numbering over to
another process. It adds no behaviour of its own beyond validation: outcomes come
from `sim.fleet`.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

from orchestrator.robot import (
    ActionHandle,
    ActionRejected,
    ActionResult,
    RobotState,
    check_action,
)
from sim.fleet import Fleet, Job
from sim.gridmap import OccupancyGrid
from sim.scenario import load_scenario
from sim.specs import Scenario
from sim.statecodec import Reader, SnapshotError
from sim.trace import TraceRecord, TraceWriter

# What the world tells the orchestrator on its own; action results come from `poll`.
OBSERVATION_KINDS = ("pose", "inventory", "fault")

# `source` is where the plan believes the robot starts (possibly a pose between two
# locations); the robot navigates from wherever it is, so only these must be known.
_LOCATION_PORTS = ("destination", "l")


class SimAdapter:
    """RobotAdapter and SteppedAdapter over a Fleet; handles are numbered from 1."""

    def __init__(self, fleet: Fleet) -> None:
        self.fleet = fleet
        self._jobs: dict[int, Job] = {}
        self._next_id = 1
        self._seen = 0

    @classmethod
    def from_scenario(cls, scenario: str | Scenario, seed: int, *, trace: bool = True) -> SimAdapter:
        """An adapter over a fresh fleet of a shipped scenario name, a path, or a Scenario."""
        spec = scenario if isinstance(scenario, Scenario) else load_scenario(scenario)
        return cls(Fleet(spec, seed, trace=TraceWriter() if trace else None))

    def snapshot(self) -> dict[str, Any]:
        """The fleet's snapshot and the next handle number (JSON data)."""
        return {"fleet": self.fleet.snapshot(), "next_handle": self._next_id}

    @classmethod
    def restore(
        cls,
        scenario: Scenario,
        snapshot: dict[str, Any],
        *,
        grid: OccupancyGrid | None = None,
        trace: TraceWriter | None = None,
    ) -> SimAdapter:
        """An adapter over the restored fleet; each robot's last handle polls and halts as before.

        Handles of jobs that a later action of the same robot had replaced are not kept.
        """
        r = Reader(snapshot)
        if not isinstance(snapshot, dict):
            raise SnapshotError(f"snapshot: expected a JSON object, got {type(snapshot).__name__}")
        adapter = cls(Fleet.restore(scenario, r["fleet"].value, grid=grid, trace=trace))
        adapter._jobs = {job.handle.id: job for job in adapter.fleet.jobs.values()}
        last = max(adapter._jobs, default=0)
        adapter._next_id = r["next_handle"].int(min_value=last + 1)
        return adapter

    def observations(self, kinds: tuple[str, ...] = OBSERVATION_KINDS) -> list[TraceRecord]:
        """Trace records of `kinds` produced since the last call, in order (the fleet needs a trace).

        These are the simulator's inputs to the log (poses, inventory changes, injected
        faults): `sim.trace.to_events` turns them into ObservationRecorded / InventoryChanged.
        """
        trace = self.fleet.trace
        if trace is None:
            raise ActionRejected("this fleet was built without a trace: no observations to read")
        new = trace.records[self._seen :]
        self._seen = len(trace.records)
        return [r for r in new if r.kind in kinds]

    def now(self) -> float:
        return self.fleet.now

    def robots(self) -> tuple[str, ...]:
        return tuple(sorted(self.fleet.robots))

    def robot_state(self, robot: str) -> RobotState:
        fleet = self.fleet
        if robot not in fleet.robots:
            raise ActionRejected(f"unknown robot {robot!r} (known: {', '.join(self.robots())})")
        body = fleet.robots[robot]
        x, y, theta = body.pose
        return RobotState(
            robot=robot,
            x=x,
            y=y,
            theta=theta,
            battery=body.battery_at(fleet.now),
            docked=body.docked,
            localised=body.localised,
            carrying=fleet.inventory.at(robot),
            location=fleet.location_of(robot),
        )

    def start(self, action: str, args: Mapping[str, str]) -> ActionHandle:
        ordered = check_action(action, args)
        values = dict(ordered)
        robot = values["r"]
        if robot not in self.fleet.robots:
            raise ActionRejected(f"{action}: unknown robot {robot!r} (known: {', '.join(self.robots())})")
        for port in _LOCATION_PORTS:
            if port in values and values[port] not in self.fleet.scenario.locations:
                known = ", ".join(sorted(self.fleet.scenario.locations))
                raise ActionRejected(f"{action}: unknown location {values[port]!r} in {port!r} (known: {known})")
        if "quantity" in values and not (values["quantity"].isdigit() and int(values["quantity"]) >= 1):
            raise ActionRejected(f"{action}: quantity must be a positive integer, got {values['quantity']!r}")
        handle = ActionHandle(self._next_id, robot, action, ordered)
        self._next_id += 1
        self._jobs[handle.id] = self.fleet.begin(handle)
        return handle

    def action_id(self, handle: ActionHandle) -> str:
        return f"sim/{handle.id}"

    def poll(self, handle: ActionHandle) -> ActionResult:
        return self._job(handle).result

    def halt(self, handle: ActionHandle) -> None:
        self.fleet.halt(self._job(handle))

    def relocalise(self, robot: str) -> ActionHandle:
        return self.start("relocalise", {"r": robot})

    def back_up_and_clear(self, robot: str) -> ActionHandle:
        return self.start("back_up_and_clear", {"r": robot})

    def restart_software(self, robot: str) -> ActionHandle:
        return self.start("restart_software", {"r": robot})

    def advance(self, dt: float) -> float:
        if not dt >= 0:
            raise ValueError(f"advance needs dt >= 0, got {dt}")
        return self.fleet.run_until(self.fleet.now + dt)

    def run_until(self, t: float) -> float:
        return self.fleet.run_until(t)

    def _job(self, handle: ActionHandle) -> Job:
        job = self._jobs.get(handle.id)
        if job is None or job.handle != handle:
            raise ActionRejected(f"handle {handle.id} was not issued by this adapter")
        return job
