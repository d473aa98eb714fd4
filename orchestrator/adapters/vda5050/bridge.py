"""Master control: a World (`runtime.world`) that drives VDA 5050 vehicles over MQTT instead of a simulation.

`step_to(t)` takes up the log's commands after `position` (ActionStarted -> an order
update, a mission's HALTED cancel -> instantActions cancelOrder; each message sent is
recorded as VdaMessageSent), reads every message received since the last step
(`state`, `connection`; a message the schema refuses is logged with the robot and
field and dropped), and appends what they say: ActionAccepted at the first state
acknowledging the update, ActionEnded when the state shows the command done (errors
mapped by `vda5050.errors`), InventoryChanged from `loads`, `pose`/`state`/
`connection` observations (coalesced like the simulator's). A vehicle that goes
CONNECTIONBROKEN or OFFLINE fails its running command (NetworkOutage). Its clock is
the loop's: `now` is the `t` it was stepped to. `resume` reads the log back: the
same orderId goes on, no message is sent twice.
"""

from __future__ import annotations

from collections.abc import Callable, Iterable
from dataclasses import dataclass, field

from orchestrator.adapters.vda5050 import models as m
from orchestrator.adapters.vda5050.fleet import VdaFleet
from orchestrator.adapters.vda5050.mqtt import Link, timestamp
from orchestrator.adapters.vda5050.orders import Command, Outcome, VehicleOrder
from orchestrator.adapters.vda5050.wire import MAJOR, MessageRefused, Vehicle, decode, encode, parse_topic
from orchestrator.errors import OrchestratorError
from orchestrator.events import (
    ActionAccepted,
    ActionEnded,
    ActionFinished,
    ActionStarted,
    Event,
    InventoryChanged,
    ObservationRecorded,
    VdaMessageSent,
    WorldStarted,
)
from orchestrator.log import get_logger
from orchestrator.robot import NETWORK_OUTAGE, SOFTWARE_ERROR, ActionRejected, ActionStatus, check_action
from orchestrator.runtime.appends import commit
from orchestrator.runtime.bus import command_args
from orchestrator.runtime.world_host import LiveFleet, RobotView, WorldSettings
from orchestrator.store import EventStore, Fence, NewEvent, RecordedEvent
from orchestrator.vocabulary import HALTED_BY_MISSION, SIMULATION_STREAM, robot_stream

log = get_logger("vda5050.bridge")
SOURCE = "vda5050"


@dataclass(slots=True)
class _Robot:
    name: str
    vehicle: Vehicle
    order: VehicleOrder
    command: Command | None = None
    state: m.State | None = None
    loads: dict[str, str | None] = field(default_factory=dict)
    connection: str = ""
    last_pose: tuple[float, bool, bool] | None = None
    summary: dict | None = None


