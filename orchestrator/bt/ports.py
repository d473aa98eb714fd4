"""Port declarations of behavior-tree nodes and the blackboard they read and write.

A port is declared once per node type (name, direction, type, default); an
instance gives it a literal string or a `{key}` blackboard reference, as in
BehaviorTree.CPP v4. This module holds no node logic and no global state.
"""

from __future__ import annotations

from collections.abc import Callable, Iterator, Mapping
from dataclasses import dataclass, field
from enum import Enum
from typing import Any

INPUT = "input"
OUTPUT = "output"
INOUT = "inout"
_NO_DEFAULT: Any = object()


def to_bool(text: str) -> bool:
    """Convert BTCPP's boolean spellings ("true"/"false", "1"/"0")."""
    if isinstance(text, bool):
        return text
    low = text.strip().lower()
    if low in ("true", "1"):
        return True
    if low in ("false", "0"):
        return False
    raise ValueError(f"not a boolean: {text!r}")


def format_value(value: Any) -> str:
    """A port value as BTCPP writes it (booleans as "true"/"false", statuses by name)."""
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, Enum):
        return value.name
    return str(value)


class AnyTypeAllowed(str):
    """Port type of an untyped BT.CPP port (`InputPort("x")`): any text or value, shown as BT::AnyTypeAllowed."""

    btcpp_type = "BT::AnyTypeAllowed"


class AnyValue(str):
    """Port type BT.CPP declares `BT::Any` (an entry of any type)."""

    btcpp_type = "BT::Any"


# Names Groot2 shows for our port types.
_GROOT_TYPES: dict[Any, str] = {str: "std::string", int: "int", float: "double", bool: "bool", object: "BT::Any"}
_CONVERTERS: dict[Any, Callable[[str], Any]] = {bool: to_bool}


@dataclass(frozen=True, slots=True)
class Port:
    """One declared port of a node type."""

    name: str
    direction: str = INPUT
    type: Callable[[str], Any] = str
    default: Any = field(default=_NO_DEFAULT)
    description: str = ""

    @property
    def required(self) -> bool:
        """An input port without a default must be given in the tree."""
        return self.direction != OUTPUT and self.default is _NO_DEFAULT

    @property
    def has_default(self) -> bool:
        return self.default is not _NO_DEFAULT

    def convert(self, text: str) -> Any:
        """Convert a literal string to the port's type (ValueError if it cannot)."""
        if self.type is str or self.type is object or self.type is AnyTypeAllowed or self.type is AnyValue:
            return text
        converter = _CONVERTERS.get(self.type) or self.type
        return converter(text)

    def coerce(self, value: Any) -> Any:
        """A blackboard value as the port's type: strings are converted, numbers cast without loss."""
        if isinstance(value, str):
            return self.convert(value)
        t = self.type
        if t is int and isinstance(value, float):
            if not value.is_integer():
                raise ValueError(f"{value!r} is not an integer")
            return int(value)
        if t is float and isinstance(value, int):
            return float(value)
        if t is bool and isinstance(value, int | float) and not isinstance(value, bool):
            if value not in (0, 1):
                raise ValueError(f"{value!r} is not a boolean")
            return bool(value)
        return value

    @property
    def groot_type(self) -> str:
        custom = getattr(self.type, "btcpp_type", None)
        if isinstance(custom, str):
            return custom
        name = getattr(self.type, "__name__", "")
        return _GROOT_TYPES.get(self.type, name if name.isidentifier() else "std::string")


def InputPort(name: str, type: Callable[[str], Any] = str, default: Any = _NO_DEFAULT, description: str = "") -> Port:
    """Declare an input port; without `default` it is required."""
    return Port(name, INPUT, type, default, description)


def OutputPort(name: str, description: str = "") -> Port:
    """Declare an output port (its value in a tree must be a `{key}` reference)."""
    return Port(name, OUTPUT, str, _NO_DEFAULT, description)


def BidirectionalPort(
    name: str, type: Callable[[str], Any] = str, default: Any = _NO_DEFAULT, description: str = ""
) -> Port:
    return Port(name, INOUT, type, default, description)


def blackboard_key(value: str) -> str | None:
    """The key of a `{key}` reference (spaces around the braces allowed, as in BT.CPP), or None for a literal."""
    text = value.strip(" ")
    if len(text) >= 3 and text[0] == "{" and text[-1] == "}":
        return text[1:-1]
    return None


