"""Run BehaviorTree.CPP's own XML documents (tests/bt/btcpp/) through this engine as BT.CPP's harness ran them.

Each document's custom tags become dummy nodes: leaves whose statuses come
from a seeded formula of (seed, uid, how often they ticked), decorators that
pass their child's status on. `traces()` ticks the main tree ten times
(`tickOnce`, 70 ms of sim time apart; BT.CPP slept to the same marks on the wall clock) for seeds 0-3 and records, per tick,
the leaves ticked (`T<uid><S|F|R>`), the leaves halted (`H<uid>`) and the
root's status (`=S`); a raised error ends a trace with `|E`. BT.CPP 4.10 ran
the same harness to write `expected.json`. Shared by the corpus test and the
benchmark; not a test itself.
"""

from __future__ import annotations

import json
import warnings
import xml.etree.ElementTree as ET
from pathlib import Path
from typing import Any

from orchestrator.bt import (
    FAILURE,
    RUNNING,
    SUCCESS,
    BidirectionalPort,
    Registry,
    StatefulAction,
    Status,
    TreeError,
    load_tree_file,
)
from orchestrator.bt.decorators import DecoratorNode
from orchestrator.bt.ports import AnyTypeAllowed
from orchestrator.bt.testing import ManualClock
from orchestrator.bt.xml import TreeXmlWarning, escape_bare_ampersands

HERE = Path(__file__).parent / "btcpp"
EXPECTED = HERE / "expected.json"
_EXPLICIT = {"Action", "Condition", "Control", "Decorator"}
#: Seconds between ticks; BT.CPP's harness slept to the same 70 ms marks (no timer of the corpus fires within 10 ms of one).
STEP = 0.07
_LETTER = {SUCCESS: "S", FAILURE: "F", RUNNING: "R", Status.SKIPPED: "K", Status.IDLE: "I"}


def documents() -> list[Path]:
    """Every vendored document, in a stable order."""
    return sorted(p for p in HERE.rglob("*.xml"))


def _elements(path: Path, seen: set[Path]) -> tuple[ET.Element | None, list[ET.Element]]:
    try:
        text = escape_bare_ampersands(path.read_text())  # as tinyxml2 (and xml.py) accept `a && b`
        root = ET.fromstring(text)
    except (ET.ParseError, OSError):
        return None, []
    out = [root]
    seen.add(path.resolve())
    for inc in root.findall("include"):
        target = (path.parent / inc.get("path", "")).resolve()
        if inc.get("path") and target not in seen:
            out += _elements(target, seen)[1]
    return root, out


def spec(path: Path) -> tuple[str | None, dict[str, tuple[str, tuple[str, ...]]]]:
    """(main tree to ask for, or None for the document's own choice; custom tag -> (kind, port names))."""
    builtin = set(Registry().ids()) | {"SubTree"}
    first, roots = _elements(path, set())
    nodes: dict[str, tuple[str, set[str]]] = {}
    trees: list[str] = []
    for root in roots:
        for bt in root.findall("BehaviorTree"):
            trees.append(bt.get("ID", ""))
            for el in bt.iter():
                if el is bt:
                    continue
                tag = el.tag
                node_id = el.get("ID", "") if tag in _EXPLICIT else tag
                if not node_id or node_id in builtin or tag == "SubTree":
                    continue
                kind = "decorator" if len(el) == 1 else "action"
                ports = {k for k in el.attrib if k[:1].isalpha() and k not in ("name", "ID") and "." not in k}
                old = nodes.get(node_id, (kind, set()))
                nodes[node_id] = (old[0] if old[0] == "decorator" else kind, old[1] | ports)
    main = None
    if first is not None and first.get("main_tree_to_execute") is None and len(trees) > 1:
        main = "MainTree" if "MainTree" in trees else trees[0]
    return main, {k: (kind, tuple(sorted(ports))) for k, (kind, ports) in sorted(nodes.items())}


