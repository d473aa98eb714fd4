"""What the HTTP API shows: mission summaries and fleet counters folded from raw log records.

Pure folds over `RecordedEvent`s read with `decode=False` (payload dicts), so the
API never decodes an event it only counts. `MissionBoard` keeps the folds for
every mission, fed in position order; it is a read model, never a source of truth.
"""

from __future__ import annotations

import threading
from collections import Counter
from collections.abc import Iterable
from dataclasses import dataclass, field
from typing import Any

from orchestrator.dispatch.book import CANDIDATE, NON_CANDIDATE
from orchestrator.mission.adaptation import EQUIVALENT
from orchestrator.store import RecordedEvent
from orchestrator.vocabulary import DISPATCH_EVENT_TYPES, REBOOT

ACCEPTED, RUNNING, HALTED, COMPLETED, ABORTED = "accepted", "running", "halted", "completed", "aborted"
CANCELLED = "cancelled"
#: Every state a mission view can be in.
STATES = (ACCEPTED, RUNNING, HALTED, COMPLETED, ABORTED, CANCELLED)
#: States a mission ends in.
ENDED = (COMPLETED, ABORTED, CANCELLED)
#: Events of a mission stream that mean a worker has started driving it.
_GOAL_BATCH = ("PolicyConfigured", "GoalAccepted")


@dataclass(slots=True)
class MissionView:
    """One mission as the log tells it."""

    mission_id: str
    robot: str = ""
    state: str = ACCEPTED
    orders: list[dict[str, Any]] = field(default_factory=list)
    delivered: list[str] = field(default_factory=list)
    plans: int = 0
    failures: list[dict[str, Any]] = field(default_factory=list)
    recoveries: list[dict[str, Any]] = field(default_factory=list)
    help_requests: list[dict[str, Any]] = field(default_factory=list)
    reason: str | None = None
    events: int = 0
    first_position: int | None = None
    last_position: int | None = None
    sim_started: float | None = None
    sim_last: float | None = None
    cancel_requested: bool = False
    deadline: float | None = None
    _halted_at: float | None = None

    def apply(self, r: RecordedEvent) -> None:
        """Fold one event of this mission's stream."""
        p, kind = r.payload, r.event_type
        self.events += 1
        self.first_position = self.first_position or r.position
        self.last_position = r.position
        if r.sim_time is not None:
            self.sim_started = r.sim_time if self.sim_started is None else self.sim_started
            self.sim_last = r.sim_time
        if kind == "GoalAccepted":
            self.robot = p["robot"]
            self.orders = [dict(o) for o in p["orders"]]
        elif kind == "OrderAdded":
            self.orders.append(dict(p["order"]))
        elif kind in DISPATCH_EVENT_TYPES:
            self.robot = p["robot"]
            return  # the dispatcher's choice: no worker has started the mission for it
        elif kind in _GOAL_BATCH:
            pass
        elif kind == "PlanProduced":
            self.plans += 1
        elif kind == "FailureDetected":
            self.failures.append(
                {
                    "failure_id": p["failure_id"],
                    "kind": p.get("failure_kind"),
                    "symptom": p.get("symptom"),
                    "task": list(p.get("task", ())),
                }
            )
        elif kind == "RecoveryDecided":
            self.recoveries.append({"failure_id": p["failure_id"], "strategy": p["strategy"], "rule": p["rule"]})
            if p["strategy"] == EQUIVALENT:
                self._substitute(p["failure_id"], (p.get("details") or {}).get("equivalent") or {})
        elif kind == "HelpRequested":
            failure = self.failures[-1] if self.failures else None
            self.help_requests.append(
                {
                    "request_id": p["request_id"],
                    "reason": p["reason"],
                    "options": list(p.get("options", ())),
                    "answered": False,
                    "position": r.position,
                    "sim_time": r.sim_time,
                    # The failure it follows (CallHelp), for the operator's screen (Fig. 14).
                    "failure_id": None if failure is None else failure["failure_id"],
                    "failure_kind": None if failure is None else failure["kind"],
                    "task": [] if failure is None else list(failure["task"]),
                    "order": _order_of(self.orders, self.delivered, [] if failure is None else failure["task"]),
                }
            )
        elif kind == "MissionCompleted":
            self.state, self.delivered = COMPLETED, list(p.get("delivered", ()))
        elif kind == "MissionAborted":
            self.state, self.reason = ABORTED, p.get("reason")
        elif kind == "MissionCancelled":
            self.state, self.reason = CANCELLED, p.get("reason")
            self.delivered = list(p.get("delivered", ()))
        elif kind == "CancellationRequested":
            self.cancel_requested = True
        elif kind == "MissionUpdated":
            if p.get("priority") is not None:
                done = set(self.delivered)
                self.orders = [
                    o if o.get("order_id") in done else {**o, "priority": p["priority"]} for o in self.orders
                ]
            if p.get("deadline") is not None:
                self.deadline = p["deadline"]
        elif kind == "MissionHalted":  # logs of the runner before the shared world
            self.state, self._halted_at = HALTED, r.sim_time
            return
        elif kind in ("OperatorResponded", "HelpTimedOut"):
            self.answered(p["request_id"])
        if self.state == HALTED and not (kind == "TreeTicked" and r.sim_time == self._halted_at):
            self.state = RUNNING  # resumed (the halt's own TreeTicked closes the halt batch)
        if kind not in _GOAL_BATCH and self.state == ACCEPTED:
            self.state = RUNNING

    def _substitute(self, failure_id: str, equivalent: dict[str, Any]) -> None:
        """The order the failure's task served now names the equivalent component recovery chose (as the
        mission's own state does), so later failures and help requests show the one being handled."""
        component = equivalent.get("component")
        failure = next((f for f in self.failures if f["failure_id"] == failure_id), None)
        if not component or failure is None:
            return
        order = _order_of(self.orders, self.delivered, failure["task"])
        if order is not None:
            self.orders = [
                {**o, "component": component} if o["order_id"] == order["order_id"] else o for o in self.orders
            ]

    def answered(self, request_id: str) -> None:
        for request in self.help_requests:
            if request["request_id"] == request_id:
                request["answered"] = True

    def as_json(self) -> dict[str, Any]:
        return {
            "mission_id": self.mission_id,
            "robot": self.robot,
            "state": self.state,
            "orders": self.orders,
            "delivered": self.delivered,
            "plans": self.plans,
            "failures": self.failures,
            "recoveries": self.recoveries,
            "help_requests": self.help_requests,
            "reason": self.reason,
            "deadline": self.deadline,
            "events": self.events,
            "first_position": self.first_position,
            "last_position": self.last_position,
            "sim_duration": None if self.sim_started is None else round(self.sim_last - self.sim_started, 3),
        }


