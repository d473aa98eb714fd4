"""CLI: `amrorch replay [MISSION|--all] --verify` and `amrorch replay MISSION --policy FILE --from POSITION`."""

from __future__ import annotations

from typing import Annotated

import typer

from orchestrator.errors import ConfigurationError


def replay_command(
    mission: Annotated[str | None, typer.Argument(help="Mission id (without the mission- prefix).")] = None,
    all_missions: Annotated[bool, typer.Option("--all", help="Every mission in the log, in order.")] = False,
    verify_log: Annotated[bool, typer.Option("--verify", help="Re-derive every decision and compare.")] = False,
    policy: Annotated[str | None, typer.Option("--policy", help="TOML file of PolicyConfigured fields.")] = None,
    from_position: Annotated[int | None, typer.Option("--from", help="Log position the policy holds from.")] = None,
    db: Annotated[str | None, typer.Option("--db", help="Database URL (env AMRORCH_DATABASE_URL).")] = None,
    jobs: Annotated[int, typer.Option("--jobs", min=1, help="With --all: verify in this many processes.")] = 1,
) -> None:
    """Verify that the log's decisions re-derive from its inputs (exit 1 at the first divergence), or what-if."""
    from orchestrator.store import open_store

    if verify_log == (policy is not None):
        raise ConfigurationError("pass either --verify or --policy FILE")
    if policy is not None:
        if mission is None or all_missions:
            raise ConfigurationError("a what-if replays one MISSION (not --all)")
        _what_if(db, mission, policy, from_position)
        return
    if from_position is not None:
        raise ConfigurationError("--from goes with --policy")
    if (mission is None) == (not all_missions):
        raise ConfigurationError("pass a MISSION or --all")
    if jobs > 1 and mission is not None:
        raise ConfigurationError("--jobs goes with --all")
    from orchestrator.dispatch.verify import verify_dispatch
    from orchestrator.replay.parallel import verify_in_processes
    from orchestrator.replay.verify import verify
    from orchestrator.store import resolve_database_url
    from orchestrator.vocabulary import DISPATCH_EVENT_TYPES

    with open_store(db, existing=True) as store:
        if mission is not None and not store.stream_version(f"mission-{mission}"):
            raise ConfigurationError(f"no mission {mission!r} in {store.url_for_display}")
        records = list(store.read_all())
        reports = verify(store, mission, records=records) if jobs == 1 else []
    if jobs > 1:
        reports = verify_in_processes(resolve_database_url(db), jobs, records=records)
    for report in reports:
        typer.echo(report.describe())
        if not report.identical:
            raise typer.Exit(1)
    if not reports:
        typer.echo("no missions in the log")
    # The dispatcher's decisions re-derive from the whole log's prefix, whichever mission was asked for.
    if any(r.event_type in DISPATCH_EVENT_TYPES for r in records):
        dispatch = verify_dispatch(records)
        typer.echo(dispatch.describe())
        if not dispatch.identical:
            raise typer.Exit(1)


def _what_if(db: str | None, mission: str, policy_file: str, from_position: int | None) -> None:
    from orchestrator.replay.whatif import load_policy_file, what_if
    from orchestrator.runtime.fold import mission_log
    from orchestrator.store import open_store

    with open_store(db, existing=True) as store:
        if not store.stream_version(f"mission-{mission}"):
            raise ConfigurationError(f"no mission {mission!r} in {store.url_for_display}")
        records = store.read_all()
        base = mission_log(records, mission).policy
        policy = load_policy_file(policy_file, base)
        report = what_if(store, mission, policy, from_position, records=records)
    typer.echo(report.describe())
