"""A worker's index of the log, checkpointed: a worker that starts folds only what came after the newest
checkpoint, and knows exactly what a worker that folds the whole log knows."""

from __future__ import annotations

import threading
import time

import pytest
import sqlalchemy as sa

from orchestrator.dispatch.book import FleetBook
from orchestrator.events import PolicyConfigured
from orchestrator.knowledge.world import WorldModel
from orchestrator.replay import verify
from orchestrator.runtime.claims import LeasedClaims
from orchestrator.runtime.fleet_index import CHECKPOINT, CheckpointUnreadable, FleetIndex, robot_world, world_at
from orchestrator.runtime.lab_fleet import fleet_names, load_fleet_world, write_fleet_scenario
from orchestrator.runtime.worker import FleetSource, FleetWorker
from orchestrator.service.goals import GoalIn, accept_goal
from orchestrator.store import open_store
from orchestrator.store.checkpoints import CheckpointTable


def _facts(model: WorldModel) -> list[bytes]:
    return sorted(model.facts().splitlines())


def _full_fold(store, through: int) -> FleetIndex:
    index = FleetIndex(FleetBook())
    index.fold([r for r in store.read_all() if r.position <= through])
    return index


def _fleet(tmp_path, store, robots: int = 3) -> FleetSource:
    names = fleet_names(robots)
    load_fleet_world(store, names)
    for k, robot in enumerate(names, start=1):
        order = {"order_id": "o1", "component_type": "box", "component": f"box_ws2_{k:02d}",
                 "destination": "workstation_1"}  # fmt: skip
        accept_goal(store, GoalIn.model_validate({"robot": robot, "mission_id": f"m{k}", "orders": [order]}),
                    PolicyConfigured())  # fmt: skip
    return FleetSource(str(write_fleet_scenario(tmp_path, names)), seed=1)


def _first_worker(store, source, every: int) -> FleetWorker:
    """A world owner that checkpoints its index every `every` positions, run to 20 s and then dead."""
    first = FleetWorker(
        store, source, worker_id="first", claims=LeasedClaims(store, ttl=0.3), pace=0.0, index_checkpoint_every=every
    )
    stop = threading.Event()
    first.heartbeat()
    while first.stats.sim_time < 20.0:
        first.step(stop)
        if first.wall() - first._beat > first.heartbeat_every:
            first.heartbeat()
        first.heartbeat()  # a heartbeat a step: checkpoints come due at the positions, not the wall clock
    time.sleep(0.4)  # it dies: its leases run out
    return first


def _second_worker(store, source) -> tuple[FleetWorker, list[int]]:
    second = FleetWorker(store, source, worker_id="second", claims=LeasedClaims(store, ttl=60), pace=0.0)
    read_from: list[int] = []
    second.loop.readers.insert(0, lambda new: read_from.append(new[0].position))
    return second, read_from


def test_a_worker_starts_from_the_newest_checkpoint_and_knows_what_the_whole_log_says(tmp_path):
    store = open_store(f"sqlite:///{tmp_path / 'log.db'}")
    source = _fleet(tmp_path, store)
    _first_worker(store, source, every=10)
    table = CheckpointTable(store)
    kept = table.positions(CHECKPOINT)
    assert len(kept) >= 3 and kept == sorted(kept, reverse=True)
    second, read_from = _second_worker(store, source)
    second.heartbeat()
    assert read_from[0] == kept[0] + 1, "the worker read the log from the newest checkpoint on, not from 0"
    # What it restored and folded on is what folding the whole log gives, byte for byte.
    assert second.index.encode() == _full_fold(store, second.index.position).encode()
    # A mission taken over folds its world from a checkpoint too: the same world as the log's start gives.
    for robot in fleet_names(3):
        for at in (kept[-1], kept[0], second.index.position):
            expected = WorldModel.from_store(store, at, robots=(robot,))
            assert _facts(world_at(store, at, robot)) == _facts(expected), (robot, at)
    stop = threading.Event()
    while second.drivers or second._to_resume:
        second.step(stop)
        if second.wall() - second._beat > second.heartbeat_every:
            second.heartbeat()
        assert second.stats.sim_time < 3600.0
    assert second.stats.missions_resumed == 3
    ends = [
        r.event_type for r in store.read_all(decode=False) if r.event_type in ("MissionCompleted", "MissionAborted")
    ]
    assert ends == ["MissionCompleted"] * 3
    assert all(report.identical for report in verify(store)), "every mission re-derives, takeover included"
    store.close()


