"""Rows of the events table into `RecordedEvent`s: the hot loop of every reader of the log.

Replay, the projection, live subscribers and takeovers all read the log through
`rows_to_events`, so it is kept flat: JSON parsed once with orjson, each event built by a
per-class builder made once (it sets the slots straight from the payload and turns JSON lists
into the tuples the class declares), each envelope made by `tuple.__new__` without the named
tuple's Python-level constructor, and the cyclic garbage collector held off while a page is
decoded (a page of tuples and dicts would otherwise trigger several collections that find
nothing to free). Anything unusual (an older schema version, a payload that does not fit,
a class with `__post_init__`) goes through `events.decode_event`, which upcasts or names the
position. It does no I/O.
"""

from __future__ import annotations

import dataclasses
import gc
import types
from collections.abc import Callable, Iterable
from typing import Any

import orjson

from orchestrator.events import Event, current_decoders, decode_event, event_class
from orchestrator.store.base import RecordedEvent

_loads = orjson.loads
_tuple_new = tuple.__new__

Builder = Callable[[dict[str, Any]], Event]

#: event_type -> (class, current schema version, builder or None); filled on first sight.
_BUILDERS: dict[str, tuple[type[Event], int, Builder | None]] = {}


class _Misfit(Exception):
    """The payload is not exactly the class's fields: let `decode_event` handle (and name) it."""


def compile_builder(cls: type[Event], converters: dict[str, Callable[[list], tuple]]) -> Builder | None:
    """A function building `cls` from a payload holding exactly its fields, or None when the class
    needs its own constructor (a `__post_init__`, fields that are not slots). It raises `_Misfit`
    (or KeyError) for any other payload. `converters` maps tuple-typed fields to their converter."""
    names = [f.name for f in dataclasses.fields(cls)]
    if "__post_init__" in cls.__dict__ or not all(
        isinstance(cls.__dict__.get(n), types.MemberDescriptorType) for n in names
    ):
        return None
    scope: dict[str, Any] = {"new": object.__new__, "cls": cls, "Misfit": _Misfit, "count": len(names)}
    lines = ["def build(p):", "    if len(p) != count:", "        raise Misfit", "    o = new(cls)"]
    for i, name in enumerate(names):
        scope[f"set{i}"] = cls.__dict__[name].__set__
        if name in converters:
            scope[f"conv{i}"] = converters[name]
            lines.append(f"    v = p[{name!r}]")
            lines.append(f"    set{i}(o, conv{i}(v) if type(v) is list else v)")
        else:
            lines.append(f"    set{i}(o, p[{name!r}])")
    lines.append("    return o")
    exec("\n".join(lines), scope)  # the dataclasses module builds its methods the same way
    return scope["build"]


def _builder(event_type: str) -> tuple[type[Event], int, Builder | None] | None:
    cls = event_class(event_type)
    if cls is None:
        return None
    known = _BUILDERS.get(event_type)
    if known is not None and known[0] is cls:
        return known
    _, version, tuple_fields = current_decoders()[event_type]
    entry = (cls, version, compile_builder(cls, dict(tuple_fields)))
    _BUILDERS[event_type] = entry
    return entry


def rows_to_events(rows: Iterable[Any], decode: bool) -> list[RecordedEvent]:
    """RecordedEvents of `rows` (position, stream_id, stream_version, event_type, schema_version,
    payload, metadata, sim_time, recorded_at), JSON given as text or already parsed; with `decode`,
    each carries its event object (EventDecodingError names the position of one that cannot be)."""
    out: list[RecordedEvent] = []
    append = out.append
    page: dict[str, tuple[type[Event], int, Builder | None] | None] = {}
    collecting = gc.isenabled()
    if collecting:
        gc.disable()
    try:
        for position, stream_id, version, event_type, schema_version, payload, meta, st, rec in rows:
            if type(payload) is str:
                payload = _loads(payload)
            if type(meta) is str:
                meta = _loads(meta)
            event = None
            if decode:
                try:
                    entry = page[event_type]
                except KeyError:
                    entry = page[event_type] = _builder(event_type)
                if entry is not None and entry[1] == schema_version and entry[2] is not None:
                    try:
                        event = entry[2](payload)
                    except (_Misfit, KeyError):
                        event = decode_event(event_type, schema_version, payload, position)
                else:
                    event = decode_event(event_type, schema_version, payload, position)
            append(
                _tuple_new(
                    RecordedEvent,
                    (position, stream_id, version, event_type, schema_version, payload, meta, st, rec, event),
                )
            )
    finally:
        if collecting:
            gc.enable()
    return out


__all__ = ["compile_builder", "rows_to_events"]
