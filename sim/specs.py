"""The values a scenario is made of: locations, robots, operators, items, people, scripts, orders.

Frozen dataclasses only; `sim.scenario` reads and checks files into them and
`sim.warehouse` builds them in code. Nothing here reads files or runs anything.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

from sim.faults import Fault
from sim.shapes import Pose, Rect


@dataclass(frozen=True, slots=True)
class Location:
    name: str
    kind: str
    pose: Pose


@dataclass(frozen=True, slots=True)
class RobotSpec:
    name: str
    start: str
    pose: Pose
    docked: bool = True
    battery: float = 1.0
    params: tuple[tuple[str, float], ...] = ()


@dataclass(frozen=True, slots=True)
class OperatorSpec:
    """A human at a location who loads and unloads; times in seconds, drawn uniformly."""

    name: str
    location: str
    load_time: tuple[float, float] = (20.0, 60.0)
    unload_time: tuple[float, float] = (15.0, 40.0)
    refuse_probability: float = 0.0
    partial_probability: float = 0.0
    patience: float = 300.0


@dataclass(frozen=True, slots=True)
class ItemSpec:
    id: str
    type: str
    location: str


@dataclass(frozen=True, slots=True)
class PersonSpec:
    """A person walking a polyline of (x, y) waypoints from sim time `start`."""

    name: str
    waypoints: tuple[tuple[float, float], ...]
    speed: float = 1.0
    start: float = 0.0
    radius: float = 0.3
    loop: bool = False


@dataclass(frozen=True, slots=True)
class ScriptStep:
    """One scripted action for `sim run`: an action of the PDDL domain and its BT ports."""

    action: str
    args: tuple[tuple[str, str], ...]
    line: int = 0


@dataclass(frozen=True, slots=True)
class OrderSpec:
    """A transport order the orchestrator receives at sim time `at` (the shape of GoalAccepted.orders), or,
    with `on` = "failure", `at` sim seconds after the mission's first recorded failure (a new order
    that arrives with a failure, as in case study 4.2)."""

    at: float
    order_id: str
    component_type: str
    destination: str
    quantity: int = 1
    priority: str = "LowPriority"
    time_constraint: str = "FlexibleSchedule"
    component: str | None = None
    robot: str | None = None
    #: The order's class (e.g. "urgent") and deadline (sim seconds): Table 1's context is computed from them.
    order_class: str | None = None
    deadline: float | None = None
    on: str | None = None

    def as_order(self) -> dict[str, object]:
        """The order dict GoalAccepted / OrderAdded carry."""
        out: dict[str, object] = {
            "order_id": self.order_id,
            "component_type": self.component_type,
            "destination": self.destination,
            "quantity": self.quantity,
            "priority": self.priority,
            "time_constraint": self.time_constraint,
        }
        if self.component is not None:
            out["component"] = self.component
        if self.order_class is not None:
            out["order_class"] = self.order_class
        if self.deadline is not None:
            out["deadline"] = self.deadline
        return out


PRIORITIES = ("HighPriority", "LowPriority")
#: What an order's `on` may name: "failure", the mission's first recorded failure.
ORDER_TRIGGERS = ("failure",)
TIME_CONSTRAINTS = ("TightSchedule", "FlexibleSchedule")


@dataclass(frozen=True, slots=True)
class Scenario:
    name: str
    file: Path
    map_file: Path
    duration: float
    pose_period: float
    locations: dict[str, Location]
    corridors: dict[str, Rect] = field(default_factory=dict)
    walls: dict[str, Rect] = field(default_factory=dict)
    obstacles: dict[str, Rect] = field(default_factory=dict)
    people: tuple[PersonSpec, ...] = ()
    robots: tuple[RobotSpec, ...] = ()
    operators: tuple[OperatorSpec, ...] = ()
    items: tuple[ItemSpec, ...] = ()
    catalogue: dict[str, str] = field(default_factory=dict)
    faults: tuple[Fault, ...] = ()
    scripts: dict[str, tuple[ScriptStep, ...]] = field(default_factory=dict)
    orders: tuple[OrderSpec, ...] = ()

    def location(self, name: str) -> Location:
        return self.locations[name]