class VdaBridge:
    """The fleet's world when its robots are VDA 5050 vehicles (see module docstring)."""

    def __init__(
        self,
        store: EventStore,
        fleet: VdaFleet,
        *,
        position: int,
        now: float = 0.0,
        fence: Fence | None = None,
        settings: WorldSettings | None = None,
        live: LiveFleet | None = None,
        link: Callable[[list[str]], Link] | None = None,
        stamp: Callable[[], str] = timestamp,
    ) -> None:
        self.store = store
        self.fleet = fleet
        self.position = position
        self.resumed = False
        self.fence = fence
        self.settings = settings or WorldSettings()
        self.live = live if live is not None else LiveFleet()
        self.stamp = stamp
        self._now = now
        self.robots = {name: _Robot(name, v, VehicleOrder(name)) for name, v in sorted(fleet.robots.items())}
        self._by_vehicle = {(r.vehicle.manufacturer, r.vehicle.serial_number): r for r in self.robots.values()}
        self._positions = {
            name: m.NodePosition(x=x, y=y, theta=theta, mapId=fleet.map_id)
            for name, (x, y, theta) in sorted(fleet.locations.items())
        }
        self._out: list[tuple[str, Event, int | None]] = []
        self._unwritten: list[tuple[str, Event, float, int | None]] = []
        self._commits = 0
        self._host_id = f"vda5050:{position}"
        #: Messages received and refused (schema or topic), for the metrics and the bench.
        self.received = 0
        self.refused = 0
        topics = [f"{fleet.interface}/{MAJOR}/+/+/{t}" for t in ("state", "connection", "factsheet")]
        self.link = (link or (lambda subs: Link(fleet.broker, f"amrorch-master-{position}", subs)))(topics)

    # -- starting and taking over -------------------------------------------------------------

    @classmethod
    def start(cls, store: EventStore, fleet: VdaFleet, *, pace: float, host: str = "", **kwargs) -> VdaBridge:
        """A fresh world of VDA 5050 vehicles, recorded as WorldStarted (scenario: the map's)."""
        bridge = cls(store, fleet, position=store.last_position(), **kwargs)
        bridge._record(SIMULATION_STREAM, WorldStarted(fleet.scenario, 0, float(pace), {}, host))
        bridge._commit()
        return bridge

    @classmethod
    def resume(cls, store: EventStore, fleet: VdaFleet, *, pace: float, host: str = "", **kwargs) -> VdaBridge:
        """Take over the world the log records: every order sent, every command and what became of it.

        An order in progress goes on under its orderId; a command already sent is not sent
        again (the vehicle's next state says where it is). Raises OrchestratorError when the
        log holds no world.
        """
        records = store.read_all(1)
        origin = next((r for r in reversed(records) if isinstance(r.event, WorldStarted)), None)
        if origin is None:
            raise OrchestratorError(f"{store.url_for_display}: the log holds no world to take over")
        now = max((r.sim_time or 0.0 for r in records), default=0.0)
        bridge = cls(store, fleet, position=records[-1].position, now=now, **kwargs)
        bridge.resumed = True
        bridge._fold(records)
        bridge._host_id = f"vda5050:{bridge.position}"
        bridge._record(SIMULATION_STREAM, WorldStarted(fleet.scenario, 0, float(pace), {}, host, origin.position))
        bridge._commit()
        return bridge

    def _fold(self, records: list[RecordedEvent]) -> None:
        for r in records:
            event = r.event
            name = (
                event.data.get("robot", "") if isinstance(event, ObservationRecorded) else getattr(event, "robot", "")
            )
            robot = self.robots.get(str(name))
            if robot is None:
                continue
            if isinstance(event, ActionStarted) and event.action_id:
                robot.command = Command(event.action_id, event.mission_id, event.action, _args(event), r.position)
            elif isinstance(event, VdaMessageSent):
                if event.topic == "order":
                    robot.order.follow(event.message)
                    if robot.command is not None and robot.command.action_id == event.action_id:
                        nodes = sorted(event.message["nodes"], key=lambda n: n["sequenceId"])
                        robot.command.sent = True
                        robot.command.order_id = event.message["orderId"]
                        robot.command.update_id = int(event.message["orderUpdateId"])
                        robot.command.destination = nodes[-1]["nodeId"]
                        robot.command.destination_sequence = int(nodes[-1]["sequenceId"])
                        robot.command.resend = dict(event.message)
                elif event.topic == "instantActions":
                    robot.order.headers["instantActions"] = int(event.message["headerId"])
                    robot.order.open = False
                    if robot.command is not None and robot.command.action_id == event.action_id:
                        robot.command.cancel_id = event.message["actions"][0]["actionId"]
            elif isinstance(event, ActionAccepted) and robot.command and robot.command.action_id == event.action_id:
                robot.command.accepted, robot.command.resend = True, None
            elif _halts(event) and robot.command and robot.command.action_id == event.action_id:
                robot.command.halt_requested = True  # cancelled on the first step unless its cancel was sent
            elif isinstance(event, ActionEnded) and robot.command and robot.command.action_id == event.action_id:
                robot.command = None
                if event.status != ActionStatus.SUCCESS.value:
                    robot.order.open = False
            elif isinstance(event, ObservationRecorded) and event.source == SOURCE:
                if event.kind == "pose":
                    d = event.data
                    robot.last_pose = (r.sim_time or 0.0, bool(d["docked"]), bool(d["localised"]))
                elif event.kind == "state":
                    robot.summary = dict(event.data)
                    robot.loads = {c: t for c, t in event.data.get("loads", [])}
                elif event.kind == "connection":
                    robot.connection = str(event.data["state"])

    # -- the World protocol -----------------------------------------------------------------------

    @property
    def now(self) -> float:
        return self._now

    def catch_up_to(self, t: float) -> None:
        self._now = max(self._now, t)

    def step_to(self, t: float, records: Iterable[RecordedEvent] | None = None) -> None:
        """Send what the log's new commands ask, record what the vehicles said, go on to `t`."""
        self._now = max(self._now, t)
        for record in self.store.read_all(self.position + 1) if records is None else records:
            if record.position <= self.position:
                continue
            self.position = record.position
            self._command(record.event, record.position)
        touched: set[str] = set()
        for topic, payload in self.link.drain():
            self._message(topic, payload, touched)
        for robot in self.robots.values():  # held until the vehicle has said where it is, or taken over unsent
            command = robot.command
            if command is not None and command.halt_requested and not command.cancel_id:
                self._cancel(robot, command)
            elif command is not None and not command.sent and robot.state is not None:
                self._send(robot, command)
            elif command is not None and command.resend is not None and robot.state is not None:
                self._resend(robot, command)
        self._poses(touched)
        self._commit()
        self._publish()

    def halt(self) -> None:
        """Stop in good order: write what is pending and leave the broker (the vehicles drive on)."""
        self._commit()
        self.link.close()

    def close(self) -> None:
        self.link.close()

    # -- commands -> messages ------------------------------------------------------------------------

    def _command(self, event: Event | None, position: int) -> None:
        if isinstance(event, ActionStarted) and event.action_id:
            robot = self.robots.get(event.robot)
            try:
                if robot is None:
                    raise ActionRejected(f"no robot {event.robot!r} in this fleet (it has: {', '.join(self.robots)})")
                args = dict(check_action(event.action, command_args(event.action, tuple(event.args))))
                for port in ("destination", "l"):
                    if port in args and args[port] not in self._positions:
                        raise ActionRejected(f"{event.action}: no location {args[port]!r} on the map")
            except ActionRejected as exc:
                ended = ActionEnded(event.robot, event.mission_id, event.action_id, "FAILURE", SOFTWARE_ERROR, str(exc))
                self._record(robot_stream(event.robot), ended, position)
                return
            assert robot is not None
            if robot.command is not None:  # preempted, as the simulator does
                if not robot.command.cancel_id:
                    self._cancel(robot, robot.command)
                self._end(robot, Outcome("HALTED", None, f"preempted by {event.action} ({event.action_id})"))
            robot.command = Command(event.action_id, event.mission_id, event.action, args, position)
            if robot.state is not None:  # else sent when the vehicle's first state comes
                self._send(robot, robot.command)
        elif _halts(event):
            assert isinstance(event, ActionFinished)
            robot = self.robots.get(event.robot)
            if robot is not None and robot.command is not None and robot.command.action_id == event.action_id:
                self._cancel(robot, robot.command)

    def _send(self, robot: _Robot, command: Command) -> None:
        here = robot.state.lastNodeId if robot.state is not None and robot.state.lastNodeId else ""
        here = here or command.args.get("source") or command.args.get("l") or robot.order.base_node
        nodes, edges = robot.order.plan(command, here, self._positions)
        order = m.Order(
            **self._header(robot, "order"), orderId=command.order_id, orderUpdateId=command.update_id,
            nodes=nodes, edges=edges,
        )  # fmt: skip
        self._publish_message(robot, "order", order, command)
        command.sent = True

    def _resend(self, robot: _Robot, command: Command) -> None:
        """Taken over: the last owner recorded this order update as sent, but the vehicle's state does not
        show it (the owner may have died between recording and sending). The same update again is
        ignored by a vehicle that has it (VDA 5050: an orderUpdateId already taken), so it is sent once more."""
        message, command.resend = command.resend, None
        assert message is not None and robot.state is not None
        if command.accepted or command.taken_up(robot.state) or command.ended(robot.state) is not None:
            return  # the vehicle has it: its state is read as usual
        log.info("vda5050.resent", robot=robot.name, order=command.order_id, update=command.update_id)
        self.link.publish(
            robot.vehicle.topic("order", self.fleet.interface), encode("order", m.Order.model_validate(message))
        )

    def _cancel(self, robot: _Robot, command: Command) -> None:
        command.cancel_id = f"{command.action_id}/cancel"
        if not command.sent:  # the vehicle never had it
            self._end(robot, Outcome("HALTED", None, "cancelled before it was sent"))
            return
        cancel = m.Action(actionType="cancelOrder", actionId=command.cancel_id, blockingType="HARD")
        self._publish_message(
            robot,
            "instantActions",
            m.InstantActions(**self._header(robot, "instantActions"), actions=[cancel]),
            command,
        )
        robot.order.open = False

    def _header(self, robot: _Robot, topic: str) -> dict:
        return {
            "headerId": robot.order.next_header(topic), "timestamp": self.stamp(), "version": m.VERSION,
            "manufacturer": robot.vehicle.manufacturer, "serialNumber": robot.vehicle.serial_number,
        }  # fmt: skip

    def _publish_message(self, robot: _Robot, topic: str, message, command: Command) -> None:
        payload = encode(topic, message)
        # Recorded before it is sent: a bridge killed in between sends it again, under the same ids.
        self._record(
            robot_stream(robot.name),
            VdaMessageSent(robot.name, topic, command.action_id, message.model_dump(mode="json", exclude_none=True)),
            command.position,
        )
        self._commit()
        self.link.publish(robot.vehicle.topic(topic, self.fleet.interface), payload)

    # -- messages -> events ----------------------------------------------------------------------------

    def _message(self, topic: str, payload: bytes, touched: set[str]) -> None:
        self.received += 1
        try:
            vehicle, name = parse_topic(topic, self.fleet.interface)
        except MessageRefused as exc:
            self.refused += 1
            log.warning("vda5050.refused", topic=topic, error=str(exc))
            return
        robot = self._by_vehicle.get((vehicle.manufacturer, vehicle.serial_number))
        if robot is None:
            return  # a vehicle of another fleet on the same broker
        try:
            message = decode(name, payload, vehicle)
        except MessageRefused as exc:
            self.refused += 1
            log.warning("vda5050.refused", robot=robot.name, topic=name, error=str(exc))
            return
        if isinstance(message, m.State):
            self._state(robot, message, touched)
        elif isinstance(message, m.Connection):
            self._connection(robot, message.connectionState, touched)

    def _state(self, robot: _Robot, state: m.State, touched: set[str]) -> None:
        robot.state = state
        stream = robot_stream(robot.name)
        command = robot.command
        if command is not None and command.sent and not command.accepted:
            refused = command.refused(state)
            if refused is not None:
                self._end(robot, refused)
                touched.add(robot.name)
                command = None
            elif command.taken_up(state):
                command.accepted = True
                self._record(
                    stream, ActionAccepted(robot.name, command.mission_id, command.action_id), command.position
                )
                touched.add(robot.name)
        loads = {load.loadId or "": load.loadType for load in state.loads or [] if load.loadId}
        if loads != robot.loads:
            for component in sorted(set(loads) - set(robot.loads)):
                self._record_world(InventoryChanged(component, loads[component] or "", robot.name, state.lastNodeId))
            for component in sorted(set(robot.loads) - set(loads)):
                where = command.args.get("l", state.lastNodeId) if command is not None else state.lastNodeId
                self._record_world(InventoryChanged(component, robot.loads[component] or "", where, robot.name))
            robot.loads = loads
        summary = _summary(robot.name, state)
        if summary != robot.summary:
            robot.summary = summary
            self._record(stream, ObservationRecorded(SOURCE, "state", summary))
        if command is not None and command.accepted:
            outcome = command.ended(state)
            if outcome is not None:
                self._end(robot, outcome)
                touched.add(robot.name)

    def _connection(self, robot: _Robot, state: str, touched: set[str]) -> None:
        if state == robot.connection:
            return
        robot.connection = state
        self._record(
            robot_stream(robot.name), ObservationRecorded(SOURCE, "connection", {"robot": robot.name, "state": state})
        )
        if state != "ONLINE" and robot.command is not None:
            self._end(robot, Outcome("FAILURE", NETWORK_OUTAGE, f"{robot.vehicle} is {state}"))
            touched.add(robot.name)

    def _end(self, robot: _Robot, outcome: Outcome) -> None:
        command = robot.command
        assert command is not None
        robot.command = None
        if outcome.status != "SUCCESS":
            robot.order.open = False  # the vehicle has dropped the rest of the order
        ended = ActionEnded(
            robot.name, command.mission_id, command.action_id, outcome.status, outcome.failure_kind,
            outcome.detail, dict(outcome.data),
        )  # fmt: skip
        self._record(robot_stream(robot.name), ended, command.position)

    def _poses(self, touched: set[str]) -> None:
        for name, robot in self.robots.items():
            state = robot.state
            if state is None or state.agvPosition is None:
                continue
            docked, localised = state.batteryState.charging, state.agvPosition.positionInitialized
            last = robot.last_pose
            due = (
                name in touched
                or last is None
                or (docked, localised) != last[1:]
                or (state.driving and self._now - last[0] >= self.settings.pose_every - 1e-9)
            )
            if due:
                robot.last_pose = (self._now, docked, localised)
                p = state.agvPosition
                data = {"robot": name, "x": p.x, "y": p.y, "theta": p.theta,
                        "battery": state.batteryState.batteryCharge / 100.0, "localised": localised, "docked": docked}  # fmt: skip
                self._record(robot_stream(name), ObservationRecorded(SOURCE, "pose", data))

    # -- writing ---------------------------------------------------------------------------------------

    def _record(self, stream: str, event: Event, cause: int | None = None) -> None:
        self._out.append((stream, event, cause))

    def _record_world(self, event: Event) -> None:
        from orchestrator.vocabulary import WORLD_STREAM

        self._record(WORLD_STREAM, event)

    def _commit(self) -> None:
        events = self._unwritten + [(s, e, self._now, c) for s, e, c in self._out]
        self._out = []
        if not events:
            return
        batches: dict[str, list[NewEvent]] = {}
        for stream, event, at, cause in events:
            batches.setdefault(stream, []).append(NewEvent(event, sim_time=at, causation_id=cause))
        self._unwritten = events
        commit(
            self.store,
            batches,
            fence=self.fence,
            correlation_id=None,
            command_id=f"{self._host_id}:{self._commits + 1}",
        )
        self._unwritten = []
        self._commits += 1

    def _publish(self) -> None:
        views = {}
        for name, robot in self.robots.items():
            s = robot.state
            if s is None or s.agvPosition is None:
                continue
            p = s.agvPosition
            command = robot.command
            views[name] = RobotView(
                name, p.x, p.y, p.theta, (s.velocity.vx or 0.0) if s.velocity else 0.0,
                s.batteryState.batteryCharge / 100.0, s.batteryState.charging, p.positionInitialized,
                s.operatingMode, command.action if command else "", command.mission_id if command else "",
            )  # fmt: skip
        self.live.publish(self._now, views)


