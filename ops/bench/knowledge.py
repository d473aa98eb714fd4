"""Benchmark of the SPARQL projection: fold throughput, Listing 1 and a history aggregate at 1M triples.

Prints one line per figure (`figures.py`, with targets). The fold's peer is RocksDB's own write
path in the same run: the same batches' N-Quads, rendered beforehand, written by pyoxigraph's
transactional `load` and by its bulk loader (what the fold uses for large batches), in µs per
quad; the fold's figure says how close it gets to the bulk path. The query peer is rdflib
answering the same two queries over a 100k-triple subset, beside pyoxigraph over that subset.
The history is synthetic but shaped like the case studies (missions with plans, ticks,
actions, failures of the taxonomy, diagnoses, recoveries).
Run: .venv/bin/python ops/bench/knowledge.py [--missions N]
"""

from __future__ import annotations

import argparse
import random
import statistics
import sys
import tempfile
import time
from pathlib import Path

import rdflib
from pyoxigraph import DefaultGraph, RdfFormat, Store

sys.path.insert(0, str(Path(__file__).resolve().parent))
from figures import figure

from orchestrator import events as ev
from orchestrator.knowledge.history import event_lines, event_triples
from orchestrator.knowledge.namespaces import PREFIXES
from orchestrator.knowledge.projection import Projection
from orchestrator.knowledge.world import LISTING_1, lab_world_event
from orchestrator.store import NewEvent, RecordedEvent, open_store

ROOT = Path(__file__).resolve().parents[2]
AGGREGATE = (ROOT / "docs" / "queries" / "failures-by-kind-and-robot.rq").read_text()
LISTING = LISTING_1.format(component_type="box")
KINDS = (
    "ObjectNotFound",
    "Stockouts",
    "PathPlanningProblem",
    "CollisionWithMovableObject",
    "CollisionWithFixedObject",
    "LocalizationFailures",
    "SchedulingFailures",
    "PerceptionFailures",
    "MechanicalError",
    "SoftwareError",
)
ROBOTS = tuple(f"robot_{i}" for i in range(5))
STRATEGIES = ("RepeatLastAction", "ChangeForEquivalentTask", "RemoveFailureTask", "IgnoreFailure", "CallHelp")


def mission_events(rng: random.Random, n: int, t0: float, poses: bool = False) -> list[tuple[str, float, ev.Event]]:
    """One mission: goal, plan, dispatch, ticks and actions, sometimes a failure and its recovery;
    with `poses`, the robot's pose observed at each tick, as the simulator reports it."""
    m, robot = f"m{n}", rng.choice(ROBOTS)
    stream = f"mission-{m}"
    plan = (
        ("undock", robot),
        ("move_base", robot, "dock", "warehouse_1"),
        ("wait_until_loading", robot, "warehouse_1", "box_1"),
        ("move_base", robot, "warehouse_1", "workstation_1"),
        ("wait_until_unload", robot, "workstation_1", "box_1"),
        ("dock", robot),
    )
    out: list[tuple[str, float, ev.Event]] = []
    t = t0

    def put(event: ev.Event, dt: float = 0.1, s: str = stream) -> None:
        nonlocal t
        t += dt
        out.append((s, t, event))

    put(
        ev.GoalAccepted(
            m,
            robot,
            (
                {
                    "order_id": f"{m}-o1",
                    "component_type": "box",
                    "destination": "workstation_1",
                    "quantity": 1,
                    "priority": "High",
                    "time_constraint": "Tight",
                },
            ),
        )
    )
    put(ev.PlanProduced(m, "p1", plan, 6.0, "fast-downward", "24.06", 0.05, "h"))
    put(ev.TreeDispatched(m, "p1", "<root/>"))
    tick = 0
    for action in plan:
        put(ev.ActionStarted(m, robot, action[0], action[1:]))
        for _ in range(5):
            tick += 1
            put(ev.TreeTicked(m, tick, 9, (("root/seq", "RUNNING", "RUNNING"),)))
            if poses:
                put(
                    ev.ObservationRecorded(
                        "sim",
                        "pose",
                        {
                            "robot": robot,
                            "x": round(rng.uniform(0, 20), 3),
                            "y": round(rng.uniform(0, 10), 3),
                            "theta": 0.0,
                            "battery": 0.9,
                            "docked": False,
                            "localised": True,
                        },
                    ),
                    0.0,
                    f"robot-{robot}",
                )
        put(ev.ActionFinished(m, robot, action[0], action[1:], "SUCCESS"))
    if rng.random() < 0.5:
        kind = rng.choice(KINDS)
        put(ev.FailureDetected(m, "f1", "plan_monitor", plan[1], "symptom", kind))
        put(ev.FailureDiagnosed(m, "f1", kind, ("InaccurateInventory",), "narrative", "High", "Tight", "Available"))
        put(ev.RecoveryDecided(m, "f1", rng.choice(STRATEGIES), "t1-r1"))
        put(ev.PlanProduced(m, "p2", plan, 6.0, "fast-downward", "24.06", 0.05, "h2"))
        put(ev.PlanAdapted(m, "p1", "p2", "f1"))
    put(ev.MissionCompleted(m, ("box_1",)))
    return out


