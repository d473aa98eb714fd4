"""Re-record the golden logs of tests/golden/ from the current code: `python -m tests.golden.regenerate [NAME ...]`.

Use it only after a change that is meant to alter what the case studies log (a new
event or payload field, another plan, strategy or tick pattern), when
tests/golden/test_golden_logs.py fails for exactly that reason. Then read
`git diff tests/golden/` (it is the behaviour change) and commit it with the change.
Never to silence a failure you have not understood: that is the divergence it reports.
NAME is one of the CASES of goldens.py (default: all).
"""

from __future__ import annotations

import sys
import tempfile
from pathlib import Path

from orchestrator.log import configure_logging
from tests.golden.goldens import CASES, golden_path, record


def main(argv: list[str]) -> int:
    names = argv or list(CASES)
    unknown = [n for n in names if n not in CASES]
    if unknown:
        print(f"unknown golden log {', '.join(unknown)} (known: {', '.join(CASES)})", file=sys.stderr)
        return 2
    configure_logging("warning", "console")
    for name in names:
        with tempfile.TemporaryDirectory() as tmp:
            lines = record(name, Path(tmp))
        path = golden_path(name)
        path.write_text("".join(line + "\n" for line in lines), encoding="utf-8")
        print(f"wrote {path} ({len(lines)} events)")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
