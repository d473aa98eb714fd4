"""The on-disk projection: batches with their checkpoint, catch-up == rebuild, crash safety."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import textwrap
import time
from pathlib import Path

import pytest

from orchestrator import events as ev
from orchestrator.errors import ConfigurationError, StoreError
from orchestrator.knowledge.projection import Projection, projection_path, rebuild
from orchestrator.knowledge.sparql import run_query
from orchestrator.knowledge.world import LISTING_1
from orchestrator.store import ANY_VERSION, open_store
from tests.knowledge.histories import append_case_41


def _rows(projection: Projection, query: str) -> list[str]:
    return run_query(projection.store, query, "csv").body.decode().splitlines()[1:]


def _listing_1(projection: Projection) -> dict[str, int]:
    rows = [r.split(",") for r in _rows(projection, LISTING_1.format(component_type="box"))]
    return {loc.rsplit("#", 1)[1]: int(n) for loc, n in rows}


def test_projection_path_is_beside_a_sqlite_file_or_configured(tmp_path, monkeypatch) -> None:
    monkeypatch.delenv("AMRORCH_PROJECTION_PATH", raising=False)
    assert projection_path(f"sqlite:///{tmp_path}/x.db") == Path(f"{tmp_path}/x.db.oxigraph")
    assert projection_path("postgresql://u:p@h/db", tmp_path / "p") == tmp_path / "p"
    monkeypatch.setenv("AMRORCH_PROJECTION_PATH", str(tmp_path / "env"))
    assert projection_path("postgresql://u@h/db") == tmp_path / "env"
    monkeypatch.delenv("AMRORCH_PROJECTION_PATH")
    with pytest.raises(ConfigurationError, match="--projection PATH"):
        projection_path("postgresql://u:secret@h/db")


def test_catch_up_folds_world_and_history_with_checkpoint(store, tmp_path) -> None:
    append_case_41(store)
    with Projection(tmp_path / "p") as projection:
        stats = projection.catch_up(store, batch_size=4)
        assert stats.position == store.last_position() == projection.position()
        assert stats.batches == -(-store.last_position() // 4)
        assert _listing_1(projection) == {"workstation_3": 10, "workstation_2": 15, "workstation_1": 5}
        failures = _rows(
            projection, "SELECT ?f WHERE { ?f a amr:ObjectNotFound ; amr:ofMission ?m . ?m amr:robot on:idmind }"
        )
        assert failures == ["https://w3id.org/amrorch/history/failure/m1/f1"]
        expected = _rows(
            projection, "SELECT ?l WHERE { GRAPH hist:graph\\/world { on:box_1 amr:expectedLocation ?l } }"
        )
        assert expected == []
        again = projection.catch_up(store)
        assert again.events == 0


def test_world_changes_replace_triples_while_history_keeps_every_move(store, tmp_path) -> None:
    for i, where in enumerate(["workstation_1", "warehouse_2", "workstation_3"]):
        store.append("world", [ev.InventoryChanged("box_ws2_01", "box", where)], ANY_VERSION, sim_time=float(i))
    with Projection(tmp_path / "p") as projection:
        projection.catch_up(store, batch_size=2)
        assert _listing_1(projection)["workstation_3"] == 11
        assert _listing_1(projection)["workstation_2"] == 14
        moves = _rows(
            projection,
            "SELECT ?to WHERE { ?e amr:component on:box_ws2_01 ; amr:toLocation ?to ; amr:position ?p } ORDER BY ?p",
        )
        assert [m.rsplit("#", 1)[1] for m in moves] == ["workstation_1", "warehouse_2", "workstation_3"]


def test_world_edits_netted_in_a_batch_equal_folding_event_by_event(store, tmp_path) -> None:
    other = """@prefix on: <http://www.semanticweb.org/idmind#> .
    @prefix amr: <https://w3id.org/amrorch/ontology#> .
    on:bay a on:warehouse . on:idmind amr:batteryLevel 0.5 ."""
    pose = lambda **data: ev.ObservationRecorded("sim", "pose", {"robot": "idmind", **data})  # noqa: E731
    world = [
        pose(x=1.0, y=2.0),
        pose(x=1.5, y=2.5, location="warehouse_1"),
        ev.InventoryChanged("box_1", "box", "workstation_1"),
        ev.InventoryChanged("box_1", "box", None),
        ev.ObservationRecorded("sim", "carrying", {"robot": "idmind", "components": ["box_1", "box_2"]}),
        ev.RobotStatusChanged("idmind", "NonCandidateForMission"),
        pose(x=3.0, y=4.0),
        ev.WorldLoaded("other", other, "d"),
        pose(x=5.0, y=6.0),
        ev.ObservationRecorded("sim", "battery", {"robot": "idmind", "level": 0.25}),
        ev.InventoryChanged("box_9", "box", "bay"),
        ev.InventoryChanged("box_9", "box", "bay"),
        ev.ObservationRecorded("sim", "object_not_found", {"component": "box_9"}),
        ev.WorldLoaded("other", other, "d"),
        ev.ObservationRecorded("sim", "carrying", {"robot": "idmind", "components": ["box_3"]}),
        ev.ObservationRecorded("sim", "docked", {"robot": "idmind", "docked": True}),
        pose(x=7.0, y=8.0),
        ev.InventoryChanged("box_3", "box", "bay"),
        pose(x=9.0, y=8.0),
        ev.InventoryChanged("box_3", "box", "dock"),
        ev.ObservationRecorded("sim", "carrying", {"robot": "idmind", "components": []}),
    ]
    for i, event in enumerate(world):
        store.append("world", [event], ANY_VERSION, sim_time=float(i))
    with Projection(tmp_path / "one-by-one") as one_by_one:
        one_by_one.catch_up(store, batch_size=1)
        expected = one_by_one.nquads()
    for size in (1000, 4, 7):
        with Projection(tmp_path / f"batch-{size}") as batched:
            batched.catch_up(store, batch_size=size)
            assert batched.nquads() == expected, size
    xs = [q for q in expected if "idmind#idmind> <https://w3id.org/amrorch/ontology#xCoordinate>" in q]
    assert [x.split('"')[1] for x in xs] == ["9", "9"]  # the last pose, in the default and the world graph


def test_incremental_catch_up_and_rebuild_give_identical_triples(store, tmp_path) -> None:
    with Projection(tmp_path / "inc") as incremental:
        append_case_41(store, "m1")
        incremental.catch_up(store, batch_size=3)
        append_case_41(store, "m2", t0=30.0)
        incremental.catch_up(store, batch_size=5)
        folded = incremental.nquads()
    stats = rebuild(store, tmp_path / "inc")
    assert stats.position == store.last_position()
    with Projection(tmp_path / "inc") as rebuilt:
        assert rebuilt.nquads() == folded
    rebuild(store, tmp_path / "other", batch_size=1000)
    with Projection(tmp_path / "other") as one_batch:
        assert one_batch.nquads() == folded


def test_a_crash_after_a_batch_neither_skips_nor_double_applies(store, tmp_path) -> None:
    append_case_41(store)
    append_case_41(store, "m2", t0=30.0)

    class Crash(Exception):
        pass

    def crash_after_three(position: int) -> None:
        seen.append(position)
        if len(seen) == 3:
            raise Crash

    seen: list[int] = []
    with Projection(tmp_path / "p") as projection:
        with pytest.raises(Crash):
            projection.catch_up(store, batch_size=4, after_batch=crash_after_three)
        assert projection.position() == seen[-1] == 12
    with Projection(tmp_path / "p") as resumed:
        resumed.catch_up(store, batch_size=4)
        resumed_quads = resumed.nquads()
    rebuild(store, tmp_path / "fresh")
    with Projection(tmp_path / "fresh") as fresh:
        assert fresh.nquads() == resumed_quads


@pytest.mark.slow
def test_a_killed_projector_process_resumes_to_the_same_triples(store, db_url, tmp_path) -> None:
    for i in range(20):
        append_case_41(store, f"m{i}", t0=i * 30.0, ticks=20)
    target = tmp_path / "killed"
    script = textwrap.dedent(f"""
        from orchestrator.knowledge.projection import Projection
        from orchestrator.store import open_store
        store = open_store({db_url!r})
        projection = Projection({str(target)!r})
        projection.catch_up(store, batch_size=7, after_batch=lambda position: print(position, flush=True))
    """)
    child = subprocess.Popen([sys.executable, "-c", script], stdout=subprocess.PIPE, text=True)
    assert child.stdout is not None
    for _ in range(5):
        child.stdout.readline()
    # Killed while it keeps folding: most likely in the middle of a batch's transaction.
    os.kill(child.pid, signal.SIGKILL)
    child.wait(30)
    with Projection(target) as resumed:
        assert 0 < resumed.position() < store.last_position()
        resumed.catch_up(store, batch_size=7)
        resumed_quads = resumed.nquads()
    rebuild(store, tmp_path / "fresh")
    with Projection(tmp_path / "fresh") as fresh:
        assert fresh.nquads() == resumed_quads


def test_unknown_event_types_are_skipped_and_counted(store, tmp_path) -> None:
    from tests.knowledge.test_history import KnowledgeTestUnmapped

    store.append("system", [KnowledgeTestUnmapped("a"), KnowledgeTestUnmapped("b")], ANY_VERSION)
    with Projection(tmp_path / "p") as projection:
        stats = projection.catch_up(store)
        assert stats.skipped == {"KnowledgeTestUnmapped": 2}
        assert projection.position() == store.last_position()


def test_a_projection_ahead_of_its_log_asks_for_a_rebuild(store, tmp_path) -> None:
    append_case_41(store)
    with Projection(tmp_path / "p") as projection:
        projection.catch_up(store)
    with (
        open_store(f"sqlite:///{tmp_path / 'other.db'}") as other,
        Projection(tmp_path / "p") as projection,
        pytest.raises(StoreError, match="projection rebuild"),
    ):
        projection.catch_up(other)


def test_a_batch_already_folded_is_refused(store, tmp_path) -> None:
    with Projection(tmp_path / "p") as projection:
        projection.catch_up(store)
        with pytest.raises(StoreError, match="already folded up to 1"):
            projection.apply_batch(store.read_all(1))


def test_a_projection_held_by_another_process_is_a_clear_error(store, tmp_path) -> None:
    target = tmp_path / "held"
    holder = subprocess.Popen(
        [
            sys.executable,
            "-c",
            f"import pyoxigraph, time; s = pyoxigraph.Store({str(target)!r}); print('ok', flush=True); time.sleep(60)",
        ],
        stdout=subprocess.PIPE,
        text=True,
    )
    try:
        assert holder.stdout is not None and holder.stdout.readline().strip() == "ok"
        with pytest.raises(StoreError, match=f"cannot open the SPARQL projection at {target}"):
            Projection(target)
    finally:
        holder.kill()
        holder.wait(10)


def test_follow_folds_new_events_live_until_stopped(store, tmp_path) -> None:
    import threading

    stop = threading.Event()
    seen: list[int] = []
    with Projection(tmp_path / "p") as projection:
        follower = threading.Thread(
            target=projection.follow, args=(store, stop), kwargs={"idle_timeout": 0.05, "after_batch": seen.append}
        )
        follower.start()
        try:
            append_case_41(store)
            deadline = time.monotonic() + 30
            while projection.position() < store.last_position() and time.monotonic() < deadline:
                time.sleep(0.05)
            assert projection.position() == store.last_position()
        finally:
            stop.set()
            follower.join(10)
        assert not follower.is_alive() and seen == sorted(seen)
        folded = projection.nquads()
    rebuild(store, tmp_path / "fresh")
    with Projection(tmp_path / "fresh") as fresh:
        assert fresh.nquads() == folded


def test_a_projection_written_by_another_mapping_is_refolded(store, tmp_path) -> None:
    from pyoxigraph import Literal, Quad

    from orchestrator.knowledge.projection import CHECKPOINT_GRAPH, projection_format
    from orchestrator.knowledge.terms import amr, hist

    append_case_41(store)
    with Projection(tmp_path / "p") as projection:
        assert projection.catch_up(store).refolded is False
        assert projection.stored_format() == projection_format()
        current = Quad(hist("projection"), amr("projectionFormat"), Literal(projection_format()), CHECKPOINT_GRAPH)
        projection.store.remove(current)
        projection.store.add(Quad(hist("projection"), amr("projectionFormat"), Literal("older"), CHECKPOINT_GRAPH))
        projection.store.add(Quad(hist("stale"), amr("from"), Literal("an older mapping")))
        stats = projection.catch_up(store)
        assert stats.refolded and stats.events == store.last_position()
        refolded = projection.nquads()
    rebuild(store, tmp_path / "fresh")
    with Projection(tmp_path / "fresh") as fresh:
        assert fresh.nquads() == refolded


def test_a_second_world_loaded_replaces_the_world_but_not_the_history(store, tmp_path) -> None:
    from orchestrator.knowledge.world import WorldModel

    other = """@prefix on: <http://www.semanticweb.org/idmind#> .
    @prefix amr: <https://w3id.org/amrorch/ontology#> .
    on:bay a on:warehouse ; amr:xCoordinate 1.0 ; amr:yCoordinate 2.0 .
    [] a on:box ; on:hasLocation on:bay ."""
    append_case_41(store)
    store.append("world", [ev.WorldLoaded("other", other, "d")], ANY_VERSION, sim_time=50.0)
    with Projection(tmp_path / "p") as projection:
        projection.catch_up(store, batch_size=5)
        assert _listing_1(projection) == {"bay": 1}
        assert _rows(projection, "SELECT ?f WHERE { ?f a amr:ObjectNotFound }") == [
            "https://w3id.org/amrorch/history/failure/m1/f1"
        ]
        world = WorldModel.from_projection(projection)
        folded = projection.nquads()
    assert world.triples() == WorldModel.from_store(store).triples()
    assert [loc.name for loc in world.locations()] == ["bay"]
    rebuild(store, tmp_path / "fresh", batch_size=3)
    with Projection(tmp_path / "fresh") as fresh:
        assert fresh.nquads() == folded


# -- large batches: the bulk loader, and crashes between its two steps ------------------------------


def _posed_log(store, missions: int = 6, ticks: int = 12) -> None:
    """Case-4.1 missions whose robot reports a pose each tick: every batch edits (removes) world triples."""
    for m in range(missions):
        append_case_41(store, f"m{m}", t0=m * 40.0, ticks=2)
        for t in range(ticks):
            store.append(
                "robot-idmind",
                [ev.ObservationRecorded("sim", "pose", {"robot": "idmind", "x": m + t / 10, "y": float(t)})],
                ANY_VERSION,
                sim_time=m * 40.0 + 10 + t,
            )


def _without_checkpoint(lines: list[str]) -> list[str]:
    return [q for q in lines if "history/graph/checkpoint>" not in q]


def _reference(store, tmp_path, position: int, history_position: int) -> list[str]:
    """What a store folded to `position`, plus the history of the events up to `history_position`, holds."""
    from pyoxigraph import RdfFormat

    from orchestrator.knowledge.history import event_lines

    with Projection(tmp_path / f"ref-{position}-{history_position}") as ref:
        ref.fold([store.read_all(1, position)])
        extra = [line for r in store.read_all(position + 1, history_position - position) for line in event_lines(r)]
        if extra:
            ref.store.load("\n".join(extra), format=RdfFormat.N_TRIPLES)
        return _without_checkpoint(ref.nquads())


@pytest.mark.parametrize("batch_size", [5, 13, 1000])
def test_bulk_loaded_batches_give_the_same_triples_as_transactions(store, tmp_path, monkeypatch, batch_size) -> None:
    import orchestrator.knowledge.projection as projection_module

    _posed_log(store)
    with Projection(tmp_path / "tx") as transactional:
        transactional.catch_up(store, batch_size=batch_size)
        expected = transactional.nquads()
    monkeypatch.setattr(projection_module, "BULK_MIN_QUADS", 0)
    with Projection(tmp_path / "bulk") as bulk:
        bulk.catch_up(store, batch_size=batch_size)
        assert bulk.checkpoint() == (store.last_position(), store.last_position())
        assert _without_checkpoint(bulk.nquads()) == _without_checkpoint(expected)
    rebuild(store, tmp_path / "bulk", batch_size=batch_size)
    with Projection(tmp_path / "bulk") as rebuilt:
        assert _without_checkpoint(rebuilt.nquads()) == _without_checkpoint(expected)
        assert rebuilt.position() == store.last_position()


class _CrashOnUpdate:
    """A store whose next SPARQL update dies, as the process would between the bulk load and it."""

    def __init__(self, inner) -> None:
        self.inner = inner

    def update(self, text: str) -> None:
        raise OSError("killed between the history and the world edits")

    def __getattr__(self, name: str):
        return getattr(self.inner, name)


def test_a_crash_between_history_and_world_leaves_a_store_that_matches_its_checkpoint(
    store, tmp_path, monkeypatch
) -> None:
    import orchestrator.knowledge.projection as projection_module

    _posed_log(store)
    monkeypatch.setattr(projection_module, "BULK_MIN_QUADS", 0)
    with Projection(tmp_path / "p") as projection:
        projection.catch_up(store, batch_size=20)
        before = projection.position()
        projection.store = _CrashOnUpdate(projection.store)
        for _ in range(2):  # pose batches after the first: each needs the world update
            store.append(
                "robot-idmind", [ev.ObservationRecorded("sim", "pose", {"robot": "idmind", "x": 99.0, "y": 1.0})], -1
            )
        with pytest.raises(StoreError, match="killed between"):
            projection.catch_up(store, batch_size=20)
        projection.store = projection.store.inner
        position, history_position = projection.checkpoint()
        assert (position, history_position) == (before, store.last_position())
        assert _without_checkpoint(projection.nquads()) == _reference(store, tmp_path, position, history_position)
        projection.catch_up(store, batch_size=20)
        resumed = _without_checkpoint(projection.nquads())
    rebuild(store, tmp_path / "fresh")
    with Projection(tmp_path / "fresh") as fresh:
        assert _without_checkpoint(fresh.nquads()) == resumed


@pytest.mark.slow
@pytest.mark.parametrize("delay", [0.0, 0.05, 0.2])
def test_sigkill_mid_batch_leaves_the_store_its_checkpoint_says(store, db_url, tmp_path, delay) -> None:
    """A folding process killed with SIGKILL at some point of a bulk batch: the store equals a clean
    fold to its checkpoint (world) and history checkpoint, and resuming ends at a clean rebuild."""
    _posed_log(store, missions=30, ticks=30)
    target = tmp_path / "killed"
    script = textwrap.dedent(f"""
        import orchestrator.knowledge.projection as projection_module
        from orchestrator.knowledge.projection import Projection
        from orchestrator.store import open_store
        projection_module.BULK_MIN_QUADS = 0
        store = open_store({db_url!r})
        projection = Projection({str(target)!r})
        projection.catch_up(store, batch_size=40, after_batch=lambda position: print(position, flush=True))
    """)
    child = subprocess.Popen([sys.executable, "-c", script], stdout=subprocess.PIPE, text=True)
    assert child.stdout is not None
    for _ in range(4):
        child.stdout.readline()
    time.sleep(delay)
    os.kill(child.pid, signal.SIGKILL)
    child.wait(30)
    with Projection(target) as killed:
        position, history_position = killed.checkpoint()
        assert 0 < position <= history_position < store.last_position()
        assert _without_checkpoint(killed.nquads()) == _reference(store, tmp_path, position, history_position)
        killed.catch_up(store)
        resumed = _without_checkpoint(killed.nquads())
    rebuild(store, tmp_path / "fresh")
    with Projection(tmp_path / "fresh") as fresh:
        assert _without_checkpoint(fresh.nquads()) == resumed


@pytest.mark.parametrize(
    "value", ["a", 'say "hi"', "back\\slash", "line\nbreak", "é ✓", "tab\there", "\x7f", "", "ctl\x01", "m1-o1/x"]
)
def test_the_fast_term_writers_agree_with_quote_and_json(value) -> None:
    import json
    from urllib.parse import quote

    from orchestrator.knowledge.namespaces import HIST
    from orchestrator.knowledge.ntriples import hist, text
    from orchestrator.knowledge.terms import IRI_SAFE

    assert text(value) == json.dumps(value, ensure_ascii=False)
    assert hist(value) == f"<{HIST}{quote(value, safe=IRI_SAFE)}>"