def synthetic_log(missions: int, seed: int = 7, poses: bool = False) -> list[RecordedEvent]:
    """The lab world then `missions` missions, as recorded events with positions."""
    rng = random.Random(seed)
    raw: list[tuple[str, float, ev.Event]] = [("world", 0.0, lab_world_event())]
    for n in range(missions):
        raw.extend(mission_events(rng, n, n * 60.0, poses))
    return [RecordedEvent(i + 1, s, 1, type(e).event_type, 1, {}, {}, t, 0.0, e) for i, (s, t, e) in enumerate(raw)]


BATCH = 5000


def fold(target: Path, log: list[RecordedEvent], batch: int = BATCH) -> tuple[Projection, float]:
    projection = Projection(target)
    started = time.perf_counter()
    projection.fold(log[i : i + batch] for i in range(0, len(log), batch))
    projection.flush()
    return projection, time.perf_counter() - started


def write_path_costs(work: Path, log: list[RecordedEvent], batch: int = BATCH) -> tuple[float, float, int]:
    """(transactional load, bulk load) in µs per quad for the log's history batches, pre-rendered
    (the ontology and world edits left out: pure insertion), and the quads written."""
    texts = ["\n".join(line for r in log[i : i + batch] for line in event_lines(r)) for i in range(0, len(log), batch)]
    costs = []
    quads = 0
    for name, method in (("tx", "load"), ("bulk", "bulk_load")):
        store = Store(str(work / f"writepath-{name}"))
        started = time.perf_counter()
        for text in texts:
            getattr(store, method)(text, format=RdfFormat.N_TRIPLES, lenient=True)
        store.flush()
        costs.append(time.perf_counter() - started)
        quads = len(store)
        del store
    return costs[0] / quads * 1e6, costs[1] / quads * 1e6, quads


def best_ms(fn, repeat: int) -> tuple[float, float]:
    """(best, median) wall time of `repeat` runs after a warm-up; best is the least
    disturbed by the other processes on a shared machine (timeit's advice)."""
    fn()
    times = []
    for _ in range(repeat):
        started = time.perf_counter()
        fn()
        times.append((time.perf_counter() - started) * 1000)
    return min(times), statistics.median(times)


def oxigraph_query(projection: Projection, text: str):
    return lambda: list(projection.store.query(text, prefixes=PREFIXES))


