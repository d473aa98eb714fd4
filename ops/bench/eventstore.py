"""Event-store throughput next to the raw driver on the same table (the ceiling) and `eventsourcing`.

One line per figure (`figures.py`): each side is the best of ROUNDS rounds, ours and the raw
driver alternating so both see the same machine load. The raw peers write into and read from
a database migrated by the store itself (the same table and indexes), with known positions and
no checks: what the driver alone costs. Read peers: raw sqlite3 / psycopg (text JSONB) with
orjson parsing payload and metadata, rows dropped as they come (streamed) -- the strictest
ceiling; ours builds every event object and envelope. SQLite runs on files in a temporary
folder (WAL); PostgreSQL when AMRORCH_TEST_DATABASE_URL (or AMRORCH_BENCH_DATABASE_URL) is set,
on scratch databases it creates and drops.
Usage: python ops/bench/eventstore.py [--quick] [--postgresql (its figures only)]
"""

from __future__ import annotations

import functools
import json
import os
import sqlite3
import sys
import tempfile
import time
import uuid
from dataclasses import dataclass
from datetime import UTC, datetime
from pathlib import Path

import orjson
import sqlalchemy as sa

sys.path.insert(0, str(Path(__file__).resolve().parent))
from figures import figure

from orchestrator.events import Event, register
from orchestrator.log import configure_logging
from orchestrator.store import ANY_VERSION, open_store

QUICK = "--quick" in sys.argv
POSTGRESQL_ONLY = "--postgresql" in sys.argv
ROUNDS = 1 if QUICK else 3
N_SINGLE_FULL = 200 if QUICK else 500
N_SINGLE_NORMAL = 1_000 if QUICK else 3_000
N_BATCHED = 10_000 if QUICK else 30_000
N_READ = 50_000 if QUICK else 200_000
BATCH = 100

_INSERT_COLUMNS = (
    "position, stream_id, stream_version, event_type, schema_version, payload, metadata, command_id, "
    "sim_time, recorded_at"
)
_SELECT = (
    "SELECT position, stream_id, stream_version, event_type, schema_version, payload, metadata, sim_time, "
    "recorded_at FROM events WHERE position >= {p} ORDER BY position LIMIT {p}"
)


@register
@dataclass(frozen=True, slots=True)
class BenchPinged(Event):
    robot: str
    count: int
    x: float
    y: float
    tags: tuple[str, ...]


def _event(i: int) -> BenchPinged:
    return BenchPinged("idmind", i, i * 0.5, -i * 0.25, ("a", "b"))


def _payload(i: int) -> str:
    return json.dumps(
        {"robot": "idmind", "count": i, "x": i * 0.5, "y": -i * 0.25, "tags": ["a", "b"]}, separators=(",", ":")
    )


def _row(i: int, stream: str) -> tuple:
    return (i + 1, stream, i + 1, "BenchPinged", 1, _payload(i), "{}", None, None, 0.0)


def rate(n: int, seconds: float) -> float:
    return n / seconds if seconds > 0 else float("inf")


def alternate(*measures):
    """Best of ROUNDS for each measure, run in turn each round (a shared machine's load hits all)."""
    best = [0.0] * len(measures)
    for _ in range(ROUNDS):
        for i, measure in enumerate(measures):
            best[i] = max(best[i], measure())
    return best


# -- amrorch -------------------------------------------------------------------------------------


def ours_append(url: str, n: int, batch: int) -> float:
    with open_store(url) as store:
        start = time.perf_counter()
        for b in range(0, n, batch):
            store.append(f"mission-{b % 7}", [_event(i) for i in range(b, b + batch)], ANY_VERSION)
        return rate(n, time.perf_counter() - start)


def ours_read(url: str) -> float:
    with open_store(url) as store:
        start = time.perf_counter()
        position, total = 1, 0
        while page := store.read_all(position, 10_000):
            total += len(page)
            position = page[-1].position + 1
        return rate(total, time.perf_counter() - start)


# -- raw sqlite3, same table ---------------------------------------------------------------------


def migrated_sqlite(path: Path) -> Path:
    """A SQLite file with the store's schema (its migrations), empty."""
    open_store(f"sqlite:///{path}").close()
    return path


def raw_sqlite_append(path: Path, n: int, batch: int, synchronous: str) -> float:
    conn = sqlite3.connect(path, isolation_level=None)
    conn.execute("PRAGMA journal_mode=WAL")
    conn.execute(f"PRAGMA synchronous={synchronous}")
    sql = f"INSERT INTO events ({_INSERT_COLUMNS}) VALUES (?,?,?,?,?,?,?,?,?,?)"
    start = time.perf_counter()
    for b in range(0, n, batch):
        rows = [_row(i, f"mission-{b % 7}") for i in range(b, b + batch)]
        conn.execute("BEGIN IMMEDIATE")
        if batch == 1:
            conn.execute(sql, rows[0])
        else:
            conn.executemany(sql, rows)
        conn.execute("COMMIT")
    elapsed = time.perf_counter() - start
    conn.close()
    return rate(n, elapsed)


