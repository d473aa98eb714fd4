"""The simulator as VDA 5050 vehicles: `amrorch sim agv` runs a scenario's robots behind MQTT.

Each robot of the scenario is one vehicle (manufacturer `amrorch`, serial number the
robot's name) driven by the same `sim.Fleet` (A*, MPC, operators, faults). A vehicle
takes orders (nodes are the map's locations by name; a released edge is a drive, a
node's actions run on arrival, HARD and in order), order updates stitched at the last
base node, and instantActions (cancelOrder, startPause, stopPause); an actionId it
has already run is never run again. It publishes `state` on every change and every
`state_every` wall seconds, `connection` (retained; the last will is
CONNECTIONBROKEN), `factsheet` (retained) and `visualization`. The fleet is paced
against the wall clock: this is a stand-in for real robots, not part of any decision.
"""

from __future__ import annotations

import json
import threading
import time
from dataclasses import dataclass, field

from orchestrator.adapters.vda5050 import models as m
from orchestrator.adapters.vda5050.errors import ERROR_TYPE_OF
from orchestrator.adapters.vda5050.mqtt import BrokerUrl, Link, timestamp
from orchestrator.adapters.vda5050.wire import MessageRefused, Vehicle, decode, encode, parse_topic
from orchestrator.errors import OrchestratorError
from orchestrator.log import get_logger
from orchestrator.robot import SOFTWARE_ERROR, ActionHandle, ActionStatus
from sim.fleet import Fleet, Job
from sim.specs import Scenario

log = get_logger("vda5050.vehicles")

MANUFACTURER = "amrorch"
MAP_ID = "map"

#: actionType -> (the simulator's action, whether it takes the node as `l` and a load as `o`).
NODE_ACTIONS: dict[str, tuple[str, bool]] = {
    "pick": ("wait_until_loading", True),
    "drop": ("wait_until_unload", True),
    "dock": ("dock", False),
    "undock": ("undock", False),
    "relocalise": ("relocalise", False),
    "backUpAndClear": ("back_up_and_clear", False),
    "restartSoftware": ("restart_software", False),
}
INSTANT_ACTIONS = ("cancelOrder", "startPause", "stopPause", "factsheetRequest", "stateRequest")


@dataclass(slots=True)
class _Step:
    """One thing the vehicle does in order: drive an edge, or run a node's action."""

    kind: str  # "edge" | "action"
    edge: m.Edge | None = None
    end: m.Node | None = None
    action: m.Action | None = None
    node: str = ""


@dataclass(slots=True)
class SimVehicle:
    """One simulated vehicle's VDA 5050 side: its order, what is left of it, its action states."""

    robot: str
    vehicle: Vehicle
    order_id: str = ""
    order_update_id: int = 0
    last_node: str = ""
    last_sequence: int = 0
    steps: list[_Step] = field(default_factory=list)
    node_states: list[m.NodeState] = field(default_factory=list)
    edge_states: list[m.EdgeState] = field(default_factory=list)
    action_states: dict[str, m.ActionState] = field(default_factory=dict)
    ran: set[str] = field(default_factory=set)  # every actionId taken: none runs twice
    errors: list[m.Error] = field(default_factory=list)
    job: Job | None = None
    step: _Step | None = None
    paused: bool = False
    headers: dict[str, int] = field(default_factory=dict)
    changed: bool = True

    def header(self, topic: str) -> dict:
        self.headers[topic] = self.headers.get(topic, -1) + 1
        return {
            "headerId": self.headers[topic],
            "timestamp": timestamp(),
            "version": m.VERSION,
            "manufacturer": self.vehicle.manufacturer,
            "serialNumber": self.vehicle.serial_number,
        }


