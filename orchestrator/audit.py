"""A mission's timeline read back from the log: goal, plans, failures, diagnoses, decisions, outcome.

`mission_timeline` turns the mission's stream into `AuditEntry` rows (sim time,
wall time, what happened, in a sentence); `format_timeline` prints them as a
table, JSON or Markdown. It reads the log only; it decides nothing.
"""

from __future__ import annotations

import json
from collections.abc import Iterable
from dataclasses import asdict, dataclass
from datetime import UTC, datetime

from orchestrator.events import (
    ActionFinished,
    FailureDetected,
    FailureDiagnosed,
    GlobalRecoveryPerformed,
    GoalAccepted,
    HelpRequested,
    MissionAborted,
    MissionCompleted,
    OperatorResponded,
    OrderAdded,
    PlanAdapted,
    PlanProduced,
    RecoveryDecided,
    TreeDispatched,
    TreeTicked,
)
from orchestrator.store import EventStore, RecordedEvent


@dataclass(frozen=True, slots=True)
class AuditEntry:
    position: int
    sim_time: float | None
    recorded_at: float
    kind: str
    text: str


def _steps(actions: Iterable[tuple[str, ...]]) -> str:
    out = []
    for a in actions:
        name, args = a[0], a[1:]
        if name == "move_base":
            out.append(f"move {args[0]}->{args[1]}")
        elif name == "wait_until_loading":
            out.append(f"load {args[1]}@{args[0]}")
        elif name == "wait_until_unload":
            out.append(f"unload {args[1]}@{args[0]}")
        else:
            out.append(name)
    return ", ".join(out)


def describe(recorded: RecordedEvent) -> str | None:
    """One sentence for an event worth a line in the audit (None: fold it into the tick count)."""
    e = recorded.event
    if isinstance(e, GoalAccepted):
        orders = "; ".join(
            f"{o['order_id']}: {o.get('component') or o['component_type']} -> {o['destination']} "
            f"({o.get('priority', '')})"
            for o in e.orders
        )
        return f"goal for {e.robot}: {orders}"
    if isinstance(e, OrderAdded):
        o = e.order
        return f"new order {o['order_id']}: {o.get('component') or o['component_type']} -> {o['destination']} ({o.get('priority')})"
    if isinstance(e, PlanProduced):
        return f"plan {e.plan_id} by {e.planner} (cost {e.cost:g}): {_steps(e.actions)}"
    if isinstance(e, TreeDispatched):
        return f"tree of {e.plan_id} dispatched"
    if isinstance(e, ActionFinished) and e.status != "SUCCESS":
        return f"{e.action} {' '.join(e.args)}: {e.status} {e.failure_kind or ''} {e.detail}".rstrip()
    if isinstance(e, ActionFinished):
        return f"{e.action} {' '.join(e.args)}: done"
    if isinstance(e, FailureDetected):
        return f"failure {e.failure_id} ({e.source}): {e.failure_kind} - {e.symptom}"
    if isinstance(e, FailureDiagnosed):
        return (
            f"diagnosis: {e.failure_class} in {' < '.join(e.taxonomy)}; narrative {e.narrative}; "
            f"context {e.priority}/{e.time_constraint}/{e.resources}"
        )
    if isinstance(e, RecoveryDecided):
        text = f"decision: {e.strategy} (rule {e.rule}: {e.details.get('reason', '')})"
        equivalent = e.details.get("equivalent")
        if equivalent:
            cands = ", ".join(
                f"{c['location']} {c['distance']:.2f} m (has {c['available']}, min {c['minimum']})"
                + (f" excluded: {c['excluded']}" if c["excluded"] else "")
                for c in equivalent["candidates"]
            )
            text += f"; Listing 1 {equivalent['listing_1']}; Listing 2 {equivalent['listing_2']}"
            text += f"; candidates: {cands}; chosen: {equivalent['chosen']} ({equivalent['component']})"
        return text
    if isinstance(e, PlanAdapted):
        return f"plan adapted {e.old_plan_id} -> {e.new_plan_id}: {e.reason}"
    if isinstance(e, HelpRequested):
        return f"help requested {e.request_id}: {e.reason}"
    if isinstance(e, OperatorResponded):
        return f"operator {e.operator} answered {e.request_id}: {e.action}"
    if isinstance(e, GlobalRecoveryPerformed):
        return f"global recovery {e.attempt}: {e.action} -> {e.status}"
    if isinstance(e, MissionCompleted):
        return f"mission completed; delivered {', '.join(e.delivered) or 'nothing'}"
    if isinstance(e, MissionAborted):
        return f"mission aborted: {e.reason}"
    return None


