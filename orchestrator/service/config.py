"""The daemon's configuration: one TOML file, every key also settable from the environment.

Precedence, highest first: command-line options, `AMRORCH_<SECTION>_<KEY>`
variables, the TOML file, the defaults below. It validates and types values; it
does not open databases or sockets (that is `server.py`).
"""

from __future__ import annotations

import dataclasses
import ipaddress
import os
import re
import tomllib
from collections.abc import Mapping
from dataclasses import dataclass, field, fields
from pathlib import Path
from typing import Any

from orchestrator.errors import ConfigurationError
from orchestrator.events import PolicyConfigured
from orchestrator.store import DEFAULT_DATABASE_URL

ENV_PREFIX = "AMRORCH_"
LOG_FORMATS = ("auto", "json", "console")


@dataclass(frozen=True, slots=True)
class DatabaseConfig:
    url: str = DEFAULT_DATABASE_URL


@dataclass(frozen=True, slots=True)
class FleetConfig:
    #: `sim:<scenario>`: one simulation of that scenario (a shipped name or a file) hosts every robot.
    source: str = "sim:lab"
    seed: int = 1
    #: Sim seconds per wall second (1.0: real time); 0 (`--pace max`) runs as fast as it goes.
    pace: float = 1.0
    #: Sim seconds a mission may run before it is aborted.
    max_sim_time: float = 1800.0
    #: `vda5050:` fleets: the scenario whose map (locations) and world model the robots work in.
    map: str = ""
    #: `vda5050:` fleets: the robots, `name=manufacturer/serialNumber, ...`.
    robots: str = ""

    @property
    def is_vda5050(self) -> bool:
        return self.source.startswith("vda5050:")

    @property
    def scenario(self) -> str:
        return self.map if self.is_vda5050 else self.source.removeprefix("sim:")


@dataclass(frozen=True, slots=True)
class WorldConfig:
    #: Sim seconds between the world owner's snapshots of the simulation (WorldSnapshot).
    snapshot_every: float = 60.0
    #: Sim seconds between recorded pose reports of a moving robot (live views get every step).
    pose_every: float = 5.0


@dataclass(frozen=True, slots=True)
class WorkersConfig:
    #: Mission workers of this daemon: 0 accepts goals without driving them (API only); 1 runs
    #: in the daemon's process; each one more is an `amrorch worker` child process.
    count: int = 1
    #: Seconds a worker's mission lease lasts without renewal; a dead worker's missions move after it.
    lease_ttl: float = 10.0
    #: Seconds between a worker's lease renewals (the lease table only: nothing goes to the log).
    heartbeat: float = 3.0
    #: Missions one worker drives at most at once.
    capacity: int = 16


@dataclass(frozen=True, slots=True)
class PolicyConfig:
    """The retry/recovery policy recorded with every accepted goal (PolicyConfigured)."""

    name: str = "default"
    planning_attempts: int = 3
    replanning_attempts: int = 3
    global_recovery_attempts: int = 2
    action_retry_attempts: int = 1
    tick_period: float = 0.1
    repeat_delay: float = 2.0
    help_timeout: float = 600.0
    battery_reserve: float = 0.05
    deadline_margin: float = 120.0

    def event(self) -> PolicyConfigured:
        return PolicyConfigured(**dataclasses.asdict(self))


#: Shortest bearer token accepted: 16 characters of RFC 6750's token alphabet (about 96 bits).
MIN_TOKEN_LENGTH = 16
_TOKEN = re.compile(r"[A-Za-z0-9\-._~+/]+=*")


def is_loopback(host: str) -> bool:
    """Whether `host` names a loopback interface (only local processes can connect)."""
    if host == "localhost":
        return True
    try:
        return ipaddress.ip_address(host).is_loopback
    except ValueError:
        return False


def check_token(
    token: str,
    host: str,
    *,
    setting: str = "http.token",
    host_setting: str = "http.host",
    variable: str = "AMRORCH_HTTP_TOKEN",
) -> None:
    """Raise ConfigurationError for a token clients could not send or could guess, or none beyond loopback."""
    if token:
        if not _TOKEN.fullmatch(token):
            raise ConfigurationError(
                f"{setting}: a bearer token is letters, digits and -._~+/ (then = padding), with no spaces "
                "or other characters"
            )
        if len(token) < MIN_TOKEN_LENGTH:
            raise ConfigurationError(
                f"{setting}: {len(token)} characters is too short to resist guessing; use at least "
                f"{MIN_TOKEN_LENGTH} (e.g. `openssl rand -base64 24`)"
            )
    elif not is_loopback(host):
        raise ConfigurationError(
            f"{host_setting} {host!r} is not a loopback address: set {setting} (or {variable}) "
            "so clients must send a bearer token"
        )