def raw_sqlite_read(path: Path, loads=orjson.loads) -> float:
    conn = sqlite3.connect(path)
    start = time.perf_counter()
    total = 0
    for row in conn.execute(_SELECT.format(p="?"), (1, 10**12)):
        loads(row[5])
        loads(row[6])
        total += 1
    elapsed = time.perf_counter() - start
    conn.close()
    return rate(total, elapsed)


# -- eventsourcing (its SQLite module) -----------------------------------------------------------


@functools.cache
def _es_event_class():
    from eventsourcing.domain import DomainEvent

    @dataclass(frozen=True)
    class EsPinged(DomainEvent):
        robot: str
        count: int
        x: float
        y: float
        tags: list

    return EsPinged


def _es_parts(path: Path):
    from eventsourcing.persistence import DatetimeAsISO, JSONTranscoder, Mapper, UUIDAsHex
    from eventsourcing.sqlite import SQLiteApplicationRecorder, SQLiteDatastore

    datastore = SQLiteDatastore(str(path))
    recorder = SQLiteApplicationRecorder(datastore)
    recorder.create_table()
    transcoder = JSONTranscoder()
    transcoder.register(UUIDAsHex())
    transcoder.register(DatetimeAsISO())
    return _es_event_class(), Mapper(transcoder=transcoder), recorder


def es_append(path: Path, n: int, batch: int) -> float:
    EsPinged, mapper, recorder = _es_parts(path)
    ids = [uuid.UUID(int=k + 1) for k in range(7)]
    versions = [0] * 7
    now = datetime.now(UTC)
    start = time.perf_counter()
    for b in range(0, n, batch):
        k = b % 7
        stored = []
        for i in range(b, b + batch):
            versions[k] += 1
            stored.append(
                mapper.to_stored_event(EsPinged(ids[k], versions[k], now, "idmind", i, i * 0.5, -i * 0.25, ["a", "b"]))
            )
        recorder.insert_events(stored)
    return rate(n, time.perf_counter() - start)


def es_read(path: Path) -> float:
    _EsPinged, mapper, recorder = _es_parts(path)
    start = time.perf_counter()
    position, total = 1, 0
    while page := recorder.select_notifications(position, 10_000):
        for notification in page:
            mapper.to_domain_event(notification)
        total += len(page)
        position = page[-1].id + 1
    return rate(total, time.perf_counter() - start)


# -- PostgreSQL ----------------------------------------------------------------------------------


class Scratch:
    """Scratch databases on a server, each migrated by the store; all dropped at the end."""

    def __init__(self, admin_url: str) -> None:
        self.admin = sa.make_url(admin_url).set(drivername="postgresql+psycopg")
        self.engine = sa.create_engine(self.admin, isolation_level="AUTOCOMMIT")
        self.names: list[str] = []

    def new(self) -> str:
        name = f"amrorch_bench_{uuid.uuid4().hex[:8]}"
        with self.engine.connect() as conn:
            conn.execute(sa.text(f'CREATE DATABASE "{name}"'))
        self.names.append(name)
        url = self.admin.set(database=name).render_as_string(hide_password=False)
        open_store(url).close()
        return url

    def close(self) -> None:
        with self.engine.connect() as conn:
            for name in self.names:
                conn.execute(sa.text(f'DROP DATABASE IF EXISTS "{name}" WITH (FORCE)'))
        self.engine.dispose()


def _conninfo(url: str) -> str:
    return sa.make_url(url).set(drivername="postgresql").render_as_string(hide_password=False)


def raw_pg_append(url: str, n: int, batch: int) -> float:
    import psycopg

    sql = f"INSERT INTO events ({_INSERT_COLUMNS}) VALUES (%s,%s,%s,%s,%s,%s::jsonb,%s::jsonb,%s,%s,%s)"
    with psycopg.connect(_conninfo(url)) as conn, conn.cursor() as cur:
        cur.execute("DELETE FROM events")
        conn.commit()
        start = time.perf_counter()
        for b in range(0, n, batch):
            rows = [_row(i, f"mission-{b % 7}") for i in range(b, b + batch)]
            if batch == 1:
                cur.execute(sql, rows[0])
            else:
                cur.executemany(sql, rows)  # pipelined by psycopg: batched, no COPY
            conn.commit()
        return rate(n, time.perf_counter() - start)


def raw_pg_read(url: str) -> float:
    import psycopg
    from psycopg.types.string import TextLoader

    loads = orjson.loads
    with psycopg.connect(_conninfo(url)) as conn:
        conn.adapters.register_loader("jsonb", TextLoader)
        start = time.perf_counter()
        total = 0
        with conn.cursor() as cur:
            cur.execute(_SELECT.format(p="%s"), (1, 10**12))
            for row in cur:
                loads(row[5])
                loads(row[6])
                total += 1
        return rate(total, time.perf_counter() - start)


