"""What differs between database families: placeholders, the write lock, change notification, waiting.

The store's hot paths (append, read) run on the driver's cursor of a connection
checked out of SQLAlchemy's pool: SQLAlchemy's per-statement overhead (~100 µs)
would otherwise dominate a single-event append. The SQL is the same on both
families except for what this object supplies.
"""

from __future__ import annotations

import abc
from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:
    from orchestrator.store.sql import SqlEventStore


class Dialect(abc.ABC):
    """Backend-specific behaviour of `SqlEventStore`."""

    name: str
    #: DBAPI placeholder of the driver ("?" for sqlite3, "%s" for psycopg).
    placeholder: str
    #: SQL expression wrapping a placeholder that carries JSON text.
    json_placeholder: str
    #: Row-lock suffix of the fence check (empty where the write lock already serialises everything).
    share_lock: str = ""
    #: SQL expression of the server's clock in seconds since the epoch (lease expiry).
    now_sql: str
    #: Suffix of the lease acquisition SELECT that locks the rows it returns, skipping locked ones.
    skip_locked: str = ""
    #: SQL condition, on a `leases` row, that its holder's session is gone (None: not known here).
    absent_sql: str | None = None

    #: The database lets one writer in at a time: the store keeps one connection for its appends
    #: (`connection.HeldConnection`) instead of checking one out for each. A dialect whose appends are
    #: one call (`append_call_sql`) holds one in autocommit for them whatever this says.
    single_writer: bool = False

    #: The statement that runs a whole append as one server-side call (`sql._write_in_one_call`), its
    #: answer rows fetched; None: the store's own statements append.
    append_call_sql: str | None = None
    #: The same call for one event of one stream, its parameters scalars (None: `append_call_sql` does it).
    append_one_call_sql: str | None = None

    @property
    def appends_in_one_call(self) -> bool:
        return self.append_call_sql is not None

    def adapt_to_schema(self, engine: Any) -> None:
        """Called once when the store opens (after any upgrade), to use what the log's schema offers."""

    @abc.abstractmethod
    def begin_write(self, cursor: Any) -> None:
        """Start the append transaction and take the store-wide write lock."""

    def begin_lease(self, cursor: Any) -> None:
        """Start a lease-table transaction (serialised with other writers where there are no row locks)."""

    def after_append(self, cursor: Any, last_position: int) -> None:
        """Called inside the append transaction after the rows are inserted."""

    @abc.abstractmethod
    def commit(self, connection: Any, cursor: Any) -> None:
        """Commit the append transaction."""

    @abc.abstractmethod
    def rollback(self, connection: Any, cursor: Any) -> None:
        """Roll the append transaction back."""

    def is_broken(self, connection: Any) -> bool:
        """Whether the driver connection can no longer be used (lost, closed)."""
        return False

    def idle_connection_lost(self, connection: Any) -> bool:
        """Whether an idle driver connection held out of the pool was lost meanwhile, without a round trip
        (the pool's pre-ping costs one); False where connections cannot be lost (a file)."""
        return False

    @abc.abstractmethod
    def wait_for_events(self, store: SqlEventStore, after_position: int, timeout: float) -> None:
        """Block until an event after `after_position` may exist, or `timeout` passes."""

    def presence(self, holder: str) -> Any:
        """Start holding `holder`'s presence (`presence.py`); None where the family has no sessions to watch."""
        return None

    def close(self) -> None:
        """Release dialect-held resources (listen connections)."""
