"""`amrorch serve`: the daemon's command; options override the configuration file and environment."""

from __future__ import annotations

from typing import Annotated

import typer


def serve_command(
    db: Annotated[str | None, typer.Option("--db", help="Database URL (env AMRORCH_DATABASE_URL).")] = None,
    fleet: Annotated[str | None, typer.Option(help="Fleet: sim:<scenario> (env AMRORCH_FLEET_SOURCE).")] = None,
    workers: Annotated[
        int | None,
        typer.Option(
            help="Mission workers: 0 (API only), 1 (in process), N (N-1 child processes) (env AMRORCH_WORKERS_COUNT).",
        ),
    ] = None,
    host: Annotated[str | None, typer.Option(help="Bind address (default 127.0.0.1).")] = None,
    port: Annotated[int | None, typer.Option(help="TCP port (default 8080).")] = None,
    pace: Annotated[
        str | None,
        typer.Option(
            help="Sim seconds per wall second: 1.0 real time (default), N faster, max (env AMRORCH_FLEET_PACE)."
        ),
    ] = None,
    config: Annotated[str | None, typer.Option("--config", help="TOML file (env AMRORCH_CONFIG).")] = None,
) -> None:
    """Run the daemon: HTTP API, the fleet's world and mission worker, until SIGTERM or SIGINT."""
    from orchestrator.log import configure_logging
    from orchestrator.service.config import load_config
    from orchestrator.service.server import Daemon

    settings = load_config(
        config,
        overrides={
            "database.url": db,
            "fleet.source": fleet,
            "workers.count": workers,
            "http.host": host,
            "http.port": port,
            "fleet.pace": parse_pace(pace),
        },
    )
    configure_logging(settings.log.level, settings.log.format)
    Daemon(settings).serve()


def parse_pace(text: str | None) -> float | None:
    """`--pace`: a positive number of sim seconds per wall second, or `max` (0: as fast as it goes)."""
    from orchestrator.errors import ConfigurationError

    if text is None:
        return None
    if text.strip().lower() == "max":
        return 0.0
    try:
        value = float(text)
    except ValueError:
        raise ConfigurationError(f"--pace {text!r}: a number of sim seconds per wall second, or max") from None
    if not value > 0:
        raise ConfigurationError(f"--pace {text!r}: must be > 0 (or max)")
    return value


def worker_command(
    db: Annotated[str | None, typer.Option("--db", help="Database URL (env AMRORCH_DATABASE_URL).")] = None,
    fleet: Annotated[str | None, typer.Option(help="Fleet: sim:<scenario> (env AMRORCH_FLEET_SOURCE).")] = None,
    worker_id: Annotated[str | None, typer.Option("--id", help="Worker id (default: <host>-<pid>).")] = None,
    pace: Annotated[str | None, typer.Option(help="As for serve: 1.0, N or max (env AMRORCH_FLEET_PACE).")] = None,
    config: Annotated[str | None, typer.Option("--config", help="TOML file (env AMRORCH_CONFIG).")] = None,
) -> None:
    """Run one mission worker without HTTP (another host, or a child of `serve --workers N`), until SIGTERM."""
    from orchestrator.log import configure_logging
    from orchestrator.service.config import load_config
    from orchestrator.service.server import run_worker

    settings = load_config(
        config, overrides={"database.url": db, "fleet.source": fleet, "fleet.pace": parse_pace(pace)}
    )
    configure_logging(settings.log.level, settings.log.format)
    run_worker(settings, worker_id)
