"""A simulation scenario: the map, named locations, robots, operators, inventory, faults, scripts.

`load_scenario(name_or_path)` reads a YAML scenario (a shipped name such as `lab`
or `case_4_1`, or a path), checks every name it refers to and returns frozen
dataclasses; an error names file, line and field. A file may say `base: other.yaml`
to take every top-level section it does not set from that file. This module
builds nothing live: `sim/fleet.py` turns a Scenario into a running simulation.
"""

from __future__ import annotations

from pathlib import Path

from orchestrator.resources import data_path
from orchestrator.robot import ACTION_PORTS
from sim.faults import parse_faults, parse_rect
from sim.shapes import Pose, Rect
from sim.specs import (
    ORDER_TRIGGERS,
    PRIORITIES,
    TIME_CONSTRAINTS,
    ItemSpec,
    Location,
    OperatorSpec,
    OrderSpec,
    PersonSpec,
    RobotSpec,
    Scenario,
    ScriptStep,
)
from sim.yamlspec import ScenarioError, Spec, load_spec

__all__ = [
    "ItemSpec",
    "Location",
    "OperatorSpec",
    "OrderSpec",
    "PersonSpec",
    "Pose",
    "Rect",
    "RobotSpec",
    "Scenario",
    "ScenarioError",
    "ScriptStep",
    "load_scenario",
    "resolve_scenario",
    "shipped_scenarios",
]

SECTIONS = (
    "name",
    "base",
    "map",
    "duration",
    "pose_period",
    "locations",
    "corridors",
    "walls",
    "obstacles",
    "people",
    "robots",
    "operators",
    "inventory",
    "catalogue",
    "faults",
    "scripts",
    "orders",
)
LOCATION_KINDS = ("dock", "warehouse", "workstation", "waypoint")
# Fields of sim.robot.RobotParams a scenario may set per robot.
ROBOT_PARAMS = (
    "v_max",
    "w_max",
    "a_max",
    "alpha_max",
    "radius",
    "drain_per_m",
    "drain_per_s",
    "charge_per_s",
    "stuck_timeout",
)


def shipped_scenarios() -> list[str]:
    """Names accepted by `load_scenario` besides paths."""
    folder = data_path("domains", "lab")
    names = ["lab", "warehouse"] + sorted(p.stem for p in folder.glob("case_*.yaml"))
    return names


def resolve_scenario(name_or_path: str) -> Path:
    """The file of a shipped scenario name, or the given path when it exists."""
    path = Path(name_or_path)
    if path.is_file():
        return path
    if name_or_path in ("lab", "warehouse"):
        return data_path("domains", name_or_path, "scenario.yaml")
    shipped = data_path("domains", "lab", f"{name_or_path}.yaml")
    if "/" not in name_or_path and shipped.is_file():
        return shipped
    raise ScenarioError(
        f"scenario {name_or_path!r}: no such file and not a shipped name (shipped: {', '.join(shipped_scenarios())})"
    )


def load_scenario(name_or_path: str | Path) -> Scenario:
    """Read and check a scenario; raises ScenarioError naming file, line and field."""
    path = resolve_scenario(str(name_or_path))
    sections = _sections(path, depth=0)
    return _build(path, sections)


def _sections(path: Path, depth: int) -> dict[str, Spec]:
    root = load_spec(path)
    root.only(*SECTIONS)
    own = dict(root.items())
    if "base" not in own:
        return own
    if depth > 4:
        raise own["base"].error("base files nest too deep")
    base_path = (path.parent / own["base"].str()).resolve()
    if not base_path.is_file():
        raise own["base"].error(f"base file {base_path} does not exist")
    merged = _sections(base_path, depth + 1)
    merged.pop("name", None)
    merged.update(own)
    return merged


