"""Re-record the golden logs of tests/golden/ from the current code: `python -m tests.golden.regenerate [NAME ...]`.

Use it only after a change that is meant to alter what the case studies log (a new
event or payload field, another plan, strategy or tick pattern), when
tests/golden/test_golden_logs.py fails for exactly that reason. Then read
`git diff tests/golden/` (it is the behaviour change) and commit it with the change.
Never to silence a failure you have not understood: that is the divergence it reports.
NAME is one of the CASES of goldens.py (default: all). With `--hash` nothing is written:
each case is run and `NAME SHA256` of the log it would write is printed (the portable-numerics
test runs this under several CPU kernels).
"""

from __future__ import annotations

import hashlib
import sys
import tempfile
from pathlib import Path

from orchestrator.log import configure_logging
from tests.golden.goldens import CASES, golden_path, record


def golden_text(lines: list[str]) -> str:
    """The content of a golden file holding `lines`."""
    return "".join(line + "\n" for line in lines)


def main(argv: list[str]) -> int:
    only_hash = "--hash" in argv
    names = [a for a in argv if a != "--hash"] or list(CASES)
    unknown = [n for n in names if n not in CASES]
    if unknown:
        print(f"unknown golden log {', '.join(unknown)} (known: {', '.join(CASES)})", file=sys.stderr)
        return 2
    configure_logging("warning", "console")
    for name in names:
        with tempfile.TemporaryDirectory() as tmp:
            lines = record(name, Path(tmp))
        if only_hash:
            print(name, hashlib.sha256(golden_text(lines).encode()).hexdigest())
            continue
        path = golden_path(name)
        path.write_text(golden_text(lines), encoding="utf-8")
        print(f"wrote {path} ({len(lines)} events)")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