def parse_origins(text: str, setting: str = "http.cors_origins") -> tuple[str, ...]:
    """CORS origins from a comma-separated list: `*`, or `scheme://host[:port]` each."""
    origins = tuple(o.strip() for o in text.split(",") if o.strip())
    for origin in origins:
        if origin != "*" and not re.fullmatch(r"https?://[^/\s]+", origin):
            raise ConfigurationError(f"{setting}: {origin!r} is not an origin (scheme://host[:port], no path), nor `*`")
    return origins


@dataclass(frozen=True, slots=True)
class HttpConfig:
    host: str = "127.0.0.1"
    port: int = 8080
    #: Bearer token; required when `host` is not a loopback address.
    token: str = ""
    #: Origins browsers may call the API from (CORS), comma-separated, or `*`; empty: none.
    cors_origins: str = ""
    #: Largest request body in bytes (413 beyond).
    max_body_bytes: int = 1 << 20

    @property
    def on_loopback(self) -> bool:
        return is_loopback(self.host)

    @property
    def origins(self) -> tuple[str, ...]:
        return parse_origins(self.cors_origins)


@dataclass(frozen=True, slots=True)
class LogConfig:
    format: str = "auto"
    level: str = "info"


@dataclass(frozen=True, slots=True)
class SparqlConfig:
    #: Directory of the on-disk projection ("" = beside the database).
    projection: str = ""
    timeout: float = 10.0
    #: Queries answered at once; more wait in a queue of `queue`, past which /sparql is 503.
    concurrency: int = 2
    queue: int = 16


@dataclass(frozen=True, slots=True)
class ServiceConfig:
    database: DatabaseConfig = field(default_factory=DatabaseConfig)
    fleet: FleetConfig = field(default_factory=FleetConfig)
    world: WorldConfig = field(default_factory=WorldConfig)
    workers: WorkersConfig = field(default_factory=WorkersConfig)
    policy: PolicyConfig = field(default_factory=PolicyConfig)
    http: HttpConfig = field(default_factory=HttpConfig)
    log: LogConfig = field(default_factory=LogConfig)
    sparql: SparqlConfig = field(default_factory=SparqlConfig)

    def goal_policy(self) -> PolicyConfigured:
        """The policy recorded with every accepted goal: `[policy]` and the fleet's mission time limit."""
        return dataclasses.replace(self.policy.event(), max_sim_time=self.fleet.max_sim_time)

    def check(self) -> ServiceConfig:
        """Raise ConfigurationError for a combination the daemon must refuse; return self."""
        if self.fleet.is_vda5050:
            from orchestrator.adapters.vda5050.fleet import VdaFleet
            from orchestrator.adapters.vda5050.mqtt import BrokerUrl

            BrokerUrl.parse(self.fleet.source.removeprefix("vda5050:"), "fleet.source")
            if not self.fleet.map:
                raise ConfigurationError("fleet.map: a vda5050 fleet names the scenario of its map (e.g. lab)")
            VdaFleet.parse_robots(self.fleet.robots)
        elif not self.fleet.source.startswith("sim:") or not self.fleet.scenario:
            raise ConfigurationError(
                f"fleet.source {self.fleet.source!r}: use `sim:<scenario>` or `vda5050:mqtt://HOST:PORT`"
            )
        if self.workers.count < 0:
            raise ConfigurationError(f"workers.count {self.workers.count}: must be >= 0")
        if not 0 < self.workers.heartbeat <= self.workers.lease_ttl / 2:
            raise ConfigurationError(
                f"workers.heartbeat {self.workers.heartbeat}: must be > 0 and at most half of workers.lease_ttl "
                f"({self.workers.lease_ttl}), or leases expire between renewals"
            )
        if self.workers.capacity < 1:
            raise ConfigurationError(f"workers.capacity {self.workers.capacity}: must be >= 1")
        if not self.fleet.pace >= 0:
            raise ConfigurationError(f"fleet.pace {self.fleet.pace}: must be >= 0 (0 = as fast as it goes)")
        if not self.fleet.max_sim_time > 0:
            raise ConfigurationError(f"fleet.max_sim_time {self.fleet.max_sim_time}: must be > 0 sim seconds")
        if not (self.world.snapshot_every > 0 and self.world.pose_every > 0):
            raise ConfigurationError("world.snapshot_every and world.pose_every must be > 0 sim seconds")
        if self.log.format not in LOG_FORMATS:
            raise ConfigurationError(f"log.format {self.log.format!r}: use one of {', '.join(LOG_FORMATS)}")
        if not 0 <= self.http.port <= 65535:
            raise ConfigurationError(f"http.port {self.http.port}: not a TCP port")
        check_token(self.http.token, self.http.host, variable=f"{ENV_PREFIX}HTTP_TOKEN")
        self.http.origins  # noqa: B018 (raises for a malformed origin)
        if self.http.max_body_bytes < 1024:
            raise ConfigurationError(f"http.max_body_bytes {self.http.max_body_bytes}: must be >= 1024")
        if self.sparql.timeout <= 0:
            raise ConfigurationError(f"sparql.timeout {self.sparql.timeout}: must be > 0")
        if self.sparql.concurrency < 1 or self.sparql.queue < 0:
            raise ConfigurationError(
                f"sparql.concurrency {self.sparql.concurrency} / sparql.queue {self.sparql.queue}: "
                "need at least 1 running and 0 or more waiting"
            )
        return self


