"""`amrorch`: the command line. Uses only the public API of the package.

Every command takes `--db URL` (else AMRORCH_DATABASE_URL, else
sqlite:///./amrorch.db). Errors print one line naming what and where, and exit
non-zero: 2 when the command cannot start on what it was given (ConfigurationError,
StoreUnavailable: a bad option or input, an unreachable database), 1 when the work fails.
"""

from __future__ import annotations

import json
import sys
import threading
from typing import Annotated

import click
import typer
from typer.core import TyperGroup

from orchestrator.errors import ConfigurationError, OrchestratorError, StoreUnavailable
from orchestrator.log import configure_logging
from orchestrator.store import RecordedEvent, open_store


class _ErrorTranslatingGroup(TyperGroup):
    """Turns project errors into one line on stderr and an exit code, for every subcommand."""

    def invoke(self, ctx: click.Context):  # type: ignore[override]
        try:
            return super().invoke(ctx)
        except (StoreUnavailable, ConfigurationError) as exc:
            click.echo(f"amrorch: error: {exc}", err=True)
            ctx.exit(2)
        except OrchestratorError as exc:
            click.echo(f"amrorch: error: {exc}", err=True)
            ctx.exit(1)


app = typer.Typer(
    name="amrorch",
    cls=_ErrorTranslatingGroup,
    help="Orchestrate AMR fleets: plans, behavior trees, failure recovery, an auditable event log.",
    no_args_is_help=True,
    pretty_exceptions_enable=False,
    add_completion=False,
)
db_app = typer.Typer(help="Database schema (Alembic revisions).", no_args_is_help=True)
events_app = typer.Typer(help="Read the event log; export and import it as JSON Lines.", no_args_is_help=True)
app.add_typer(db_app, name="db")
app.add_typer(events_app, name="events")
# Sub-apps of the areas (their modules import their heavy dependencies lazily).
from orchestrator.adapters.vda5050.commands import agv_command  # noqa: E402
from orchestrator.knowledge.commands import projection_app, sparql_app  # noqa: E402
from orchestrator.knowledge.ontology_commands import ontology_app  # noqa: E402
from orchestrator.replay.commands import replay_command  # noqa: E402
from orchestrator.runtime.commands import audit, list_missions, mission_app, operator_app  # noqa: E402
from orchestrator.service.commands import serve_command, worker_command  # noqa: E402
from sim.commands import sim_app  # noqa: E402

app.add_typer(sparql_app, name="sparql")
app.add_typer(projection_app, name="projection")
app.add_typer(ontology_app, name="ontology")
sim_app.command("agv")(agv_command)
app.add_typer(sim_app, name="sim")
app.add_typer(mission_app, name="mission")
app.add_typer(operator_app, name="operator")
app.command("serve")(serve_command)
app.command("worker")(worker_command)
app.command("replay")(replay_command)
app.command("audit")(audit)  # also `mission audit`
app.command("missions")(list_missions)  # also `mission list`

DbOption = Annotated[
    str | None,
    typer.Option("--db", help="Database URL (env AMRORCH_DATABASE_URL; default sqlite:///./amrorch.db)."),
]


@app.callback()
def _root(
    log_level: Annotated[str, typer.Option(help="Log level.")] = "warning",
    log_format: Annotated[str, typer.Option(help="auto, json or console.")] = "auto",
) -> None:
    configure_logging(log_level, log_format)


# -- db -----------------------------------------------------------------------


@db_app.command("upgrade")
def db_upgrade(
    db: DbOption = None,
    revision: Annotated[str, typer.Argument(help="Target revision.")] = "head",
) -> None:
    """Apply schema revisions up to REVISION (default: head)."""
    from orchestrator.store.migrate import current_revision, upgrade_schema

    store = open_store(db, upgrade=False)
    try:
        upgrade_schema(store.engine, revision)  # type: ignore[attr-defined]
        if revision == "head":
            from orchestrator.knowledge.bootstrap import ensure_world_loaded

            ensure_world_loaded(store)
        typer.echo(f"{store.url_for_display}: at revision {current_revision(store.engine)}")  # type: ignore[attr-defined]
    finally:
        store.close()


@db_app.command("current")
def db_current(db: DbOption = None) -> None:
    """Print the schema revision of the database and the newest one this code ships."""
    from orchestrator.store.migrate import current_revision, head_revision

    store = open_store(db, upgrade=False)
    try:
        current = current_revision(store.engine) or "(empty: run `amrorch db upgrade`)"  # type: ignore[attr-defined]
        typer.echo(f"{store.url_for_display}: current {current}, head {head_revision()}")
    finally:
        store.close()


# -- events ---------------------------------------------------------------------


def _format_event(recorded: RecordedEvent, as_json: bool) -> str:
    if as_json:
        return json.dumps(
            {
                "position": recorded.position,
                "stream_id": recorded.stream_id,
                "stream_version": recorded.stream_version,
                "event_type": recorded.event_type,
                "schema_version": recorded.schema_version,
                "sim_time": recorded.sim_time,
                "recorded_at": recorded.recorded_at,
                "metadata": recorded.metadata,
                "payload": recorded.payload,
            },
            sort_keys=True,
        )
    sim = "-" if recorded.sim_time is None else f"{recorded.sim_time:.2f}"
    payload = json.dumps(recorded.payload, sort_keys=True)
    if len(payload) > 160:
        payload = payload[:157] + "..."
    return (
        f"{recorded.position:>8} {recorded.stream_id}@{recorded.stream_version:<4} "
        f"t={sim:<8} {recorded.event_type:<20} {payload}"
    )


