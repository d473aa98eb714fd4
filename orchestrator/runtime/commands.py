"""CLI for missions: run a case study, list missions, audit one, answer a help request."""

from __future__ import annotations

from typing import Annotated

import typer

from orchestrator.errors import ConfigurationError

mission_app = typer.Typer(help="Run and inspect missions.", no_args_is_help=True)
operator_app = typer.Typer(help="Answer the robots' requests for help (Fig. 14).", no_args_is_help=True)

DbOption = Annotated[str | None, typer.Option("--db", help="Database URL (env AMRORCH_DATABASE_URL).")]


@mission_app.command("case")
def run_case_command(
    case: Annotated[str, typer.Argument(help="Case study: 4.1 or 4.2.")],
    db: DbOption = None,
    seed: Annotated[int, typer.Option(help="Simulator seed.")] = 1,
    mission_id: Annotated[str | None, typer.Option("--mission", help="Mission id.")] = None,
) -> None:
    """Run a case study of the paper in the simulated lab and print its audit."""
    from orchestrator.audit import format_timeline, mission_timeline
    from orchestrator.runtime.cases import CASES, run_case
    from orchestrator.store import open_store

    if case not in CASES:
        raise ConfigurationError(f"unknown case study {case!r} (known: {', '.join(CASES)})")
    study = CASES[case](**({"mission_id": mission_id} if mission_id else {}), seed=seed)
    with open_store(db) as store:
        if store.stream_version(f"mission-{study.mission_id}"):
            raise ConfigurationError(
                f"mission {study.mission_id!r} already exists in {store.url_for_display}; pass --mission NEW_ID"
            )
        result = run_case(study, store)
        entries, ticks = mission_timeline(store, study.mission_id)
    typer.echo(format_timeline(entries, ticks))
    typer.echo(f"outcome: {result.outcome}; delivered {', '.join(result.delivered) or 'nothing'}")
    if result.outcome != "completed":
        raise typer.Exit(1)


@mission_app.command("list")
def list_missions(db: DbOption = None) -> None:
    """Missions in the log with their state, sim-time and wall-clock durations, and who drove them last."""
    from orchestrator.store import open_store

    with open_store(db, existing=True) as store:
        typer.echo(f"{'MISSION':<24} {'STATE':<10} {'SIM':>10} {'WALL':>10}  EVENTS")
        for stream in store.stream_ids("mission-"):
            events = store.read_stream(stream, decode=False)
            kinds = [e.event_type for e in events]
            state = "accepted" if "TreeTicked" not in kinds and "SimulationStarted" not in kinds else "running"
            if "MissionCompleted" in kinds:
                state = "completed"
            elif "MissionAborted" in kinds:
                state = "aborted"
            elif "MissionHalted" in kinds[-2:]:
                state = "halted"
            times = [e.sim_time for e in events if e.sim_time is not None]
            span = f"{max(times) - min(times):.1f} s" if times else "-"
            wall = f"{events[-1].recorded_at - events[0].recorded_at:.1f} s"
            typer.echo(f"{stream.removeprefix('mission-'):<24} {state:<10} {span:>10} {wall:>10}  {len(events)}")


@mission_app.command("audit")
def audit(
    mission: Annotated[str, typer.Argument(help="Mission id.")],
    db: DbOption = None,
    fmt: Annotated[
        str, typer.Option("--format", help="table, json, md, or btlog (Groot2 replay, needs -o).")
    ] = "table",
    output: Annotated[str | None, typer.Option("-o", "--output", help="File for --format btlog (*.btlog).")] = None,
) -> None:
    """The mission's timeline: goal, plans, failures, diagnoses with the rule that fired, outcome."""
    from orchestrator.audit import format_timeline, mission_btlog, mission_timeline
    from orchestrator.store import open_store

    if fmt not in ("table", "json", "md", "btlog"):
        raise ConfigurationError(f"--format must be table, json, md or btlog, not {fmt!r}")
    if fmt == "btlog":
        if not output or not output.endswith(".btlog"):
            raise ConfigurationError("--format btlog needs -o FILE ending in .btlog (Groot2 opens only those)")
        with open_store(db, existing=True) as store:
            try:
                data = mission_btlog(store, mission)
            except LookupError as exc:
                raise ConfigurationError(str(exc)) from None
        with open(output, "wb") as out:
            out.write(data)
        typer.echo(f"{output}: {len(data)} bytes")
        return
    with open_store(db, existing=True) as store:
        entries, ticks = mission_timeline(store, mission)
    if not entries:
        raise ConfigurationError(f"no mission {mission!r} in the log")
    typer.echo(format_timeline(entries, ticks, fmt))


@operator_app.command("answer")
def answer(
    request_id: Annotated[str, typer.Argument(help="The HelpRequested request id.")],
    action: Annotated[str, typer.Option(help="confirm, retry, partial, change_destination or abort.")],
    db: DbOption = None,
    quantity: Annotated[int | None, typer.Option(help="For partial: how many.")] = None,
    destination: Annotated[str | None, typer.Option(help="For change_destination.")] = None,
    operator: Annotated[str, typer.Option(help="Who answers.")] = "operator",
    note: Annotated[str, typer.Option(help="Free text.")] = "",
) -> None:
    """Answer a help request; the waiting mission carries on with the fix."""
    from orchestrator.events import OperatorResponded
    from orchestrator.mission.adaptation import HELP_OPTIONS
    from orchestrator.service.answers import RequestClosed, answer_request
    from orchestrator.store import open_store

    if action not in HELP_OPTIONS:
        raise ConfigurationError(f"--action must be one of {', '.join(HELP_OPTIONS)}, not {action!r}")
    with open_store(db, existing=True) as store:
        mission = next(
            (
                s.removeprefix("mission-")
                for s in store.stream_ids("mission-")
                for r in store.read_stream(s, decode=False)
                if r.event_type == "HelpRequested" and r.payload.get("request_id") == request_id
            ),
            None,
        )
        if mission is None:
            raise ConfigurationError(f"no help request {request_id!r} in the log")
        try:
            answer_request(store, mission, OperatorResponded(request_id, action, operator, quantity, destination, note))
        except RequestClosed as exc:
            raise ConfigurationError(str(exc)) from None
    typer.echo(f"answered {request_id}: {action}")
