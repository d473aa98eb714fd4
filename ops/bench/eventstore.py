"""Event-store throughput, side by side with the raw driver (ceiling) and the `eventsourcing` library.

One line per figure: `name: value unit`, each the best of 3 rounds. SQLite runs on files in a temporary
folder (WAL); PostgreSQL runs when AMRORCH_TEST_DATABASE_URL (or
AMRORCH_BENCH_DATABASE_URL) is set, on a scratch database it creates and drops.
Usage: python ops/bench/eventstore.py [--quick]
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

import sqlalchemy as sa

from orchestrator.events import Event, register
from orchestrator.log import configure_logging
from orchestrator.store import ANY_VERSION, open_store

QUICK = "--quick" in sys.argv
N_SINGLE_FULL = 300 if QUICK else 1_000
N_SINGLE_NORMAL = 1_000 if QUICK else 5_000
N_BATCHED = 10_000 if QUICK else 50_000
N_READ = 50_000 if QUICK else 200_000
BATCH = 100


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
        {"robot": "idmind", "count": i, "x": i * 0.5, "y": -i * 0.25, "tags": ["a", "b"]},
        separators=(",", ":"),
    )


def line(name: str, value: float, unit: str, note: str = "") -> None:
    print(f"{name}: {value:,.0f} {unit}" + (f"  ({note})" if note else ""), flush=True)


def rate(n: int, seconds: float) -> float:
    return n / seconds if seconds > 0 else float("inf")


ROUNDS = 1 if QUICK else 3


def best(measure, *paths_and_args):
    """Best of ROUNDS runs (fresh files each round): throughput on a shared machine is noisy."""
    results = []
    for r in range(ROUNDS):
        args = [
            a.with_name(f"{a.stem}-{r}{a.suffix}")
            if isinstance(a, Path)
            else a.replace(".db", f"-{r}.db")
            if isinstance(a, str) and a.startswith("sqlite")
            else a
            for a in paths_and_args
        ]
        results.append(measure(*args))
    return max(results)


# -- amrorch -------------------------------------------------------------------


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
        while True:
            page = store.read_all(position, 10_000)
            if not page:
                break
            total += len(page)
            position = page[-1].position + 1
        return rate(total, time.perf_counter() - start)


# -- raw sqlite3 -----------------------------------------------------------------

_RAW_SCHEMA = (
    "CREATE TABLE events (position INTEGER PRIMARY KEY, stream_id TEXT NOT NULL, "
    "stream_version INTEGER NOT NULL, event_type TEXT NOT NULL, schema_version INTEGER NOT NULL, "
    "payload TEXT NOT NULL, metadata TEXT NOT NULL, command_id TEXT, sim_time REAL, "
    "recorded_at REAL NOT NULL, UNIQUE (stream_id, stream_version))"
)


def raw_sqlite_append(path: Path, n: int, batch: int, synchronous: str) -> float:
    conn = sqlite3.connect(path, isolation_level=None)
    conn.execute("PRAGMA journal_mode=WAL")
    conn.execute(f"PRAGMA synchronous={synchronous}")
    conn.execute(_RAW_SCHEMA)
    sql = "INSERT INTO events VALUES (?,?,?,?,?,?,?,?,?,?)"
    start = time.perf_counter()
    for b in range(0, n, batch):
        rows = [
            (i + 1, f"mission-{b % 7}", i + 1, "BenchPinged", 1, _payload(i), "{}", None, None, 0.0)
            for i in range(b, b + batch)
        ]
        conn.execute("BEGIN IMMEDIATE")
        conn.executemany(sql, rows)
        conn.execute("COMMIT")
    elapsed = time.perf_counter() - start
    conn.close()
    return rate(n, elapsed)


def raw_sqlite_read(path: Path) -> float:
    conn = sqlite3.connect(path)
    start = time.perf_counter()
    total = 0
    loads = json.loads
    for row in conn.execute(
        "SELECT position, stream_id, stream_version, event_type, "
        "schema_version, payload, metadata, sim_time, recorded_at "
        "FROM events ORDER BY position"
    ):
        loads(row[5])
        loads(row[6])
        total += 1
    elapsed = time.perf_counter() - start
    conn.close()
    return rate(total, elapsed)


# -- eventsourcing (its SQLite module) ------------------------------------------------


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

    EsPinged = _es_event_class()
    datastore = SQLiteDatastore(str(path))
    recorder = SQLiteApplicationRecorder(datastore)
    recorder.create_table()
    transcoder = JSONTranscoder()
    transcoder.register(UUIDAsHex())
    transcoder.register(DatetimeAsISO())
    return EsPinged, Mapper(transcoder=transcoder), recorder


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
    while True:
        page = recorder.select_notifications(position, 10_000)
        if not page:
            break
        for notification in page:
            mapper.to_domain_event(notification)
        total += len(page)
        position = page[-1].id + 1
    return rate(total, time.perf_counter() - start)


# -- PostgreSQL ---------------------------------------------------------------------


def pg_scratch(admin_url: str):
    admin = sa.make_url(admin_url).set(drivername="postgresql+psycopg")
    name = f"amrorch_bench_{uuid.uuid4().hex[:8]}"
    engine = sa.create_engine(admin, isolation_level="AUTOCOMMIT")
    with engine.connect() as conn:
        conn.execute(sa.text(f'CREATE DATABASE "{name}"'))
    return engine, name, admin.set(database=name).render_as_string(hide_password=False)


def raw_pg_append(url: str, n: int, batch: int) -> float:
    import psycopg

    conninfo = sa.make_url(url).set(drivername="postgresql").render_as_string(hide_password=False)
    with psycopg.connect(conninfo) as conn:
        conn.execute(
            "CREATE TABLE raw_events (position bigint PRIMARY KEY, stream_id varchar(200), "
            "stream_version int, event_type varchar(100), schema_version int, payload jsonb, "
            "metadata jsonb, command_id varchar(200), sim_time float8, recorded_at float8, "
            "UNIQUE (stream_id, stream_version))"
        )
        conn.commit()
        start = time.perf_counter()
        with conn.cursor() as cur:
            for b in range(0, n, batch):
                rows = [
                    (i + 1, f"mission-{b % 7}", i + 1, "BenchPinged", 1, _payload(i), "{}", None, None, 0.0)
                    for i in range(b, b + batch)
                ]
                cur.executemany("INSERT INTO raw_events VALUES (%s,%s,%s,%s,%s,%s::jsonb,%s::jsonb,%s,%s,%s)", rows)
                conn.commit()
        return rate(n, time.perf_counter() - start)


def raw_pg_read(url: str) -> float:
    import psycopg

    conninfo = sa.make_url(url).set(drivername="postgresql").render_as_string(hide_password=False)
    with psycopg.connect(conninfo) as conn:
        start = time.perf_counter()
        total = 0
        with conn.cursor() as cur:
            cur.execute(
                "SELECT position, stream_id, stream_version, event_type, schema_version, "
                "payload, metadata, sim_time, recorded_at FROM events ORDER BY position"
            )
            for _ in cur:
                total += 1
        return rate(total, time.perf_counter() - start)


def main() -> None:
    configure_logging("warning")
    with tempfile.TemporaryDirectory() as tmp:
        d = Path(tmp)
        print(f"# event store benchmark ({'quick' if QUICK else 'full'}), events/s unless noted")
        for sync, n in (("FULL", N_SINGLE_FULL), ("NORMAL", N_SINGLE_NORMAL)):
            ours = best(ours_append, f"sqlite:///{d / f'o1{sync}.db'}?synchronous={sync}", n, 1)
            raw = best(raw_sqlite_append, d / f"r1{sync}.db", n, 1, sync)
            line(f"sqlite append 1/txn synchronous={sync} amrorch", ours, "events/s", f"{ours / raw:.0%} of raw")
            line(f"sqlite append 1/txn synchronous={sync} raw sqlite3", raw, "events/s")
        es1 = best(es_append, d / "es1.db", N_SINGLE_NORMAL, 1)
        line("sqlite append 1/txn eventsourcing (its default pragmas)", es1, "events/s")

        ours_b = best(ours_append, f"sqlite:///{d / 'ob.db'}", N_BATCHED, BATCH)
        raw_b = best(raw_sqlite_append, d / "rb.db", N_BATCHED, BATCH, "NORMAL")
        es_b = best(es_append, d / "esb.db", N_BATCHED, BATCH)
        line(
            f"sqlite append batch={BATCH} amrorch",
            ours_b,
            "events/s",
            f"{ours_b / raw_b:.0%} of raw, {ours_b / es_b:.1f}x eventsourcing",
        )
        line(f"sqlite append batch={BATCH} raw sqlite3 executemany", raw_b, "events/s")
        line(f"sqlite append batch={BATCH} eventsourcing", es_b, "events/s")

        ours_append(f"sqlite:///{d / 'read.db'}", N_READ, 1000)
        raw_sqlite_append(d / "rread.db", N_READ, 1000, "NORMAL")
        es_append(d / "esread.db", N_READ, 1000)
        ours_r = max(ours_read(f"sqlite:///{d / 'read.db'}") for _ in range(ROUNDS))
        raw_r = max(raw_sqlite_read(d / "rread.db") for _ in range(ROUNDS))
        es_r = max(es_read(d / "esread.db") for _ in range(ROUNDS))
        line(
            "sqlite read-all decoded into event objects amrorch",
            ours_r,
            "events/s",
            f"{ours_r / raw_r:.0%} of raw, {ours_r / es_r:.1f}x eventsourcing",
        )
        line("sqlite read-all raw sqlite3 + json.loads", raw_r, "rows/s")
        line("sqlite read-all eventsourcing decoded", es_r, "events/s")

    pg = os.environ.get("AMRORCH_BENCH_DATABASE_URL") or os.environ.get("AMRORCH_TEST_DATABASE_URL")
    if not pg:
        print("# postgresql: set AMRORCH_TEST_DATABASE_URL to include it")
        return
    engine, name, url = pg_scratch(pg)
    try:
        ours1 = ours_append(url, N_SINGLE_NORMAL, 1)
        raw1 = raw_pg_append(url, N_SINGLE_NORMAL, 1)
        line("postgresql append 1/txn amrorch", ours1, "events/s", f"{ours1 / raw1:.0%} of raw")
        line("postgresql append 1/txn raw psycopg", raw1, "events/s")
        oursb = ours_append(url, N_BATCHED, BATCH)
        with sa.create_engine(sa.make_url(url).set(drivername="postgresql+psycopg")).begin() as c:
            c.execute(sa.text("DROP TABLE raw_events"))
        rawb = raw_pg_append(url, N_BATCHED, BATCH)
        line(f"postgresql append batch={BATCH} amrorch", oursb, "events/s", f"{oursb / rawb:.0%} of raw")
        line(f"postgresql append batch={BATCH} raw psycopg executemany", rawb, "events/s")
        ours_pr = ours_read(url)
        raw_pr = raw_pg_read(url)
        line(
            "postgresql read-all decoded into event objects amrorch",
            ours_pr,
            "events/s",
            f"{ours_pr / raw_pr:.0%} of raw",
        )
        line("postgresql read-all raw psycopg (jsonb parsed by the driver)", raw_pr, "rows/s")
        print("# eventsourcing's PostgreSQL module needs psycopg_pool; the issue compares its SQLite module")
    finally:
        with engine.connect() as conn:
            conn.execute(sa.text(f'DROP DATABASE IF EXISTS "{name}" WITH (FORCE)'))
        engine.dispose()


if __name__ == "__main__":
    main()
