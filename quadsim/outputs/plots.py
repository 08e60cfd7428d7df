"""Plain images for reports, rendered headless (matplotlib's Agg canvas, no pyplot state).

``tracking_figure``: each referenced axis against its reference, and the rotor thrusts with their limits, for one
run. ``compare_figure``: the referenced axes of every run overlaid, one panel per axis, like the thesis's figures
4.2-4.12. Both are written atomically as PNG.
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure

from quadsim.outputs.artifacts import atomic_write
from quadsim.sim.run import Run
from quadsim.vehicle import state as S
from quadsim.vehicle.heading import follow
from quadsim.vehicle.state import UNITS

WIDTH_IN, PANEL_IN, DPI = 12.0, 2.6, 100
"""Figure width and height per panel in inches, and resolution: 1200 px wide, 260 px per panel."""
PLANT_STYLES = {"linear": ":", "nonlinear": "--", "mujoco": "-"}
MAX_POINTS = 20000
"""Most points drawn per curve: longer flights are thinned evenly (the picture is the same, the memory is not)."""
MIN_SPAN = 0.02
"""Smallest y-range of an axis panel (m or rad), so that round-off is not magnified into curves."""


def _figure(panels: int) -> tuple[Figure, list]:
    fig = Figure(figsize=(WIDTH_IN, PANEL_IN * panels), dpi=DPI, layout="constrained")
    FigureCanvasAgg(fig)
    axes = fig.subplots(panels, 1, sharex=True, squeeze=False)[:, 0]
    return fig, list(axes)


def _thin(run: Run) -> slice:
    """The rows of a run to draw."""
    return slice(None, None, max(1, run.samples // MAX_POINTS))


def _shown(run: Run, rows: slice, i: int):
    """State entry i of a run as drawn: a wrapped yaw is unwrapped to follow its (possibly multi-turn) reference."""
    return follow(run.x[rows, i], run.x_ref[rows, i]) if i == S.PSI else run.x[rows, i]


def _at_least(ax, span: float) -> None:
    lo, hi = ax.get_ylim()
    if hi - lo < span:
        mid = 0.5 * (lo + hi)
        ax.set_ylim(mid - span / 2, mid + span / 2)


def tracking_figure(run: Run) -> Figure:
    """One panel per referenced axis (state and reference against time), then the rotor thrusts."""
    axes_names = list(run.referenced)
    fig, axes = _figure(len(axes_names) + 1)
    rows = _thin(run)
    t = run.t[rows]
    for ax, axis in zip(axes, axes_names):
        i = S.AXIS_INDEX[axis]
        ax.plot(t, _shown(run, rows, i), color="tab:blue", linewidth=1.6, label=axis)
        ax.plot(t, run.x_ref[rows, i], color="black", linestyle="--", linewidth=1.0, label="reference")
        _at_least(ax, MIN_SPAN)
        ax.set_ylabel(f"{axis} [{UNITS[axis]}]")
        ax.legend(loc="upper right", fontsize=8)
        ax.grid(alpha=0.3)
    ax = axes[-1]
    for k in range(4):
        ax.plot(t, run.thrust[rows, k], linewidth=1.0, label=f"rotor {k + 1}")
    lo, hi = run.thrust_limits
    for limit in (lo, hi):
        ax.axhline(limit, color="tab:red", linestyle="--", linewidth=1.0)
    ax.set_ylabel("thrust [N]")
    ax.set_xlabel("time [s]")
    ax.legend(loc="upper right", fontsize=8, ncols=4)
    ax.grid(alpha=0.3)
    fig.suptitle(f"{run.scenario}: {run.label}, {run.status}" + (f" ({run.reason})" if run.reason else ""))
    return fig


def compare_figure(runs: Sequence[Run], title: str) -> Figure:
    """The referenced axes of every run overlaid, one panel per axis; colour per controller, line per plant."""
    referenced = list(runs[0].referenced) if runs else []
    fig, axes = _figure(max(1, len(referenced)))
    colors = {}
    for ax, axis in zip(axes, referenced):
        i = S.AXIS_INDEX[axis]
        longest = max(runs, key=lambda r: r.samples)
        rows = _thin(longest)
        ax.plot(longest.t[rows], longest.x_ref[rows, i], color="black", linestyle="--", linewidth=1.2, label="reference")
        for run in runs:
            color = colors.setdefault(run.controller, f"C{len(colors) % 10}")
            rows = _thin(run)
            ax.plot(run.t[rows], _shown(run, rows, i), color=color, linestyle=PLANT_STYLES.get(run.plant, "-"),
                    linewidth=1.0, label=run.label)
        _at_least(ax, MIN_SPAN)
        ax.set_ylabel(f"{axis} [{UNITS[axis]}]")
        ax.grid(alpha=0.3)
    axes[0].legend(loc="upper left", fontsize=7, ncols=3)
    axes[-1].set_xlabel("time [s]")
    fig.suptitle(title)
    return fig


def save_png(fig: Figure, path: Path) -> Path:
    """Write a figure to a PNG atomically."""
    return atomic_write(Path(path), lambda tmp: fig.savefig(tmp, format="png"))


def image_size(fig: Figure) -> tuple[int, int]:
    """(width, height) in pixels that ``save_png`` produces."""
    w, h = fig.get_size_inches() * fig.dpi
    return int(round(w)), int(round(h))


def sweep_figures(rows, controllers: Sequence[str], parameters: Sequence[str]) -> dict[str, Figure]:
    """``rmse_vs_parameters``: position RMSE against each varied parameter, per controller (failures marked at
    the top); ``success_region``: which runs completed over the first two varied parameters, one panel per
    controller (only with two or more parameters)."""
    figures = {}
    if not rows or not parameters:
        return figures
    fig = Figure(figsize=(WIDTH_IN, PANEL_IN * len(parameters)), dpi=DPI, layout="constrained")
    FigureCanvasAgg(fig)
    axes = fig.subplots(len(parameters), 1, squeeze=False)[:, 0]
    completed_rmse = [r["rmse_position"] for r in rows if r["status"] == "completed" and r["rmse_position"] == r["rmse_position"]]
    top = max(completed_rmse) * 1.5 if completed_rmse else 1.0
    for ax, param in zip(axes, parameters):
        for k, name in enumerate(controllers):
            ok = [(r[param], r["rmse_position"]) for r in rows if r["controller"] == name and r["status"] == "completed"]
            bad = [r[param] for r in rows if r["controller"] == name and r["status"] != "completed"]
            if ok:
                ax.scatter(*zip(*ok), s=14, color=f"C{k}", label=name)
            if bad:
                ax.scatter(bad, [top] * len(bad), s=30, marker="x", color=f"C{k}")
        ax.set_xlabel(param)
        ax.set_ylabel("position RMSE [m]")
        ax.set_yscale("log")
        ax.grid(alpha=0.3)
    axes[0].legend(fontsize=8, ncols=min(len(controllers), 6))
    fig.suptitle("position RMSE against each varied parameter (x at the top: crashed, diverged or error)")
    figures["rmse_vs_parameters"] = fig
    if len(parameters) >= 2:
        px, py = parameters[0], parameters[1]
        n = len(controllers)
        fig = Figure(figsize=(WIDTH_IN, 3.2 * ((n + 2) // 3)), dpi=DPI, layout="constrained")
        FigureCanvasAgg(fig)
        grid = fig.subplots((n + 2) // 3, 3, squeeze=False)
        for ax, name in zip(grid.flat, controllers):
            mine = [r for r in rows if r["controller"] == name]
            for ok, color, label in ((True, "tab:green", "completed"), (False, "tab:red", "failed")):
                pts = [(r[px], r[py]) for r in mine if (r["status"] == "completed") == ok]
                if pts:
                    ax.scatter(*zip(*pts), s=14, color=color, label=label)
            ax.set_title(name)
            ax.set_xlabel(px)
            ax.set_ylabel(py)
            ax.grid(alpha=0.3)
        for ax in list(grid.flat)[n:]:
            ax.set_visible(False)
        grid.flat[0].legend(fontsize=8)
        fig.suptitle(f"success region over {px} and {py}")
        figures["success_region"] = fig
    return figures
