"""The MQTT link (paho-mqtt): a broker URL, a connected client, and received messages queued for a loop.

Callbacks run on paho's network thread; they only put messages on a queue, which
the owner's loop drains in its own order. This module decides nothing.
"""

from __future__ import annotations

import queue
import threading
from dataclasses import dataclass
from datetime import UTC, datetime
from urllib.parse import urlsplit

import paho.mqtt.client as paho
from paho.mqtt.enums import CallbackAPIVersion

from orchestrator.errors import ConfigurationError, OrchestratorError


@dataclass(frozen=True, slots=True)
class BrokerUrl:
    host: str
    port: int

    @classmethod
    def parse(cls, url: str, where: str = "broker") -> BrokerUrl:
        """`mqtt://HOST:PORT` (port 1883 by default); ConfigurationError names `where`."""
        parts = urlsplit(url)
        if parts.scheme != "mqtt" or not parts.hostname:
            raise ConfigurationError(f"{where} {url!r}: expected mqtt://HOST:PORT")
        try:
            port = parts.port or 1883
        except ValueError:
            raise ConfigurationError(f"{where} {url!r}: the port is not a number") from None
        return cls(parts.hostname, port)

    def __str__(self) -> str:
        return f"mqtt://{self.host}:{self.port}"


def timestamp() -> str:
    """Now, as VDA 5050 headers write it (ISO 8601, UTC, milliseconds): a header, never a decision's input."""
    return datetime.now(UTC).strftime("%Y-%m-%dT%H:%M:%S.%f")[:-3] + "Z"


class Link:
    """One MQTT client: `publish`, and every message of its subscriptions in `inbox` as (topic, payload)."""

    def __init__(
        self,
        broker: BrokerUrl,
        client_id: str,
        subscriptions: list[str],
        *,
        will: tuple[str, bytes] | None = None,
        timeout: float = 5.0,
    ) -> None:
        self.broker = broker
        self.inbox: queue.SimpleQueue[tuple[str, bytes]] = queue.SimpleQueue()
        self._subscriptions = subscriptions
        self._connected = threading.Event()
        self.client = paho.Client(CallbackAPIVersion.VERSION2, client_id=client_id, protocol=paho.MQTTv311)
        if will is not None:
            self.client.will_set(will[0], will[1], qos=1, retain=True)
        self.client.on_connect = self._on_connect
        self.client.on_message = self._on_message
        try:
            self.client.connect(broker.host, broker.port, keepalive=5)
        except OSError as exc:
            raise OrchestratorError(f"MQTT broker {broker}: cannot connect ({exc})") from None
        self.client.loop_start()
        if not self._connected.wait(timeout):
            self.close()
            raise OrchestratorError(f"MQTT broker {broker}: no CONNACK within {timeout} s")

    def _on_connect(self, client, userdata, flags, reason_code, properties) -> None:
        for topic in self._subscriptions:  # again after every reconnect
            client.subscribe(topic, qos=1)
        self._connected.set()

    def _on_message(self, client, userdata, message) -> None:
        self.inbox.put((message.topic, bytes(message.payload)))

    def publish(self, topic: str, payload: bytes, *, retain: bool = False, wait: float = 0.0) -> None:
        """Send at QoS 1; `wait` > 0: block up to that many seconds until the broker has it."""
        info = self.client.publish(topic, payload, qos=1, retain=retain)
        if wait > 0:
            try:
                info.wait_for_publish(wait)
            except (RuntimeError, ValueError):
                pass  # not connected: the message is lost, as it would be on a real link

    def drain(self) -> list[tuple[str, bytes]]:
        """Every message received since the last drain, in arrival order."""
        out = []
        while True:
            try:
                out.append(self.inbox.get_nowait())
            except queue.Empty:
                return out

    def close(self, *, clean: bool = True) -> None:
        """Disconnect (clean: no last will) and stop the network thread."""
        if clean:
            self.client.disconnect()
        self.client.loop_stop()


__all__ = ["BrokerUrl", "Link", "timestamp"]
