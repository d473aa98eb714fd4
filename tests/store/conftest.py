"""Store tests log through structlog (retries, rollbacks): bind it to this test's stderr."""

from __future__ import annotations

import pytest

from orchestrator.log import configure_logging


@pytest.fixture(autouse=True)
def _logging_to_this_tests_stderr():
    # CLI tests elsewhere leave structlog bound to a CliRunner's closed stream.
    configure_logging("info")
