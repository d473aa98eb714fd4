"""The event kernel: ordering, ties, cancellation, named handlers, snapshots, per-source RNGs,
paced mode, no wall clock in sim/."""

import json
import re
from pathlib import Path

import numpy as np
import pytest

import sim
from sim.kernel import PacedRunner, Scheduler, stable_hash
from sim.statecodec import Reader, SnapshotError


def recording(seed=1):
    s = Scheduler(seed=seed)
    seen = []
    s.register("note", seen.append)
    return s, seen


def test_events_run_in_time_order_and_ties_in_insertion_order():
    s, seen = recording()
    s.schedule(2.0, "note", "c")
    s.schedule(1.0, "note", "a")
    s.schedule(1.0, "note", "b")
    s.schedule(2.0, "note", "d")
    s.run_until(10.0)
    assert seen == ["a", "b", "c", "d"]
    assert s.now == 10.0


def test_clock_is_the_time_of_the_running_event_and_events_can_schedule_more():
    s = Scheduler(seed=1)
    seen = []

    def tick(n):
        seen.append((s.now, n))
        if n < 3:
            s.schedule_in(0.5, "tick", n + 1)

    s.register("tick", tick)
    s.schedule(1.0, "tick", 0)
    s.run_until(1.7)
    assert seen == [(1.0, 0), (1.5, 1)]
    s.run_until(5.0)
    assert seen[-1] == (2.5, 3)


def test_cancelled_events_do_not_run():
    s, seen = recording()
    h = s.schedule(1.0, "note", "x")
    s.schedule(2.0, "note", "y")
    s.cancel(h)
    assert len(s) == 1
    while s.step():
        pass
    assert seen == ["y"] and s.now == 2.0


def test_scheduling_in_the_past_is_rejected():
    s, _ = recording()
    s.run_until(5.0)
    with pytest.raises(ValueError, match="clock is at 5.0"):
        s.schedule(4.0, "note", "late")


def test_queue_entries_are_data_dispatched_by_registered_name():
    s, _ = recording()
    with pytest.raises(ValueError, match="no event handler named 'nope'"):
        s.schedule(1.0, "nope")
    with pytest.raises(ValueError, match="already registered"):
        s.register("note", print)
    for bad in (print, (1, 2), {1: "x"}, float("nan"), np.float32(1.0)):
        with pytest.raises(ValueError, match="args of note"):
            s.schedule(1.0, "note", bad)
    s.schedule(1.0, "note", {"a": [1, 2.5, None, True, "x"]})  # JSON values are fine


def test_a_restored_scheduler_runs_the_same_events_and_draws_the_same_numbers():
    def build():
        s = Scheduler(seed=9)
        seen = []

        def draw(name, n):
            value = float(s.rng(name).random())
            seen.append((s.now, name, n, value))
            if n < 6:
                s.schedule_in(0.25 + value, "draw", name, n + 1)

        s.register("draw", draw)
        return s, seen

    a, seen_a = build()
    for name in ("p", "q", "r"):
        a.schedule(0.5, "draw", name, 0)
    cancelled = a.schedule(1.0, "draw", "x", 0)
    a.cancel(cancelled)
    a.run_until(1.3)
    state = json.loads(json.dumps(a.snapshot()))
    assert all(entry[1] != cancelled.seq for entry in state["queue"])
    b, seen_b = build()
    b.restore(Reader(state))
    assert b.now == a.now and len(b) == len(a)
    a.run_until(10.0)
    b.run_until(10.0)
    done = len(seen_b)
    assert done > 6 and seen_b == seen_a[len(seen_a) - done :]
    assert b.snapshot() == a.snapshot()


def test_a_snapshot_from_inside_an_event_is_refused():
    s = Scheduler(seed=1)
    s.register("peek", s.snapshot)
    s.schedule(1.0, "peek")
    with pytest.raises(RuntimeError, match="between events, not inside the handler 'peek'"):
        s.run_until(2.0)
    assert s.snapshot()["now"] == 1.0