def _status(seed: int, uid: int, n: int) -> Status:
    if seed == 0:
        return SUCCESS
    x = (seed * 1000003 + uid * 7919 + n * 104729) % 97
    return SUCCESS if x < 55 else FAILURE if x < 80 else RUNNING


class _Run:
    def __init__(self) -> None:
        self.events: list[str] = []
        self.seed = 0


class _DummyLeaf(StatefulAction):
    __slots__ = ("n", "run", "uid")

    def __init__(self, name: str | None = None, *, ports: Any = None, id: str | None = None) -> None:
        super().__init__(name, ports=ports, id=id)
        self.n = self.uid = 0
        self.run: _Run | None = None

    def _step(self) -> Status:
        assert self.run is not None
        st = _status(self.run.seed, self.uid, self.n)
        self.n += 1
        self.run.events.append(f"T{self.uid}{_LETTER[st]}")
        return st

    def on_start(self) -> Status:
        return self._step()

    def on_running(self) -> Status:
        return self._step()

    def on_halted(self) -> None:
        assert self.run is not None
        self.run.events.append(f"H{self.uid}")


class _DummyDecorator(DecoratorNode):
    __slots__ = ()

    def _tick(self) -> Status:
        st = self.child.tick()
        if st is SUCCESS or st is FAILURE:
            self.child.halt()
        return st


def registry(nodes: dict[str, tuple[str, tuple[str, ...]]]) -> Registry:
    """Built-ins plus a dummy node for each custom tag."""
    reg = Registry()
    for node_id, (kind, ports) in nodes.items():
        declared = tuple(BidirectionalPort(p, AnyTypeAllowed) for p in ports)
        base: type = _DummyDecorator if kind == "decorator" else _DummyLeaf
        cls = type(f"Dummy_{node_id}", (base,), {"__slots__": (), "ports": declared})
        if kind == "decorator":
            reg.register_control(cls, node_id)
        else:
            reg.register(cls, node_id)
    return reg


def traces(path: Path) -> dict[str, Any]:
    """{"rejected": message} or {"traces": [trace of seed 0..3]} for one document, from this engine."""
    main, nodes = spec(path)
    reg = registry(nodes)
    out = []
    for seed in range(4):
        run = _Run()
        run.seed = seed
        clock = ManualClock()
        try:
            with warnings.catch_warnings():
                warnings.simplefilter("ignore", TreeXmlWarning)
                tree = load_tree_file(path, reg, main_tree=main, clock=clock)
        except TreeError as exc:
            return {"rejected": str(exc)}
        for uid, node in enumerate(tree.nodes(), 1):
            if isinstance(node, _DummyLeaf):
                node.uid, node.run = uid, run
        trace = ""
        for _ in range(10):
            try:
                tree.tick()
            except TreeError:
                trace += "|E"
                break
            trace += "".join(e + " " for e in run.events)
            run.events.clear()
            trace += f"={_LETTER[tree.last_status]} "
            clock.now = round(clock.now + STEP, 6)
        out.append(trace.rstrip())
    return {"traces": out}


def expected() -> dict[str, Any]:
    """What BT.CPP 4.10 gave for each document (relative path -> rejected/traces)."""
    return json.loads(EXPECTED.read_text())


def key(path: Path) -> str:
    """A document's key in expected.json: its path under tests/bt/btcpp/."""
    return path.relative_to(HERE).as_posix()


def agrees(want: dict[str, Any], got: dict[str, Any]) -> bool:
    """Both refuse the document, or both give the same traces.

    Where BT.CPP's own runs differed (its timers run on the wall clock), each
    seed's trace must be one BT.CPP gave.
    """
    if "rejected" in want:
        return "rejected" in got
    traces = got.get("traces")
    if traces is None or "traces" not in want:
        return False
    if want.get("wall_clock_dependent"):
        return all(t in seen for t, seen in zip(traces, want["observed"]))
    return traces == want["traces"]
