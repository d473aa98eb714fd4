"""Where every component is: at a location, on a robot, or gone; and which ones a pick takes.

Each holder (location or robot name) keeps its components in insertion order, so
picks are deterministic. `pick` resolves a requested component the way an
operator would: the named one if it is there, else one of the same type. Its state
is a snapshot of what moved since the start (`state` / `load_state`). It only
answers and moves; timing and refusal belong to `sim.operators`.
"""

from __future__ import annotations

from collections.abc import Iterable, Mapping
from dataclasses import dataclass

from orchestrator.robot import OBJECT_NOT_FOUND, STOCKOUTS
from sim.statecodec import Reader


@dataclass(frozen=True, slots=True)
class InventoryChange:
    """A component moved from `previous` to `location` (None: it appeared or vanished)."""

    component: str
    component_type: str
    location: str | None
    previous: str | None


@dataclass(frozen=True, slots=True)
class Pick:
    """Which components a request resolves to, or why it cannot be served."""

    components: tuple[str, ...]
    failure_kind: str | None = None
    detail: str = ""


class Inventory:
    """Components by holder. `catalogue` knows types of ids that may not exist (expected ones)."""

    def __init__(self, items: Iterable[tuple[str, str, str]], catalogue: Mapping[str, str] = ()) -> None:
        self._type: dict[str, str] = dict(catalogue)
        self._holder: dict[str, str] = {}
        self._held: dict[str, dict[str, None]] = {}
        for component, component_type, holder in items:
            if component in self._holder:
                raise ValueError(f"component {component!r} is listed twice")
            self._type[component] = component_type
            self._put(component, holder)
        self._initial = {holder: tuple(held) for holder, held in self._held.items()}

    def _put(self, component: str, holder: str) -> None:
        self._holder[component] = holder
        self._held.setdefault(holder, {})[component] = None

    def type_of(self, component: str) -> str | None:
        return self._type.get(component)

    def holder_of(self, component: str) -> str | None:
        return self._holder.get(component)

    def at(self, holder: str) -> tuple[str, ...]:
        """Components held by a location or robot, in arrival order."""
        return tuple(self._held.get(holder, {}))

    def count(self, holder: str, component_type: str | None = None) -> int:
        return sum(1 for c in self.at(holder) if component_type is None or self._type[c] == component_type)

    def counts(self) -> dict[str, dict[str, int]]:
        """{holder: {type: count}} with holders and types sorted; empty holders left out."""
        out: dict[str, dict[str, int]] = {}
        for holder in sorted(self._held):
            by_type: dict[str, int] = {}
            for c in self._held[holder]:
                by_type[self._type[c]] = by_type.get(self._type[c], 0) + 1
            if by_type:
                out[holder] = dict(sorted(by_type.items()))
        return out

    def pick(self, holder: str, wanted: str, quantity: int = 1) -> Pick:
        """The components of `holder` that serve a request for `wanted` (an id or a type).

        The named component when `holder` has it, else others of its type (an
        equivalent component). None there: ObjectNotFound; fewer than asked: Stockouts
        with the ones there are.
        """
        held = self.at(holder)
        wanted_type = self._type.get(wanted)
        chosen: list[str] = []
        if wanted in held:
            chosen.append(wanted)
        for c in held:
            if len(chosen) >= quantity:
                break
            if c not in chosen and self._matches(c, wanted, wanted_type):
                chosen.append(c)
        if not chosen:
            kind = f" (a {wanted_type})" if wanted_type and wanted_type != wanted else ""
            return Pick((), OBJECT_NOT_FOUND, f"no {wanted}{kind} at {holder}")
        if len(chosen) < quantity:
            return Pick(tuple(chosen), STOCKOUTS, f"{holder} has {len(chosen)} of {quantity} {wanted} asked")
        return Pick(tuple(chosen))

    def _matches(self, component: str, wanted: str, wanted_type: str | None) -> bool:
        # Types compare case-insensitively: the paper writes "Cylinder", the world model "cylinder".
        own = self._type[component].lower()
        return own == (wanted_type if wanted_type is not None else wanted).lower()

    def move(self, component: str, to: str | None) -> InventoryChange:
        """Move a component to another holder (None: it leaves the world)."""
        previous = self._holder.pop(component, None)
        if previous is not None:
            del self._held[previous][component]
        if to is not None:
            self._put(component, to)
        return InventoryChange(component, self._type[component], to, previous)

    def empty(self, holder: str, component_type: str | None = None) -> list[InventoryChange]:
        """Remove every component (of a type) from a holder: an emptied shelf."""
        return [
            self.move(c, None) for c in self.at(holder) if component_type is None or self._type[c] == component_type
        ]

    # -- snapshots -----------------------------------------------------------------------

    def state(self) -> dict[str, dict[str, list[str]]]:
        """What differs from the initial holdings, per holder: {"gone": [...], "added": [...]}.

        A holder's components are always its initial ones that never left (in their
        initial order) followed by those that arrived since (in arrival order), so the
        components gone from the first part and the whole second part say it exactly.
        """
        out: dict[str, dict[str, list[str]]] = {}
        for holder in sorted(self._held):
            now = list(self._held[holder])
            initial = self._initial.get(holder, ())
            if len(now) == len(initial) and now == list(initial):
                continue
            position = {c: i for i, c in enumerate(initial)}
            kept, last = 0, -1
            for c in now:
                i = position.get(c, -1)
                if i <= last:
                    break
                kept, last = kept + 1, i
            stayed = set(now[:kept])
            out[holder] = {"gone": [c for c in initial if c not in stayed], "added": now[kept:]}
        return out

    def load_state(self, r: Reader) -> None:
        """Take a `state` back (on an inventory built from the same items and catalogue)."""
        holdings = {holder: list(held) for holder, held in self._initial.items()}
        for holder, change in r.items():
            initial = self._initial.get(holder, ())
            gone = change["gone"].strs()
            unknown = sorted(set(gone) - set(initial))
            if unknown:
                raise change["gone"].error(f"{', '.join(unknown)} did not start at {holder}")
            gone_set = set(gone)
            holdings[holder] = [c for c in initial if c not in gone_set] + change["added"].strs()
        holder_of: dict[str, str] = {}
        for holder, components in holdings.items():
            for c in components:
                if c not in self._type:
                    raise r.error(f"unknown component {c!r} at {holder}")
                if c in holder_of:
                    raise r.error(f"component {c!r} is both at {holder_of[c]} and at {holder}")
                holder_of[c] = holder
        self._holder = holder_of
        self._held = {holder: dict.fromkeys(components) for holder, components in holdings.items()}
