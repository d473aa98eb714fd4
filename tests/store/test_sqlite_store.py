"""The store contract on SQLite, plus SQLite's own settings."""

from __future__ import annotations

import pytest
import sqlalchemy as sa

from orchestrator.errors import ConfigurationError
from orchestrator.store import open_store
from tests.store.contract import SqlStoreContract


class TestSqliteStore(SqlStoreContract):
    @pytest.fixture(autouse=True)
    def _url(self, sqlite_url):
        self.url = sqlite_url

    def make_store(self):
        return open_store(self.url)


def _pragma(store, name):
    with store.engine.connect() as conn:
        return conn.exec_driver_sql(f"PRAGMA {name}").scalar()


def test_sqlite_runs_in_wal_with_busy_timeout(sqlite_url):
    with open_store(sqlite_url) as store:
        assert _pragma(store, "journal_mode") == "wal"
        assert _pragma(store, "busy_timeout") == 30000
        assert _pragma(store, "synchronous") == 1  # NORMAL


def test_synchronous_full_from_the_url(sqlite_url):
    with open_store(sqlite_url + "?synchronous=FULL") as store:
        assert _pragma(store, "synchronous") == 2


def test_bad_synchronous_mode_is_a_configuration_error(sqlite_url):
    with pytest.raises(ConfigurationError, match="synchronous"):
        open_store(sqlite_url + "?synchronous=SOMETIMES")


def test_memory_database_is_refused():
    with pytest.raises(ConfigurationError, match="file database"):
        open_store("sqlite://")


def test_unsupported_backend_is_refused():
    with pytest.raises(ConfigurationError, match="unsupported database"):
        open_store("mysql://root@127.0.0.1/test")


def test_a_second_writer_waits_for_the_first(sqlite_url):
    """BEGIN IMMEDIATE: a writer holding the lock makes the next one wait, not fail."""
    import threading

    from orchestrator.store import NO_STREAM
    from tests.store.contract import ping

    with open_store(sqlite_url) as store:
        holder = sa.create_engine(sa.make_url(sqlite_url))
        conn = holder.raw_connection()
        conn.isolation_level = None
        conn.execute("BEGIN IMMEDIATE")
        done = threading.Event()

        def append() -> None:
            store.append("mission-a", [ping(1)], NO_STREAM)
            done.set()

        worker = threading.Thread(target=append)
        worker.start()
        assert not done.wait(0.5)
        conn.execute("COMMIT")
        assert done.wait(5)
        worker.join()
        conn.close()
        holder.dispose()
        assert store.last_position() == 1


def test_appends_share_one_held_connection_and_a_broken_one_is_replaced(sqlite_url):
    """SQLite has one writer at a time: the store keeps one connection for its appends (threads queue on
    a lock, not in SQLite's busy handler). A connection that breaks fails its append and is replaced."""
    import threading

    from orchestrator.store import ANY_VERSION
    from tests.store.contract import ping

    with open_store(sqlite_url) as store:
        pool = store.engine.pool

        def append_many(offset: int) -> None:
            for i in range(50):
                store.append(f"mission-{offset}", [ping(offset + i)], ANY_VERSION)

        threads = [threading.Thread(target=append_many, args=(k * 100,)) for k in range(4)]
        for t in threads:
            t.start()
        for t in threads:
            t.join()
        assert [r.position for r in store.read_all()] == list(range(1, 201))
        assert pool.checkedout() == 1  # the appends' connection, kept

        with store._writer.lent(sqlite_url, "test") as raw:  # break it behind the store's back
            raw.driver_connection.close()
        with pytest.raises(Exception, match="closed database"):
            store.append("mission-x", [ping(1)], ANY_VERSION)
        assert store.append("mission-x", [ping(2)], ANY_VERSION) == [201]  # on a new connection
        assert [r.event.count for r in store.read_stream("mission-x")] == [2]
    assert pool.checkedout() == 0
