"""VDA 5050 on the wire: the topic layout, and messages encoded and decoded against the official schemas.

Topics are `interfaceName/majorVersion/manufacturer/serialNumber/topic` (`uagv/v2/...`).
Every message sent is checked against its vendored JSON schema (`schemas/`, VDA's MIT
licence beside them) before it leaves; every message received is checked before it is
read, and a bad one is a `MessageRefused` naming the vehicle, the topic and the field.
This module does no I/O.
"""

from __future__ import annotations

import json
from dataclasses import dataclass
from functools import cache
from importlib import resources

import jsonschema_rs
from pydantic import ValidationError

from orchestrator.adapters.vda5050.models import MODELS, VERSION
from orchestrator.errors import OrchestratorError

INTERFACE = "uagv"
MAJOR = "v" + VERSION.split(".")[0]
TOPICS = tuple(MODELS)


class MessageRefused(OrchestratorError):
    """A VDA 5050 message that is not valid JSON or not valid against its schema."""


@dataclass(frozen=True, slots=True)
class Vehicle:
    """One vehicle as VDA 5050 names it."""

    manufacturer: str
    serial_number: str

    def topic(self, topic: str, interface: str = INTERFACE) -> str:
        """The MQTT topic of this vehicle's `topic` messages."""
        if topic not in TOPICS:
            raise OrchestratorError(f"no VDA 5050 topic {topic!r} (known: {', '.join(TOPICS)})")
        return f"{interface}/{MAJOR}/{self.manufacturer}/{self.serial_number}/{topic}"

    def __str__(self) -> str:
        return f"{self.manufacturer}/{self.serial_number}"


def parse_topic(topic: str, interface: str = INTERFACE) -> tuple[Vehicle, str]:
    """(vehicle, topic name) of an MQTT topic of the layout; MessageRefused when it is not one."""
    parts = topic.split("/")
    if len(parts) != 5 or parts[0] != interface or parts[1] != MAJOR or parts[4] not in TOPICS:
        raise MessageRefused(f"topic {topic!r} is not {interface}/{MAJOR}/<manufacturer>/<serialNumber>/<topic>")
    return Vehicle(parts[2], parts[3]), parts[4]


@cache
def _validator(topic: str):
    name = f"{topic}.schema.json"
    text = resources.files("orchestrator.adapters.vda5050").joinpath("schemas", name).read_text("utf-8")
    return jsonschema_rs.validator_for(json.loads(text))


def schema_errors(topic: str, message: dict) -> list[str]:
    """Every way `message` breaks the official schema of `topic`, each as `field: why`."""
    out = []
    for error in _validator(topic).iter_errors(message):
        field = ".".join(str(p) for p in error.instance_path) or "(message)"
        out.append(f"{field}: {error.message}")
    return sorted(out)


def encode(topic: str, message) -> bytes:
    """The JSON of a model `message` for `topic`, checked against the schema (a bad one is our bug)."""
    data = message.model_dump(mode="json", exclude_none=True)
    errors = schema_errors(topic, data)
    if errors:
        raise OrchestratorError(f"VDA 5050 {topic} we were about to send is invalid: {'; '.join(errors)}")
    return json.dumps(data, separators=(",", ":"), sort_keys=True).encode()


def decode(topic: str, payload: bytes, vehicle: Vehicle | str):
    """The model of a received `topic` message; MessageRefused names the vehicle, topic and field."""
    where = f"VDA 5050 {topic} from {vehicle}"
    try:
        data = json.loads(payload)
    except (UnicodeDecodeError, ValueError) as exc:
        raise MessageRefused(f"{where}: not JSON ({exc})") from None
    if not isinstance(data, dict):
        raise MessageRefused(f"{where}: (message): a JSON object is required, got {type(data).__name__}")
    errors = schema_errors(topic, data)
    if errors:
        raise MessageRefused(f"{where}: {'; '.join(errors)}")
    try:
        message = MODELS[topic].model_validate(data)
    except ValidationError as exc:
        fields = "; ".join(f"{'.'.join(str(p) for p in e['loc'])}: {e['msg']}" for e in exc.errors())
        raise MessageRefused(f"{where}: {fields}") from None
    if (
        isinstance(vehicle, Vehicle)
        and getattr(message, "serialNumber", vehicle.serial_number) != vehicle.serial_number
    ):
        raise MessageRefused(f"{where}: serialNumber: {message.serialNumber!r} is not the topic's vehicle")
    return message


__all__ = [
    "INTERFACE",
    "MAJOR",
    "TOPICS",
    "MessageRefused",
    "Vehicle",
    "decode",
    "encode",
    "parse_topic",
    "schema_errors",
]
