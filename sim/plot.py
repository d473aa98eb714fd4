"""Draw a simulation trace: the map, named locations, planned paths, trajectories, failures, faults.

`plot_trace(records, out)` renders with matplotlib's Agg backend into a PNG (or
any format matplotlib writes from the suffix). It reads only the trace and the
map file named in its `meta` record; it does not re-run the simulation.
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

import matplotlib

matplotlib.use("Agg")  # headless: never open a window, never need a display

import matplotlib.pyplot as plt
from matplotlib.patches import Rectangle

from sim.gridmap import FREE, OccupancyGrid
from sim.trace import TraceError, TraceRecord

_COLOURS = ("tab:blue", "tab:orange", "tab:green", "tab:purple", "tab:brown", "tab:pink", "tab:olive")


def plot_trace(records: Sequence[TraceRecord], out: Path, map_file: Path | None = None, name: str = "") -> None:
    """Render the trace into `out`. TraceError when there is no meta record or no readable map."""
    meta = next((r.data for r in records if r.kind == "meta"), None)
    if meta is None:
        raise TraceError(f"{name or 'trace'}: no 'meta' record (was it written by `amrorch sim run`?)")
    map_path = map_file or Path(meta["map"])
    if not map_path.is_file():
        raise TraceError(f"{name or 'trace'}: map file {map_path} not found (pass --map)")
    grid = OccupancyGrid.load(map_path)

    fig, ax = plt.subplots(figsize=(8, 8 * (grid.extent[3] - grid.extent[2]) / (grid.extent[1] - grid.extent[0]) + 0.6))
    ax.imshow(
        grid.state != FREE, cmap="Greys", origin="lower", extent=grid.extent, vmin=0, vmax=1.6, interpolation="nearest"
    )
    moved = {r.data["target"] for r in records if r.kind == "fault" and r.data["type"] == "move_wall"}
    for label, rect in meta.get("walls", {}).items():
        if label in moved:
            _rect(ax, rect, "sienna", 0.5, f"{label} (moved away)", fill=False)
        else:
            _rect(ax, rect, "sienna", 0.5, label)
    for label, rect in meta.get("corridors", {}).items():
        _rect(ax, rect, "gold", 0.25, label, fill=False)

    robots = list(meta.get("robots", []))
    colour = {robot: _COLOURS[i % len(_COLOURS)] for i, robot in enumerate(robots)}
    poses: dict[str, list[tuple[float, float, float]]] = {r: [] for r in robots}
    for r in records:
        if r.kind == "pose":
            poses.setdefault(r.data["robot"], []).append((r.t, r.data["x"], r.data["y"]))
        elif r.kind == "path":
            xs, ys = zip(*r.data["points"]) if r.data["points"] else ((), ())
            ax.plot(xs, ys, linestyle="--", linewidth=0.9, color=colour.get(r.data["robot"], "grey"), alpha=0.6)
    for robot, samples in poses.items():
        if samples:
            ax.plot(
                [s[1] for s in samples],
                [s[2] for s in samples],
                linewidth=2.0,
                color=colour.get(robot, "grey"),
                label=f"{robot} trajectory",
            )

    stock = meta.get("inventory", {})
    for name_, pose in meta.get("locations", {}).items():
        ax.plot(pose[0], pose[1], marker="s", markersize=7, color="tab:cyan", markeredgecolor="black")
        held = ", ".join(f"{n} {t}" for t, n in stock.get(name_, {}).items())
        label = f"{name_}\n[{held}]" if held else name_
        ax.annotate(label, (pose[0], pose[1]), textcoords="offset points", xytext=(6, -18 if held else -12), fontsize=8)

    for r in records:
        if r.kind == "action_finished" and r.data["status"] == "FAILURE":
            x, y = _pose_at(poses.get(r.data["robot"], []), r.t)
            ax.plot(x, y, marker="X", markersize=14, color="red", markeredgecolor="black")
            ax.annotate(
                f"{r.data['failure_kind']}\n{r.data['action']} t={r.t:.1f}s",
                (x, y),
                textcoords="offset points",
                xytext=(8, 6),
                fontsize=8,
                color="darkred",
                bbox={"boxstyle": "round", "fc": "white", "ec": "darkred", "alpha": 0.85},
            )
        elif r.kind == "fault":
            if "rect" in r.data:
                _rect(ax, r.data["rect"], "red", 0.45, f"{r.data['type']} {r.data['target']} t={r.t:.0f}s")
            elif r.data["type"] in ("close_corridor", "open_corridor"):
                rect = meta.get("corridors", {}).get(r.data["target"])
                if rect is not None and r.data["type"] == "close_corridor":
                    _rect(ax, rect, "red", 0.45, f"closed t={r.t:.0f}s")

    ax.set_xlim(grid.extent[0], grid.extent[1])
    ax.set_ylim(grid.extent[2], grid.extent[3])
    ax.set_aspect("equal")
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    ax.set_title(f"{meta.get('scenario', '')}  seed {meta.get('seed', '?')}  (failures: red X)")
    if any(poses.values()):
        ax.legend(loc="lower left", fontsize=8)
    fig.tight_layout()
    out.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(out, dpi=110)
    plt.close(fig)


def _rect(ax, rect: Sequence[float], colour: str, alpha: float, label: str, fill: bool = True) -> None:
    x0, y0, x1, y1 = rect
    ax.add_patch(
        Rectangle(
            (x0, y0),
            x1 - x0,
            y1 - y0,
            facecolor=colour if fill else "none",
            edgecolor=colour,
            alpha=alpha if fill else 0.9,
            linewidth=1.2,
            linestyle="-" if fill else ":",
        )
    )
    ax.annotate(label, (x0, y1), textcoords="offset points", xytext=(0, 2), fontsize=6, color=colour)


def _pose_at(samples: list[tuple[float, float, float]], t: float) -> tuple[float, float]:
    """The last sampled position at or before t (the first one if none precedes it)."""
    best = samples[0] if samples else (0.0, 0.0, 0.0)
    for sample in samples:
        if sample[0] > t:
            break
        best = sample
    return best[1], best[2]
