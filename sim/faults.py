"""The fault schedule of a scenario: what goes wrong, when, to whom.

`parse_faults` reads the scenario's `faults:` list into `Fault` values, checking
each type, its fields and the names it refers to. Applying a fault to the live
simulation is `sim.injector.inject`'s job; this module holds no state.
"""

from __future__ import annotations

from dataclasses import dataclass

from sim.shapes import Rect
from sim.statecodec import Reader
from sim.yamlspec import Spec

# type -> {field: kind}; kinds: a name category (robot, corridor, ...), "rect", "seconds",
# "fraction", "text"; a leading "?" marks an optional field.
FAULT_FIELDS: dict[str, dict[str, str]] = {
    "close_corridor": {"corridor": "corridor"},
    "open_corridor": {"corridor": "corridor"},
    "move_wall": {"wall": "wall", "to": "rect"},
    "place_obstacle": {"obstacle": "text", "rect": "rect"},
    "remove_obstacle": {"obstacle": "obstacle"},
    # `component_type`, not `type`: a fault's own `type` key names the fault.
    "empty_shelf": {"location": "location", "component_type": "?text"},
    "drop_localisation": {"robot": "robot"},
    "drain_battery": {"robot": "robot", "level": "fraction"},
    "software_crash": {"robot": "robot"},
    "operator_absent": {"operator": "operator", "duration": "?seconds"},
    "network_outage": {"robot": "robot", "duration": "seconds"},
}
FAULT_TYPES: tuple[str, ...] = tuple(FAULT_FIELDS)


@dataclass(frozen=True, slots=True)
class Fault:
    """One scheduled fault. `target` is the corridor, wall, obstacle, location, robot or operator."""

    at: float
    type: str
    target: str
    rect: Rect | None = None
    duration: float | None = None
    level: float | None = None
    component_type: str | None = None
    line: int = 0

    def describe(self) -> str:
        extra = []
        if self.rect is not None:
            extra.append(f"rect={self.rect.as_list()}")
        if self.duration is not None:
            extra.append(f"duration={self.duration:g}s")
        if self.level is not None:
            extra.append(f"level={self.level:g}")
        if self.component_type is not None:
            extra.append(f"type={self.component_type}")
        return " ".join([self.type, self.target, *extra])

    def as_data(self) -> dict:
        """The fault as JSON data (a scheduled fault's event argument)."""
        return {
            "at": self.at,
            "type": self.type,
            "target": self.target,
            "rect": None if self.rect is None else self.rect.as_list(),
            "duration": self.duration,
            "level": self.level,
            "component_type": self.component_type,
            "line": self.line,
        }

    @staticmethod
    def from_data(r: Reader) -> Fault:
        """The fault `as_data` wrote; SnapshotError names a bad field."""
        rect = r["rect"]
        values = [v.number() for v in rect.list(4)] if not rect.is_null else None
        return Fault(
            at=r["at"].number(),
            type=r["type"].one_of(FAULT_TYPES),
            target=r["target"].str(),
            rect=None if values is None else Rect(*values),
            duration=r["duration"].opt_number(),
            level=r["level"].opt_number(),
            component_type=r["component_type"].opt_str(),
            line=r["line"].int(),
        )


def parse_rect(spec: Spec) -> Rect:
    """[x0, y0, x1, y1] in metres with x0 < x1 and y0 < y1."""
    x0, y0, x1, y1 = spec.floats(4)
    if not (x0 < x1 and y0 < y1):
        raise spec.error(f"expected [x0, y0, x1, y1] with x0 < x1 and y0 < y1, got {[x0, y0, x1, y1]}")
    return Rect(x0, y0, x1, y1)


def parse_faults(spec: Spec, names: dict[str, set[str]]) -> tuple[Fault, ...]:
    """The faults of a scenario in file order; `names` maps a category to the known names."""
    out = []
    names = {**names, "obstacle": set(names.get("obstacle", set()))}  # grows with place_obstacle
    for item in spec.seq():
        type_spec = item.req("type")
        kind = type_spec.str()
        if kind not in FAULT_FIELDS:
            raise type_spec.error(f"unknown fault type {kind!r} (expected one of: {', '.join(FAULT_TYPES)})")
        fields = FAULT_FIELDS[kind]
        item.only("at", "type", *fields)
        at = item.req("at").float(min_value=0.0)
        values: dict[str, object] = {}
        target = ""
        for name, field_kind in fields.items():
            optional = field_kind.startswith("?")
            field_kind = field_kind.lstrip("?")
            value = item.get(name)
            if value is None:
                if optional:
                    continue
                raise item.error(f"missing field {name!r} of fault {kind}")
            if field_kind == "rect":
                values["rect"] = parse_rect(value)
            elif field_kind == "seconds":
                values["duration"] = value.float(min_value=0.0)
            elif field_kind == "fraction":
                values["level"] = value.float(min_value=0.0, max_value=1.0)
            elif field_kind == "text":
                if name == "component_type":
                    values["component_type"] = value.str()
                else:
                    target = value.str()
            else:
                text = value.str()
                known = names.get(field_kind, set())
                if text not in known:
                    raise value.error(f"unknown {field_kind} {text!r} (known: {', '.join(sorted(known)) or 'none'})")
                target = text
        if kind == "place_obstacle":
            names["obstacle"].add(target)
        out.append(Fault(at=at, type=kind, target=target, line=item.line, **values))  # type: ignore[arg-type]
    return tuple(out)
