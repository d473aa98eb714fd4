"""The store contract on PostgreSQL (runs when AMRORCH_TEST_DATABASE_URL is set; CI sets it)."""

from __future__ import annotations

import threading

import pytest

from orchestrator.store import ANY_VERSION, NO_STREAM, open_store
from tests.store.contract import SqlStoreContract, ping


class TestPostgresStore(SqlStoreContract):
    @pytest.fixture(autouse=True)
    def _url(self, pg_url):
        self.url = pg_url

    def make_store(self):
        return open_store(self.url)


class TestPostgresStoreOnASchemaWithoutTheAppendFunction(SqlStoreContract):
    """A log at revision 0005 (opened without upgrading) has no `amrorch_append`: the store appends with its
    own statements there, under the same contract."""

    @pytest.fixture(autouse=True)
    def _url(self, pg_url):
        from orchestrator.store.migrate import upgrade_schema

        self.url = pg_url
        with open_store(pg_url, upgrade=False) as store:
            upgrade_schema(store.engine, "0005_checkpoints")

    def make_store(self):
        store = open_store(self.url, upgrade=False)
        assert not store.dialect.appends_in_one_call
        return store


def test_an_upgraded_log_appends_in_one_call_and_an_older_one_with_statements(pg_url):
    from orchestrator.store.migrate import downgrade_schema

    with open_store(pg_url) as store:
        assert store.dialect.appends_in_one_call
        store.append("mission-a", [ping(1)], NO_STREAM)
        downgrade_schema(store.engine, "0005_checkpoints")
    with open_store(pg_url, upgrade=False) as older:
        assert not older.dialect.appends_in_one_call
        assert older.append("mission-a", [ping(2)], 1) == [2]
    with open_store(pg_url) as upgraded:  # upgrading again brings the function back
        assert upgraded.dialect.appends_in_one_call
        assert upgraded.append("mission-a", [ping(3)], 2) == [3]
        assert [r.event.count for r in upgraded.read_stream("mission-a")] == [1, 2, 3]


def test_payload_is_jsonb_queryable(pg_url):
    import sqlalchemy as sa

    with open_store(pg_url) as store:
        store.append("mission-a", [ping(3, robot="r2")], NO_STREAM)
        with store.engine.connect() as conn:
            robot = conn.execute(sa.text("SELECT payload->>'robot' FROM events")).scalar()
        assert robot == "r2"


def test_live_subscriber_is_woken_by_notify(pg_url):
    """With LISTEN/NOTIFY the subscriber gets a new event well before its idle timeout."""
    import time

    with open_store(pg_url) as store:
        stop = threading.Event()
        got: list[float] = []
        store.append("mission-a", [ping(0)], NO_STREAM)

        def later() -> None:
            time.sleep(0.5)
            got.append(time.monotonic())
            store.append("mission-a", [ping(1)], ANY_VERSION)

        threading.Thread(target=later).start()
        seen = []
        for recorded in store.subscribe(1, stop=stop, idle_timeout=30.0):
            seen.append(recorded.position)
            if len(seen) == 2:
                latency = time.monotonic() - got[0]
                stop.set()
        assert seen == [1, 2]
        assert latency < 5.0


def test_a_page_of_the_log_reads_its_range_of_the_index_on_a_table_never_analysed(pg_url):
    """Paging through a log PostgreSQL has no statistics of yet (a fresh import, a busy hour before
    autovacuum) costs a page, not a full scan and sort of the table per page."""
    with open_store(pg_url) as store:
        for b in range(20):
            store.append("mission-a", [ping(i) for i in range(b * 1_000, (b + 1) * 1_000)], ANY_VERSION)
        raw = store.engine.raw_connection()
        try:
            with raw.driver_connection.cursor() as cursor:
                cursor.execute(
                    "SELECT last_analyze, last_autoanalyze FROM pg_stat_user_tables WHERE relname = 'events'"
                )
                never_analysed = cursor.fetchone() == (None, None)
                cursor.execute("EXPLAIN " + store._sql_read_all, (10_001, 20_000, 10_000))
                plan = "\n".join(row[0] for row in cursor.fetchall())
        finally:
            raw.close()
        assert "Seq Scan" not in plan and "Index Cond" in plan and "events_pkey" in plan, plan
        page = store.read_all(10_001, 10_000)
        assert [r.position for r in page] == list(range(10_001, 20_001))
        assert [r.event.count for r in store.read_all(19_998, 10_000)] == [19_997, 19_998, 19_999]
    if not never_analysed:
        pytest.fail("autovacuum analysed the table during the test: it no longer shows the plan without statistics")


def test_an_append_is_its_own_transaction_and_gives_its_connection_back_as_it_came(pg_url):
    """The append call runs in autocommit (no BEGIN and COMMIT round trips) on the connection the store
    holds for its appends; what the pool hands out is out of autocommit, after a refused append too, and
    the pool is not grown by it."""
    from orchestrator.errors import ConcurrencyError

    with open_store(pg_url, pool_size=1) as store:
        assert store.append("mission-a", [ping(1)], NO_STREAM) == [1]
        with pytest.raises(ConcurrencyError):
            store.append("mission-a", [ping(2)], NO_STREAM)
        assert store.append("mission-a", [ping(3)], 1) == [2]
        raw = store.engine.raw_connection()
        try:
            assert raw.driver_connection.autocommit is False
        finally:
            raw.close()
        assert store.engine.pool.checkedin() == 1
        assert [r.event.count for r in store.read_stream("mission-a")] == [1, 3]


def test_a_connection_that_cannot_leave_autocommit_is_not_pooled_again(pg_url):
    """Work that leaves a transaction open on the held autocommit connection gets it replaced at the next
    lend (it is no longer idle), and, when it is given back, invalidated rather than pooled in autocommit
    (psycopg refuses to leave autocommit, and the pool's reset would roll it back and pool it so): every
    later unit of work gets a connection out of autocommit."""
    import psycopg

    from orchestrator.store.connection import HeldConnection, as_one_transaction, in_transaction

    with open_store(pg_url) as store:
        engine = store.engine
        dialect = store.dialect
        engine.pool.dispose()

        def leaves_a_transaction_open(cursor):
            cursor.execute("BEGIN")
            return cursor.connection.info.backend_pid

        def state(cursor):
            return cursor.connection.info.backend_pid, cursor.connection.info.transaction_status

        held = HeldConnection(engine, dialect, autocommit=True)
        left_open = as_one_transaction(engine, dialect, leaves_a_transaction_open, url="test", doing="test", held=held)
        pid, status = as_one_transaction(engine, dialect, state, url="test", doing="test", held=held)
        assert pid != left_open and status == psycopg.pq.TransactionStatus.IDLE
        as_one_transaction(engine, dialect, leaves_a_transaction_open, url="test", doing="test", held=held)
        held.close()
        for _ in range(3):
            in_autocommit = in_transaction(
                engine,
                dialect,
                dialect.begin_write,
                lambda cursor: cursor.connection.autocommit,
                url="test",
                doing="test",
            )
            assert in_autocommit is False
        store.append("mission-a", [ping(1)], NO_STREAM)
        assert [r.event.count for r in store.read_all()] == [1]
