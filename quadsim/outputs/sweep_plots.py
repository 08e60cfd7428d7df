"""The images of a sweep: how each controller's tracking varies with the mismatch, and where it fails.

``rmse_vs_parameters``: position RMSE against each varied parameter (a vector parameter such as the wind against
its magnitude; a parameter whose value never changes gets no panel), a colour per controller, failed flights
marked at the top. ``success_region``: one panel per controller over the first two varying columns (two scalar
parameters, or two components of a vector), each flight a point coloured by its RMSE on one shared logarithmic
scale, failed flights as red crosses.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.colors import LogNorm
from matplotlib.figure import Figure

from quadsim.sim.status import Status

WIDTH_IN, ROW_IN, DPI = 13.0, 2.8, 100
FAILURE = "tab:red"
MARKERS = ("o", "s", "^", "D", "v", "P", "*", "h")
"""One marker shape per controller, so that controllers whose points coincide stay distinguishable."""
DODGE = 0.004
"""Horizontal offset between controllers' points, as a fraction of the parameter's range."""
CONSTANT = 1e-12
"""A parameter whose values span less than this never varied."""


def _values(rows: Sequence[dict[str, Any]], parameter) -> np.ndarray:
    """A parameter's value in each row: the scalar, or the magnitude of the vector."""
    cols = np.array([[float(r[c]) for c in parameter.columns] for r in rows])
    return cols[:, 0] if len(parameter.columns) == 1 else np.linalg.norm(cols, axis=1)


def _label(parameter, magnitude: bool) -> str:
    unit = f" [{parameter.unit}]" if parameter.unit else ""
    return f"|{parameter.key}|{unit}" if magnitude else f"{parameter.key}{unit}"


def _column_label(parameter, column: str) -> str:
    return f"{column} [{parameter.unit}]" if parameter.unit else column


def _completed(row) -> bool:
    return row["status"] == Status.COMPLETED and row["rmse_position"] == row["rmse_position"]


def sweep_figures(rows: Sequence[dict[str, Any]], controllers: Sequence[str],
                  parameters: Sequence, title: str = "") -> dict[str, Figure]:
    """The sweep's figures by file stem; ``parameters`` are ``quadsim.batch.sweep.plan.SweptParameter``s, ``title``
    names the sweep in their titles (``sweep mass on payload``)."""
    if not rows or not parameters:
        return {}
    varying = [p for p in parameters if np.ptp(_values(rows, p)) > CONSTANT]
    figures = {}
    if varying:
        figures["rmse_vs_parameters"] = _rmse_figure(rows, controllers, varying, title)
    plane = [(p, c) for p in parameters for c in p.columns
             if np.ptp([float(r[c]) for r in rows]) > CONSTANT][:2]
    if len(plane) == 2:
        figures["success_region"] = _region_figure(rows, controllers, plane, title)
    return figures


def _rmse_figure(rows, controllers, varying, title: str) -> Figure:
    n = len(varying)
    fig = Figure(figsize=(WIDTH_IN, ROW_IN * n + 0.9), dpi=DPI)
    FigureCanvasAgg(fig)
    height = fig.get_figheight()
    fig.subplots_adjust(left=0.07, right=1.0 - 2.6 / WIDTH_IN, top=1.0 - 0.5 / height, bottom=0.55 / height,
                        hspace=0.45)
    axes = fig.subplots(n, 1, squeeze=False)[:, 0]
    good = [float(r["rmse_position"]) for r in rows if _completed(r)]
    top = max(good) * 1.6 if good else 1.0
    labels = {}
    for name in controllers:
        flown = [float(r["rmse_position"]) for r in rows if r["controller"] == name and _completed(r)]
        labels[name] = f"{name}: median {np.median(flown) * 1e3:.3g} mm" if flown else f"{name}: none completed"
    for ax, parameter in zip(axes, varying):
        values = _values(rows, parameter)
        dodge = DODGE * float(np.ptp(values))  # side by side: controllers that fly alike do not hide each other
        for k, name in enumerate(controllers):
            shift = (k - (len(controllers) - 1) / 2) * dodge
            mine = [(v + shift, r) for v, r in zip(values, rows) if r["controller"] == name]
            ok = [(v, float(r["rmse_position"])) for v, r in mine if _completed(r)]
            bad = [v for v, r in mine if not _completed(r)]
            if ok:
                ax.scatter(*zip(*ok), s=30, facecolors="none", edgecolors=f"C{k}", linewidths=1.3,
                           marker=MARKERS[k % len(MARKERS)], label=labels[name])
            if bad:
                ax.scatter(bad, [top] * len(bad), s=40, marker="x", color=f"C{k}")
        ax.set_xlabel(_label(parameter, len(parameter.columns) > 1))
        ax.set_ylabel("position RMSE [m]")
        ax.set_yscale("log")
        ax.grid(alpha=0.3, which="both")
    handles, labels = axes[0].get_legend_handles_labels()
    fig.legend(handles, labels, loc="upper right", bbox_to_anchor=(1.0, 1.0 - 0.5 / height),
               title="controller, position RMSE", frameon=False, fontsize=9)
    fig.suptitle(f"{title + ': ' if title else ''}position RMSE against each varied parameter (controllers set "
                 f"{DODGE:.1%} of its range apart; x at the top: failed)")
    return fig


def _region_figure(rows, controllers, plane, title: str) -> Figure:
    (px, cx), (py, cy) = plane
    n = len(controllers)
    ncols = min(3, n)
    nrows = (n + ncols - 1) // ncols
    fig = Figure(figsize=(WIDTH_IN, 3.4 * nrows + 0.9), dpi=DPI)
    FigureCanvasAgg(fig)
    height = fig.get_figheight()
    fig.subplots_adjust(left=0.07, right=0.88, top=1.0 - 0.65 / height, bottom=0.6 / height, hspace=0.3, wspace=0.3)
    grid = fig.subplots(nrows, ncols, squeeze=False, sharex=True, sharey=True)
    good = np.array([float(r["rmse_position"]) for r in rows if _completed(r) and float(r["rmse_position"]) > 0])
    norm = LogNorm(vmin=good.min(), vmax=max(good.max(), good.min() * 1.01)) if good.size else None
    points = None
    for ax, name in zip(grid.flat, controllers):
        mine = [r for r in rows if r["controller"] == name]
        ok = [r for r in mine if _completed(r) and float(r["rmse_position"]) > 0]
        bad = [r for r in mine if not _completed(r)]
        if ok:
            points = ax.scatter([float(r[cx]) for r in ok], [float(r[cy]) for r in ok], s=28, norm=norm,
                                c=[float(r["rmse_position"]) for r in ok], cmap="viridis")
        if bad:
            ax.scatter([float(r[cx]) for r in bad], [float(r[cy]) for r in bad], s=40, marker="x", color=FAILURE,
                       label="failed")
        ax.set_title(f"{name}: {len(ok)} of {len(mine)} completed", fontsize=10)
        ax.grid(alpha=0.3)
    for ax in grid[-1]:
        ax.set_xlabel(_column_label(px, cx))
        ax.tick_params(labelbottom=True)
    for ax in grid[:, 0]:
        ax.set_ylabel(_column_label(py, cy))
    for ax in list(grid.flat)[n:]:
        ax.set_visible(False)
    if points is not None:
        bar = fig.colorbar(points, ax=list(grid.flat), fraction=0.03, pad=0.02)
        bar.set_label("position RMSE [m]")
    fig.suptitle(f"{title + ': ' if title else ''}where each controller flies, over {cx} and {cy} (colour: RMSE; "
                 "red x: failed)")
    return fig
