"""The engine reads time only from the injected clock and has no hidden randomness."""

import re
from pathlib import Path

import orchestrator.bt

FORBIDDEN = re.compile(r"\btime\.(time|monotonic|perf_counter)\b|datetime\.now|\brandom\.|uuid4|import time\b")


def test_bt_package_never_reads_wall_clock_or_randomness():
    root = Path(orchestrator.bt.__file__).parent
    offenders = [
        f"{p.name}:{i}"
        for p in sorted(root.glob("*.py"))
        for i, line in enumerate(p.read_text().splitlines(), 1)
        if FORBIDDEN.search(line)
    ]
    assert offenders == []
