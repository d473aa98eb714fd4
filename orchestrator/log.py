"""structlog configuration: JSON lines when stderr is not a terminal, readable output when it is."""

from __future__ import annotations

import logging
import sys

import structlog


def configure_logging(level: str = "info", fmt: str = "auto") -> None:
    """Configure structlog once for the process. `fmt` is "json", "console" or "auto"."""
    use_json = fmt == "json" or (fmt == "auto" and not sys.stderr.isatty())
    processors: list = [
        structlog.contextvars.merge_contextvars,
        structlog.processors.add_log_level,
        structlog.processors.TimeStamper(fmt="iso", utc=True),
    ]
    if use_json:
        processors += [structlog.processors.format_exc_info, structlog.processors.JSONRenderer()]
    else:
        processors += [structlog.dev.ConsoleRenderer(colors=sys.stderr.isatty())]
    structlog.configure(
        processors=processors,
        wrapper_class=structlog.make_filtering_bound_logger(
            logging.getLevelNamesMapping().get(level.upper(), logging.INFO)
        ),
        logger_factory=structlog.PrintLoggerFactory(file=_Stderr()),
        # Not cached: a module's logger follows a later configure_logging (a test, a CLI run).
        cache_logger_on_first_use=False,
    )
    # SQLAlchemy's pool prints a traceback ("Exception during reset or similar") when it cannot roll
    # back a connection the database dropped; it discards that connection, and the store reports the
    # outage itself (StoreUnavailable, `store.retry` / `store.unavailable` lines).
    logging.getLogger("sqlalchemy.pool").setLevel(logging.CRITICAL)


class _Stderr:
    """Whatever `sys.stderr` is when a line is written (a CLI runner swaps it and closes its own)."""

    def write(self, text: str) -> int:
        return sys.stderr.write(text)

    def flush(self) -> None:
        sys.stderr.flush()


def get_logger(name: str) -> structlog.typing.FilteringBoundLogger:
    """A bound logger carrying the component name."""
    return structlog.get_logger(component=name)
