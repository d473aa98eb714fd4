"""The SPARQL projection: a catch-up fold of the event log into an on-disk pyoxigraph store.

The default graph holds everything a query needs: the history (every event as
triples, `history.py`, all with `hist:` subjects), the current world
(`world_delta.py`, `on:` subjects) and the shipped ontology. `hist:graph/world`
keeps a copy of the current world alone (to reset it, and to ask about the world
only); `hist:graph/checkpoint` the checkpoint. A batch's world deltas are first netted
(`world_edits.py`). It is derived data: `rebuild` recreates it from the log into a
fresh store and swaps it in. Querying is `sparql.py`.

How a batch is written, and why a crash never leaves a store that disagrees with
its checkpoint:
- a small batch (the live follower's) is one store transaction: its history, its
  world edits and its checkpoint (`amr:checkpointPosition`);
- a large batch (a catch-up, a rebuild) goes through pyoxigraph's bulk loader, which
  writes sorted files and ingests them all at once (atomic since pyoxigraph 0.5) and
  costs less than half of a transaction per quad. When the batch only adds, that one
  call carries the history, the world additions and the checkpoint. When its world
  edits remove triples (poses replacing poses), the history goes first with a
  history checkpoint (`amr:historyPosition`), then one transaction applies the world
  edits with the checkpoint. Between the two the store holds exactly the history up
  to the history checkpoint and the world up to the checkpoint, which is what
  `checkpoint()` says; the next catch-up resumes at the checkpoint and re-adds that
  history (adding a triple twice is a no-op), so it ends where a clean rebuild does.
"""

from __future__ import annotations

import hashlib
import os
import shutil
import threading
from collections import Counter
from collections.abc import Callable, Iterable, Iterator, Sequence
from concurrent.futures import Future, ThreadPoolExecutor
from dataclasses import dataclass, field
from functools import lru_cache
from pathlib import Path

import sqlalchemy as sa
from pyoxigraph import RdfFormat, Store

from orchestrator.errors import ConfigurationError, StoreError
from orchestrator.knowledge.history import event_lines, is_mapped
from orchestrator.knowledge.tbox import ontology_triples
from orchestrator.knowledge.terms import amr, hist, integer
from orchestrator.knowledge.world_delta import WorldDelta, world_delta
from orchestrator.knowledge.world_edits import Segment, net_world_edits
from orchestrator.store import EventStore, RecordedEvent

WORLD_GRAPH = hist("graph/world")
CHECKPOINT_GRAPH = hist("graph/checkpoint")
_PROJECTION = hist("projection")
_CHECKPOINT = amr("checkpointPosition")
_HISTORY = amr("historyPosition")
_FORMAT = amr("projectionFormat")

#: Quads folded between two flushes of the store's write buffers (see `_commit`).
FLUSH_EVERY_QUADS = 100_000
#: A batch of at least this many quads goes through the bulk loader (see the module docstring);
#: below it, a transaction is cheaper than the loader's files.
BULK_MIN_QUADS = 20_000

#: Called with the last position of each committed batch (a public hook for crash tests).
AfterBatch = Callable[[int], None]


@dataclass
class FoldStats:
    """What one `catch_up` folded."""

    events: int = 0
    batches: int = 0
    quads: int = 0
    position: int = 0
    skipped: Counter[str] = field(default_factory=Counter)
    #: True when the store was built by another mapping or ontology and was folded afresh.
    refolded: bool = False


@lru_cache(maxsize=1)
def projection_format() -> str:
    """A digest of what decides the projection's triples: the mapping modules and the ontology.

    A projection written under another digest is refolded from the log on the next catch-up.
    """
    from orchestrator.knowledge import history, ntriples, world_delta

    digest = hashlib.sha256()
    for module in (history, ntriples, world_delta):
        digest.update(Path(module.__file__).read_bytes())
    for triple in sorted(str(t) for t in ontology_triples()):
        digest.update(triple.encode())
    return digest.hexdigest()[:16]


def projection_path(database_url: str, override: str | os.PathLike[str] | None = None) -> Path:
    """Where the projection of `database_url` lives.

    `override` (--projection), else AMRORCH_PROJECTION_PATH, else beside a SQLite
    file (`dir/x.db` -> `dir/x.db.oxigraph`); other databases need one of the first two.
    """
    chosen = override or os.environ.get("AMRORCH_PROJECTION_PATH")
    if chosen:
        return Path(chosen)
    url = sa.make_url(database_url)
    if url.get_backend_name() == "sqlite" and url.database not in (None, "", ":memory:"):
        return Path(url.database + ".oxigraph")
    raise ConfigurationError(
        f"no projection path for {url.render_as_string(hide_password=True)}: "
        "pass --projection PATH or set AMRORCH_PROJECTION_PATH"
    )


