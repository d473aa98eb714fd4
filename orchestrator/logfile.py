"""The event log as a JSON Lines file: export, check and import (`amrorch events export|import`).

One event a line, keys `stream, version, type, schema_version, payload, metadata,
sim_time`; line n is log position n (a file is a whole log, from position 1).
The wall clock is left out (`recorded_at`) or, with `zero_wall_clock`, zeroed
(payload fields such as PlanProduced.wall_time), so a re-run exports the same bytes.
It is not a backup: an imported event's `recorded_at` is the time of the import.
"""

from __future__ import annotations

import json
from collections.abc import Iterable, Iterator, Sequence
from dataclasses import dataclass
from typing import Any

from orchestrator.errors import ConfigurationError, EventDecodingError, StoreError
from orchestrator.events import Event, decode_event, event_class, event_payload
from orchestrator.runtime.divergence import WALL_CLOCK_FIELDS
from orchestrator.store import EventStore, NewEvent, RecordedEvent
from orchestrator.store.leases import MISSION_LEASE, WORLD_LEASE, LeaseTable

#: The keys of a line, in the order they are written.
KEYS = ("stream", "version", "type", "schema_version", "payload", "metadata", "sim_time")
#: Metadata the store's append can write (anything else could not be imported faithfully).
METADATA_KEYS = frozenset({"correlation_id", "causation_id", "command_id", "epoch"})


class LogFileError(ConfigurationError):
    """A line of a log file is not an event this code can import; names the file and line."""

    def __init__(self, source: str, line: int, message: str) -> None:
        self.source = source
        self.line = line
        super().__init__(f"{source}:{line}: {message}")


@dataclass(frozen=True, slots=True)
class LogLine:
    """One checked line of a log file: the envelope as written, and the decoded event."""

    line: int
    stream: str
    version: int
    type: str
    schema_version: int
    payload: dict[str, Any]
    metadata: dict[str, Any]
    sim_time: float | None
    event: Event

    def as_json(self) -> dict[str, Any]:
        return {
            "stream": self.stream,
            "version": self.version,
            "type": self.type,
            "schema_version": self.schema_version,
            "payload": self.payload,
            "metadata": self.metadata,
            "sim_time": self.sim_time,
        }


def record_json(record: RecordedEvent, *, zero_wall_clock: bool = False) -> dict[str, Any]:
    """The line object of a stored event (read with or without decoding)."""
    payload = record.payload
    if zero_wall_clock and WALL_CLOCK_FIELDS.intersection(payload):
        payload = {k: (0.0 if k in WALL_CLOCK_FIELDS else v) for k, v in payload.items()}
    return {
        "stream": record.stream_id,
        "version": record.stream_version,
        "type": record.event_type,
        "schema_version": record.schema_version,
        "payload": payload,
        "metadata": record.metadata,
        "sim_time": record.sim_time,
    }


def dump_line(obj: dict[str, Any]) -> str:
    """A line object as its one line of text (no newline)."""
    return json.dumps(obj, ensure_ascii=False, allow_nan=False)


def export_lines(records: Iterable[RecordedEvent], *, zero_wall_clock: bool = False) -> Iterator[str]:
    """The lines (without newlines) of a whole log, `records` in position order from 1.

    Raises StoreError if the positions are not 1, 2, 3, ... (a file's line numbers are its positions).
    """
    for n, record in enumerate(records, start=1):
        if record.position != n:
            raise StoreError(
                f"the log has no event at position {n} (next is {record.position}): "
                "a log file's line numbers are its positions"
            )
        yield dump_line(record_json(record, zero_wall_clock=zero_wall_clock))