def _order_of(orders: list[dict[str, Any]], delivered: list[str], task: list[str]) -> dict[str, Any] | None:
    """The order a failed task served: the one whose component the task names, else the first open one."""
    for order in orders:
        if order.get("component") and order["component"] in task[1:]:
            return dict(order)
    open_ = [o for o in orders if o["order_id"] not in delivered]
    return dict(open_[0]) if open_ else None


def fold_mission(
    mission_id: str, records: Iterable[RecordedEvent], answers: Iterable[RecordedEvent] = ()
) -> MissionView:
    """A mission's view from its stream and the `world` stream's OperatorResponded records."""
    view = MissionView(mission_id)
    for r in records:
        view.apply(r)
    for r in answers:
        if r.event_type == "OperatorResponded":
            view.answered(r.payload["request_id"])
    return view


class MissionBoard:
    """Every mission's view and fleet counters, folded from the log in position order. Thread-safe."""

    def __init__(self) -> None:
        self._lock = threading.Lock()
        self.missions: dict[str, MissionView] = {}
        self.requests: dict[str, str] = {}
        self.answered: set[str] = set()
        self.failures_by_kind: Counter[str] = Counter()
        self.recoveries_by_strategy: Counter[str] = Counter()
        #: The newest RobotStatusChanged status of each robot (CandidateForMission when none).
        self.robot_status: dict[str, str] = {}
        self.position = 0

    def apply(self, batch: Iterable[RecordedEvent]) -> None:
        with self._lock:
            for r in batch:
                self.position = r.position
                if r.stream_id.startswith("mission-"):
                    mission_id = r.stream_id.removeprefix("mission-")
                    view = self.missions.get(mission_id)
                    if view is None:
                        view = self.missions[mission_id] = MissionView(mission_id)
                    view.apply(r)
                    if r.event_type == "FailureDetected":
                        self.failures_by_kind[r.payload.get("failure_kind") or "unclassified"] += 1
                    elif r.event_type == "RecoveryDecided":
                        self.recoveries_by_strategy[r.payload["strategy"]] += 1
                    elif r.event_type == "HelpRequested":
                        self.requests[r.payload["request_id"]] = mission_id
                    elif r.event_type in ("OperatorResponded", "HelpTimedOut"):
                        self._answered(r.payload["request_id"])
                elif r.event_type == "OperatorResponded":  # logs before answers went to the mission's stream
                    self._answered(r.payload["request_id"])
                elif r.event_type == "RobotStatusChanged":
                    self.robot_status[r.payload["robot"]] = r.payload["status"]
                elif r.event_type == "RobotServiceChanged":
                    self.robot_status[r.payload["robot"]] = CANDIDATE if r.payload["in_service"] else NON_CANDIDATE
                    for request_id in r.payload.get("answers", ()):
                        self._answered(request_id)

    def _answered(self, request_id: str) -> None:
        self.answered.add(request_id)
        mission_id = self.requests.get(request_id)
        if mission_id is not None:
            self.missions[mission_id].answered(request_id)

    def help_requests(self, state: str = "pending") -> list[dict[str, Any]]:
        """Help requests of every mission, newest first. `pending`: unanswered, in a mission still open, or
        asking for a reboot (an aborted mission's) while its robot is out of service; `answered`: answered
        or timed out; `all`: these and the unanswered ones of ended missions."""
        with self._lock:
            out = []
            for mission_id, view in self.missions.items():
                out_of_service = self.robot_status.get(view.robot) == NON_CANDIDATE
                for request in view.help_requests:
                    answered = request["answered"]
                    waits = view.state not in ENDED or (REBOOT in request["options"] and out_of_service)
                    pending = not answered and waits
                    if state == "all" or (pending if state == "pending" else answered):
                        out.append({**request, "mission_id": mission_id, "robot": view.robot, "pending": pending})
            return sorted(out, key=lambda r: r.get("position", 0), reverse=True)

    def robots(self) -> set[str]:
        """Every robot a goal or a status change has named."""
        with self._lock:
            return {v.robot for v in self.missions.values() if v.robot} | set(self.robot_status)

    def robot_of(self, mission_id: str) -> str | None:
        """The robot the mission is for (its goal's, or the dispatcher's choice), None if unknown."""
        with self._lock:
            view = self.missions.get(mission_id)
            return view.robot if view is not None and view.robot else None

    def current_mission(self, robot: str) -> str | None:
        """The mission the robot drives now: its earliest unfinished one."""
        with self._lock:
            open_ = [
                (v.first_position or 0, m)
                for m, v in self.missions.items()
                if v.robot == robot and v.state in (ACCEPTED, RUNNING, HALTED)
            ]
            return min(open_)[1] if open_ else None

    def note_answered(self, request_id: str) -> None:
        """Mark an answer this process just appended, before the follower folds it (read-your-writes)."""
        with self._lock:
            self.answered.add(request_id)
            mission_id = self.requests.get(request_id)
            if mission_id is not None:
                self.missions[mission_id].answered(request_id)

    def listing(self, state: str | None = None) -> list[dict[str, Any]]:
        with self._lock:
            return [v.as_json() for _, v in sorted(self.missions.items()) if state is None or v.state == state]

    def counts(self) -> tuple[dict[str, int], dict[str, int], dict[str, int]]:
        """(missions by state, failures by kind, recoveries by strategy)."""
        with self._lock:
            states = Counter(v.state for v in self.missions.values())
            by_state = {s: states.get(s, 0) for s in STATES}
            return by_state, dict(self.failures_by_kind), dict(self.recoveries_by_strategy)
