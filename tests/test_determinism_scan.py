"""Decision code and the simulator take time, randomness and ids only from injected sources,
and do only arithmetic whose result does not depend on the CPU.

Scans the syntax tree for wall-clock reads, unseeded randomness, random ids, and
CPU-dependent arithmetic: numpy's transcendental ufuncs (SIMD kernels chosen by
CPU), BLAS/LAPACK products (`@`, `dot`, `linalg`, `einsum`; kernels chosen by
CPU), libm's transcendental functions through `math` (glibc picks FMA/AVX2
variants), `math.hypot`/`math.dist` (their algorithm changed between Python
releases), `**` on floats (libm's pow), numpy's `interp`, and numpy random
distributions that evaluate libm (`exponential`, `normal`, ...). `orchestrator/fmath.py`
holds the portable replacements. Every module of the package is either scanned
or named in SHELL with the reason it is outside the decision path; a listed
path that does not exist fails the scan.
"""

from __future__ import annotations

import ast
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]

#: The decision path and the simulator: everything here is scanned.
SCANNED = [
    "orchestrator/events.py",
    "orchestrator/fmath.py",
    "orchestrator/robot.py",
    "orchestrator/audit.py",
    "orchestrator/bt",
    "orchestrator/planning",
    "orchestrator/knowledge",
    "orchestrator/recovery",
    "orchestrator/dispatch",
    "orchestrator/mission",
    "orchestrator/replay",
    "orchestrator/runtime",
    "orchestrator/vocabulary.py",
    "orchestrator/service/goals.py",
    "orchestrator/service/views.py",
    "orchestrator/service/answers.py",
    "orchestrator/service/inbox.py",
    "orchestrator/service/mission_commands.py",
    "orchestrator/service/schemas.py",
    "orchestrator/adapters/__init__.py",
    "orchestrator/adapters/vda5050/__init__.py",
    "orchestrator/adapters/vda5050/models.py",
    "orchestrator/adapters/vda5050/errors.py",
    "orchestrator/adapters/vda5050/wire.py",
    "orchestrator/adapters/vda5050/orders.py",
    "orchestrator/adapters/vda5050/bridge.py",
    "orchestrator/adapters/vda5050/fleet.py",
    "sim",
]

#: The imperative shell: modules outside the scan, and why they may read clocks or do I/O.
SHELL = {
    "orchestrator/__init__.py": "package marker",
    "orchestrator/cli.py": "the command line: prints, times commands",
    "orchestrator/demo.py": "runs the case study and prints its audit",
    "orchestrator/errors.py": "error classes",
    "orchestrator/log.py": "structlog set-up; log lines carry wall-clock timestamps",
    "orchestrator/logfile.py": "export and import of the log as a file",
    "orchestrator/resources.py": "where the shipped data files are",
    "orchestrator/store": "the log itself: the recorded_at envelope, connections, retries",
    "orchestrator/service/__init__.py": "package marker",
    "orchestrator/service/app.py": "HTTP routes: validate, append commands, read views",
    "orchestrator/service/commands.py": "the `serve`/`worker` commands",
    "orchestrator/service/config.py": "configuration files and environment",
    "orchestrator/service/metrics.py": "Prometheus counters, read-model refresh pacing",
    "orchestrator/service/projector.py": "the projector role's lease and forwarding",
    "orchestrator/service/server.py": "process lifecycle: threads, signals, child workers",
    "orchestrator/service/stop_signals.py": "process lifecycle: signal handlers, a pipe and its watcher thread",
    "orchestrator/service/guards.py": "CORS, bearer token, request-size limit before every route",
    "orchestrator/service/openapi.py": "the OpenAPI document, enums of the world model's names",
    "orchestrator/service/console.py": "serves the console's static pages and the routes only screens need",
    "orchestrator/service/world_map.py": "reads the scenario's map image for screens",
    "orchestrator/service/fleet_views.py": "live poses for screens (10 Hz frames on the event stream), no history",
    "orchestrator/adapters/vda5050/commands.py": "the `sim agv` command: signals, the wall-clock loop",
    "orchestrator/adapters/vda5050/mqtt.py": "the MQTT client: sockets and paho's network thread",
    "orchestrator/adapters/vda5050/vehicles.py": "simulated robots behind MQTT, paced against the wall clock; VDA 5050 timestamps",
}