def parse_lines(lines: Iterable[str], source: str) -> list[LogLine]:
    """Check every line of a log file and decode its event; raises LogFileError at the first bad line.

    Checked: a JSON object with exactly KEYS; a registered event type whose payload decodes
    (older schema versions are upcast; a field missing at the current version takes its
    default) and writes back with the values the file holds;
    stream versions 1, 2, ... per stream; metadata within METADATA_KEYS, a causation id
    naming an earlier line, and a command id on one run of consecutive lines of one stream.
    """
    out: list[LogLine] = []
    versions: dict[str, int] = {}
    commands: dict[str, int] = {}  # command id -> line of its last use
    command_streams: dict[str, set[str]] = {}  # command id -> the streams its append wrote
    for n, text in enumerate(lines, start=1):
        parsed = _parse_line(text, n, source)
        expected = versions.get(parsed.stream, 0) + 1
        if parsed.version != expected:
            raise LogFileError(
                source,
                n,
                f"stream {parsed.stream!r} version {parsed.version}, "
                f"expected {expected} (versions of a stream go 1, 2, 3, ...)",
            )
        versions[parsed.stream] = parsed.version
        cause = parsed.metadata.get("causation_id")
        if cause is not None and not (isinstance(cause, int) and 1 <= cause < n):
            raise LogFileError(source, n, f"causation_id {cause!r} is not the position of an earlier line")
        command = parsed.metadata.get("command_id")
        if command is not None:
            last = commands.get(command)
            if last is not None and (last != n - 1 or _append_key(out[-1]) != _append_key(parsed)):
                raise LogFileError(
                    source,
                    n,
                    f"command_id {command!r} was used for another append (line {last}); a command appends once",
                )
            if last is not None and out[-1].stream != parsed.stream and parsed.stream in command_streams[command]:
                raise LogFileError(
                    source,
                    n,
                    f"command_id {command!r} appends to {parsed.stream!r} twice, with another stream between: "
                    "one append writes each stream's events together",
                )
            commands[command] = n
            command_streams.setdefault(command, set()).add(parsed.stream)
        out.append(parsed)
    return out


def _parse_line(text: str, n: int, source: str) -> LogLine:
    try:
        obj = json.loads(text, parse_constant=_no_constant)
    except ValueError as exc:
        raise LogFileError(source, n, f"not JSON: {exc}") from None
    if not isinstance(obj, dict):
        raise LogFileError(source, n, f"expected a JSON object, got {type(obj).__name__}")
    if set(obj) != set(KEYS):
        missing, extra = sorted(set(KEYS) - set(obj)), sorted(set(obj) - set(KEYS))
        raise LogFileError(
            source,
            n,
            "keys must be "
            + ", ".join(KEYS)
            + (f"; missing {', '.join(missing)}" if missing else "")
            + (f"; unexpected {', '.join(extra)}" if extra else ""),
        )
    for key, kind in (
        ("stream", str),
        ("version", int),
        ("type", str),
        ("schema_version", int),
        ("payload", dict),
        ("metadata", dict),
    ):
        value = obj[key]
        if not isinstance(value, kind) or isinstance(value, bool):
            raise LogFileError(source, n, f"{key} must be a {kind.__name__}, got {value!r}")
    sim_time = obj["sim_time"]
    if sim_time is not None and (isinstance(sim_time, bool) or not isinstance(sim_time, (int, float))):
        raise LogFileError(source, n, f"sim_time must be a number or null, got {sim_time!r}")
    unknown = sorted(set(obj["metadata"]) - METADATA_KEYS)
    if unknown:
        raise LogFileError(
            source, n, f"metadata {', '.join(unknown)} cannot be imported (known: {', '.join(sorted(METADATA_KEYS))})"
        )
    epoch = obj["metadata"].get("epoch")
    correlation = obj["metadata"].get("correlation_id")
    if epoch is not None and (
        isinstance(epoch, bool) or not isinstance(epoch, int) or epoch < 1 or not isinstance(correlation, str | None)
    ):
        raise LogFileError(
            source,
            n,
            f"metadata epoch must be a positive integer, with the correlation_id of the mission whose lease "
            f"it was (none: the world's lease), got {epoch!r}",
        )
    try:
        event = decode_event(obj["type"], obj["schema_version"], obj["payload"], n)
    except EventDecodingError as exc:
        raise LogFileError(source, n, str(exc).removeprefix(f"event at position {n}: ")) from None
    cls = event_class(obj["type"])
    if cls is not None and obj["schema_version"] == cls.schema_version:
        # A field the file lacks takes its default (added since, e.g.); one it holds must survive as written.
        written = json.loads(dump_line(event_payload(event)))
        for field, value in obj["payload"].items():
            if written.get(field) != value:
                raise LogFileError(
                    source,
                    n,
                    f"{obj['type']} payload field {field!r} would be stored as {written.get(field)!r}, not {value!r}",
                )
    return LogLine(
        n,
        obj["stream"],
        obj["version"],
        obj["type"],
        obj["schema_version"],
        obj["payload"],
        obj["metadata"],
        None if sim_time is None else float(sim_time),
        event,
    )