def mission_timeline(store: EventStore, mission_id: str) -> tuple[list[AuditEntry], int]:
    """The mission's audit rows and how many BT ticks it ran."""
    entries: list[AuditEntry] = []
    ticks = 0
    for recorded in store.read_stream(f"mission-{mission_id}"):
        if isinstance(recorded.event, TreeTicked):
            ticks = max(ticks, recorded.event.tick)
            continue
        text = describe(recorded)
        if text is not None:
            entries.append(
                AuditEntry(recorded.position, recorded.sim_time, recorded.recorded_at, recorded.event_type, text)
            )
    return entries, ticks


def format_timeline(entries: list[AuditEntry], ticks: int, fmt: str = "table") -> str:
    """The timeline as `table` (terminal), `json` or `md`."""
    if fmt == "json":
        return json.dumps({"ticks": ticks, "entries": [asdict(e) for e in entries]}, indent=2)
    rows = []
    for e in entries:
        wall = datetime.fromtimestamp(e.recorded_at, tz=UTC).strftime("%H:%M:%S.%f")[:-3]
        sim = "-" if e.sim_time is None else f"{e.sim_time:7.1f}"
        rows.append((sim, wall, e.kind, e.text))
    if fmt == "md":
        lines = ["| sim t (s) | wall (UTC) | event | what happened |", "|---|---|---|---|"]
        lines += [f"| {s.strip()} | {w} | {k} | {t} |" for s, w, k, t in rows]
        return "\n".join(lines + ["", f"{ticks} ticks"])
    lines = [f"{s} s  {w}  {k:<17} {t}" for s, w, k, t in rows]
    return "\n".join(lines + [f"({ticks} behavior-tree ticks)"])


def mission_btlog(store: EventStore, mission_id: str, tree_file: str | None = None) -> bytes:
    """The mission's recorded transitions as a Groot2 `.btlog` (BT.CPP's FileLogger2 format).

    The main tree (`tree_file`, default the shipped main.xml) is numbered as
    BT.CPP would; every dispatched plan (TreeDispatched) follows as one more
    `<BehaviorTree>` whose `_fullpath` is the ExecutePlan slot's. Each
    TreeTicked transition is placed at its event's sim time after the
    mission's first event; the file's first timestamp is that event's wall
    time. Raises LookupError if the mission has no recorded ticks.
    """
    from orchestrator.bt import Status, TreeSlot, load_root, load_tree_file
    from orchestrator.bt.btlog import LogRecord, TreeXml, encode
    from orchestrator.mission.nodes import mission_registry
    from orchestrator.resources import data_path

    registry = mission_registry()
    path = tree_file or str(data_path("domains", "trees", "main.xml"))
    tree = load_tree_file(path, registry)
    slot = next(n for n in tree.nodes() if isinstance(n, TreeSlot))
    numbered = TreeXml(tree, registry)
    slot_path = f"{slot.name}::{numbered.uids[slot.path]}"
    maps: list[dict[str, int]] = [numbered.uids]
    statuses: dict[int, str] = {}
    records: list[LogRecord] = []
    first: RecordedEvent | None = None
    for recorded in store.read_stream(f"mission-{mission_id}"):
        first = first or recorded
        event = recorded.event
        if isinstance(event, TreeDispatched):
            tid, root = load_root(event.tree_xml, registry, source=f"TreeDispatched at position {recorded.position}")
            slot.install(root)
            maps.append(numbered.add_tree(f"{tid}_{event.plan_id}", f"{slot_path}/{event.plan_id}", root))
        elif isinstance(event, TreeTicked) and event.transitions:
            offset = round(((recorded.sim_time or 0.0) - (first.sim_time or 0.0)) * 1e6)
            for node_path, before, after in event.transitions:
                uid = _uid_of(node_path, before, maps, statuses)
                statuses[uid] = after
                records.append(LogRecord(max(offset, 0), uid, Status[after]))
    if first is None or not records:
        raise LookupError(f"no recorded behavior-tree ticks for mission {mission_id!r}")
    return encode(numbered.xml(), round(first.recorded_at * 1e6), records)


def _uid_of(path: str, before: str, maps: list[dict[str, int]], statuses: dict[int, str]) -> int:
    """The uid a recorded path meant: the newest plan's node, unless an older plan's node is the one in `before`.

    A plan's swap halts the old plan's nodes in the tick after the new plan was dispatched, under the same paths.
    """
    candidates = [m[path] for m in reversed(maps) if path in m]
    if not candidates:
        raise LookupError(f"recorded path {path!r} is in no tree of the mission")
    for uid in candidates:
        if statuses.get(uid, "IDLE") == before:
            return uid
    return candidates[0]
