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
