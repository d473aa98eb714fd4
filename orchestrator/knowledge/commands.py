"""`amrorch sparql` and `amrorch projection`: query the projection, serve it, rebuild it.

`amrorch sparql 'QUERY'` is short for `amrorch sparql query 'QUERY'`. These
commands only wire options to the public API of `orchestrator.knowledge`.
"""

from __future__ import annotations

from pathlib import Path
from typing import Annotated

import click
import typer
from typer.core import TyperGroup

from orchestrator.store import open_store, resolve_database_url


class _QueryByDefaultGroup(TyperGroup):
    """Dispatches to `query` when the first argument is not a subcommand name."""

    def parse_args(self, ctx: click.Context, args: list[str]) -> list[str]:
        if args and args[0] not in self.commands and args[0] not in ("--help", "-h"):
            args = ["query", *args]
        return super().parse_args(ctx, args)


sparql_app = typer.Typer(
    cls=_QueryByDefaultGroup,
    help="SPARQL over the projection of the event log: `amrorch sparql 'QUERY'`, or `serve`.",
    no_args_is_help=True,
)
projection_app = typer.Typer(help="The SPARQL projection of the event log.", no_args_is_help=True)

DbOption = Annotated[
    str | None,
    typer.Option("--db", help="Database URL (env AMRORCH_DATABASE_URL; default sqlite:///./amrorch.db)."),
]
ProjectionOption = Annotated[
    str | None,
    typer.Option(
        "--projection", help="Projection directory (env AMRORCH_PROJECTION_PATH; default beside a SQLite file)."
    ),
]


@sparql_app.command("query")
def sparql_query(
    query: Annotated[
        str | None, typer.Argument(help="A SPARQL 1.1 query (prefixes of amr:, on:, hist:, ... are predeclared).")
    ] = None,
    file: Annotated[Path | None, typer.Option("--file", "-f", help="Read the query from this file instead.")] = None,
    db: DbOption = None,
    projection: ProjectionOption = None,
    fmt: Annotated[
        str,
        typer.Option(
            "--format",
            help="table; for SELECT/ASK json, xml, csv or tsv; for CONSTRUCT/DESCRIBE turtle, ntriples, rdfxml, "
            "jsonld or n3.",
        ),
    ] = "table",
    timeout: Annotated[
        float | None, typer.Option(help="Cancel the query after this many seconds (runs it in a worker process).")
    ] = None,
) -> None:
    """Run a read-only QUERY over the projection of the database's log (caught up first)."""
    from orchestrator.errors import ConfigurationError
    from orchestrator.knowledge.bootstrap import ensure_world_loaded
    from orchestrator.knowledge.projection import Projection, projection_path
    from orchestrator.knowledge.result_formats import FORMAT_NAMES
    from orchestrator.knowledge.sparql import NotAcceptable, run_query

    if fmt != "table" and fmt not in FORMAT_NAMES:
        raise ConfigurationError(f"--format {fmt!r}: use table or one of {', '.join(FORMAT_NAMES)}")
    if (query is None) == (file is None):
        raise ConfigurationError("give a QUERY or --file PATH (one of them)")
    if file is not None:
        try:
            query = file.read_text(encoding="utf-8")
        except OSError as exc:
            raise ConfigurationError(f"--file {file}: {exc.strerror or exc}") from None
    url = resolve_database_url(db)
    store = open_store(url)
    try:
        ensure_world_loaded(store)
        try:
            if timeout is not None:
                from orchestrator.knowledge.query_worker import QueryWorker

                worker = QueryWorker(url, projection_path(url, projection), timeout=timeout)
                try:
                    out = worker.run(query, fmt)
                finally:
                    worker.close()
            else:
                with Projection(projection_path(url, projection)) as folded:
                    folded.catch_up(store)
                    out = run_query(folded.store, query, fmt)
        except NotAcceptable as exc:
            raise ConfigurationError(f"--format {fmt}: {exc}") from None
    finally:
        store.close()
    typer.echo(out.body.decode(), nl=not out.body.endswith(b"\n"))