_CLOCK_CALLS = {"time", "time_ns", "monotonic", "monotonic_ns", "perf_counter", "perf_counter_ns", "sleep"}
_DATE_CALLS = {"now", "utcnow", "today"}
_NUMPY_GLOBAL = {"rand", "randn", "randint", "random", "choice", "shuffle", "seed", "uniform", "normal", "permutation"}
_NUMPY_TRANSCENDENTAL = {
    "sin", "cos", "tan", "arcsin", "arccos", "arctan", "arctan2", "sinh", "cosh", "tanh", "arcsinh",
    "arccosh", "arctanh", "exp", "exp2", "expm1", "log", "log2", "log10", "log1p", "logaddexp",
    "logaddexp2", "power", "float_power", "hypot", "cbrt", "interp", "sinc",
}  # fmt: skip
_NUMPY_BLAS = {"dot", "vdot", "inner", "matmul", "tensordot", "einsum", "kron", "linalg"}
_MATH_CPU = {
    "sin", "cos", "tan", "asin", "acos", "atan", "atan2", "sinh", "cosh", "tanh", "asinh", "acosh",
    "atanh", "exp", "exp2", "expm1", "log", "log2", "log10", "log1p", "pow", "hypot", "dist", "cbrt",
    "erf", "erfc", "gamma", "lgamma",
}  # fmt: skip
_RNG_LIBM = {
    "exponential", "standard_exponential", "normal", "standard_normal", "lognormal", "gamma",
    "standard_gamma", "beta", "vonmises", "weibull", "gumbel", "logistic", "laplace", "rayleigh",
    "wald", "pareto", "power", "chisquare", "standard_t", "standard_cauchy", "multivariate_normal",
}  # fmt: skip


def _is_int_constant(node: ast.AST) -> bool:
    if isinstance(node, ast.UnaryOp) and isinstance(node.op, ast.USub):
        node = node.operand
    return isinstance(node, ast.Constant) and type(node.value) is int


def offences_in(source: str) -> list[tuple[int, str, str]]:
    """(line, kind, what) for every non-deterministic or CPU-dependent construct in `source`.

    Works on the syntax tree, so docstrings and comments that name these are fine.
    """
    found: list[tuple[int, str, str]] = []
    for node in ast.walk(ast.parse(source)):
        if isinstance(node, ast.Attribute) and isinstance(node.value, ast.Name):
            owner, attr = node.value.id, node.attr
            if owner == "time" and attr in _CLOCK_CALLS:
                found.append((node.lineno, "wall clock", f"time.{attr}"))
            elif owner in ("datetime", "date") and attr in _DATE_CALLS:
                found.append((node.lineno, "wall clock", f"{owner}.{attr}"))
            elif owner == "random":
                found.append((node.lineno, "stdlib random", f"random.{attr}"))
            elif owner == "uuid" and attr in ("uuid1", "uuid4"):
                found.append((node.lineno, "random ids", f"uuid.{attr}"))
            elif owner in ("np", "numpy") and (attr in _NUMPY_TRANSCENDENTAL or attr in _NUMPY_BLAS):
                found.append((node.lineno, "cpu-dependent math", f"np.{attr}"))
            elif owner == "math" and attr in _MATH_CPU:
                found.append((node.lineno, "cpu-dependent math", f"math.{attr}"))
        if (
            isinstance(node, ast.Attribute)
            and node.attr == "dot"
            and not (isinstance(node.value, ast.Name) and node.value.id in ("np", "numpy"))
        ):
            found.append((node.lineno, "cpu-dependent math", ".dot()"))
        if isinstance(node, ast.Call) and isinstance(node.func, ast.Attribute) and node.func.attr in _RNG_LIBM:
            owner = node.func.value
            if not (isinstance(owner, ast.Name) and owner.id in ("np", "numpy", "math", "fmath")):
                found.append((node.lineno, "cpu-dependent math", f".{node.func.attr}() (a distribution through libm)"))
        if (
            isinstance(node, ast.Attribute)
            and isinstance(node.value, ast.Attribute)
            and node.value.attr == "random"
            and isinstance(node.value.value, ast.Name)
            and node.value.value.id in ("np", "numpy")
            and node.attr in _NUMPY_GLOBAL
        ):
            found.append((node.lineno, "numpy global RNG", f"np.random.{node.attr}"))
        elif isinstance(node, ast.BinOp) and isinstance(node.op, ast.MatMult):
            found.append((node.lineno, "cpu-dependent math", "@ (BLAS)"))
        elif isinstance(node, ast.BinOp) and isinstance(node.op, ast.Pow):
            if not (_is_int_constant(node.left) and _is_int_constant(node.right)):
                found.append((node.lineno, "cpu-dependent math", "** (pow)"))
        elif isinstance(node, ast.Import) and any(a.name == "random" for a in node.names):
            found.append((node.lineno, "stdlib random", "import random"))
        elif isinstance(node, ast.ImportFrom) and node.module in ("random", "uuid", "math", "numpy"):
            names = {a.name for a in node.names}
            if node.module == "random":
                found.append((node.lineno, "stdlib random", f"from random import {', '.join(sorted(names))}"))
            elif node.module == "uuid" and names & {"uuid1", "uuid4"}:
                found.append((node.lineno, "random ids", "from uuid import uuid4"))
            elif node.module == "math" and names & _MATH_CPU:
                found.append((node.lineno, "cpu-dependent math", f"from math import {', '.join(sorted(names))}"))
            elif node.module == "numpy" and names & (_NUMPY_TRANSCENDENTAL | _NUMPY_BLAS):
                found.append((node.lineno, "cpu-dependent math", f"from numpy import {', '.join(sorted(names))}"))
    return found


