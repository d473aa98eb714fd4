"""`amrorch sim ...`: run a scenario's scripted missions into a trace, and plot a trace.

Thin shell over `sim.scenario`, `sim.fleet`, `sim.adapter`, `sim.driver` and
`sim.plot`; scenario and trace errors are ConfigurationErrors, which the CLI
prints as one line with exit status 2. Runs fast-forward: sim time only.
"""

from __future__ import annotations

import dataclasses
from pathlib import Path
from typing import Annotated

import typer

from sim.scenario import ScenarioError, load_scenario, shipped_scenarios
from sim.trace import TraceWriter, read_trace

sim_app = typer.Typer(help="The deterministic fleet simulator: run scenarios, plot traces.", no_args_is_help=True)


@sim_app.command("run")
def run(
    scenario: Annotated[str, typer.Argument(help=f"A shipped scenario ({', '.join(shipped_scenarios())}) or a path.")],
    out: Annotated[Path, typer.Option("-o", "--out", help="Trace file to write (JSON lines).")],
    seed: Annotated[int, typer.Option("--seed", help="Seed of every random source.")] = 0,
    until: Annotated[float | None, typer.Option(help="Stop at this sim time (default: its duration).")] = None,
    db: Annotated[str | None, typer.Option("--db", help="Also append the trace as events to this database.")] = None,
    mission: Annotated[str, typer.Option(help="Mission id for the appended action events.")] = "sim",
    pose_period: Annotated[float | None, typer.Option(help="Seconds between pose samples.")] = None,
) -> None:
    """Run SCENARIO's scripted actions per robot and write the trace."""
    from sim.adapter import SimAdapter  # the robot model pulls in OSQP: load it only when running
    from sim.driver import ScriptDriver
    from sim.fleet import Fleet

    spec = load_scenario(scenario)
    if pose_period is not None:
        if not pose_period > 0:
            raise ScenarioError(f"--pose-period must be positive, got {pose_period}")
        spec = dataclasses.replace(spec, pose_period=pose_period)
    writer = TraceWriter()
    fleet = Fleet(spec, seed, trace=writer)
    runs = ScriptDriver(SimAdapter(fleet), spec.scripts).run(spec.duration if until is None else until)
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text(writer.dumps(), encoding="utf-8")
    for run_ in runs.values():
        last = run_.last
        outcome = (
            "no steps"
            if last is None
            else (
                f"last {run_.last_action} {last.status.value}"
                + (f" ({last.failure_kind}: {last.detail})" if last.failure_kind else "")
            )
        )
        typer.echo(f"{run_.robot}: {run_.done}/{run_.steps} steps done, {outcome}")
    typer.echo(f"t={fleet.now:.1f}s  {len(writer.records)} records -> {out}")
    if db is not None:
        from orchestrator.store import open_store
        from sim.trace import append_trace, to_events

        store = open_store(db)
        try:
            count = append_trace(store, to_events(writer.records, mission_id=mission), correlation_id=mission)
            typer.echo(f"appended {count} events to {store.url_for_display}")
        finally:
            store.close()


@sim_app.command("plot")
def plot(
    trace: Annotated[Path, typer.Argument(help="A trace written by `amrorch sim run`.")],
    out: Annotated[Path, typer.Option("-o", "--out", help="Image to write (PNG).")],
    map_file: Annotated[Path | None, typer.Option("--map", help="Map YAML, if not the trace's.")] = None,
) -> None:
    """Draw the map, planned paths, trajectories and failures of TRACE."""
    from sim.plot import plot_trace

    plot_trace(read_trace(trace), out, map_file=map_file, name=str(trace))
    typer.echo(f"wrote {out}")