@sparql_app.command("serve")
def sparql_serve(
    db: DbOption = None,
    projection: ProjectionOption = None,
    host: Annotated[str, typer.Option(help="Interface to listen on.")] = "127.0.0.1",
    port: Annotated[int, typer.Option(help="TCP port.")] = 7878,
    timeout: Annotated[float, typer.Option(help="Seconds a query may run before it is cancelled (503).")] = 10.0,
    token: Annotated[
        str,
        typer.Option(
            envvar="AMRORCH_HTTP_TOKEN",
            help="Bearer token clients must send (required beyond loopback; at least 16 characters).",
        ),
    ] = "",
    cors_origin: Annotated[
        list[str] | None,
        typer.Option(
            "--cors-origin",
            help="An origin browsers may query from, e.g. https://yasgui.example (repeatable; `*` for any).",
        ),
    ] = None,
    concurrency: Annotated[int, typer.Option(help="Queries answered at once.")] = 2,
    queue: Annotated[int, typer.Option(help="Queries waiting at most; beyond that 503 with Retry-After.")] = 16,
    max_body_bytes: Annotated[int, typer.Option(help="Largest request body (413 beyond).")] = 1 << 20,
) -> None:
    """Serve the read-only SPARQL 1.1 Protocol endpoint at http://HOST:PORT/sparql."""
    import threading

    import uvicorn

    from orchestrator.errors import ConfigurationError
    from orchestrator.knowledge.bootstrap import ensure_world_loaded
    from orchestrator.knowledge.endpoint import create_sparql_app
    from orchestrator.knowledge.projection import projection_path
    from orchestrator.knowledge.query_worker import QueryWorker
    from orchestrator.service.config import check_token, parse_origins
    from orchestrator.service.guards import add_guards

    check_token(token, host, setting="--token", host_setting="--host")
    origins = parse_origins(",".join(cors_origin or ()), "--cors-origin")
    if timeout <= 0 or concurrency < 1 or queue < 0 or max_body_bytes < 1024:
        raise ConfigurationError("--timeout must be > 0, --concurrency >= 1, --queue >= 0 and --max-body-bytes >= 1024")
    url = resolve_database_url(db)
    store = open_store(url)
    try:
        ensure_world_loaded(store)
    finally:
        store.close()
    stop = threading.Event()
    worker = QueryWorker(url, projection_path(url, projection), timeout=timeout, concurrency=concurrency, queue=queue)
    app = create_sparql_app(worker, stop=stop)
    add_guards(app, token=token, cors_origins=origins, max_body_bytes=max_body_bytes)

    class _Server(uvicorn.Server):
        def handle_exit(self, sig: int, frame) -> None:
            stop.set()  # waiting and running queries end within the endpoint's short grace
            super().handle_exit(sig, frame)

    try:
        worker.start()
        _Server(uvicorn.Config(app, host=host, port=port, log_level="warning", timeout_graceful_shutdown=5)).run()
    finally:
        stop.set()
        worker.close()


@projection_app.command("rebuild")
def projection_rebuild(db: DbOption = None, projection: ProjectionOption = None) -> None:
    """Delete the projection and fold the whole log again."""
    from orchestrator.knowledge.projection import projection_path, rebuild

    url = resolve_database_url(db)
    store = open_store(url)
    try:
        target = projection_path(url, projection)
        stats = rebuild(store, target)
    finally:
        store.close()
    skipped = ", ".join(f"{k} {v}" for k, v in sorted(stats.skipped.items())) or "none"
    typer.echo(
        f"{target}: folded {stats.events} events into {stats.quads} quads up to position {stats.position} (skipped: {skipped})"
    )


@projection_app.command("status")
def projection_status(db: DbOption = None, projection: ProjectionOption = None) -> None:
    """The projection's checkpoint and how far the log is ahead of it."""
    from orchestrator.knowledge.projection import Projection, projection_format, projection_path

    url = resolve_database_url(db)
    store = open_store(url, existing=True)
    try:
        last = store.last_position()
    finally:
        store.close()
    target = projection_path(url, projection)
    with Projection(target) as folded:
        position = folded.position()
        quads = len(folded.store)
        stored = folded.stored_format()
    fmt = "current" if stored in (None, projection_format()) else "stale: refolds on the next query"
    typer.echo(f"{target}: at position {position} of {last} ({last - position} behind), {quads} quads, format {fmt}")