def _halts(event: Event | None) -> bool:
    """Whether `event` is a mission cancelling its running action (a command to the robot)."""
    return (
        isinstance(event, ActionFinished)
        and bool(event.action_id)
        and event.status == ActionStatus.HALTED.value
        and event.detail == HALTED_BY_MISSION
    )


def _args(event: ActionStarted) -> dict[str, str]:
    try:
        return dict(check_action(event.action, command_args(event.action, tuple(event.args))))
    except ActionRejected:
        return {}


def _summary(robot: str, state: m.State) -> dict:
    """What a state says beyond the pose, as the log keeps it (recorded when it changes)."""
    return {
        "robot": robot,
        "orderId": state.orderId,
        "orderUpdateId": state.orderUpdateId,
        "lastNodeId": state.lastNodeId,
        "lastNodeSequenceId": state.lastNodeSequenceId,
        "driving": state.driving,
        "paused": bool(state.paused),
        "operatingMode": state.operatingMode,
        "actionStates": [[a.actionId, a.actionStatus] for a in state.actionStates],
        "errors": [[e.errorType, e.errorLevel, e.errorDescription or ""] for e in state.errors],
        "loads": [[load.loadId, load.loadType] for load in state.loads or [] if load.loadId],
    }


def vda_world_factory(
    fleet: VdaFleet,
    *,
    pace: float,
    host: str = "",
    settings: WorldSettings | None = None,
    live: LiveFleet | None = None,
) -> Callable[[EventStore, Fence | None], VdaBridge]:
    """A `runtime.world.WorldFactory`: the bridge taken up where the log left it, else started."""

    def make(store: EventStore, fence: Fence | None) -> VdaBridge:
        kwargs = {"fence": fence, "settings": settings, "live": live}
        try:
            return VdaBridge.resume(store, fleet, pace=pace, host=host, **kwargs)
        except OrchestratorError as exc:
            if "holds no world" not in str(exc):
                raise
        return VdaBridge.start(store, fleet, pace=pace, host=host, **kwargs)

    return make


__all__ = ["SOURCE", "VdaBridge", "vda_world_factory"]