SECTIONS: dict[str, type] = {f.name: f.default_factory().__class__ for f in fields(ServiceConfig)}  # type: ignore[misc]


def load_config(
    path: str | os.PathLike[str] | None = None,
    *,
    environ: Mapping[str, str] | None = None,
    overrides: Mapping[str, Any] | None = None,
) -> ServiceConfig:
    """The configuration from the TOML file at `path` (or AMRORCH_CONFIG), the environment and `overrides`.

    `overrides` maps "section.key" to a value (the CLI's options; None values are ignored).
    Raises ConfigurationError naming the file, line or variable and the key.
    """
    env = os.environ if environ is None else environ
    path = path or env.get(f"{ENV_PREFIX}CONFIG") or None
    # section -> key -> (value, where it came from, for messages)
    values: dict[str, dict[str, tuple[Any, str]]] = {name: {} for name in SECTIONS}
    if path is not None:
        for section, table in _read_toml(Path(path)).items():
            values[section].update({k: (v, f"{path}: {section}.{k}") for k, v in table.items()})
    for section, cls in SECTIONS.items():
        for f in fields(cls):
            name = f"{ENV_PREFIX}{section.upper()}_{f.name.upper()}"
            if name in env:
                values[section][f.name] = (env[name], name)
    for dotted, value in (overrides or {}).items():
        if value is not None:
            section, key = dotted.split(".", 1)
            values[section][key] = (value, f"option {dotted}")
    built = {}
    for section, cls in SECTIONS.items():
        kwargs = {}
        for f in fields(cls):
            if f.name in values[section]:
                value, where = values[section][f.name]
                kwargs[f.name] = _convert(f, value, where)
        built[section] = cls(**kwargs)
    return ServiceConfig(**built)


def config_environment(config: ServiceConfig) -> dict[str, str]:
    """Every option of `config` as `AMRORCH_<SECTION>_<KEY>` variables (what a child worker is started with)."""
    out = {}
    for section in SECTIONS:
        part = getattr(config, section)
        for f in fields(part):
            out[f"{ENV_PREFIX}{section.upper()}_{f.name.upper()}"] = str(getattr(part, f.name))
    return out


def _read_toml(path: Path) -> dict[str, dict[str, Any]]:
    try:
        data = tomllib.loads(path.read_text(encoding="utf-8"))
    except OSError as exc:
        raise ConfigurationError(f"{path}: cannot read the configuration: {exc.strerror}") from None
    except tomllib.TOMLDecodeError as exc:
        raise ConfigurationError(f"{path}: {exc}") from None
    for section, table in data.items():
        if section not in SECTIONS:
            raise ConfigurationError(f"{path}: unknown section [{section}] (known: {', '.join(SECTIONS)})")
        if not isinstance(table, dict):
            raise ConfigurationError(f"{path}: `{section}` must be a table ([{section}])")
        known = {f.name for f in fields(SECTIONS[section])}
        for key in table:
            if key not in known:
                raise ConfigurationError(f"{path}: unknown key {section}.{key} (known: {', '.join(sorted(known))})")
    return data


def _convert(f: dataclasses.Field, value: Any, where: str) -> Any:
    kind = f.type if isinstance(f.type, type) else {"int": int, "float": float, "str": str}[str(f.type)]
    if (kind is int and isinstance(value, bool)) or (kind is not str and value == ""):
        raise ConfigurationError(f"{where}: expected {kind.__name__}, got {value!r}")
    try:
        if kind is int and isinstance(value, float) and not value.is_integer():
            raise ValueError
        return kind(value)
    except (TypeError, ValueError):
        raise ConfigurationError(f"{where}: expected {kind.__name__}, got {value!r}") from None