def test_a_damaged_checkpoint_is_passed_over_for_an_older_one_or_the_log_from_its_start(tmp_path):
    store = open_store(f"sqlite:///{tmp_path / 'log.db'}")
    source = _fleet(tmp_path, store)
    _first_worker(store, source, every=10)
    kept = CheckpointTable(store).positions(CHECKPOINT)
    with store.engine.begin() as conn:
        conn.execute(
            sa.text("UPDATE checkpoints SET payload = :junk WHERE position = :p"), {"junk": b"junk", "p": kept[0]}
        )
    second, read_from = _second_worker(store, source)
    second.heartbeat()
    assert read_from[0] == kept[1] + 1
    assert second.index.encode() == _full_fold(store, second.index.position).encode()
    with store.engine.begin() as conn:
        conn.execute(sa.text("UPDATE checkpoints SET payload = :junk"), {"junk": b"\x78\x9c\x03\x00\x00\x00\x00\x01"})
    third, read_from = _second_worker(store, source)
    third.heartbeat()
    assert read_from[0] == 1, "no checkpoint restores: the whole log is folded"
    assert third.index.encode() == _full_fold(store, third.index.position).encode()
    store.close()


def test_an_index_encodes_to_what_it_decodes_from_and_refuses_what_it_cannot_read(tmp_path):
    store = open_store(f"sqlite:///{tmp_path / 'log.db'}")
    source = _fleet(tmp_path, store)
    _first_worker(store, source, every=10**9)  # no checkpoint written: the fold here is the only one
    records = store.read_all()
    half = len(records) // 2
    index = FleetIndex(FleetBook())
    index.fold(records[:half])
    data = index.encode()
    again = FleetIndex.decode(data)
    assert again.encode() == data and again.position == records[half - 1].position
    for robot in fleet_names(3):
        assert _facts(robot_world(data, robot)) == _facts(index.worlds.world(robot))
    assert _facts(robot_world(data, "no_such_robot")) == _facts(index.worlds.base)
    index.fold(records[half:])
    again.fold(records[half:])
    assert again.encode() == index.encode(), "a restored index folds on as the original does"
    for junk in (b"", b"not zlib", __import__("zlib").compress(b'{"format": 0}'), __import__("zlib").compress(b"[]")):
        with pytest.raises(CheckpointUnreadable):
            FleetIndex.decode(junk)
    store.close()


def test_the_checkpoint_table_keeps_the_newest_of_each_name(any_url):
    store = open_store(any_url)
    table = CheckpointTable(store)
    for position in (10, 30, 20, 40, 50):
        table.put("a", position, f"a{position}".encode(), keep=3)
    table.put("b", 5, b"b5", keep=3)
    assert table.positions("a") == [50, 40, 30]
    assert table.positions("a", at_most=45) == [40, 30]
    assert table.get("a", 40) == b"a40" and table.get("a", 20) is None and table.get("b", 5) == b"b5"
    table.put("a", 50, b"again", keep=3)  # the same position again: replaced, not added
    assert table.positions("a") == [50, 40, 30] and table.get("a", 50) == b"again"
    store.close()


def test_the_api_catalogue_starts_from_the_newest_checkpoint_and_names_what_the_whole_log_does(tmp_path, monkeypatch):
    from orchestrator.service.goals import WorldCatalog

    store = open_store(f"sqlite:///{tmp_path / 'log.db'}")
    source = _fleet(tmp_path, store)
    _first_worker(store, source, every=10)
    whole = WorldModel.from_store(store)
    slow = WorldCatalog(whole)
    from_start = WorldModel.from_store
    with monkeypatch.context() as patch:
        patch.setattr(WorldModel, "from_store", classmethod(lambda *a, **k: pytest.fail("folded from the start")))
        assert _facts(world_at(store)) == _facts(whole)
        fast = WorldCatalog.following(store)
    for name in ("locations", "components", "component_types", "robots", "facts", "location_kinds", "coordinates"):
        assert getattr(fast, name) == getattr(slow, name), name
    with store.engine.begin() as conn:
        conn.execute(sa.text("DELETE FROM checkpoints"))
    folded: list[int | None] = []
    with monkeypatch.context() as patch:
        patch.setattr(
            WorldModel,
            "from_store",
            classmethod(lambda cls, s, p=None, robots=None: folded.append(p) or from_start(s, p, robots)),
        )
        assert _facts(world_at(store)) == _facts(whole) and folded == [
            store.last_position()
        ]  # no checkpoint: from the start
    store.close()


def test_the_api_dispatcher_starts_from_the_newest_checkpoint_and_decides_as_from_the_whole_log(tmp_path):
    from orchestrator.dispatch.desk import DispatchDesk
    from orchestrator.runtime.fleet_index import current_book

    store = open_store(f"sqlite:///{tmp_path / 'log.db'}")
    source = _fleet(tmp_path, store)
    _first_worker(store, source, every=10)
    started: list[int] = []

    def start(policy):
        book = current_book(store, policy)
        started.append(book.position)
        return book

    fast, slow = DispatchDesk(store, start=start), DispatchDesk(store)
    fast.catch_up()
    slow.catch_up()
    assert started == [CheckpointTable(store).positions(CHECKPOINT)[0]]
    assert fast.book.position == slow.book.position and fast.book.robots == slow.book.robots
    assert _facts(fast.book.world) == _facts(slow.book.world)
    unfinished = {k: v for k, v in slow.book.missions.items() if not v.finished}
    assert fast.book.missions == unfinished
    order = [{"order_id": "o1", "component_type": "box", "destination": "workstation_1"}]
    assert fast.assign("new", order) == slow.assign("new", order)
    store.close()