def ratio_figure(name: str, ours: float, raw: float, target: float, peer: str) -> None:
    figure(
        name,
        ours,
        "events/s",
        note=f"{ours / raw:.0%} of {peer} at {raw:,.0f}/s",
        at_least=target,
        compare=ours / raw,
        target_unit=f"of {peer}",
    )


def main() -> None:
    configure_logging("warning")
    print(f"# event store benchmark ({'quick' if QUICK else 'full'}), best of {ROUNDS} alternating rounds")
    if not POSTGRESQL_ONLY:
        sqlite_figures()
    postgresql_figures()


def sqlite_figures() -> None:
    with tempfile.TemporaryDirectory() as tmp:
        d = Path(tmp)
        counter = iter(range(10**6))

        def fresh(prefix: str) -> Path:
            return d / f"{prefix}-{next(counter)}.db"

        for sync, n, target in (("NORMAL", N_SINGLE_NORMAL, 0.80), ("FULL", N_SINGLE_FULL, 0.70)):
            ours, raw = alternate(
                lambda sync=sync, n=n: ours_append(f"sqlite:///{fresh('o')}?synchronous={sync}", n, 1),
                lambda sync=sync, n=n: raw_sqlite_append(migrated_sqlite(fresh("r")), n, 1, sync),
            )
            ratio_figure(f"sqlite_append_1_per_txn_{sync.lower()}", ours, raw, target, "raw sqlite3")

        ours_b, raw_b, es_b = alternate(
            lambda: ours_append(f"sqlite:///{fresh('o')}", N_BATCHED, BATCH),
            lambda: raw_sqlite_append(migrated_sqlite(fresh("r")), N_BATCHED, BATCH, "NORMAL"),
            lambda: es_append(fresh("es"), N_BATCHED, BATCH),
        )
        ratio_figure(f"sqlite_append_batch_{BATCH}", ours_b, raw_b, 0.90, "raw sqlite3 executemany")
        figure(f"sqlite_append_batch_{BATCH}_vs_eventsourcing", ours_b / es_b, "x", note=f"eventsourcing {es_b:,.0f}/s")

        read_db = d / "read.db"
        ours_append(f"sqlite:///{read_db}", N_READ, 1000)
        es_db = d / "esread.db"
        es_append(es_db, N_READ, 1000)
        ours_r, raw_r, raw_json, es_r = alternate(
            lambda: ours_read(f"sqlite:///{read_db}"),
            lambda: raw_sqlite_read(read_db),
            lambda: raw_sqlite_read(read_db, json.loads),
            lambda: es_read(es_db),
        )
        ratio_figure("sqlite_read_all_into_events", ours_r, raw_r, 0.90, "raw sqlite3 + orjson")
        figure(
            "sqlite_read_all_vs_raw_json", ours_r / raw_json, "x", note=f"raw sqlite3 + json.loads {raw_json:,.0f}/s"
        )
        figure("sqlite_read_all_vs_eventsourcing", ours_r / es_r, "x", note=f"eventsourcing {es_r:,.0f}/s")


def postgresql_figures() -> None:
    pg = os.environ.get("AMRORCH_BENCH_DATABASE_URL") or os.environ.get("AMRORCH_TEST_DATABASE_URL")
    if not pg:
        print("# postgresql: set AMRORCH_TEST_DATABASE_URL to include it")
        return
    scratch = Scratch(pg)
    try:
        for batch, n, target in ((1, N_SINGLE_NORMAL, 0.80), (BATCH, N_BATCHED, 0.90)):
            ours_url, raw_url = scratch.new(), scratch.new()
            ours, raw = alternate(
                lambda batch=batch, n=n, url=ours_url: _truncated(url, lambda: ours_append(url, n, batch)),
                lambda batch=batch, n=n, url=raw_url: raw_pg_append(url, n, batch),
            )
            name = "postgresql_append_1_per_txn" if batch == 1 else f"postgresql_append_batch_{batch}"
            ratio_figure(name, ours, raw, target, "raw psycopg")
        read_url = scratch.new()
        ours_append(read_url, N_READ // 2, 1000)
        ours_pr, raw_pr = alternate(lambda: ours_read(read_url), lambda: raw_pg_read(read_url))
        ratio_figure("postgresql_read_all_into_events", ours_pr, raw_pr, 0.90, "raw psycopg + orjson")
    finally:
        scratch.close()


def _truncated(url: str, measure) -> float:
    """Run `measure` on an emptied log (each round starts from the same state as the raw peer's)."""
    engine = sa.create_engine(sa.make_url(url).set(drivername="postgresql+psycopg"))
    with engine.begin() as conn:
        conn.execute(sa.text("DELETE FROM events"))
        if sa.inspect(conn).has_table("stream_ends"):
            conn.execute(sa.text("DELETE FROM stream_ends"))
    engine.dispose()
    return measure()


if __name__ == "__main__":
    main()
