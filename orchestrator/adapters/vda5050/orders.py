"""What master control keeps per vehicle: its order (orderId, orderUpdateId, base node), its command, its last state.

A mission's command becomes one order update: `move_base` a released edge (edgeId the
command's action id) to the destination's node; load/unload/dock/undock and the
system recoveries an action on the base node (actionId the command's action id). The
first command after an order ended (finished, failed, cancelled) opens a new order at
the vehicle's last node. `Command.ended(state)` reads a `state` message: whether the
command was taken up, and how it ended. Pure: no I/O, no clock.
"""

from __future__ import annotations

import json
from dataclasses import dataclass, field

from orchestrator.adapters.vda5050 import models as m
from orchestrator.adapters.vda5050.errors import failure_kind
from orchestrator.robot import SOFTWARE_ERROR

#: The mission's action -> VDA 5050 actionType (move_base is an edge, not an action).
ACTION_TYPES: dict[str, str] = {
    "wait_until_loading": "pick",
    "wait_until_unload": "drop",
    "dock": "dock",
    "undock": "undock",
    "relocalise": "relocalise",
    "back_up_and_clear": "backUpAndClear",
    "restart_software": "restartSoftware",
}
#: Errors a vehicle answers a refused order with (VDA 5050 2.1, 6.6).
REFUSALS = ("orderError", "orderUpdateError", "validationError")


@dataclass(frozen=True, slots=True)
class Outcome:
    """How a command ended, as an ActionEnded says it."""

    status: str  # SUCCESS | FAILURE | HALTED
    failure_kind: str | None = None
    detail: str = ""
    data: dict = field(default_factory=dict)


@dataclass(slots=True)
class Command:
    """A mission's command as sent to the vehicle."""

    action_id: str
    mission_id: str
    action: str
    args: dict[str, str]
    position: int
    order_id: str = ""
    update_id: int = 0
    destination: str = ""
    destination_sequence: int = 0
    sent: bool = False
    accepted: bool = False
    cancel_id: str = ""
    halt_requested: bool = False
    #: The order message recorded as sent, when a takeover must make sure the vehicle has it.
    resend: dict | None = None

    @property
    def is_move(self) -> bool:
        return self.action == "move_base"

    def taken_up(self, state: m.State) -> bool:
        """Whether `state` shows the vehicle has this command's order update."""
        return state.orderId == self.order_id and state.orderUpdateId >= self.update_id

    def refused(self, state: m.State) -> Outcome | None:
        """A refusal of this command's order update in `state` (an orderError naming its order)."""
        for error in state.errors:
            if error.errorType in REFUSALS and error.reference("orderId") == self.order_id:
                if state.orderId == self.order_id and state.orderUpdateId >= self.update_id:
                    continue  # an older refusal; this update was taken
                return Outcome("FAILURE", SOFTWARE_ERROR, f"{error.errorType}: {error.errorDescription or ''}".strip())
        return None

    def ended(self, state: m.State) -> Outcome | None:
        """How `state` says the command ended (None: not yet)."""
        if self.cancel_id:
            cancel = _action_state(state, self.cancel_id)
            if cancel is not None and cancel.actionStatus in ("FINISHED", "FAILED"):
                return Outcome("HALTED", None, "cancelled (cancelOrder)")
        if self.is_move:
            for error in state.errors:
                if error.reference("edgeId") == self.action_id and error.errorLevel == "FATAL":
                    return _failure(error)
            if state.orderId == self.order_id and (state.lastNodeId, state.lastNodeSequenceId) == (
                self.destination,
                self.destination_sequence,
            ):
                return Outcome("SUCCESS")
            return None
        action = _action_state(state, self.action_id)
        if action is None or action.actionStatus not in ("FINISHED", "FAILED"):
            return None
        detail, data = _result(action.resultDescription)
        if action.actionStatus == "FINISHED":
            return Outcome("SUCCESS", None, detail, data)
        for error in state.errors:
            if error.reference("actionId") == self.action_id and error.errorLevel == "FATAL":
                failed = _failure(error)
                return Outcome("FAILURE", failed.failure_kind, failed.detail, data)
        return Outcome("FAILURE", SOFTWARE_ERROR, detail or "the vehicle failed the action without an error", data)


