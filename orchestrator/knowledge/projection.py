"""The SPARQL projection: a catch-up fold of the event log into an on-disk pyoxigraph store.

The default graph holds everything a query needs: the history (every event as
triples, `history.py`, all with `hist:` subjects), the current world
(`world_delta.py`, `on:` subjects) and the shipped ontology. `hist:graph/world`
keeps a copy of the current world alone (to reset it, and to ask about the world
only); `hist:graph/checkpoint` the checkpoint. Each batch of events and its checkpoint are written in
one store transaction, so a crash never double-applies or skips a batch; a batch's
world deltas are first netted (`world_edits.py`). It is derived data: `rebuild`
recreates it from the log. Querying is `sparql.py`.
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
from orchestrator.knowledge.world_edits import net_world_edits
from orchestrator.store import EventStore, RecordedEvent

WORLD_GRAPH = hist("graph/world")
CHECKPOINT_GRAPH = hist("graph/checkpoint")
_PROJECTION = hist("projection")
_CHECKPOINT = amr("checkpointPosition")
_FORMAT = amr("projectionFormat")

#: Quads folded between two flushes of the store's write buffers (see `_commit`).
FLUSH_EVERY_QUADS = 100_000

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
        try:
            self.store = Store(str(self.path))
        except OSError as exc:
            raise StoreError(f"cannot open the SPARQL projection at {self.path}: {exc}") from None

    def position(self) -> int:
        """Position of the last event folded (0: none)."""
        best = 0
        for quad in self.store.quads_for_pattern(_PROJECTION, _CHECKPOINT, None, CHECKPOINT_GRAPH):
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
        try:
            if prepared.update:
                self.store.update(prepared.text)
            else:
                # lenient: the lines are generated here from percent-encoded names, already valid.
                self.store.load(prepared.text, format=RdfFormat.N_QUADS, lenient=True)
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
        for quad in list(self.store.quads_for_pattern(_PROJECTION, _CHECKPOINT, None, CHECKPOINT_GRAPH)):
            if int(quad.object.value) < position:
                self.store.remove(quad)

    def catch_up(
        self,
        event_store: EventStore,
        *,
        batch_size: int = 1000,
        after_batch: AfterBatch | None = None,
    ) -> FoldStats:
        """Fold every event after the checkpoint, one transaction per batch."""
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
    """One batch as the text of one store call: an N-Quads load, or a SPARQL update
    when the world has triples to remove."""

    text: str
    update: bool
    first_position: int
    last_position: int
    events: int
    quads: int
    skipped: Counter[str]

    def count_into(self, stats: FoldStats | None) -> None:
        if stats is not None:
            stats.events += self.events
            stats.batches += 1
            stats.quads += self.quads
            stats.position = self.last_position
            stats.skipped.update(self.skipped)


def prepare_batch(batch: Sequence[RecordedEvent], *, first: bool) -> PreparedBatch:
    """The store text for a batch, its checkpoint included (pure: no store access)."""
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
    for recorded in batch:
        if not is_mapped(recorded.event):
            skipped[recorded.event_type] += 1
        lines.extend(event_lines(recorded))
        delta = world_delta(recorded.event, recorded.position) if recorded.event else None
        if delta is not None and not delta.empty:
            deltas.append(delta)
    segments = net_world_edits(deltas)
    if any(s.reset or s.removes for s in segments):
        # A SPARQL update request is one transaction: world edits in order,
        # then the last segment's additions, the history and the checkpoint.
        ops: list[str] = []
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
        ops.append(_insert_data(segments[-1].added(), lines, marks))
        return PreparedBatch(
            " ;\n".join(ops),
            True,
            batch[0].position,
            batch[-1].position,
            len(batch),
            len(lines) + len(marks) + 2 * sum(len(s.added()) for s in segments),
            skipped,
        )
    # One load is one transaction too: history, world additions (each to the default
    # graph and to the world graph's copy) and checkpoint.
    world = segments[0].added() if segments else []
    text = "\n".join([*lines, *world, *_in_graph(world, WORLD_GRAPH), *_in_graph(marks, CHECKPOINT_GRAPH)])
    return PreparedBatch(
        text,
        False,
        batch[0].position,
        batch[-1].position,
        len(batch),
        len(lines) + len(marks) + 2 * len(world),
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


def rebuild(event_store: EventStore, path: str | os.PathLike[str], *, batch_size: int = 1000) -> FoldStats:
    """Delete the projection at `path` and fold the whole log again."""
    target = Path(path)
    if target.exists():
        shutil.rmtree(target)
    with Projection(target) as projection:
        return projection.catch_up(event_store, batch_size=batch_size)
