"""Taking over without re-running: the world re-created where the log ends, missions folded from the log.

A run cut at any point -- its world host and mission drivers dropped as if their
process died -- and taken up again from the log alone goes on exactly as the
uninterrupted run: the same events, at the same sim times, in the same order
(the new owner's WorldStarted aside).
"""

from __future__ import annotations

import json
import sqlite3
from collections.abc import Callable

import pytest

from orchestrator.knowledge.bootstrap import ensure_world_loaded
from orchestrator.knowledge.world import WorldModel
from orchestrator.planning.tiered import OptimalFirst
from orchestrator.runtime.cases import CaseStudy, case_4_1, case_4_2
from orchestrator.runtime.fold import fold_mission, mission_log
from orchestrator.runtime.lockstep import Lockstep
from orchestrator.runtime.scripts import Script
from orchestrator.runtime.world_host import WorldHost, WorldSettings
from orchestrator.store import open_store
from orchestrator.vocabulary import SIMULATION_STREAM
from sim.scenario import load_scenario


def _run(
    case: CaseStudy,
    url: str,
    cuts: tuple[float, ...] = (),
    settings: WorldSettings | None = None,
    damage: Callable[[str], None] | None = None,
) -> list[str]:
    """The log of `case` run in lockstep, taken over from the log at each sim time of `cuts` (after
    `damage(url)`, when given)."""
    with open_store(url) as store:
        ensure_world_loaded(store)
        scenario = load_scenario(case.scenario)
        script = Script(case.inputs, case.responders)  # the outside world: it does not die with the orchestrator
        world = WorldHost.start(store, scenario, case.seed, pace=0.0, source=case.scenario, settings=settings)
        loop = Lockstep(store, world, tick_period=case.policy.tick_period, script=script)
        loop.start_mission(case.mission_id, case.robot, case.orders, case.policy)
        for cut in cuts:
            loop.run(until=lambda loop=loop, cut=cut: loop.now > cut or not loop.drivers)
            if not loop.drivers:
                break
            now = loop.now
            # The process dies: its world, its drivers and what it had read are gone.
            if damage is not None:
                damage(url)
            world = WorldHost.resume(store, scenario, pace=0.0, source=case.scenario, settings=settings)
            loop = Lockstep(store, world, tick_period=case.policy.tick_period, script=script)
            loop.now = now
            records = store.read_all()
            log = mission_log(records, case.mission_id)
            start = WorldModel.from_store(store, log.ticks[0].inputs_through, robots=(case.robot,))
            result = fold_mission(
                records, case.mission_id, log=log, world=start,
                live_planner=OptimalFirst(),
            )  # fmt: skip
            assert result.identical, result.divergence.describe()
            assert result.driver is not None
            result.driver.carry_on_at(now, case.policy.tick_period)
            loop.add(result.driver)
        loop.run()
        records = [r for r in store.read_all(decode=False) if r.stream_id != SIMULATION_STREAM]
        # Positions shift by the new owners' WorldStarted events: name a position by its rank among the rest.
        rank = {r.position: n for n, r in enumerate(records, start=1)}
        out = []
        for r in records:
            payload = {k: v for k, v in r.payload.items() if k != "wall_time"}
            if "inputs_through" in payload:
                payload["inputs_through"] = max(
                    (n for p, n in rank.items() if p <= payload["inputs_through"]), default=0
                )
            out.append(json.dumps([r.stream_id, r.event_type, payload, r.sim_time]))
        return out


SNAPSHOTS = {
    "no snapshot": WorldSettings(snapshot_every=1e9),  # re-run from the world's start
    "snapshots": WorldSettings(snapshot_every=3.0),  # restore the latest, re-run what came after it
    "snapshot at the cut": WorldSettings(snapshot_every=0.05),  # one every step: nothing to re-run
}


@pytest.mark.parametrize("settings", list(SNAPSHOTS.values()), ids=list(SNAPSHOTS))
@pytest.mark.parametrize("case", [case_4_1, case_4_2], ids=["4.1", "4.2"])
def test_a_run_taken_over_at_three_points_logs_what_the_uninterrupted_run_logs(case, settings, tmp_path):
    whole = _run(case(), f"sqlite:///{tmp_path / 'whole.db'}", settings=SNAPSHOTS["no snapshot"])
    # Cuts mid-undock, mid-navigation (before 4.2's wall moves) and while an operator loads.
    cut = _run(case(), f"sqlite:///{tmp_path / 'cut.db'}", cuts=(1.05, 9.95, 40.0), settings=settings)
    assert len(cut) == len(whole)
    first = next((i for i, (a, b) in enumerate(zip(whole, cut)) if a != b), None)
    assert first is None, f"the taken-over run parts at event {first}: {whole[first]} vs {cut[first]}"