class Projection:
    """An open projection store. One process at a time may hold it (RocksDB's lock)."""

    def __init__(self, path: str | os.PathLike[str]) -> None:
        self.path = Path(path)
        # One folder at a time: a live follower and a per-query catch-up share the store.
        self._fold_lock = threading.RLock()
        self._unflushed = 0
        _finish_swap(self.path)
        try:
            self.store = Store(str(self.path))
        except OSError as exc:
            raise StoreError(f"cannot open the SPARQL projection at {self.path}: {exc}") from None

    def position(self) -> int:
        """Position of the last event folded (0: none): history and world are complete up to it."""
        return self._mark(_CHECKPOINT)

    def checkpoint(self) -> tuple[int, int]:
        """(position, history position): the store holds the world of the events up to the first
        and the history of the events up to the second (never less than the first)."""
        position = self.position()
        return position, max(position, self._mark(_HISTORY))

    def _mark(self, predicate: object) -> int:
        best = 0
        for quad in self.store.quads_for_pattern(_PROJECTION, predicate, None, CHECKPOINT_GRAPH):
            best = max(best, int(quad.object.value))
        return best

    def stored_format(self) -> str | None:
        """The `projection_format()` the store was written under (None: empty or pre-format store)."""
        for quad in self.store.quads_for_pattern(_PROJECTION, _FORMAT, None, CHECKPOINT_GRAPH):
            return quad.object.value
        return None

    def apply_batch(self, batch: Sequence[RecordedEvent], stats: FoldStats | None = None) -> int:
        """Fold a batch (positions after the checkpoint, in order) in one transaction; quads written."""
        if not batch:
            return 0
        start = self.position()
        if batch[0].position <= start:
            raise StoreError(
                f"projection {self.path}: batch starts at position {batch[0].position}, already folded up to {start}"
            )
        prepared = prepare_batch(batch, first=start == 0)
        self._commit(prepared)
        prepared.count_into(stats)
        return prepared.quads

    def _commit(self, prepared: PreparedBatch) -> None:
        # lenient: the lines are generated here from percent-encoded names, already valid.
        try:
            if prepared.quads >= BULK_MIN_QUADS:
                self.store.bulk_load(prepared.bulk_text(), format=RdfFormat.N_QUADS, lenient=True)
                if prepared.removes:
                    self.store.update(prepared.world_update())
            elif prepared.removes:
                self.store.update(prepared.update_text())
            else:
                self.store.load(prepared.bulk_text(), format=RdfFormat.N_QUADS, lenient=True)
        except (OSError, SyntaxError) as exc:
            raise StoreError(
                f"projection {self.path}: folding positions {prepared.first_position}-"
                f"{prepared.last_position} failed: {exc}"
            ) from None
        self._drop_checkpoints_before(prepared.last_position)
        # Most of a commit's time is inserting into RocksDB's in-memory tables, and that slows
        # as they grow; flushing them now and then keeps a long catch-up about 1.3x faster
        # (fold() runs this in its writer thread, beside the next batch's rendering).
        self._unflushed += prepared.quads
        if self._unflushed >= FLUSH_EVERY_QUADS:
            self._unflushed = 0
            self.flush()

    def _drop_checkpoints_before(self, position: int) -> None:
        # The batch committed with its own checkpoint; older ones are now redundant. `position()`
        # takes the maximum, so a crash before this cleanup leaves a correct checkpoint.
        for predicate in (_CHECKPOINT, _HISTORY):
            for quad in list(self.store.quads_for_pattern(_PROJECTION, predicate, None, CHECKPOINT_GRAPH)):
                if int(quad.object.value) < position:
                    self.store.remove(quad)

    def catch_up(
        self,
        event_store: EventStore,
        *,
        batch_size: int = 5000,
        after_batch: AfterBatch | None = None,
    ) -> FoldStats:
        """Fold every event after the checkpoint, batch by batch (each atomic with its checkpoint)."""
        with self._fold_lock:
            refold = self.position() > 0 and self.stored_format() != projection_format()
            if refold:
                # Derived data written by another mapping or ontology: fold it afresh.
                self.store.clear()
            stats = FoldStats(position=self.position(), refolded=refold)
            last = event_store.last_position()
            if stats.position > last:
                raise StoreError(
                    f"projection {self.path} is at position {stats.position} but "
                    f"{event_store.url_for_display} ends at {last}: run `amrorch projection rebuild`"
                )

            def batches() -> Iterator[Sequence[RecordedEvent]]:
                position = stats.position
                while batch := event_store.read_all(position + 1, batch_size):
                    yield batch
                    position = batch[-1].position

            return self.fold(batches(), stats=stats, after_batch=after_batch)

    def fold(
        self,
        batches: Iterable[Sequence[RecordedEvent]],
        *,
        stats: FoldStats | None = None,
        after_batch: AfterBatch | None = None,
    ) -> FoldStats:
        """Fold consecutive batches that follow the checkpoint, one transaction each.

        The store parses and writes without the GIL, so the next batch is read and
        turned into text while the previous one commits; commits stay in order.
        """
        with self._fold_lock:
            stats = stats or FoldStats(position=self.position())
            position = self.position()
            with ThreadPoolExecutor(max_workers=1, thread_name_prefix="projection") as writer:
                pending: tuple[Future[None], PreparedBatch] | None = None
                for batch in _then_none(batches):
                    prepared = None
                    if batch:
                        if batch[0].position <= position:
                            raise StoreError(
                                f"projection {self.path}: batch starts at position {batch[0].position}, "
                                f"already folded up to {position}"
                            )
                        prepared = prepare_batch(batch, first=position == 0)
                        position = prepared.last_position
                    if pending is not None:
                        pending[0].result()
                        pending[1].count_into(stats)
                        pending = None
                        if after_batch is not None:
                            after_batch(stats.position)
                    if prepared is not None:
                        pending = (writer.submit(self._commit, prepared), prepared)
            return stats

    def follow(
        self,
        event_store: EventStore,
        stop: threading.Event,
        *,
        batch_size: int = 1000,
        idle_timeout: float = 1.0,
        after_batch: AfterBatch | None = None,
    ) -> FoldStats:
        """The live subscriber: catch up, then fold new events as they are committed, until `stop`."""
        total = FoldStats(position=self.position())
        while not stop.is_set():
            stats = self.catch_up(event_store, batch_size=batch_size, after_batch=after_batch)
            total.events += stats.events
            total.batches += stats.batches
            total.quads += stats.quads
            total.skipped.update(stats.skipped)
            total.position = max(total.position, stats.position)
            if stop.is_set():
                break
            event_store.wait_for_events(total.position, idle_timeout)
        return total

    def nquads(self) -> list[str]:
        """Every quad as an N-Quads line, sorted (to compare projections)."""
        return sorted(str(q) for q in self.store)

    def flush(self) -> None:
        """Write the store's buffers to its files."""
        try:
            self.store.flush()
        except OSError as exc:
            raise StoreError(f"projection {self.path}: flush failed: {exc}") from None

    def close(self) -> None:
        """Flush and release the store (and its lock) once no query result still uses it."""
        store = self.__dict__.pop("store", None)
        if store is not None:
            store.flush()
            del store

    def __enter__(self) -> Projection:
        return self

    def __exit__(self, *exc_info: object) -> None:
        self.close()