def test_a_scheduler_snapshot_with_an_unknown_handler_or_another_seed_is_refused():
    a, _ = recording(seed=3)
    a.schedule(2.0, "note", "x")
    state = json.loads(json.dumps(a.snapshot()))
    with pytest.raises(SnapshotError, match=r"snapshot.queue\[0\]\[2\]: no event handler named 'note'"):
        Scheduler(seed=3).restore(Reader(state))
    with pytest.raises(SnapshotError, match="snapshot.seed: is 3, this scheduler was built with seed 4"):
        recording(seed=4)[0].restore(Reader(state))
    state["rngs"] = {"x": {"bit_generator": "MT19937", "state": "1", "inc": "1", "has_uint32": 0, "uinteger": 0}}
    with pytest.raises(SnapshotError, match=r"snapshot.rngs.x.bit_generator: is 'MT19937'"):
        recording(seed=3)[0].restore(Reader(state))


def test_rng_per_source_is_reproducible_and_independent_of_other_sources():
    a, b = Scheduler(seed=7), Scheduler(seed=7)
    a.rng("robot/r1").random(100)  # draws elsewhere must not shift operator numbers
    x = a.rng("operator/warehouse_1").random(5)
    y = b.rng("operator/warehouse_1").random(5)
    assert np.array_equal(x, y)
    assert not np.array_equal(x, b.rng("robot/r1").random(5))
    assert not np.array_equal(x, Scheduler(seed=8).rng("operator/warehouse_1").random(5))
    assert a.rng("robot/r1") is a.rng("robot/r1")


def test_stable_hash_does_not_depend_on_the_process():
    # A constant: Python's hash() of a str would differ between processes (PYTHONHASHSEED).
    assert stable_hash("robot/r1") == 862721565


class FakeWall:
    """A scripted clock/sleeper pair standing in for time.monotonic / time.sleep."""

    def __init__(self):
        self.t = 100.0
        self.sleeps = []

    def clock(self):
        return self.t

    def sleep(self, s):
        self.sleeps.append(s)
        self.t += s


def test_paced_runner_sleeps_so_sim_time_tracks_speed_times_real_time():
    s = Scheduler(seed=1)
    seen = []
    s.register("seen", lambda t: seen.append((t, wall.t)))
    for t in (1.0, 2.0, 4.0):
        s.schedule(t, "seen", t)
    wall = FakeWall()
    PacedRunner(s, speed=2.0, clock=wall.clock, sleep=wall.sleep).run_until(6.0)
    assert seen == [(1.0, 100.5), (2.0, 101.0), (4.0, 102.0)]
    assert wall.t == pytest.approx(103.0) and s.now == 6.0


def test_paced_runner_rejects_non_positive_speed():
    with pytest.raises(ValueError, match="speed must be positive"):
        PacedRunner(Scheduler(seed=1), 0.0, clock=lambda: 0.0, sleep=lambda s: None)


def test_sim_package_reads_no_wall_clock_and_no_unseeded_randomness():
    pattern = re.compile(r"time\.time|datetime\.now|\brandom\.|uuid4")
    offenders = []
    for path in sorted(Path(sim.__file__).parent.glob("*.py")):
        for n, line in enumerate(path.read_text().splitlines(), 1):
            code = line.split("#", 1)[0]
            code = re.sub(r"np\.random\.|numpy\.random\.", "", code)
            if pattern.search(code):
                offenders.append(f"{path.name}:{n}: {line.strip()}")
    assert offenders == []


def test_paced_runner_with_the_real_clock_takes_sim_time_over_speed():
    import time

    s = Scheduler(seed=1)
    seen = []
    s.register("seen", lambda: seen.append(time.monotonic()))
    for t in (0.5, 1.0, 1.5):
        s.schedule(t, "seen")
    t0 = time.monotonic()
    PacedRunner(s, speed=10.0, clock=time.monotonic, sleep=time.sleep).run_until(2.0)
    elapsed = time.monotonic() - t0
    assert 0.2 - 0.01 <= elapsed < 1.0
    assert seen[0] - t0 >= 0.05 - 0.01 and len(seen) == 3