@dataclass(slots=True)
class VehicleOrder:
    """One vehicle's order as master control sent it."""

    robot: str
    order_id: str = ""
    update_id: int = -1
    base_node: str = ""
    base_sequence: int = 0
    open: bool = False
    orders: int = 0
    headers: dict[str, int] = field(default_factory=dict)

    def next_header(self, topic: str) -> int:
        self.headers[topic] = self.headers.get(topic, -1) + 1
        return self.headers[topic]

    def plan(
        self, command: Command, here: str, positions: dict[str, m.NodePosition]
    ) -> tuple[list[m.Node], list[m.Edge]]:
        """The nodes and edges of `command`'s order update (a new order at `here` when none is open)."""
        if not self.open:
            self.orders += 1
            self.order_id = f"{command.mission_id}/o{self.orders}"
            self.update_id, self.base_node, self.base_sequence, self.open = -1, here, 0, True
        self.update_id += 1
        command.order_id, command.update_id = self.order_id, self.update_id
        base = m.Node(nodeId=self.base_node, sequenceId=self.base_sequence, nodePosition=positions.get(self.base_node))
        if command.is_move:
            destination = command.args["destination"]
            end = m.Node(nodeId=destination, sequenceId=self.base_sequence + 2, nodePosition=positions.get(destination))
            edge = m.Edge(
                edgeId=command.action_id, sequenceId=self.base_sequence + 1,
                startNodeId=self.base_node, endNodeId=destination,
            )  # fmt: skip
            command.destination, command.destination_sequence = destination, end.sequenceId
            self.base_node, self.base_sequence = destination, end.sequenceId
            return [base, end], [edge]
        params = []
        if "o" in command.args:
            params.append(m.ActionParameter(key="loadId", value=command.args["o"]))
        if "l" in command.args:
            params.append(m.ActionParameter(key="location", value=command.args["l"]))
        if "quantity" in command.args:
            params.append(m.ActionParameter(key="quantity", value=int(command.args["quantity"])))
        action = m.Action(
            actionType=ACTION_TYPES[command.action], actionId=command.action_id, blockingType="HARD",
            actionParameters=params,
        )  # fmt: skip
        return [base.model_copy(update={"actions": [action]})], []

    def follow(self, order: dict) -> None:
        """Take in an order this bridge (or the one before it) sent: resume from the log."""
        nodes = sorted(order["nodes"], key=lambda n: n["sequenceId"])
        if order["orderId"] != self.order_id:
            self.orders += 1
        self.order_id, self.update_id, self.open = order["orderId"], int(order["orderUpdateId"]), True
        self.base_node, self.base_sequence = nodes[-1]["nodeId"], int(nodes[-1]["sequenceId"])
        self.headers["order"] = max(self.headers.get("order", -1), int(order["headerId"]))


def _action_state(state: m.State, action_id: str) -> m.ActionState | None:
    return next((a for a in state.actionStates if a.actionId == action_id), None)


def _failure(error: m.Error) -> Outcome:
    kind = failure_kind(error.errorType, error.errorLevel) or SOFTWARE_ERROR
    return Outcome("FAILURE", kind, f"{error.errorType}: {error.errorDescription or ''}".strip())


def _result(text: str | None) -> tuple[str, dict]:
    """(detail, data) of a resultDescription: the simulated vehicles write JSON, others free text."""
    if not text:
        return "", {}
    try:
        data = json.loads(text)
    except ValueError:
        return text, {}
    if not isinstance(data, dict):
        return text, {}
    detail = str(data.pop("detail", ""))
    return detail, data


__all__ = ["ACTION_TYPES", "Command", "Outcome", "VehicleOrder"]