@dataclass(frozen=True, slots=True)
class PreparedBatch:
    """One batch as the parts of its store calls (pure data; `Projection._commit` picks the calls)."""

    #: History (with the ontology in the first batch) as N-Triples statements, default graph.
    history: list[str]
    #: The netted world edits; when none removes anything, only `segments[0].adds` matter.
    segments: list[Segment]
    #: Checkpoint-graph statements: the format in the first batch, then the position.
    marks: list[str]
    first_position: int
    last_position: int
    events: int
    quads: int
    skipped: Counter[str]

    @property
    def removes(self) -> bool:
        """Whether the world edits remove triples (then they need a SPARQL update)."""
        return any(s.reset or s.removes for s in self.segments)

    def bulk_text(self) -> str:
        """N-Quads for one load: history, world additions (default and world graph) unless the world
        is edited separately, and the checkpoint (the history checkpoint when it is)."""
        marks = self.marks
        world: list[str] = []
        if self.removes:
            marks = [m.replace(f" {_CHECKPOINT} ", f" {_HISTORY} ") for m in marks]
        elif self.segments:
            world = self.segments[0].added()
        return "\n".join([*self.history, *world, *_in_graph(world, WORLD_GRAPH), *_in_graph(marks, CHECKPOINT_GRAPH)])

    def world_update(self, history: Sequence[str] = ()) -> str:
        """A SPARQL update (one transaction) applying the world edits in order, then the last
        segment's additions, `history` and the checkpoint."""
        ops: list[str] = []
        segments = self.segments
        for index, segment in enumerate(segments):
            if segment.reset:
                ops.append(f"DELETE {{ ?s ?p ?o }} WHERE {{ GRAPH {WORLD_GRAPH} {{ ?s ?p ?o }} }}")
                ops.append(f"CLEAR SILENT GRAPH {WORLD_GRAPH}")
            for subject, predicate in segment.removes:
                # World subjects are on: individuals; history subjects are all hist: IRIs.
                ops.append(f"DELETE WHERE {{ {subject} {predicate} ?o }}")
                ops.append(f"DELETE WHERE {{ GRAPH {WORLD_GRAPH} {{ {subject} {predicate} ?o }} }}")
            if index < len(segments) - 1 and segment.adds:
                ops.append(_insert_data(segment.added()))
        ops.append(_insert_data(segments[-1].added() if segments else [], history, self.marks))
        return " ;\n".join(ops)

    def update_text(self) -> str:
        """Everything of the batch as one SPARQL update (a small batch with world removals)."""
        return self.world_update(self.history)

    def count_into(self, stats: FoldStats | None) -> None:
        if stats is not None:
            stats.events += self.events
            stats.batches += 1
            stats.quads += self.quads
            stats.position = self.last_position
            stats.skipped.update(self.skipped)