def main() -> None:
    parser = argparse.ArgumentParser()
    parser.add_argument(
        "--missions", type=int, default=2700, help="missions of synthetic history (2700: about 1M triples)"
    )
    parser.add_argument("--quick", action="store_true", help="27 missions (about 10k triples)")
    args = parser.parse_args()
    if args.quick:
        args.missions = 27
    log = synthetic_log(args.missions)
    with tempfile.TemporaryDirectory() as tmp:
        work = Path(tmp)
        tx_cost, bulk_cost, written = write_path_costs(work, log)
        figure("rocksdb_transaction_write_cost", tx_cost, "us/quad", note=f"pyoxigraph load, {written} quads")
        figure("rocksdb_bulk_write_cost", bulk_cost, "us/quad", note="pyoxigraph bulk_load, the same batches")
        projection, seconds = fold(work / "full", log)
        triples = len(projection.store)
        per_quad = seconds / triples * 1e6
        figure(
            "projection_fold_throughput",
            len(log) / seconds,
            "events/s",
            note=f"{len(log)} events, {triples} triples, {per_quad:.1f} us/quad = "
            f"{bulk_cost / per_quad:.0%} of the bulk write path's speed",
            at_least=20_000,
        )

        # The case-study logs are mostly pose observations, each a world edit (remove and add x, y).
        posed = synthetic_log(max(1, args.missions // 3), poses=True)
        with_poses, posed_seconds = fold(work / "poses", posed)
        figure(
            "projection_fold_throughput_with_poses",
            len(posed) / posed_seconds,
            "events/s",
            note=f"{len(posed)} events, a pose observation per tick, {len(with_poses.store)} triples",
            at_least=15_000,
        )
        with_poses.close()

        sample = log[: min(len(log), 20000)]
        with open_store(f"sqlite:///{work / 'log.db'}") as store:
            for i in range(0, len(sample), 500):
                chunk = sample[i : i + 500]
                for s in dict.fromkeys(r.stream_id for r in chunk):
                    store.append(s, [NewEvent(r.event, r.sim_time) for r in chunk if r.stream_id == s], -1)
            with Projection(work / "from-log") as from_log:
                started = time.perf_counter()
                from_log.catch_up(store)
                catch_up = time.perf_counter() - started
        figure(
            "projection_catch_up_throughput",
            len(sample) / catch_up,
            "events/s",
            note=f"read from SQLite and folded, {len(sample)} events",
        )

        best, median = best_ms(oxigraph_query(projection, LISTING), 50)
        figure(f"listing_1_latency_at_{triples // 1000}k_triples", best, "ms", note=f"median {median:.2f}", at_most=10)
        best, median = best_ms(oxigraph_query(projection, AGGREGATE), 10)
        figure(f"history_aggregate_at_{triples // 1000}k_triples", best, "ms", note=f"median {median:.1f}", at_most=300)

        subset, count = [], 0
        for recorded in log:
            subset.append(recorded)
            count += len(event_triples(recorded))
            if count >= 100_000:
                break
        small, _ = fold(work / "subset", subset)
        graph = rdflib.Graph()
        for quad in small.store.quads_for_pattern(None, None, None, DefaultGraph()):
            graph.add(tuple(_rdflib(term) for term in (quad.subject, quad.predicate, quad.object)))
        print(f"subset_triples: {len(graph)} triples")
        for name, text in (("listing_1", LISTING), ("history_aggregate", AGGREGATE)):
            ox, _ = best_ms(oxigraph_query(small, text), 30)
            lib, _ = best_ms(lambda text=text: list(graph.query(text, initNs=PREFIXES)), 5)
            assert len(list(graph.query(text, initNs=PREFIXES))) == len(oxigraph_query(small, text)())
            print(f"{name}_subset_pyoxigraph: {ox:.2f} ms (best of 30)")
            print(f"{name}_subset_rdflib: {lib:.1f} ms (best of 5)")
            print(f"{name}_speedup_vs_rdflib: {lib / ox:.1f} x")
        small.close()
        projection.close()


def _rdflib(term):
    kind = type(term).__name__
    if kind == "NamedNode":
        return rdflib.URIRef(term.value)
    if kind == "BlankNode":
        return rdflib.BNode(term.value)
    return rdflib.Literal(
        term.value, datatype=rdflib.URIRef(term.datatype.value) if term.language is None else None, lang=term.language
    )


if __name__ == "__main__":
    sys.exit(main())
