"""A started action of a simulated robot as data: what it waits for (its phase) and what happens next.

A job is in one phase at a time, and the phase says how it is stopped: `TIMER` (a
scheduled finish, applying the effect `then` first: undock, dock, relocalise, ...),
`NAVIGATE` (the robot drives; on arrival the job finishes, or with `then == "dock"`
docks there), `HELD` (a move waits where it stands until another robot leaves its
destination: one robot to a spot), `OPERATOR` (a request waits at the operator of the action's location),
or none. No closures: a job is a snapshot (`state` / `from_state`). Running jobs is
`sim.fleet`'s business; this module only holds the values.
"""

from __future__ import annotations

from dataclasses import dataclass

from orchestrator.robot import FAILURE_KINDS, ActionHandle, ActionResult, ActionStatus
from sim.kernel import EventHandle, Scheduler
from sim.statecodec import Reader

TIMER, NAVIGATE, OPERATOR, HELD = "timer", "navigate", "operator", "held"
PHASES = ("", TIMER, NAVIGATE, OPERATOR, HELD)
# What a TIMER job does just before it succeeds (None: nothing), and what a NAVIGATE job does on arrival.
EFFECTS = ("undock", "dock", "relocalise", "back_up", "restart_software")
RUNNING = ActionResult(ActionStatus.RUNNING)


@dataclass(slots=True, eq=False)
class Job:
    """One started action: its handle, when it started, its result so far and its phase."""

    handle: ActionHandle
    started: float
    result: ActionResult = RUNNING
    phase: str = ""
    then: str | None = None
    timer: EventHandle | None = None

    def state(self) -> dict:
        h, res = self.handle, self.result
        return {
            "handle": {"id": h.id, "robot": h.robot, "action": h.action, "args": [list(a) for a in h.args]},
            "started": self.started,
            "result": {
                "status": res.status.value,
                "failure_kind": res.failure_kind,
                "detail": res.detail,
                "data": {k: list(v) if isinstance(v, list | tuple) else v for k, v in res.data.items()},
            },
            "phase": self.phase,
            "then": self.then,
            "timer": None if self.timer is None else self.timer.seq,
        }

    @staticmethod
    def from_state(r: Reader, scheduler: Scheduler) -> Job:
        """The job a `state()` describes; its timer is looked up in the restored scheduler."""
        h = r["handle"]
        args = []
        for pair in h["args"].list():
            port, value = pair.list(2)
            args.append((port.str(), value.str()))
        handle = ActionHandle(h["id"].int(), h["robot"].str(), h["action"].str(), tuple(args))
        res = r["result"]
        status = ActionStatus(res["status"].one_of(tuple(s.value for s in ActionStatus)))
        kind = res["failure_kind"].opt_str()
        if kind is not None and kind not in FAILURE_KINDS:
            raise res["failure_kind"].error(f"unknown failure kind {kind!r}")
        if not isinstance(res["data"].value, dict):
            raise res["data"].error("expected an object")
        try:
            result = ActionResult(status, kind, res["detail"].str(), dict(res["data"].value))
        except ValueError as exc:
            raise res.error(str(exc)) from None
        phase = r["phase"].one_of(PHASES)
        then = r["then"].opt_str()
        if then is not None and then not in EFFECTS:
            raise r["then"].error(f"expected one of {', '.join(EFFECTS)} or null, got {then!r}")
        timer = r["timer"].opt_int(min_value=0)
        if (phase == TIMER) != (timer is not None):
            raise r["timer"].error(f"a job in phase {phase!r} {'needs a' if phase == TIMER else 'has no'} timer")
        if phase and result.done:
            raise r["phase"].error(f"a {result.status.value} job waits for nothing, got phase {phase!r}")
        return Job(
            handle,
            r["started"].float(),
            result,
            phase,
            then,
            None if timer is None else scheduler.pending(timer),
        )