def prepare_batch(batch: Sequence[RecordedEvent], *, first: bool) -> PreparedBatch:
    """The parts of a batch's store calls, its checkpoint included (pure: no store access)."""
    lines: list[str] = []
    if first:
        # The shipped ontology rides with the first batch, so queries can follow the
        # taxonomy (rdfs:subClassOf*) and a rebuild refreshes it.
        lines.extend(f"{t.subject} {t.predicate} {t.object} ." for t in ontology_triples())
    # The checkpoint graph's statements: the format with the first batch, the position always.
    marks = [f'{_PROJECTION} {_FORMAT} "{projection_format()}" .'] if first else []
    marks.append(f"{_PROJECTION} {_CHECKPOINT} {integer(batch[-1].position)} .")
    deltas: list[WorldDelta] = []
    skipped: Counter[str] = Counter()
    extend = lines.extend
    for recorded in batch:
        event = recorded.event
        if not is_mapped(event):
            skipped[recorded.event_type] += 1
            continue
        extend(event_lines(recorded))
        delta = world_delta(event, recorded.position) if event is not None else None
        if delta is not None and not delta.empty:
            deltas.append(delta)
    segments = net_world_edits(deltas)
    return PreparedBatch(
        lines,
        segments,
        marks,
        batch[0].position,
        batch[-1].position,
        len(batch),
        len(lines) + len(marks) + 2 * sum(len(s.added()) for s in segments),
        skipped,
    )


def _then_none(items: Iterable[Sequence[RecordedEvent]]) -> Iterator[Sequence[RecordedEvent] | None]:
    yield from items
    yield None


def _in_graph(statements: Iterable[str], graph: object) -> Iterator[str]:
    """N-Triples statements ("s p o .") as N-Quads lines in `graph`."""
    return (f"{line[:-1]}{graph} ." for line in statements)


def _insert_data(world: Sequence[str], history: Sequence[str] = (), marks: Sequence[str] = ()) -> str:
    """INSERT DATA for N-Triples statements: `world` to the default graph and to the
    world graph, `history` to the default graph, `marks` to the checkpoint graph."""
    default = " ".join([*world, *history])
    named = [
        f"GRAPH {g} {{ {' '.join(body)} }}" for g, body in ((WORLD_GRAPH, world), (CHECKPOINT_GRAPH, marks)) if body
    ]
    return f"INSERT DATA {{ {default} {' '.join(named)} }}"


def _rebuild_paths(target: Path) -> tuple[Path, Path, Path]:
    """(fresh store, its completion marker, the replaced store) beside `target`."""
    return (
        target.with_name(target.name + ".rebuild"),
        target.with_name(target.name + ".rebuild-done"),
        target.with_name(target.name + ".replaced"),
    )


def _finish_swap(target: Path) -> None:
    """Complete a rebuild's swap that a crash interrupted (a no-op when there is none)."""
    fresh, done, replaced = _rebuild_paths(target)
    if done.exists() and fresh.exists():
        if target.exists():
            os.rename(target, replaced)
        os.rename(fresh, target)
    done.unlink(missing_ok=True)
    if replaced.exists():
        shutil.rmtree(replaced)


def rebuild(event_store: EventStore, path: str | os.PathLike[str], *, batch_size: int = 5000) -> FoldStats:
    """Fold the whole log into a fresh store beside `path` (bulk-loaded), then swap it in.

    The projection at `path` stays as it was until the fresh one is complete, and is held
    (its lock) meanwhile, so no other process folds or serves it; a crash during the swap is
    completed when the projection is next opened.
    """
    target = Path(path)
    _finish_swap(target)
    fresh, done, _ = _rebuild_paths(target)
    holder = Projection(target) if target.exists() else None
    try:
        if fresh.exists():
            shutil.rmtree(fresh)
        with Projection(fresh) as projection:
            stats = projection.catch_up(event_store, batch_size=batch_size)
    finally:
        if holder is not None:
            holder.close()
            del holder
    done.touch()
    _finish_swap(target)
    return stats
