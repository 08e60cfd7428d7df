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

from quadsim import state as S
from quadsim.artifacts import atomic_write
from quadsim.run import Run

WIDTH_IN, PANEL_IN, DPI = 12.0, 2.6, 100
"""Figure width and height per panel in inches, and resolution: 1200 px wide, 260 px per panel."""
UNITS = {"x": "m", "y": "m", "z": "m", "phi": "rad", "theta": "rad", "psi": "rad"}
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
        ax.plot(t, run.x[rows, i], color="tab:blue", linewidth=1.6, label=axis)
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
            ax.plot(run.t[rows], run.x[rows, i], color=color, linestyle=PLANT_STYLES.get(run.plant, "-"),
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
