"""The robot action interface: what the mission engine calls to make a robot act.

The actions of the PDDL domain (undock, move_base, wait_until_loading,
wait_until_unload, dock) and the system-level recoveries run as start / poll /
halt calls; a failed result names a failure kind of the ontology's taxonomy.
The simulator (`sim.adapter.SimAdapter`) implements it; a real robot adapter
would too. This module holds only the contract, no behaviour.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field
from enum import StrEnum
from typing import Any, Protocol, runtime_checkable

from orchestrator.errors import ConfigurationError

# BT ports of paper Fig. 6, in the order the PDDL actions take them.
ACTION_PORTS: dict[str, tuple[str, ...]] = {
    "undock": ("r",),
    "move_base": ("source", "destination", "r"),
    "wait_until_loading": ("l", "o", "r"),
    "wait_until_unload": ("l", "o", "r"),
    "dock": ("r",),
}
# Optional extra argument of the two waiting actions: how many components (default 1).
OPTIONAL_PORTS: dict[str, tuple[str, ...]] = {
    "wait_until_loading": ("quantity",),
    "wait_until_unload": ("quantity",),
}
# System-level recoveries ("Global Recovery - ARS" of Fig. 2), started like actions.
SYSTEM_ACTIONS: dict[str, tuple[str, ...]] = {
    "relocalise": ("r",),
    "back_up_and_clear": ("r",),
    "restart_software": ("r",),
}

# Failure kinds: class names of the ontology's failure taxonomy (paper Fig. 8, Table 2).
COLLISION_WITH_MOVABLE_OBJECT = "CollisionWithMovableObject"
LOCALIZATION_FAILURES = "LocalizationFailures"
COLLISION_WITH_FIXED_OBJECT = "CollisionWithFixedObject"
PATH_PLANNING_PROBLEM = "PathPlanningProblem"
OBJECT_NOT_FOUND = "ObjectNotFound"
STOCKOUTS = "Stockouts"
SCHEDULING_FAILURES = "SchedulingFailures"
PERCEPTION_FAILURES = "PerceptionFailures"
HUMAN_ROBOT_INTERACTION_FAILURES = "HumanRobotInteractionFailures"
MECHANICAL_ERROR = "MechanicalError"
# The battery cannot carry the action (empty, or short of what the plan needs): amr:LowBattery.
LOW_BATTERY = "LowBattery"
SOFTWARE_ERROR = "SoftwareError"
# The link to the robot dropped; the ontology reads it as the "temporary issue" narrative.
NETWORK_OUTAGE = "NetworkOutage"

FAILURE_KINDS: tuple[str, ...] = (
    COLLISION_WITH_MOVABLE_OBJECT,
    LOCALIZATION_FAILURES,
    COLLISION_WITH_FIXED_OBJECT,
    PATH_PLANNING_PROBLEM,
    OBJECT_NOT_FOUND,
    STOCKOUTS,
    SCHEDULING_FAILURES,
    PERCEPTION_FAILURES,
    HUMAN_ROBOT_INTERACTION_FAILURES,
    MECHANICAL_ERROR,
    SOFTWARE_ERROR,
    NETWORK_OUTAGE,
    LOW_BATTERY,
)


class ActionRejected(ConfigurationError):
    """An action could not be started: unknown action, missing or unknown argument."""


class ActionStatus(StrEnum):
    """RUNNING until the action ends in SUCCESS or FAILURE; HALTED when stopped by `halt`
    or preempted by a newer action of the same robot (not a failure of the robot)."""

    RUNNING = "RUNNING"
    SUCCESS = "SUCCESS"
    FAILURE = "FAILURE"
    HALTED = "HALTED"


@dataclass(frozen=True, slots=True)
class ActionHandle:
    """Names one started action; `id` is unique per adapter."""

    id: int
    robot: str
    action: str
    args: tuple[tuple[str, str], ...]

    def arg(self, name: str) -> str:
        return dict(self.args)[name]

    @property
    def arg_values(self) -> tuple[str, ...]:
        """The argument values in port order (the shape of ActionStarted.args)."""
        return tuple(value for _, value in self.args)


@dataclass(frozen=True, slots=True)
class ActionResult:
    """The state of an action; `failure_kind` is one of FAILURE_KINDS when status is FAILURE.

    `data` carries what the action produced (e.g. {"loaded": ["box_3"], "requested": 2}).
    """

    status: ActionStatus
    failure_kind: str | None = None
    detail: str = ""
    data: Mapping[str, Any] = field(default_factory=dict)

    def __post_init__(self) -> None:
        if self.status is ActionStatus.FAILURE and self.failure_kind not in FAILURE_KINDS:
            raise ValueError(f"a failed action needs a failure kind of the taxonomy, got {self.failure_kind!r}")
        if self.status is not ActionStatus.FAILURE and self.failure_kind is not None:
            raise ValueError(f"a {self.status.value} result carries no failure kind")

    @property
    def done(self) -> bool:
        return self.status is not ActionStatus.RUNNING


@dataclass(frozen=True, slots=True)
class RobotState:
    """What the robot reports about itself: pose (m, rad), battery fraction, flags, load.

    `location` is the named location the robot stands at (within the adapter's
    tolerance), or None between locations.
    """

    robot: str
    x: float
    y: float
    theta: float
    battery: float
    docked: bool
    localised: bool
    carrying: tuple[str, ...] = ()
    location: str | None = None


def check_action(action: str, args: Mapping[str, str]) -> tuple[tuple[str, str], ...]:
    """The args in port order; ActionRejected names an unknown action or a missing/unknown port."""
    ports = ACTION_PORTS.get(action) or SYSTEM_ACTIONS.get(action)
    if ports is None:
        known = ", ".join([*ACTION_PORTS, *SYSTEM_ACTIONS])
        raise ActionRejected(f"unknown action {action!r} (known: {known})")
    optional = OPTIONAL_PORTS.get(action, ())
    for name in args:
        if name not in ports and name not in optional:
            raise ActionRejected(f"{action}: unknown argument {name!r} (ports: {', '.join(ports + optional)})")
    missing = [p for p in ports if p not in args]
    if missing:
        raise ActionRejected(f"{action}: missing argument {missing[0]!r} (ports: {', '.join(ports)})")
    ordered = [(p, str(args[p])) for p in ports]
    ordered += [(p, str(args[p])) for p in optional if p in args]
    return tuple(ordered)


@runtime_checkable
class RobotAdapter(Protocol):
    """Starts, observes and halts robot actions. Calls never block on the robot.

    `start` raises ActionRejected for a malformed call and otherwise returns a handle
    at once; every outcome (including an unreachable robot: NETWORK_OUTAGE) comes back
    from `poll`. A finished handle keeps returning its result. `halt` stops a running
    action (it then reads HALTED); halting a finished one does nothing.
    """

    def now(self) -> float:
        """The adapter's clock in seconds (sim time for the simulator)."""
        ...

    def robots(self) -> tuple[str, ...]:
        """Names of the robots this adapter drives, sorted."""
        ...

    def robot_state(self, robot: str) -> RobotState:
        """The robot's latest state (pose, battery, docked, localised, what it carries)."""
        ...

    def start(self, action: str, args: Mapping[str, str]) -> ActionHandle: ...

    def action_id(self, handle: ActionHandle) -> str:
        """The name the log gives the action of `handle` (ActionStarted.action_id)."""
        ...

    def poll(self, handle: ActionHandle) -> ActionResult: ...

    def halt(self, handle: ActionHandle) -> None: ...

    def relocalise(self, robot: str) -> ActionHandle:
        """Global recovery: re-acquire localisation."""
        ...

    def back_up_and_clear(self, robot: str) -> ActionHandle:
        """Global recovery: reverse a little and clear the local costmap."""
        ...

    def restart_software(self, robot: str) -> ActionHandle:
        """Global recovery: restart the navigation stack (also clears a software fault)."""
        ...


@runtime_checkable
class SteppedAdapter(RobotAdapter, Protocol):
    """An adapter whose clock advances only when asked (the simulator), for lockstep ticking."""

    def advance(self, dt: float) -> float:
        """Run the world for dt seconds; returns the new time."""
        ...

    def run_until(self, t: float) -> float:
        """Run the world up to time t; returns the new time."""
        ...
