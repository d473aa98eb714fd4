"""Read YAML specification files with their line numbers kept, for errors that say where.

`load_spec(path)` composes the file into PyYAML nodes and wraps them in `Spec`,
a small typed accessor whose every error names file, line and field path. It is
not a schema language: the scenario and fault modules say what they expect.
"""

from __future__ import annotations

from collections.abc import Iterator
from pathlib import Path
from typing import Any

import yaml

from orchestrator.errors import ConfigurationError


class ScenarioError(ConfigurationError):
    """A scenario file is invalid; the message names file, line and field."""


class Spec:
    """One YAML node with its file and field path; accessors raise ScenarioError naming them."""

    __slots__ = ("file", "node", "path")

    def __init__(self, node: yaml.Node, file: str, path: str) -> None:
        self.node = node
        self.file = file
        self.path = path

    @property
    def line(self) -> int:
        return self.node.start_mark.line + 1

    def error(self, message: str) -> ScenarioError:
        """An error located at this node."""
        where = f" {self.path}:" if self.path else ""
        return ScenarioError(f"{self.file}:{self.line}:{where} {message}")

    # -- mappings -------------------------------------------------------------

    def _mapping(self) -> list[tuple[yaml.Node, yaml.Node]]:
        if not isinstance(self.node, yaml.MappingNode):
            raise self.error(f"expected a mapping, got {self.describe()}")
        return self.node.value

    def keys(self) -> list[str]:
        """The mapping's keys in file order."""
        return [k.value for k, _ in self._mapping()]

    def items(self) -> Iterator[tuple[str, Spec]]:
        """(key, value) pairs in file order."""
        for key, value in self._mapping():
            yield key.value, Spec(value, self.file, self._child(key.value))

    def entries(self) -> Iterator[tuple[Spec, Spec]]:
        """(key node, value node) pairs in file order, for errors located at the key."""
        for key, value in self._mapping():
            path = self._child(key.value)
            yield Spec(key, self.file, path), Spec(value, self.file, path)

    def has(self, key: str) -> bool:
        return key in self.keys()

    def get(self, key: str) -> Spec | None:
        """The value under key, or None when absent."""
        for k, value in self._mapping():
            if k.value == key:
                return Spec(value, self.file, self._child(key))
        return None

    def req(self, key: str) -> Spec:
        """The value under key; a missing key is an error naming it."""
        value = self.get(key)
        if value is None:
            where = f" {self.path}:" if self.path else ""
            raise ScenarioError(f"{self.file}:{self.line}:{where} missing field {key!r}")
        return value

    def only(self, *allowed: str) -> None:
        """Reject keys other than `allowed` (typos are errors, not silently ignored)."""
        for key, _value in self._mapping():
            if key.value not in allowed:
                raise Spec(key, self.file, self._child(key.value)).error(
                    f"unknown field {key.value!r} (expected one of: {', '.join(allowed)})"
                )

    # -- sequences and scalars ------------------------------------------------------

    def seq(self) -> list[Spec]:
        if not isinstance(self.node, yaml.SequenceNode):
            raise self.error(f"expected a list, got {self.describe()}")
        return [Spec(n, self.file, f"{self.path}[{i}]") for i, n in enumerate(self.node.value)]

    def is_seq(self) -> bool:
        return isinstance(self.node, yaml.SequenceNode)

    def is_mapping(self) -> bool:
        return isinstance(self.node, yaml.MappingNode)

    def scalar(self) -> Any:
        if not isinstance(self.node, yaml.ScalarNode):
            raise self.error(f"expected a single value, got {self.describe()}")
        return yaml.constructor.SafeConstructor().construct_object(self.node)

    def str(self) -> str:
        value = self.scalar()
        if not isinstance(value, str) or not value:
            raise self.error(f"expected a name, got {value!r}")
        return value

    def float(self, *, min_value: float | None = None, max_value: float | None = None) -> float:
        value = self.scalar()
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            raise self.error(f"expected a number, got {value!r}")
        value = float(value)
        if value != value or value in (float("inf"), float("-inf")):
            raise self.error(f"expected a finite number, got {value!r}")
        if min_value is not None and value < min_value:
            raise self.error(f"must be >= {min_value}, got {value}")
        if max_value is not None and value > max_value:
            raise self.error(f"must be <= {max_value}, got {value}")
        return value

    def int(self, *, min_value: int | None = None) -> int:
        value = self.scalar()
        if isinstance(value, bool) or not isinstance(value, int):
            raise self.error(f"expected an integer, got {value!r}")
        if min_value is not None and value < min_value:
            raise self.error(f"must be >= {min_value}, got {value}")
        return value

    def bool(self) -> bool:
        value = self.scalar()
        if not isinstance(value, bool):
            raise self.error(f"expected true or false, got {value!r}")
        return value

    def floats(self, n: int) -> tuple[float, ...]:
        """A list of exactly n numbers."""
        items = self.seq()
        if len(items) != n:
            raise self.error(f"expected a list of {n} numbers, got {len(items)}")
        return tuple(item.float() for item in items)

    def describe(self) -> str:
        if isinstance(self.node, yaml.MappingNode):
            return "a mapping"
        if isinstance(self.node, yaml.SequenceNode):
            return "a list"
        return repr(self.node.value)

    def _child(self, key: str) -> str:
        return f"{self.path}.{key}" if self.path else key


def load_spec(path: Path) -> Spec:
    """Compose a YAML file into a Spec; syntax errors name file and line."""
    try:
        text = path.read_text(encoding="utf-8")
    except OSError as exc:
        raise ScenarioError(f"{path}: cannot read: {exc.strerror or exc}") from None
    try:
        node = yaml.compose(text, Loader=yaml.SafeLoader)
    except yaml.MarkedYAMLError as exc:
        mark = exc.problem_mark or exc.context_mark
        line = mark.line + 1 if mark else 0
        # e.g. a flow mapping left open: the problem is found on a later line than the one to fix
        context = exc.context_mark
        started = (
            f" ({exc.context} on line {context.line + 1})"
            if exc.context and context is not None and context.line + 1 != line
            else ""
        )
        raise ScenarioError(f"{path}:{line}: invalid YAML: {exc.problem or exc}{started}") from None
    if node is None:
        raise ScenarioError(f"{path}:1: the file is empty")
    spec = Spec(node, str(path), "")
    _refuse_repeated_keys(spec)
    return spec


def _refuse_repeated_keys(spec: Spec) -> None:
    """Every mapping of the file, once: PyYAML keeps the last of a repeated key, a silent override."""
    if spec.is_mapping():
        seen: set[str] = set()
        for key, value in spec.entries():
            if key.node.value in seen:
                raise key.error("duplicate key")
            seen.add(key.node.value)
            _refuse_repeated_keys(value)
    elif spec.is_seq():
        for item in spec.seq():
            _refuse_repeated_keys(item)
