"""A mission's robot seen through the log: commands go out as events, reports come back as events.

`LoggedRobot` is the RobotAdapter the mission tree's nodes call. `start` checks the
call and hands out a handle whose `action_id` names the action in the log
(`<mission>/a<n>`, numbered in the order the mission starts them, so a fold of the
log re-creates them); the node's ActionStarted is the command the world (the
simulator, or a bridge to a real robot) acts on, and its ActionFinished with
HALTED_BY_MISSION the cancel. What the robot reports (ActionAccepted, ActionEnded)
is folded in by `observe`, in log order, and `poll` answers from it. It holds no
connection to a robot and no clock of its own: `now` is the runtime's clock.
"""

from __future__ import annotations

from collections.abc import Callable, Collection, Mapping

from orchestrator.events import ActionAccepted, ActionEnded, Event
from orchestrator.robot import (
    ACTION_PORTS,
    SYSTEM_ACTIONS,
    ActionHandle,
    ActionRejected,
    ActionResult,
    ActionStatus,
    RobotState,
    check_action,
)

_RUNNING = ActionResult(ActionStatus.RUNNING)
_HALTED = ActionResult(ActionStatus.HALTED, None, "halted")
# Ports naming a location the world must know (move_base's `source` is where the plan believes the robot is).
_LOCATION_PORTS = ("destination", "l")


def action_id(mission_id: str, number: int) -> str:
    """The name of a mission's n-th started action in the log."""
    return f"{mission_id}/a{number}"


def action_number(mission_id: str, name: str) -> int | None:
    """n of `action_id(mission_id, n)`, or None when the name is another mission's."""
    prefix = f"{mission_id}/a"
    if not name.startswith(prefix) or not name[len(prefix) :].isdigit():
        return None
    return int(name[len(prefix) :])


def command_args(action: str, values: tuple[str, ...]) -> dict[str, str]:
    """The named arguments of a recorded ActionStarted (`args` holds the values in port order)."""
    ports = ACTION_PORTS.get(action) or SYSTEM_ACTIONS.get(action)
    if ports is None or len(ports) != len(values):
        raise ActionRejected(f"{action}: cannot read arguments {list(values)!r} (ports: {ports})")
    return dict(zip(ports, values, strict=True))


class LoggedRobot:
    """RobotAdapter of one mission's robot over the log (see module docstring)."""

    def __init__(
        self,
        mission_id: str,
        robot: str,
        clock: Callable[[], float],
        locations: Callable[[], Collection[str]] | None = None,
    ) -> None:
        self.mission_id = mission_id
        self.robot = robot
        self._clock = clock
        self._locations = locations
        self._results: dict[int, ActionResult] = {}
        self._accepted: dict[int, float] = {}
        self._next = 1

    # -- the clock and the robot ---------------------------------------------------------

    def now(self) -> float:
        return self._clock()

    def robots(self) -> tuple[str, ...]:
        return (self.robot,)

    def robot_state(self, robot: str) -> RobotState:
        raise ActionRejected(
            f"{robot}: a mission reads the robot's state from the world model, which folds its reports"
        )

    # -- actions -------------------------------------------------------------------------

    def start(self, action: str, args: Mapping[str, str]) -> ActionHandle:
        ordered = check_action(action, args)
        values = dict(ordered)
        if values["r"] != self.robot:
            raise ActionRejected(f"{action}: mission {self.mission_id} drives {self.robot}, not {values['r']!r}")
        known = self._locations() if self._locations is not None else None
        if known is not None:
            for port in _LOCATION_PORTS:
                if port in values and values[port] not in known:
                    raise ActionRejected(
                        f"{action}: unknown location {values[port]!r} in {port!r} (known: {', '.join(sorted(known))})"
                    )
        handle = ActionHandle(self._next, self.robot, action, ordered)
        self._next += 1
        self._results[handle.id] = _RUNNING
        return handle

    def action_id(self, handle: ActionHandle) -> str:
        """The name the log gives the action of `handle` (ActionStarted/ActionEnded.action_id)."""
        return action_id(self.mission_id, handle.id)

    def poll(self, handle: ActionHandle) -> ActionResult:
        result = self._results.get(handle.id)
        if result is None:
            raise ActionRejected(f"handle {handle.id} was not issued for mission {self.mission_id}")
        return result

    def halt(self, handle: ActionHandle) -> None:
        if self.poll(handle).status is ActionStatus.RUNNING:
            self._results[handle.id] = _HALTED

    def relocalise(self, robot: str) -> ActionHandle:
        return self.start("relocalise", {"r": robot})

    def back_up_and_clear(self, robot: str) -> ActionHandle:
        return self.start("back_up_and_clear", {"r": robot})

    def restart_software(self, robot: str) -> ActionHandle:
        return self.start("restart_software", {"r": robot})

    # -- what the robot reports --------------------------------------------------------------

    def observe(self, event: Event, sim_time: float | None = None) -> bool:
        """Fold a report of this mission's robot; True when it changed what a poll answers."""
        if not isinstance(event, (ActionAccepted, ActionEnded)) or event.mission_id != self.mission_id:
            return False
        number = action_number(self.mission_id, event.action_id)
        if number is None or number not in self._results:
            return False
        if isinstance(event, ActionAccepted):
            self._accepted[number] = sim_time if sim_time is not None else self.now()
            return False
        if self._results[number].status is not ActionStatus.RUNNING:
            return False  # halted by the mission first: the node has recorded its own end
        self._results[number] = ActionResult(
            ActionStatus(event.status), event.failure_kind, event.detail, dict(event.data)
        )
        return True

    @property
    def running(self) -> list[int]:
        """Numbers of the actions still running, in start order."""
        return [n for n, r in self._results.items() if r.status is ActionStatus.RUNNING]


__all__ = ["LoggedRobot", "action_id", "action_number", "command_args"]