def _damage_snapshots(newest: int) -> Callable[[str], None]:
    """Make the `newest` latest WorldSnapshots of a SQLite log unrestorable, as a bug of the code that
    wrote them would (their state no longer unpacks)."""

    def damage(url: str) -> None:
        with sqlite3.connect(url.removeprefix("sqlite:///")) as db:
            rows = db.execute(
                "SELECT position, payload FROM events WHERE event_type = 'WorldSnapshot' ORDER BY position DESC LIMIT ?",
                (newest,),
            ).fetchall()
            for position, payload in rows:
                value = json.loads(payload)
                value["state"] = {"encoding": "zlib+base64", "data": "not a snapshot"}
                db.execute("UPDATE events SET payload = ? WHERE position = ?", (json.dumps(value), position))

    return damage


@pytest.mark.parametrize("newest", [1, 1000], ids=["the latest snapshot", "every snapshot"])
def test_a_snapshot_that_does_not_restore_is_passed_over_for_the_one_before_it(newest, tmp_path):
    settings = WorldSettings(snapshot_every=3.0)
    whole = _run(case_4_1(), f"sqlite:///{tmp_path / 'whole.db'}", settings=settings)
    url = f"sqlite:///{tmp_path / 'cut.db'}"
    cut = _run(case_4_1(), url, cuts=(9.95, 40.0), settings=settings, damage=_damage_snapshots(newest))
    assert cut == whole  # the older snapshot (or the world's start), re-run to the cut, is the same world
    with open_store(url) as store:
        simulation = store.read_stream(SIMULATION_STREAM)
    snapshots = [r.position for r in simulation if r.event_type == "WorldSnapshot"]
    origin, *taken = [r for r in simulation if r.event_type == "WorldStarted"]
    assert len(taken) == 2
    for t in taken:
        before = [p for p in snapshots if p < t.position]
        expected = before[-2] if newest == 1 else origin.position
        assert t.event.restored_from == expected


def test_the_new_world_owner_records_where_it_took_up_the_world(tmp_path):
    url = f"sqlite:///{tmp_path / 'cut.db'}"
    _run(case_4_1(), url, cuts=(20.0,))
    with open_store(url) as store:
        started = [r for r in store.read_stream(SIMULATION_STREAM) if r.event_type == "WorldStarted"]
    assert [s.event.restored_from for s in started] == [None, started[0].position]
    with open_store(url) as store:
        before = [r for r in store.read_all(1, started[1].position - 1) if r.stream_id.startswith("robot-")]
    # The simulation is taken up where the world last reported (the missions' clock went on to the cut).
    assert started[1].sim_time == before[-1].sim_time and started[1].sim_time <= 20.1


def test_a_new_owner_restores_the_latest_snapshot_and_reads_only_the_log_after_it(tmp_path):
    url = f"sqlite:///{tmp_path / 'cut.db'}"
    _run(case_4_1(), url, cuts=(20.0,), settings=WorldSettings(snapshot_every=3.0))
    with open_store(url) as store:
        simulation = store.read_stream(SIMULATION_STREAM)
    snapshots = [r for r in simulation if r.event_type == "WorldSnapshot"]
    (origin, taken) = [r for r in simulation if r.event_type == "WorldStarted"]
    before = [s for s in snapshots if s.position < taken.position]
    # Snapshots every 3 s up to the cut, and the new owner took up the latest of them.
    assert len(before) >= 6 and all(b.sim_time - a.sim_time < 3.1 for a, b in zip(before, before[1:]))
    assert taken.event.restored_from == before[-1].position and taken.event.seed == origin.event.seed
    state = before[-1].event.state
    assert state["encoding"] == "zlib+base64" and len(state["data"]) < state["bytes"]


def _not_taken_up(store) -> list[str]:
    records = store.read_all(decode=False)
    answered = {r.payload["action_id"] for r in records if r.event_type in ("ActionAccepted", "ActionEnded")}
    return [
        r.payload["action_id"]
        for r in records
        if r.event_type == "ActionStarted" and r.payload["action_id"] not in answered
    ]


def test_a_command_the_last_owner_never_took_up_is_taken_up_by_the_next(tmp_path):
    # The owner stopped between a mission's command and its own next step: the new owner takes it up
    # (before, it read past it, and the robot stood still until the mission's sim time ran out).
    case = case_4_1()
    with open_store(f"sqlite:///{tmp_path / 'cut.db'}") as store:
        ensure_world_loaded(store)
        scenario = load_scenario(case.scenario)
        world = WorldHost.start(store, scenario, case.seed, pace=0.0, source=case.scenario)
        loop = Lockstep(store, world, tick_period=case.policy.tick_period, script=Script(case.inputs, case.responders))
        loop.start_mission(case.mission_id, case.robot, case.orders, case.policy)
        loop.run(until=lambda: bool(_not_taken_up(store)) or not loop.drivers)
        (command,) = _not_taken_up(store)
        WorldHost.resume(store, scenario, pace=0.0, source=case.scenario)
        assert _not_taken_up(store) == []
        records = store.read_all(decode=False)
        accepted = [r for r in records if r.event_type == "ActionAccepted" and r.payload["action_id"] == command]
        taken = [r for r in records if r.event_type == "WorldStarted"][-1]
        assert len(accepted) == 1 and accepted[0].position > taken.position