def _build(path: Path, s: dict[str, Spec]) -> Scenario:
    def need(key: str) -> Spec:
        if key not in s:
            raise ScenarioError(f"{path}:1: missing field {key!r}")
        return s[key]

    map_spec = need("map")
    map_file = (Path(map_spec.file).parent / map_spec.str()).resolve()
    if not map_file.is_file():
        raise map_spec.error(f"map file {map_file} does not exist")
    locations = _locations(need("locations"))
    corridors = _rects(s.get("corridors"))
    walls = _rects(s.get("walls"))
    _check_poses(need("locations"), locations, map_file, walls)
    obstacles = _rects(s.get("obstacles"))
    robots = _robots(need("robots"), locations)
    operators = _operators(s.get("operators"), locations)
    items, catalogue = _inventory(s.get("inventory"), s.get("catalogue"), locations)
    names = {
        "robot": {r.name for r in robots},
        "location": set(locations),
        "corridor": set(corridors),
        "wall": set(walls),
        "operator": {o.name for o in operators},
        "obstacle": set(obstacles),
    }
    faults = parse_faults(s["faults"], names) if "faults" in s else ()
    scripts = _scripts(s.get("scripts"), names)
    return Scenario(
        name=s["name"].str() if "name" in s else path.stem,
        file=path.resolve(),
        map_file=map_file,
        duration=s["duration"].float(min_value=0.0) if "duration" in s else 3600.0,
        pose_period=s["pose_period"].float(min_value=0.01) if "pose_period" in s else 1.0,
        locations=locations,
        corridors=corridors,
        walls=walls,
        obstacles=obstacles,
        people=_people(s.get("people")),
        robots=robots,
        operators=operators,
        items=items,
        catalogue=catalogue,
        faults=faults,
        scripts=scripts,
        orders=_orders(s.get("orders"), names),
    )


def _pose(spec: Spec) -> Pose:
    items = spec.seq()
    if len(items) not in (2, 3):
        raise spec.error(f"expected [x, y] or [x, y, theta], got {len(items)} numbers")
    values = [item.float() for item in items]
    return Pose(*values)


def _name_in(spec: Spec, known: set[str] | dict, what: str) -> str:
    name = spec.str()
    if name not in known:
        raise spec.error(f"unknown {what} {name!r} (known: {', '.join(sorted(known)) or 'none'})")
    return name


def _locations(spec: Spec) -> dict[str, Location]:
    out: dict[str, Location] = {}
    for name, loc in spec.items():
        loc.only("pose", "kind")
        kind = loc.get("kind")
        kind_name = kind.str() if kind else name.rstrip("_0123456789")
        if kind_name not in LOCATION_KINDS:
            raise (kind or loc).error(
                f"unknown location kind {kind_name!r} (expected one of: {', '.join(LOCATION_KINDS)})"
            )
        out[name] = Location(name, kind_name, _pose(loc.req("pose")))
    if not out:
        raise spec.error("at least one location is needed")
    return out


def _robot_param(key: str, value: Spec) -> float:
    """One robot parameter, checked as `RobotParams` checks it (a speed of 0 is an error here, at its line)."""
    from sim.robot import RobotParams  # the controller's imports, only when a scenario sets parameters

    number = value.float(min_value=0.0)
    try:
        RobotParams(**{key: number})
    except ValueError as exc:
        raise value.error(str(exc).removeprefix(f"RobotParams.{key} ")) from None
    return number


def _check_poses(spec: Spec, locations: dict[str, Location], map_file: Path, walls: dict[str, Rect]) -> None:
    """Every location's pose on the map, in a free cell, and in no wall: else an error at its line in `spec`."""
    from sim.gridmap import OccupancyGrid

    grid = OccupancyGrid.load(map_file)
    x0, x1, y0, y1 = grid.extent
    for name, loc in spec.items():
        pose = loc.req("pose")
        x, y = locations[name].pose.x, locations[name].pose.y
        where = f"pose ({x:g}, {y:g}) of {name!r}"
        if not (x0 <= x < x1 and y0 <= y < y1):
            raise pose.error(f"{where} is outside the map {map_file.name} (x {x0:g} to {x1:g} m, y {y0:g} to {y1:g} m)")
        if not grid.is_free(x, y):
            raise pose.error(f"{where} lies in an occupied cell of the map {map_file.name}")
        inside = sorted(wall for wall, rect in walls.items() if rect.contains(x, y))
        if inside:
            raise pose.error(f"{where} lies inside wall {inside[0]!r}")


def _rects(spec: Spec | None) -> dict[str, Rect]:
    if spec is None:
        return {}
    out: dict[str, Rect] = {}
    for name, value in spec.items():
        value.only("rect")
        out[name] = parse_rect(value.req("rect"))
    return out


