"""How VDA 5050 errors map onto the failure taxonomy (paper Fig. 8), in both directions.

VDA 5050 2.1 itself names only protocol errors (`validationError`, `orderError`,
`orderUpdateError`, `noOrderToCancel`): those are our software's fault
(SoftwareError). Every other errorType is the vendor's; the ones below are what the
simulated vehicles send and what a vendor's names should be configured to. An
errorType not listed maps by its level: FATAL -> MechanicalError (the vehicle stopped
for a reason of its own), WARNING -> no failure (recorded, not acted on).
"""

from __future__ import annotations

from orchestrator.robot import (
    COLLISION_WITH_FIXED_OBJECT,
    COLLISION_WITH_MOVABLE_OBJECT,
    HUMAN_ROBOT_INTERACTION_FAILURES,
    LOCALIZATION_FAILURES,
    LOW_BATTERY,
    MECHANICAL_ERROR,
    NETWORK_OUTAGE,
    OBJECT_NOT_FOUND,
    PATH_PLANNING_PROBLEM,
    PERCEPTION_FAILURES,
    SCHEDULING_FAILURES,
    SOFTWARE_ERROR,
    STOCKOUTS,
)

#: errorType -> failure kind of the taxonomy.
ERROR_TYPES: dict[str, str] = {
    "validationError": SOFTWARE_ERROR,
    "orderError": SOFTWARE_ERROR,
    "orderUpdateError": SOFTWARE_ERROR,
    "noOrderToCancel": SOFTWARE_ERROR,
    "softwareError": SOFTWARE_ERROR,
    "noRouteError": PATH_PLANNING_PROBLEM,
    "collisionMovableObject": COLLISION_WITH_MOVABLE_OBJECT,
    "collisionFixedObject": COLLISION_WITH_FIXED_OBJECT,
    "localizationError": LOCALIZATION_FAILURES,
    "mechanicalError": MECHANICAL_ERROR,
    "batteryLowError": LOW_BATTERY,
    "loadNotFound": OBJECT_NOT_FOUND,
    "stockout": STOCKOUTS,
    "schedulingError": SCHEDULING_FAILURES,
    "perceptionError": PERCEPTION_FAILURES,
    "operatorError": HUMAN_ROBOT_INTERACTION_FAILURES,
    "connectionBroken": NETWORK_OUTAGE,
}

#: Failure kind -> the errorType a simulated vehicle reports it as.
ERROR_TYPE_OF: dict[str, str] = {
    kind: error_type
    for error_type, kind in ERROR_TYPES.items()
    if error_type not in ("orderError", "orderUpdateError", "noOrderToCancel", "validationError")
}


def failure_kind(error_type: str, level: str) -> str | None:
    """The taxonomy's failure kind of a VDA 5050 error (None: a warning that fails nothing)."""
    kind = ERROR_TYPES.get(error_type)
    if kind is not None:
        return kind
    return MECHANICAL_ERROR if level == "FATAL" else None


__all__ = ["ERROR_TYPES", "ERROR_TYPE_OF", "failure_kind"]