class SimVehicles:
    """Every robot of a scenario as a VDA 5050 vehicle on one broker (see module docstring)."""

    def __init__(
        self,
        scenario: Scenario,
        broker: BrokerUrl | None = None,
        *,
        seed: int = 1,
        pace: float = 1.0,
        state_every: float = 1.0,
    ) -> None:
        self.scenario = scenario
        self.fleet = Fleet(scenario, seed)
        self.pace = pace
        self.state_every = state_every
        self.vehicles = {
            r.name: SimVehicle(r.name, Vehicle(MANUFACTURER, r.name), last_node=r.start) for r in scenario.robots
        }
        self._by_serial = {v.vehicle.serial_number: v for v in self.vehicles.values()}
        self._next_handle = 1
        self.links: dict[str, Link] = {}
        self.broker = broker
        self.refused = 0
        self.published = 0

    def connect(self) -> None:
        """One MQTT client a vehicle (its last will CONNECTIONBROKEN); connection and factsheet, retained."""
        if self.broker is None:
            raise OrchestratorError("the simulated vehicles were made without a broker to connect to")
        for v in self.vehicles.values():
            will = (v.vehicle.topic("connection"), self._connection(v, "CONNECTIONBROKEN"))
            link = Link(
                self.broker,
                f"amrorch-agv-{v.robot}",
                [v.vehicle.topic("order"), v.vehicle.topic("instantActions")],
                will=will,
            )
            self.links[v.robot] = link
            link.publish(v.vehicle.topic("connection"), self._connection(v, "ONLINE"), retain=True)
            link.publish(v.vehicle.topic("factsheet"), self._factsheet(v), retain=True)

    # -- the loop -----------------------------------------------------------------------------

    def run(self, stop: threading.Event, *, period: float = 0.02, until: float | None = None) -> None:
        """Take messages, run the fleet paced against the wall clock, publish, until `stop` (or sim `until`)."""
        wall0, sim0 = time.monotonic(), self.fleet.now
        last_state = -1e9
        while not stop.is_set():
            self.take_messages()
            target = sim0 + (time.monotonic() - wall0) * self.pace if self.pace > 0 else self.fleet.now + 0.1
            if until is not None:
                target = min(target, until)
            if target > self.fleet.now:
                self.fleet.run_until(target)
            self.advance()
            periodic = time.monotonic() - last_state >= self.state_every
            if periodic:
                last_state = time.monotonic()
            self.publish_states(force=periodic)
            if until is not None and self.fleet.now >= until:
                return
            stop.wait(period)

    def close(self, *, clean: bool = True) -> None:
        """Go OFFLINE (clean) or just drop the links (the broker then sends CONNECTIONBROKEN); only the
        vehicles connected so far, if `connect` failed halfway."""
        for v in self.vehicles.values():
            link = self.links.get(v.robot)
            if link is None:
                continue
            if clean:
                link.publish(v.vehicle.topic("connection"), self._connection(v, "OFFLINE"), retain=True, wait=2.0)
            link.close(clean=clean)

    def take_messages(self) -> None:
        for robot in sorted(self.links):
            for topic, payload in self.links[robot].drain():
                try:
                    vehicle, name = parse_topic(topic)
                    v = self._by_serial[vehicle.serial_number]
                    message = decode(name, payload, vehicle)
                except (MessageRefused, KeyError) as exc:
                    self.refused += 1
                    log.warning("vda5050.refused", robot=robot, error=str(exc))
                    v = self.vehicles[robot]
                    v.errors.append(
                        m.Error(errorType="validationError", errorLevel="WARNING", errorDescription=str(exc)[:500])
                    )
                    v.changed = True
                    continue
                if isinstance(message, m.Order):
                    self.order(v, message)
                elif isinstance(message, m.InstantActions):
                    for action in message.actions:
                        self.instant(v, action)

    # -- orders ---------------------------------------------------------------------------------

    def order(self, v: SimVehicle, order: m.Order) -> None:
        """Take an order or an order update (stitched at the last base node)."""
        v.changed = True
        nodes = sorted(order.nodes, key=lambda n: n.sequenceId)
        edges = sorted(order.edges, key=lambda e: e.sequenceId)
        if order.orderId == v.order_id:
            if order.orderUpdateId <= v.order_update_id:
                if order.orderUpdateId < v.order_update_id:
                    self._error(
                        v,
                        "orderUpdateError",
                        "WARNING",
                        f"orderUpdateId {order.orderUpdateId} is older than {v.order_update_id}",
                        orderId=order.orderId,
                    )
                return  # the same update again: already taken
            base = self._base(v)
            if not nodes or nodes[0].nodeId != base[0] or nodes[0].sequenceId != base[1]:
                self._error(
                    v,
                    "orderUpdateError",
                    "WARNING",
                    f"the update does not start at the last base node {base[0]} ({base[1]})",
                    orderId=order.orderId,
                )
                return
        else:
            if v.steps or (v.job is not None and not v.job.result.done):
                self._error(
                    v,
                    "orderError",
                    "WARNING",
                    f"order {v.order_id} is still running: cancel it first",
                    orderId=order.orderId,
                )
                return
            if not nodes or nodes[0].nodeId != v.last_node:
                first = nodes[0].nodeId if nodes else "(none)"
                self._error(
                    v,
                    "orderError",
                    "WARNING",
                    f"the order starts at {first}, the vehicle is at {v.last_node}",
                    orderId=order.orderId,
                )
                return
            v.node_states, v.edge_states, v.errors, v.action_states = [], [], [], {}
            v.last_sequence = nodes[0].sequenceId
        for node in nodes:
            if node.nodeId not in self.scenario.locations:
                self._error(
                    v,
                    "validationError",
                    "WARNING",
                    f"no location {node.nodeId!r} on this vehicle's map",
                    nodeId=node.nodeId,
                    orderId=order.orderId,
                )
                return
        v.order_id, v.order_update_id = order.orderId, order.orderUpdateId
        v.errors = []
        edge_by_start = {e.startNodeId: e for e in edges}
        for i, node in enumerate(nodes):
            if i > 0:
                edge = edges[i - 1] if i - 1 < len(edges) else edge_by_start.get(nodes[i - 1].nodeId)
                if edge is None or not edge.released:
                    break
                v.steps.append(_Step("edge", edge=edge, end=node, node=node.nodeId))
                v.edge_states.append(m.EdgeState(edgeId=edge.edgeId, sequenceId=edge.sequenceId, released=True))
                v.node_states.append(
                    m.NodeState(nodeId=node.nodeId, sequenceId=node.sequenceId, released=node.released)
                )
            if not node.released:
                break
            for action in node.actions:
                if action.actionId in v.ran:
                    continue  # run once, whatever is sent again
                v.action_states[action.actionId] = m.ActionState(
                    actionId=action.actionId, actionType=action.actionType, actionStatus="WAITING"
                )
                v.ran.add(action.actionId)
                v.steps.append(_Step("action", action=action, node=node.nodeId))

    def _base(self, v: SimVehicle) -> tuple[str, int]:
        """The last released node of the order (the vehicle's own node when nothing is left)."""
        if v.node_states:
            last = v.node_states[-1]
            return last.nodeId, last.sequenceId
        return v.last_node, v.last_sequence

    def instant(self, v: SimVehicle, action: m.Action) -> None:
        v.changed = True
        if action.actionType == "cancelOrder":
            if not v.order_id or (not v.steps and (v.job is None or v.job.result.done)):
                self._error(v, "noOrderToCancel", "WARNING", "no order to cancel", actionId=action.actionId)
            else:
                if v.job is not None and not v.job.result.done:
                    self.fleet.halt(v.job)
                self._drop_order(v, "cancelled")
            v.action_states[action.actionId] = m.ActionState(
                actionId=action.actionId, actionType="cancelOrder", actionStatus="FINISHED"
            )
        elif action.actionType == "startPause":
            v.paused = True
            if v.job is not None and not v.job.result.done and v.step is not None and v.step.kind == "edge":
                self.fleet.halt(v.job)
                v.steps.insert(0, v.step)  # driven again from where it stopped on stopPause
                v.job, v.step = None, None
            v.action_states[action.actionId] = m.ActionState(
                actionId=action.actionId, actionType="startPause", actionStatus="FINISHED"
            )
        elif action.actionType == "stopPause":
            v.paused = False
            v.action_states[action.actionId] = m.ActionState(
                actionId=action.actionId, actionType="stopPause", actionStatus="FINISHED"
            )
        elif action.actionType == "factsheetRequest":
            self.links[v.robot].publish(v.vehicle.topic("factsheet"), self._factsheet(v), retain=True)
            v.action_states[action.actionId] = m.ActionState(
                actionId=action.actionId, actionType=action.actionType, actionStatus="FINISHED"
            )
        elif action.actionType == "stateRequest":
            v.action_states[action.actionId] = m.ActionState(
                actionId=action.actionId, actionType=action.actionType, actionStatus="FINISHED"
            )
        else:
            v.action_states[action.actionId] = m.ActionState(
                actionId=action.actionId, actionType=action.actionType, actionStatus="FAILED",
                resultDescription=f"instant action {action.actionType!r} is not supported",
            )  # fmt: skip

    def _drop_order(self, v: SimVehicle, why: str) -> None:
        for step in v.steps:
            if step.action is not None:
                v.action_states[step.action.actionId] = v.action_states[step.action.actionId].model_copy(
                    update={"actionStatus": "FAILED", "resultDescription": why}
                )
        v.steps, v.node_states, v.edge_states = [], [], []
        v.job, v.step = None, None

    def _error(self, v: SimVehicle, error_type: str, level: str, description: str, **refs: str) -> None:
        references = [m.ErrorReference(referenceKey=k, referenceValue=str(val)) for k, val in refs.items()]
        v.errors.append(
            m.Error(
                errorType=error_type, errorLevel=level, errorDescription=description[:500], errorReferences=references
            )
        )  # type: ignore[arg-type]
        v.changed = True

    # -- running the steps ---------------------------------------------------------------------

    def advance(self) -> None:
        """Finish what the fleet finished, start what comes next (every vehicle, in name order)."""
        for robot in sorted(self.vehicles):
            v = self.vehicles[robot]
            if v.job is not None and v.job.result.done:
                self._ended(v)
            while v.job is None and v.steps and not v.paused:
                self._start(v, v.steps.pop(0))
                if v.job is not None and v.job.result.done:  # failed or done at once
                    self._ended(v)

    def _start(self, v: SimVehicle, step: _Step) -> None:
        v.changed = True
        if step.kind == "edge":
            assert step.edge is not None
            args = (("source", step.edge.startNodeId), ("destination", step.node), ("r", v.robot))
            action = "move_base"
        else:
            assert step.action is not None
            known = NODE_ACTIONS.get(step.action.actionType)
            if known is None:
                v.action_states[step.action.actionId] = v.action_states[step.action.actionId].model_copy(
                    update={
                        "actionStatus": "FAILED",
                        "resultDescription": f"unknown actionType {step.action.actionType!r}",
                    }
                )
                self._error(
                    v,
                    "validationError",
                    "FATAL",
                    f"unknown actionType {step.action.actionType!r}",
                    actionId=step.action.actionId,
                )
                self._drop_order(v, "an earlier action failed")
                return
            action, takes_load = known
            args = (("r", v.robot),)
            if takes_load:
                load = str(step.action.parameter("loadId", step.action.parameter("loadType", "")))
                args = (("l", str(step.action.parameter("location", step.node))), ("o", load), ("r", v.robot))
                quantity = step.action.parameter("quantity")
                if quantity is not None:
                    args += (("quantity", str(int(quantity))),)
            v.action_states[step.action.actionId] = v.action_states[step.action.actionId].model_copy(
                update={"actionStatus": "RUNNING"}
            )
        handle = ActionHandle(self._next_handle, v.robot, action, args)
        self._next_handle += 1
        v.step, v.job = step, self.fleet.begin(handle)

    def _ended(self, v: SimVehicle) -> None:
        job, step = v.job, v.step
        assert job is not None and step is not None
        v.job, v.step, v.changed = None, None, True
        result = job.result
        if result.status is ActionStatus.HALTED:
            return  # a cancel or a pause: said by the instant action
        failed = result.status is ActionStatus.FAILURE
        if step.kind == "edge":
            assert step.edge is not None and step.end is not None
            if failed:
                kind = result.failure_kind or SOFTWARE_ERROR
                self._error(
                    v,
                    ERROR_TYPE_OF.get(kind, "softwareError"),
                    "FATAL",
                    result.detail,
                    edgeId=step.edge.edgeId,
                    orderId=v.order_id,
                )
                self._drop_order(v, "the drive before it failed")
                return
            v.last_node, v.last_sequence = step.end.nodeId, step.end.sequenceId
            v.edge_states = [e for e in v.edge_states if e.sequenceId > step.edge.sequenceId]
            v.node_states = [n for n in v.node_states if n.sequenceId > step.end.sequenceId]
            return
        assert step.action is not None
        data = {k: val for k, val in result.data.items()}
        detail = json.dumps({"detail": result.detail, **data}, sort_keys=True) if (data or result.detail) else None
        status = "FAILED" if failed else "FINISHED"
        v.action_states[step.action.actionId] = v.action_states[step.action.actionId].model_copy(
            update={"actionStatus": status, "resultDescription": detail}
        )
        if failed:
            kind = result.failure_kind or SOFTWARE_ERROR
            self._error(
                v,
                ERROR_TYPE_OF.get(kind, "softwareError"),
                "FATAL",
                result.detail,
                actionId=step.action.actionId,
                orderId=v.order_id,
            )
            self._drop_order(v, "an earlier action failed")

    # -- messages out ---------------------------------------------------------------------------

    def publish_states(self, *, force: bool = False) -> None:
        for robot in sorted(self.vehicles):
            v = self.vehicles[robot]
            if not (force or v.changed):
                continue
            v.changed = False
            link = self.links[robot]
            link.publish(v.vehicle.topic("state"), encode("state", self.state(v)))
            link.publish(v.vehicle.topic("visualization"), encode("visualization", self._visualization(v)))
            self.published += 1

    def state(self, v: SimVehicle) -> m.State:
        robot = self.fleet.robots[v.robot]
        x, y, theta = robot.pose
        now = self.fleet.now
        loads = [m.Load(loadId=c, loadType=self.fleet.inventory.type_of(c)) for c in self.fleet.inventory.at(v.robot)]
        driving = v.job is not None and not v.job.result.done and v.step is not None and v.step.kind == "edge"
        return m.State(
            **v.header("state"),
            orderId=v.order_id,
            orderUpdateId=v.order_update_id,
            lastNodeId=v.last_node,
            lastNodeSequenceId=v.last_sequence,
            nodeStates=list(v.node_states),
            edgeStates=list(v.edge_states),
            driving=driving,
            paused=v.paused,
            agvPosition=m.AgvPosition(x=x, y=y, theta=theta, mapId=MAP_ID, positionInitialized=robot.localised),
            velocity=m.Velocity(vx=robot.v, vy=0.0, omega=robot.w),
            loads=loads,
            actionStates=[v.action_states[k] for k in v.action_states],
            batteryState=m.BatteryState(
                batteryCharge=round(100.0 * robot.battery_level(now), 3), charging=robot.docked
            ),
            operatingMode="AUTOMATIC",
            errors=list(v.errors),
            safetyState=m.SafetyState(eStop="NONE", fieldViolation=False),
            simTime=now,
        )

    def _visualization(self, v: SimVehicle) -> m.Visualization:
        robot = self.fleet.robots[v.robot]
        x, y, theta = robot.pose
        return m.Visualization(
            **v.header("visualization"),
            agvPosition=m.AgvPosition(x=x, y=y, theta=theta, mapId=MAP_ID, positionInitialized=robot.localised),
            velocity=m.Velocity(vx=robot.v, vy=0.0, omega=robot.w),
        )

    def _connection(self, v: SimVehicle, state: str) -> bytes:
        return encode("connection", m.Connection(**v.header("connection"), connectionState=state))  # type: ignore[arg-type]

    def _factsheet(self, v: SimVehicle) -> bytes:
        actions = [m.AgvAction(actionType=t, actionScopes=["NODE"]) for t in NODE_ACTIONS]
        actions += [m.AgvAction(actionType=t, actionScopes=["INSTANT"]) for t in INSTANT_ACTIONS]
        sheet = m.Factsheet(
            **v.header("factsheet"),
            typeSpecification=m.TypeSpecification(
                seriesName="amrorch-sim", agvKinematic="DIFF", agvClass="CARRIER", maxLoadMass=50.0,
                localizationTypes=["NATURAL"], navigationTypes=["AUTONOMOUS"],
            ),
            physicalParameters=m.PhysicalParameters(
                speedMin=0.0, speedMax=1.0, accelerationMax=0.8, decelerationMax=0.8, heightMax=0.5, width=0.6, length=0.6
            ),
            protocolLimits={"maxStringLens": {}, "maxArrayLens": {}, "timing": {"minOrderInterval": 0.0, "minStateInterval": 0.0}},
            protocolFeatures=m.ProtocolFeatures(agvActions=actions),
        )  # fmt: skip
        return encode("factsheet", sheet)


__all__ = ["MANUFACTURER", "MAP_ID", "NODE_ACTIONS", "SimVehicle", "SimVehicles"]