def _robots(spec: Spec, locations: dict[str, Location]) -> tuple[RobotSpec, ...]:
    out = []
    seen: set[str] = set()
    for item in spec.seq():
        item.only("name", "start", "docked", "battery", "params")
        name = item.req("name").str()
        if name in seen:
            raise item.req("name").error(f"robot {name!r} is listed twice")
        seen.add(name)
        start = _name_in(item.req("start"), locations, "location")
        params = []
        if item.has("params"):
            for key, value in item.req("params").items():
                if key not in ROBOT_PARAMS:
                    raise value.error(f"unknown robot parameter (expected one of: {', '.join(ROBOT_PARAMS)})")
                params.append((key, _robot_param(key, value)))
        out.append(
            RobotSpec(
                name=name,
                start=start,
                pose=locations[start].pose,
                docked=item.req("docked").bool() if item.has("docked") else locations[start].kind == "dock",
                battery=item.req("battery").float(min_value=0.0, max_value=1.0) if item.has("battery") else 1.0,
                params=tuple(params),
            )
        )
    if not out:
        raise spec.error("at least one robot is needed")
    return tuple(out)


def _people(spec: Spec | None) -> tuple[PersonSpec, ...]:
    if spec is None:
        return ()
    out = []
    for item in spec.seq():
        item.only("name", "waypoints", "speed", "start", "radius", "loop")
        points = tuple(p.floats(2) for p in item.req("waypoints").seq())
        if not points:
            raise item.req("waypoints").error("a person needs at least one waypoint")
        kwargs: dict = {}
        for key in ("speed", "radius"):
            if item.has(key):
                kwargs[key] = item.req(key).float(min_value=0.01)
        if item.has("start"):
            kwargs["start"] = item.req("start").float(min_value=0.0)
        if item.has("loop"):
            kwargs["loop"] = item.req("loop").bool()
        out.append(PersonSpec(item.req("name").str(), points, **kwargs))  # type: ignore[arg-type]
    return tuple(out)


def _interval(spec: Spec) -> tuple[float, float]:
    lo, hi = spec.floats(2)
    if not 0.0 <= lo <= hi:
        raise spec.error(f"expected [min, max] seconds with 0 <= min <= max, got {[lo, hi]}")
    return lo, hi


def _operators(spec: Spec | None, locations: dict[str, Location]) -> tuple[OperatorSpec, ...]:
    if spec is None:
        return ()
    out = []
    at: dict[str, str] = {}
    for item in spec.seq():
        item.only(
            "name", "location", "load_time", "unload_time", "refuse_probability", "partial_probability", "patience"
        )
        name = item.req("name").str()
        location = _name_in(item.req("location"), locations, "location")
        if location in at:
            raise item.req("location").error(f"{location} already has operator {at[location]!r}")
        at[location] = name
        kwargs: dict = {}
        for key in ("load_time", "unload_time"):
            if item.has(key):
                kwargs[key] = _interval(item.req(key))
        for key in ("refuse_probability", "partial_probability"):
            if item.has(key):
                kwargs[key] = item.req(key).float(min_value=0.0, max_value=1.0)
        if item.has("patience"):
            kwargs["patience"] = item.req("patience").float(min_value=0.0)
        out.append(OperatorSpec(name=name, location=location, **kwargs))
    return tuple(out)


def _inventory(
    spec: Spec | None, catalogue_spec: Spec | None, locations: dict[str, Location]
) -> tuple[tuple[ItemSpec, ...], dict[str, str]]:
    items: list[ItemSpec] = []
    seen: dict[str, int] = {}
    if spec is not None:
        for key_spec, entries in spec.entries():
            location = _name_in(key_spec, locations, "location")
            for entry in entries.seq():
                entry.only("id", "type", "count", "names")
                type_name = entry.req("type").str()
                if entry.has("id"):
                    for other in ("count", "names"):
                        if entry.has(other):
                            raise entry.req(other).error(f"give either id or {other}, not both")
                    ids = [entry.req("id").str()]
                else:
                    count = entry.req("count").int(min_value=0) if entry.has("count") else 1
                    pattern = entry.req("names").str() if entry.has("names") else "{type}_{location}_{n}"
                    try:
                        ids = [
                            pattern.format(type=type_name.lower(), location=location, n=i) for i in range(1, count + 1)
                        ]
                    except (KeyError, IndexError, ValueError) as exc:
                        raise entry.req("names").error(
                            f"a name pattern may use {{type}}, {{location}} and {{n}} (e.g. 'box_ws2_{{n:02d}}'): {exc}"
                        ) from None
                for item_id in ids:
                    if item_id in seen:
                        raise entry.error(f"component {item_id!r} is already listed (line {seen[item_id]})")
                    seen[item_id] = entry.line
                    items.append(ItemSpec(item_id, type_name, location))
    catalogue = {item.id: item.type for item in items}
    if catalogue_spec is not None:
        for item_id, type_spec in catalogue_spec.items():
            type_name = type_spec.str()
            if catalogue.get(item_id, type_name) != type_name:
                raise type_spec.error(f"{item_id} is a {catalogue[item_id]} in the inventory")
            catalogue[item_id] = type_name
    return tuple(items), catalogue