_MISSING: Any = object()


class Blackboard:
    """Key/value store of one tree, or of one SubTree instance inside it.

    A child blackboard (a SubTree's) maps some of its keys to its parent's
    (`remap`: child key -> parent key); with `autoremap` every key it does not
    hold itself is looked up in, and written to, the parent. `@key` always
    names a key of the root blackboard, as in BTCPP v4.
    """

    __slots__ = ("_autoremap", "_data", "_declared", "_parent", "_remap", "_seq")

    def __init__(
        self,
        initial: Mapping[str, Any] | None = None,
        *,
        parent: Blackboard | None = None,
        remap: Mapping[str, str] | None = None,
        autoremap: bool = False,
    ) -> None:
        self._data: dict[str, Any] = dict(initial or {})
        #: Per entry, how many times it was written (BT.CPP's sequence_id; WasEntryUpdated reads it).
        self._seq: dict[str, int] = dict.fromkeys(self._data, 1)
        #: Entries a port names but nobody wrote yet: they exist (a script may `=` them) without a value.
        self._declared: set[str] = set()
        self._parent = parent
        self._remap = dict(remap or {})
        self._autoremap = autoremap
        if self._remap and parent is None:
            raise ValueError("a remapped blackboard needs a parent")

    @property
    def root(self) -> Blackboard:
        bb = self
        while bb._parent is not None:
            bb = bb._parent
        return bb

    def _route(self, key: str) -> tuple[Blackboard, str]:
        bb = self
        while True:
            if key.startswith("@"):
                return bb.root, key[1:]
            parent = bb._parent
            if parent is None:
                return bb, key
            if key in bb._remap:
                bb, key = parent, bb._remap[key]
                continue
            if bb._autoremap and key not in bb._data:
                bb = parent
                continue
            return bb, key

    def get(self, key: str, default: Any = _MISSING) -> Any:
        """The value of `key`; KeyError naming the key if absent and no default."""
        bb, k = self._route(key)
        try:
            return bb._data[k]
        except KeyError:
            if default is not _MISSING:
                return default
            raise KeyError(f"blackboard has no entry {key!r}") from None

    def set(self, key: str, value: Any) -> None:
        bb, k = self._route(key)
        bb._data[k] = value
        seq = bb._seq
        seq[k] = seq.get(k, 0) + 1

    def unset(self, key: str) -> None:
        """Remove an entry (nothing if absent), as BT.CPP's UnsetBlackboard."""
        bb, k = self._route(key)
        bb._data.pop(k, None)
        bb._seq.pop(k, None)
        bb._declared.discard(k)

    def declare(self, key: str) -> None:
        """Make `key` exist without a value, as BT.CPP creates the entry a port names when the tree is built."""
        bb, k = self._route(key)
        if k not in bb._data:
            bb._declared.add(k)

    def has_value(self, key: str) -> bool:
        """Whether `key` holds a value (an entry only declared by a port does not)."""
        bb, k = self._route(key)
        return k in bb._data

    def sequence_id(self, key: str) -> int | None:
        """How many times `key` was written, or None if it is not set."""
        bb, k = self._route(key)
        return bb._seq.get(k) if k in bb._data else None

    def entries(self) -> dict[str, Any]:
        """This blackboard's own entries (not its parent's): key -> value, in insertion order."""
        return dict(self._data)

    def state(self) -> dict[str, Any]:
        """Its own entries and write counts, for a snapshot (values as they are; the caller checks JSON)."""
        return {"entries": dict(self._data), "writes": dict(self._seq), "declared": sorted(self._declared)}

    def restore_state(self, state: Mapping[str, Any]) -> None:
        """Replace its own entries and write counts by those of `state()`."""
        self._data = dict(state["entries"])
        self._seq = {k: int(v) for k, v in state["writes"].items()}
        self._declared = set(state.get("declared", ()))

    def __contains__(self, key: str) -> bool:
        """Whether the entry exists, with a value or only declared by a port."""
        bb, k = self._route(key)
        return k in bb._data or k in bb._declared

    def __getitem__(self, key: str) -> Any:
        return self.get(key)

    def __setitem__(self, key: str, value: Any) -> None:
        self.set(key, value)

    def keys(self) -> Iterator[str]:
        """Keys held by this blackboard itself (not its parent's), in insertion order."""
        return iter(list(self._data))

    def __repr__(self) -> str:
        return f"Blackboard({self._data!r})"