# path -> kinds allowed there, with the reason.
ALLOWED: dict[str, set[str]] = {
    # Records how long the external planner ran (a PlanProduced field); never decides anything.
    "orchestrator/planning/fast_downward.py": {"wall clock"},
    "orchestrator/planning/pyperplan_planner.py": {"wall clock"},
    "orchestrator/planning/resident.py": {"wall clock"},
    # Benchmark/test world generator: a `random.Random(seed)` instance, never the global RNG;
    # its uniform draws are exact arithmetic on the generator's output.
    "orchestrator/planning/synthetic.py": {"stdlib random"},
    # The worker paces the world's steps to wall time and times its leases and retries (the shell
    # of the runtime); the decisions it drives are the driver's, timed by the world's sim clock.
    "orchestrator/runtime/worker.py": {"wall clock"},
    # How long a lease holder has been seen without its database session (`presence.py`): which
    # worker holds a role, never what a mission decides.
    "orchestrator/runtime/claims.py": {"wall clock"},
    # The CLI's `mission case` times the run it prints; decides nothing.
    "orchestrator/runtime/commands.py": {"wall clock"},
    # The `sim` CLI's paced mode paces the sim clock against real time (imperative shell).
    "sim/commands.py": {"wall clock"},
    # SPARQL endpoint query time limits are service behaviour, not decisions.
    "orchestrator/knowledge/endpoint.py": {"wall clock"},
    "orchestrator/knowledge/commands.py": {"wall clock"},
    "orchestrator/knowledge/query_worker.py": {"wall clock"},
    # A new mission's id is made when its goal arrives and recorded in GoalAccepted: an input,
    # never re-derived.
    "orchestrator/service/goals.py": {"random ids"},
    # The portable functions themselves: their constants come from exact rational arithmetic
    # (Fraction ** int) at import, never from a float pow.
    "orchestrator/fmath.py": {"cpu-dependent math"},
    # Figures for people (matplotlib); nothing reads them back.
    "sim/plot.py": {"cpu-dependent math"},
}


def _paths(entries) -> list[Path]:
    files: list[Path] = []
    for entry in entries:
        path = ROOT / entry
        files.extend(sorted(path.rglob("*.py")) if path.is_dir() else [path])
    return files


def test_every_listed_path_exists():
    missing = [p for p in [*SCANNED, *SHELL, *ALLOWED] if not (ROOT / p).exists()]
    assert not missing, f"the determinism scan lists paths that do not exist: {missing}"


def test_every_module_is_scanned_or_named_as_shell():
    covered = {p.relative_to(ROOT).as_posix() for p in _paths([*SCANNED, *SHELL])}
    every = {p.relative_to(ROOT).as_posix() for top in ("orchestrator", "sim") for p in (ROOT / top).rglob("*.py")}
    assert every - covered == set(), f"scan these modules or name them in SHELL with why: {sorted(every - covered)}"


def test_scanned_code_is_deterministic_and_portable():
    offences = []
    for path in _paths(SCANNED):
        rel = path.relative_to(ROOT).as_posix()
        allowed = ALLOWED.get(rel, set())
        for line, kind, what in offences_in(path.read_text()):
            if kind not in allowed:
                offences.append(f"{rel}:{line}: {kind}: {what}")
    assert not offences, "non-deterministic or CPU-dependent code on the decision path:\n" + "\n".join(offences)


def test_the_scan_catches_what_it_is_meant_to():
    samples = {
        "wall clock": ["t = time.time()", "datetime.now(tz)", "time.sleep(1)"],
        "stdlib random": ["import random", "x = random.random()", "from random import Random"],
        "numpy global RNG": ["np.random.rand(3)"],
        "random ids": ["uuid.uuid4()", "from uuid import uuid4"],
        "cpu-dependent math": [
            "c = np.cos(a)",
            "np.arctan2(y, x)",
            "np.hypot(a, b)",
            "np.interp(x, xp, fp)",
            "np.linalg.norm(v)",
            "a @ b",
            "a.dot(b)",
            "np.dot(a, b)",
            "math.sin(x)",
            "math.hypot(x, y)",
            "math.dist(p, q)",
            "x ** 2",
            "v ** 0.5",
            "rng.exponential(2.0)",
            "from math import sin",
        ],
    }
    for kind, lines in samples.items():
        for line in lines:
            assert [k for _, k, _ in offences_in(line)] == [kind], (kind, line)
    fine = [
        "rng = np.random.default_rng(seed)\nx = rng.random()",
        '"""Pass time.monotonic from the CLI."""',
        "y = math.sqrt(x) + math.floor(x) + math.fmod(x, 2.0) + math.remainder(x, 1.0)",
        "n = 2 ** 20",
        "z = np.sqrt(a * a + b * b)",
        "k = rng.integers(5)",
    ]
    for source in fine:
        assert not offences_in(source), source