def _orders(spec: Spec | None, names: dict[str, set[str]]) -> tuple[OrderSpec, ...]:
    if spec is None:
        return ()
    out = []
    seen: set[str] = set()
    for item in spec.seq():
        item.only(
            "at",
            "id",
            "component_type",
            "destination",
            "quantity",
            "priority",
            "time_constraint",
            "component",
            "robot",
            "order_class",
            "deadline",
            "on",
        )
        order_id = item.req("id").str()
        if order_id in seen:
            raise item.req("id").error(f"order {order_id!r} is listed twice")
        seen.add(order_id)
        kwargs: dict = {}
        for key, allowed in (("priority", PRIORITIES), ("time_constraint", TIME_CONSTRAINTS)):
            if item.has(key):
                value = item.req(key).str()
                if value not in allowed:
                    raise item.req(key).error(f"expected one of: {', '.join(allowed)}, got {value!r}")
                kwargs[key] = value
        if item.has("quantity"):
            kwargs["quantity"] = item.req("quantity").int(min_value=1)
        if item.has("component"):
            kwargs["component"] = item.req("component").str()
        if item.has("robot"):
            kwargs["robot"] = _name_in(item.req("robot"), names["robot"], "robot")
        if item.has("order_class"):
            kwargs["order_class"] = item.req("order_class").str()
        if item.has("deadline"):
            kwargs["deadline"] = item.req("deadline").float(min_value=0.0)
        if item.has("on"):
            on = item.req("on").str()
            if on not in ORDER_TRIGGERS:
                raise item.req("on").error(f"expected one of: {', '.join(ORDER_TRIGGERS)}, got {on!r}")
            kwargs["on"] = on
        out.append(
            OrderSpec(
                at=item.req("at").float(min_value=0.0) if item.has("at") else 0.0,
                order_id=order_id,
                component_type=item.req("component_type").str(),
                destination=_name_in(item.req("destination"), names["location"], "location"),
                **kwargs,
            )
        )
    return tuple(out)


def _scripts(spec: Spec | None, names: dict[str, set[str]]) -> dict[str, tuple[ScriptStep, ...]]:
    if spec is None:
        return {}
    out: dict[str, tuple[ScriptStep, ...]] = {}
    for key_spec, steps in spec.entries():
        robot = _name_in(key_spec, names["robot"], "robot")
        parsed = []
        for step in steps.seq():
            action_spec = step.req("action")
            action = action_spec.str()
            if action not in ACTION_PORTS:
                raise action_spec.error(f"unknown action {action!r} (expected one of: {', '.join(ACTION_PORTS)})")
            ports = ACTION_PORTS[action]
            step.only("action", *ports, "quantity")
            args = []
            for port in ports:
                value = step.get(port)
                if port == "r":
                    text = _name_in(value, names["robot"], "robot") if value else robot
                    if text != robot:
                        raise value.error(f"a script of {robot} cannot command {text}")
                elif value is None:
                    raise step.error(f"missing field {port!r} of {action}")
                elif port == "o":
                    text = value.str()
                else:
                    text = _name_in(value, names["location"], "location")
                args.append((port, text))
            if step.has("quantity"):
                args.append(("quantity", str(step.req("quantity").int(min_value=1))))
            parsed.append(ScriptStep(action, tuple(args), step.line))
        out[robot] = tuple(parsed)
    return out
