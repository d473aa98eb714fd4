"""Reading and writing simulator state as JSON data: errors that name the field, float arrays as base64.

Every part of the simulator that has state (scheduler, world, robots, reference paths,
MPC warm starts, operators, inventory, jobs) writes it as plain JSON values and reads it
back through a `Reader`, whose errors say which field of the snapshot is missing or wrong
(`snapshot.robots.r1.pose: expected 3 numbers, got 2`). The snapshot's envelope (schema,
digest, scenario check) is `sim.snapshot`'s job; nothing here knows a fleet.
"""

from __future__ import annotations

import base64
import binascii
import math
from collections.abc import Iterator
from typing import Any

import numpy as np

from orchestrator.errors import ConfigurationError

_SCALARS = (str, int, bool, type(None))


class SnapshotError(ConfigurationError):
    """A simulator snapshot cannot be restored; the message names the field and what is wrong."""


def check_data(value: Any, where: str) -> None:
    """Raise ValueError unless `value` is JSON data: str, int, finite float, bool, None, lists, str-keyed dicts.

    Tuples count as lists only at the top (a handler's argument tuple): JSON would turn
    any inner tuple into a list, and a restored run must see exactly what the first one saw.
    """
    items = value if isinstance(value, tuple) else (value,)
    for item in items:
        _check(item, where)


def _check(value: Any, where: str) -> None:
    kind = type(value)
    if kind in _SCALARS:
        return
    if kind is float:
        if not math.isfinite(value):
            raise ValueError(f"{where}: {value!r} is not a finite number")
        return
    if kind is list:
        for item in value:
            _check(item, where)
        return
    if kind is dict:
        for key, item in value.items():
            if type(key) is not str:
                raise ValueError(f"{where}: dict key {key!r} is not a string")
            _check(item, where)
        return
    raise ValueError(f"{where}: {value!r} ({kind.__name__}) is not JSON data (str, int, float, bool, None, list, dict)")


def floats_b64(values: np.ndarray) -> str:
    """A float array as base64 of its little-endian float64 bytes (exact, and smaller than a JSON list)."""
    return base64.b64encode(np.ascontiguousarray(values, dtype="<f8").tobytes()).decode("ascii")


class Reader:
    """One value of a snapshot with its field path; accessors raise SnapshotError naming the path."""

    __slots__ = ("path", "value")

    def __init__(self, value: Any, path: str = "snapshot") -> None:
        self.value = value
        self.path = path

    def error(self, message: str) -> SnapshotError:
        return SnapshotError(f"{self.path}: {message}")

    def _expected(self, what: str) -> SnapshotError:
        shown = repr(self.value)
        return self.error(f"expected {what}, got {shown if len(shown) <= 60 else shown[:57] + '...'}")

    # -- mappings ------------------------------------------------------------------------
    def __getitem__(self, key: str) -> Reader:
        if not isinstance(self.value, dict):
            raise self._expected("an object")
        if key not in self.value:
            raise self.error(f"missing field {key!r}")
        return Reader(self.value[key], f"{self.path}.{key}")

    def has(self, key: str) -> bool:
        return isinstance(self.value, dict) and key in self.value

    def items(self) -> Iterator[tuple[str, Reader]]:
        if not isinstance(self.value, dict):
            raise self._expected("an object")
        for key, value in self.value.items():
            yield key, Reader(value, f"{self.path}.{key}")

    # -- sequences -----------------------------------------------------------------------
    def list(self, length: int | None = None) -> list[Reader]:
        if not isinstance(self.value, list):
            raise self._expected("a list")
        if length is not None and len(self.value) != length:
            raise self.error(f"expected {length} items, got {len(self.value)}")
        return [Reader(v, f"{self.path}[{i}]") for i, v in enumerate(self.value)]

    def floats(self, length: int | None = None) -> list[float]:
        return [item.float() for item in self.list(length)]

    def strs(self) -> list[str]:
        return [item.str() for item in self.list()]

    def array(self, length: int | None = None) -> np.ndarray:
        """A float64 array written by `floats_b64`."""
        if not isinstance(self.value, str):
            raise self._expected("base64 text of float64 values")
        try:
            raw = base64.b64decode(self.value.encode("ascii"), validate=True)
        except (binascii.Error, UnicodeEncodeError):
            raise self.error("is not valid base64") from None
        if len(raw) % 8:
            raise self.error(f"holds {len(raw)} bytes, not a whole number of float64 values")
        out = np.frombuffer(raw, dtype="<f8").astype(np.float64)
        if length is not None and len(out) != length:
            raise self.error(f"expected {length} float64 values, got {len(out)}")
        if not np.isfinite(out).all():
            raise self.error("holds a value that is not a finite number")
        return out

    # -- scalars -------------------------------------------------------------------------
    def float(self) -> float:
        v = self.value
        if isinstance(v, bool) or not isinstance(v, int | float) or not math.isfinite(v):
            raise self._expected("a finite number")
        return float(v)

    def number(self) -> int | float:
        """An int or a float, kept as it is (a value that was an int in the run stays one)."""
        v = self.value
        if isinstance(v, bool) or not isinstance(v, int | float) or not math.isfinite(v):
            raise self._expected("a finite number")
        return v

    def opt_number(self) -> int | float | None:
        return None if self.value is None else self.number()

    def int(self, min_value: int | None = None) -> int:
        v = self.value
        if isinstance(v, bool) or not isinstance(v, int):
            raise self._expected("an integer")
        if min_value is not None and v < min_value:
            raise self.error(f"must be >= {min_value}, got {v}")
        return v

    def hex_int(self) -> int:
        if not isinstance(self.value, str):
            raise self._expected("a hexadecimal integer")
        try:
            return int(self.value, 16)
        except ValueError:
            raise self._expected("a hexadecimal integer") from None

    def str(self) -> str:
        if not isinstance(self.value, str):
            raise self._expected("a string")
        return self.value

    def bool(self) -> bool:
        if not isinstance(self.value, bool):
            raise self._expected("true or false")
        return self.value

    def one_of(self, choices: tuple[str, ...]) -> str:
        text = self.str()
        if text not in choices:
            raise self.error(f"expected one of {', '.join(map(repr, choices))}, got {text!r}")
        return text

    @property
    def is_null(self) -> bool:
        return self.value is None

    def opt_float(self) -> float | None:
        return None if self.value is None else self.float()

    def opt_str(self) -> str | None:
        return None if self.value is None else self.str()

    def opt_int(self, min_value: int | None = None) -> int | None:
        return None if self.value is None else self.int(min_value)
