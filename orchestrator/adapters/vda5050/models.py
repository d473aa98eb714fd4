"""Typed VDA 5050 2.1 messages (pydantic): order, instantActions, state, connection, factsheet, visualization.

The models are what the code reads and writes; the vendored official JSON schemas
(`vda5050.schema`) are what a message must satisfy on the wire. Only the fields the
bridge and the simulated vehicles use are typed in depth; the rest of a received
message is kept, not dropped (`extra="allow"`), so nothing the schema allows is refused.
"""

from __future__ import annotations

from typing import Literal

from pydantic import BaseModel, ConfigDict, Field

#: The protocol version this package speaks (topic major version `v2`).
VERSION = "2.1.0"

BlockingType = Literal["NONE", "SOFT", "HARD"]
ActionStatusValue = Literal["WAITING", "INITIALIZING", "RUNNING", "FINISHED", "FAILED"]
OperatingMode = Literal["AUTOMATIC", "SEMIAUTOMATIC", "MANUAL", "SERVICE", "TEACHIN"]
ConnectionStateValue = Literal["ONLINE", "OFFLINE", "CONNECTIONBROKEN"]


class _Model(BaseModel):
    model_config = ConfigDict(extra="allow", frozen=True)


class Header(_Model):
    headerId: int
    timestamp: str
    version: str = VERSION
    manufacturer: str
    serialNumber: str


class ActionParameter(_Model):
    key: str
    value: str | float | int | bool | list | dict


class Action(_Model):
    actionType: str
    actionId: str
    blockingType: BlockingType = "HARD"
    actionDescription: str | None = None
    actionParameters: list[ActionParameter] = Field(default_factory=list)

    def parameter(self, key: str, default=None):
        """The value of parameter `key` (default when absent)."""
        return next((p.value for p in self.actionParameters if p.key == key), default)


class NodePosition(_Model):
    x: float
    y: float
    theta: float | None = None
    mapId: str
    allowedDeviationXY: float | None = None
    allowedDeviationTheta: float | None = None


class Node(_Model):
    nodeId: str
    sequenceId: int
    released: bool = True
    nodePosition: NodePosition | None = None
    actions: list[Action] = Field(default_factory=list)


class Edge(_Model):
    edgeId: str
    sequenceId: int
    released: bool = True
    startNodeId: str
    endNodeId: str
    maxSpeed: float | None = None
    actions: list[Action] = Field(default_factory=list)


class Order(Header):
    orderId: str
    orderUpdateId: int
    zoneSetId: str | None = None
    nodes: list[Node]
    edges: list[Edge]


class InstantActions(Header):
    actions: list[Action]


class NodeState(_Model):
    nodeId: str
    sequenceId: int
    released: bool
    nodePosition: NodePosition | None = None


class EdgeState(_Model):
    edgeId: str
    sequenceId: int
    released: bool


class AgvPosition(_Model):
    x: float
    y: float
    theta: float
    mapId: str
    positionInitialized: bool
    localizationScore: float | None = None


class Velocity(_Model):
    vx: float | None = None
    vy: float | None = None
    omega: float | None = None


class Load(_Model):
    loadId: str | None = None
    loadType: str | None = None
    loadPosition: str | None = None


class ActionState(_Model):
    actionId: str
    actionType: str | None = None
    actionDescription: str | None = None
    actionStatus: ActionStatusValue
    resultDescription: str | None = None


class BatteryState(_Model):
    batteryCharge: float
    charging: bool
    batteryVoltage: float | None = None
    batteryHealth: int | None = None
    reach: int | None = None


class ErrorReference(_Model):
    referenceKey: str
    referenceValue: str


class Error(_Model):
    errorType: str
    errorLevel: Literal["WARNING", "FATAL"]
    errorDescription: str | None = None
    errorReferences: list[ErrorReference] = Field(default_factory=list)

    def reference(self, key: str) -> str | None:
        return next((r.referenceValue for r in self.errorReferences if r.referenceKey == key), None)


class SafetyState(_Model):
    eStop: Literal["AUTOACK", "MANUAL", "REMOTE", "NONE"] = "NONE"
    fieldViolation: bool = False


class State(Header):
    orderId: str
    orderUpdateId: int
    lastNodeId: str
    lastNodeSequenceId: int
    nodeStates: list[NodeState] = Field(default_factory=list)
    edgeStates: list[EdgeState] = Field(default_factory=list)
    driving: bool
    paused: bool | None = None
    newBaseRequest: bool | None = None
    agvPosition: AgvPosition | None = None
    velocity: Velocity | None = None
    loads: list[Load] | None = None
    actionStates: list[ActionState] = Field(default_factory=list)
    batteryState: BatteryState
    operatingMode: OperatingMode = "AUTOMATIC"
    errors: list[Error] = Field(default_factory=list)
    safetyState: SafetyState = Field(default_factory=SafetyState)


class Connection(Header):
    connectionState: ConnectionStateValue


class Visualization(_Model):
    headerId: int | None = None
    timestamp: str | None = None
    version: str | None = None
    manufacturer: str | None = None
    serialNumber: str | None = None
    agvPosition: AgvPosition | None = None
    velocity: Velocity | None = None


class TypeSpecification(_Model):
    seriesName: str
    agvKinematic: Literal["DIFF", "OMNI", "THREEWHEEL"]
    agvClass: Literal["FORKLIFT", "CONVEYOR", "TUGGER", "CARRIER"]
    maxLoadMass: float
    localizationTypes: list[Literal["NATURAL", "REFLECTOR", "RFID", "DMC", "SPOT", "GRID"]]
    navigationTypes: list[Literal["PHYSICAL_LINE_GUIDED", "VIRTUAL_LINE_GUIDED", "AUTONOMOUS"]]


class PhysicalParameters(_Model):
    speedMin: float
    speedMax: float
    accelerationMax: float
    decelerationMax: float
    heightMax: float
    width: float
    length: float


class AgvAction(_Model):
    actionType: str
    actionScopes: list[Literal["INSTANT", "NODE", "EDGE"]]
    actionDescription: str | None = None


class ProtocolFeatures(_Model):
    optionalParameters: list[dict] = Field(default_factory=list)
    agvActions: list[AgvAction]


class Factsheet(Header):
    typeSpecification: TypeSpecification
    physicalParameters: PhysicalParameters
    protocolLimits: dict
    protocolFeatures: ProtocolFeatures
    agvGeometry: dict = Field(default_factory=dict)
    loadSpecification: dict = Field(default_factory=dict)


#: Model of each topic's messages.
MODELS: dict[str, type[_Model]] = {
    "order": Order,
    "instantActions": InstantActions,
    "state": State,
    "connection": Connection,
    "factsheet": Factsheet,
    "visualization": Visualization,
}

__all__ = [
    "MODELS",
    "VERSION",
    "Action",
    "ActionParameter",
    "ActionState",
    "AgvPosition",
    "BatteryState",
    "Connection",
    "Edge",
    "EdgeState",
    "Error",
    "ErrorReference",
    "Factsheet",
    "Header",
    "InstantActions",
    "Load",
    "Node",
    "NodePosition",
    "NodeState",
    "Order",
    "SafetyState",
    "State",
    "Velocity",
    "Visualization",
]
