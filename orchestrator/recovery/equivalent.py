"""Finding an equivalent task: the same kind of component elsewhere (ChangeForEquivalentTask).

Listing 1 (components of the type by location) and Listing 2 (each location's
minimum) are asked of the world model, then the pickup model of Eq. (1)-(2c)
chooses the location. The answer records every candidate, its distance and why
the others were excluded. Pure: it reads the world model, it changes nothing.
"""

from __future__ import annotations

from collections import Counter
from collections.abc import Mapping
from dataclasses import dataclass

from orchestrator.knowledge.world import WorldModel
from orchestrator.recovery.pickup import PickupCandidate, PickupChoice, choose_pickup_location


@dataclass(frozen=True, slots=True)
class EquivalentTask:
    """Where to fetch instead, and which component: `component` is None when nothing is feasible."""

    component_type: str
    counts: dict[str, int]
    minima: dict[str, int]
    choice: PickupChoice
    component: str | None

    @property
    def location(self) -> str | None:
        return self.choice.chosen

    def as_dict(self) -> dict[str, object]:
        return {
            "component_type": self.component_type,
            "listing_1": dict(self.counts),
            "listing_2": dict(self.minima),
            **self.choice.as_dict(),
            "component": self.component,
        }


def find_equivalent(
    world: WorldModel,
    component_type: str,
    quantity: int,
    robot_xy: tuple[float, float],
    *,
    not_found_at: str | None,
    ordering_location: str | None,
    unavailable: Mapping[str, str] | None = None,
    exclude_components: frozenset[str] = frozenset(),
) -> EquivalentTask:
    """Listings 1 and 2 on `world`, then Eq. (1)-(2c); the component is the first by name there.

    `exclude_components` (missing, or reserved by another mission) are not counted where they lie.

    Only places are candidates: Listing 1 also counts what a robot carries (its holder is the
    robot), and another robot's load is not there for the taking.
    """
    places = {loc.name for loc in world.locations()}
    counts = {loc: n for loc, n in world.count_by_location(component_type).items() if loc in places}
    minima = {loc: world.minimum(loc, component_type) for loc in counts}
    # What Listing 1 counts that is not for the taking: missing, or held by another mission.
    held = Counter(
        c.location for c in world.components(type=component_type) if c.name in exclude_components and c.location
    )
    available = {loc: n - held[loc] for loc, n in counts.items()}
    candidates = [
        PickupCandidate(loc, *world.coordinates(loc), available[loc], minima[loc])
        for loc in sorted(available)
        if available[loc] > 0
    ]
    choice = choose_pickup_location(
        candidates,
        robot_xy,
        quantity,
        not_found_at=not_found_at,
        ordering_location=ordering_location,
        unavailable=unavailable,
    )
    component = None
    if choice.chosen is not None:
        there = sorted(
            c.name
            for c in world.components(type=component_type, location=choice.chosen)
            if c.name not in exclude_components
        )
        component = there[0] if there else None
    return EquivalentTask(component_type, counts, minima, choice, component)