def _no_constant(name: str) -> None:
    raise ValueError(f"{name} is not a JSON value")


def import_lines(store: EventStore, lines: Sequence[LogLine], source: str) -> int:
    """Append checked `lines` to `store` so that line n is position n; how many were appended.

    The store must be empty or hold a prefix of the file (e.g. the lab world that
    `amrorch db upgrade` loads): those lines are skipped. Otherwise LogFileError at the
    first line that differs, before anything is written. Consecutive lines of one stream
    with the same correlation id go in one append, and consecutive lines of one command id
    (on any streams) in one atomic `append_batch`, as they were written.
    """
    existing = store.read_all(1, len(lines) + 1, decode=False)
    if len(existing) > len(lines):
        raise LogFileError(
            source,
            len(lines),
            f"{store.url_for_display} holds more events than the file "
            f"({store.last_position()} > {len(lines)}): import into an empty database",
        )
    for record, line in zip(existing, lines):
        if record.position != line.line or record_json(record) != line.as_json():
            raise LogFileError(
                source,
                line.line,
                f"{store.url_for_display} already holds a different event "
                f"at position {record.position}: import into an empty database",
            )
    appended = 0
    leases = None
    for batch in _batches(lines[len(existing) :]):
        head = batch[0]
        fence = None
        if head.metadata.get("epoch") is not None:
            # A lease holder wrote it: the epoch comes back through the lease, at that epoch again
            # (a mission's lease when a mission is named, else the world owner's).
            leases = leases or LeaseTable(store)
            mission = head.metadata.get("correlation_id")
            lease = f"{MISSION_LEASE}{mission}" if mission else WORLD_LEASE
            fence = leases.restore(lease, head.metadata["epoch"])
        items: list[tuple[str, int, list[NewEvent]]] = []
        for line in batch:
            if not items or items[-1][0] != line.stream:
                items.append((line.stream, line.version - 1, []))
            items[-1][2].append(NewEvent(line.event, line.sim_time, line.metadata.get("causation_id")))
        written = store.append_batch(
            items, fence=fence, command_id=head.metadata.get("command_id"),
            correlation_id=head.metadata.get("correlation_id"),
        )  # fmt: skip
        positions = [p for stream_positions in written for p in stream_positions]
        if positions != [x.line for x in batch]:
            raise StoreError(
                f"{source}:{head.line}: {store.url_for_display} stored lines {head.line}-"
                f"{batch[-1].line} at positions {positions[0]}-{positions[-1]}: "
                "another writer appended during the import"
            )
        appended += len(batch)
    return appended


def _batches(lines: Sequence[LogLine]) -> Iterator[list[LogLine]]:
    """Consecutive lines one append wrote: one stream's with the same keys, or every stream's of one command."""
    batch: list[LogLine] = []
    for line in lines:
        one_command = line.metadata.get("command_id") is not None
        if batch and (
            (line.stream != batch[0].stream and not one_command) or _append_key(line) != _append_key(batch[0])
        ):
            yield batch
            batch = []
        batch.append(line)
    if batch:
        yield batch


def _append_key(line: LogLine) -> tuple[Any, Any, Any]:
    return line.metadata.get("correlation_id"), line.metadata.get("command_id"), line.metadata.get("epoch")


def read_log_file(path: str) -> list[LogLine]:
    """parse_lines of a file (UTF-8); a missing file is a ConfigurationError naming it."""
    try:
        with open(path, "rb") as handle:
            return parse_lines(_utf8_lines(handle, path), path)
    except FileNotFoundError:
        raise ConfigurationError(f"{path}: no such file") from None


def _utf8_lines(handle: Iterable[bytes], path: str) -> Iterator[str]:
    """The file's lines as text, a line that is not UTF-8 named by its number and column."""
    for n, raw in enumerate(handle, start=1):
        try:
            yield raw.decode("utf-8").rstrip("\n")
        except UnicodeDecodeError as exc:
            raise ConfigurationError(
                f"{path}:{n}: not UTF-8 text (byte 0x{raw[exc.start]:02x} at column {exc.start + 1})"
            ) from None


__all__ = [
    "KEYS",
    "LogFileError",
    "LogLine",
    "dump_line",
    "export_lines",
    "import_lines",
    "parse_lines",
    "read_log_file",
    "record_json",
]
