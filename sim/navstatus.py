"""What a navigation reports: its state, and on failure a kind from the failure taxonomy.

Plain values shared by the robot, the fleet and the action adapter; no behaviour.
"""

from __future__ import annotations

from dataclasses import dataclass
from enum import Enum

from orchestrator.errors import OrchestratorError

# Failure kinds, named as in the ontology's taxonomy (Fig. 8 and Table 2).
PATH_PLANNING = "PathPlanningProblem"
COLLISION_MOVABLE = "CollisionWithMovableObject"
COLLISION_FIXED = "CollisionWithFixedObject"
LOCALIZATION = "LocalizationFailures"
MECHANICAL = "MechanicalError"
LOW_BATTERY = "LowBattery"  # an empty battery: a ResourceFailure the dock's charger repairs, not a broken part
FAILURE_KINDS = (PATH_PLANNING, COLLISION_MOVABLE, COLLISION_FIXED, LOCALIZATION, MECHANICAL, LOW_BATTERY)


class RobotStateError(OrchestratorError):
    """A robot was asked for something its state does not allow (e.g. navigating while docked)."""


class NavState(Enum):
    IDLE = "idle"
    RUNNING = "running"
    ARRIVED = "arrived"
    FAILED = "failed"


@dataclass(frozen=True, slots=True)
class NavStatus:
    """Outcome of a navigation so far; `failure_kind` names a taxonomy class when FAILED."""

    state: NavState
    failure_kind: str | None = None
    detail: str = ""

    @staticmethod
    def failed(kind: str, detail: str) -> NavStatus:
        return NavStatus(NavState.FAILED, kind, detail)


IDLE = NavStatus(NavState.IDLE)
RUNNING = NavStatus(NavState.RUNNING)
ARRIVED = NavStatus(NavState.ARRIVED)