@events_app.command("tail")
def events_tail(
    db: DbOption = None,
    count: Annotated[int, typer.Option("-n", "--count", help="How many of the newest events.")] = 20,
    follow: Annotated[bool, typer.Option("--follow", "-f", help="Keep printing new events.")] = False,
    as_json: Annotated[bool, typer.Option("--json", help="One JSON object a line.")] = False,
) -> None:
    """Print the newest events, and with --follow every new one as it is committed."""
    store = open_store(db, existing=True)
    try:
        start = max(1, store.last_position() - count + 1)
        if not follow:
            for recorded in store.read_all(start, decode=False):
                typer.echo(_format_event(recorded, as_json))
            return
        stop = threading.Event()
        try:
            for recorded in store.subscribe(start, stop=stop, decode=False):
                typer.echo(_format_event(recorded, as_json))
                sys.stdout.flush()
        except KeyboardInterrupt:
            stop.set()
    finally:
        store.close()


@events_app.command("show")
def events_show(
    stream: Annotated[str, typer.Argument(help="Stream id, e.g. mission-m1, world, system.")],
    db: DbOption = None,
    from_version: Annotated[int, typer.Option(help="First stream version to show.")] = 1,
    as_json: Annotated[bool, typer.Option("--json", help="One JSON object a line.")] = False,
) -> None:
    """Print every event of one stream."""
    store = open_store(db, existing=True)
    try:
        events = store.read_stream(stream, from_version, decode=False)
        if not events:
            raise ConfigurationError(f"stream {stream!r} has no events in {store.url_for_display}")
        for recorded in events:
            typer.echo(_format_event(recorded, as_json))
    finally:
        store.close()


@events_app.command("stats")
def events_stats(
    db: DbOption = None,
    as_json: Annotated[bool, typer.Option("--json", help="Print JSON.")] = False,
) -> None:
    """Counts of events by type and by stream kind."""
    store = open_store(db, existing=True)
    try:
        stats = store.stats()
    finally:
        store.close()
    if as_json:
        typer.echo(
            json.dumps(
                {
                    "events": stats.events,
                    "streams": stats.streams,
                    "last_position": stats.last_position,
                    "by_type": stats.by_type,
                    "by_stream_kind": stats.by_stream_kind,
                },
                sort_keys=True,
            )
        )
        return
    typer.echo(f"events: {stats.events}  streams: {stats.streams}  last position: {stats.last_position}")
    for kind, n in stats.by_stream_kind.items():
        typer.echo(f"  stream kind {kind:<12} {n}")
    for event_type, n in stats.by_type.items():
        typer.echo(f"  {event_type:<24} {n}")


@events_app.command("export")
def events_export(
    db: DbOption = None,
    out: Annotated[str | None, typer.Option("--out", "-o", help="File to write (default: stdout).")] = None,
    zero_wall_clock: Annotated[
        bool, typer.Option("--zero-wall-clock", help="Write wall-clock payload fields (planner wall_time) as 0.0.")
    ] = False,
) -> None:
    """Write the whole log as JSON Lines, one event a line (line n is position n; no recorded_at)."""
    from orchestrator.logfile import export_lines

    with open_store(db, existing=True) as store:
        lines = list(export_lines(store.read_all(decode=False), zero_wall_clock=zero_wall_clock))
    text = "".join(line + "\n" for line in lines)
    if out is None:
        typer.echo(text, nl=False)
        return
    try:
        with open(out, "w", encoding="utf-8") as handle:
            handle.write(text)
    except OSError as exc:
        raise ConfigurationError(f"cannot write {out}: {exc.strerror}") from None
    typer.echo(f"exported {len(lines)} events to {out}", err=True)


@events_app.command("import")
def events_import(
    file: Annotated[str, typer.Argument(help="JSON Lines file written by `amrorch events export`.")],
    db: DbOption = None,
) -> None:
    """Append a JSON Lines log to an empty database (line n becomes position n); checks every line first.

    A bad line is reported as FILE:LINE and nothing is written. A database that holds
    a prefix of the file (e.g. the lab world `amrorch db upgrade` loads) gets the rest.
    """
    from orchestrator.logfile import import_lines, read_log_file

    lines = read_log_file(file)
    with open_store(db) as store:
        appended = import_lines(store, lines, file)
        where = store.url_for_display
    typer.echo(f"imported {appended} of {len(lines)} events from {file} into {where}")


# -- demo -------------------------------------------------------------------------


@app.command("demo")
def demo(
    db: Annotated[str, typer.Option("--db", help="Database URL for the demo.")] = "sqlite:///./demo.db",
) -> None:
    """Run the end-to-end demo on a fresh database and print its audit."""
    from orchestrator.demo import run_demo

    run_demo(db, echo=typer.echo)


# -- entry point --------------------------------------------------------------------


def main() -> None:
    """Console-script entry point."""
    app()


__all__ = ["app", "main"]
