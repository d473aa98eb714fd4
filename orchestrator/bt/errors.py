"""Errors of the behavior-tree engine: one root (`TreeError`) and what went wrong where.

Definition errors come from Python-built trees, XML errors name `file:line`,
execution errors name the node's path. Nothing else lives here.
"""

from __future__ import annotations

from orchestrator.errors import OrchestratorError


class TreeError(OrchestratorError):
    """A behavior tree could not be defined, loaded or ticked."""


class TreeDefinitionError(TreeError):
    """A tree built in Python is malformed (wrong child count, unknown or bad port)."""


class TreeXmlError(TreeError):
    """A BTCPP XML document is malformed or does not match the registry."""

    def __init__(self, message: str, *, source: str = "<string>", line: int | None = None) -> None:
        self.source = source
        self.line = line
        where = f"{source}:{line}" if line is not None else source
        super().__init__(f"{where}: {message}")


class TreeExecutionError(TreeError):
    """A node raised or misbehaved while ticked or halted; `path` says which."""

    def __init__(self, path: str, message: str) -> None:
        self.path = path
        super().__init__(f"{path}: {message}")
