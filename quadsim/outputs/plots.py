"""Plain images of flights for reports, rendered headless (matplotlib's Agg canvas, no pyplot state).

``tracking_figure`` (one run, ``tracking.png``): each referenced axis against its reference beside its tracking
error, then the rotor thrusts against their limits and, when the vehicle moves in both x and y, the path seen from
above. ``compare_figure`` (``compare.png``): the tracking error of every run, one row per referenced axis and one
column per plant, a colour and a line style per controller, their position RMSE in the legend. A flight that
crashed or diverged is marked where it ended. Errors are the flown state minus the reference (the yaw's difference
wrapped into [-pi, pi)), in mm or mrad when they are small. Written atomically as PNG (``save_png``).
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure

from quadsim.outputs.artifacts import atomic_write
from quadsim.vehicle import state as S
from quadsim.vehicle.heading import follow, yaw_difference
from quadsim.vehicle.state import UNITS

if TYPE_CHECKING:  # a Run is what these functions are given: the simulation layer sits below
    from quadsim.sim.run import Run

WIDTH_IN, ROW_IN, DPI = 13.0, 2.3, 100
"""Figure width and height per row of panels in inches, and resolution (1300 px wide, 230 px a row)."""
LEFT_IN, TOP_IN, BOTTOM_IN = 0.85, 0.75, 0.55
"""Margins in inches: the y labels, the title (and a legend above the first panel), the x label."""
TITLE_LINE_IN = 0.22
"""A title's second line, in inches."""
MAX_POINTS = 3000
"""Most points drawn per curve (about two per pixel column): longer flights are thinned evenly."""
MIN_SPAN = 0.02
"""Smallest y-range of a value panel (m or rad), so that round-off is not magnified into curves."""
SMALL = 0.1
"""Errors whose largest magnitude is below this (m or rad) are drawn in mm or mrad."""
ROUND_OFF = 1e-9
"""m or rad: an error never larger than this is said to be zero to round-off."""
MOVES = 0.05
"""m: a horizontal axis whose reference spans more than this counts as moving (for the top view)."""
VEHICLE, REFERENCE, FAILURE = "tab:blue", "black", "tab:red"
ROTOR_COLORS = ("tab:blue", "tab:orange", "tab:green", "tab:purple")
"""Rotors 1-4; red is kept for failures, grey for the limits."""
LIMIT = "dimgray"
NEAR_LIMIT = 0.2
"""Fraction of the rotors' range: thrusts that come this close to a limit are drawn on the whole range."""


def _canvas(rows: int, cols: int, right_in: float = 0.25, wspace: float = 0.22, hspace: float = 0.42,
            **kw) -> tuple[Figure, np.ndarray]:
    """A figure of rows x cols panels with fixed margins (in inches: room for the title, the labels and, with
    ``right_in``, a legend at the right). Fixed margins draw in half the time of matplotlib's constrained layout."""
    height = ROW_IN * rows + TOP_IN + BOTTOM_IN
    fig = Figure(figsize=(WIDTH_IN, height), dpi=DPI)
    FigureCanvasAgg(fig)
    fig.subplots_adjust(left=LEFT_IN / WIDTH_IN, right=1.0 - right_in / WIDTH_IN, top=1.0 - TOP_IN / height,
                        bottom=BOTTOM_IN / height, hspace=hspace, wspace=wspace)
    return fig, fig.subplots(rows, cols, squeeze=False, **kw)


def _thin(run: Run) -> slice:
    """The rows of a run to draw."""
    return slice(None, None, max(1, run.samples // MAX_POINTS))


def _value(run: Run, rows: slice, i: int) -> np.ndarray:
    """State entry i as drawn: a wrapped yaw is unwrapped to follow its (possibly multi-turn) reference."""
    return follow(run.x[rows, i], run.x_ref[rows, i]) if i == S.PSI else run.x[rows, i]


def tracking_error(run: Run, rows: slice, i: int) -> np.ndarray:
    """Flown minus reference of state entry i (m or rad), the yaw's wrapped into [-pi, pi)."""
    if i == S.PSI:
        return np.array([yaw_difference(a, b) for a, b in zip(run.x[rows, i], run.x_ref[rows, i])])
    return run.x[rows, i] - run.x_ref[rows, i]


def error_scale(axis: str, largest: float) -> tuple[float, str]:
    """(factor, unit) to draw an axis's error in: mm or mrad below ``SMALL``, else m or rad."""
    unit = UNITS[axis]
    return (1e3, "m" + unit) if largest < SMALL else (1.0, unit)


def _failed(run: Run) -> bool:
    return run.status.failed


def _mark_end(ax, run: Run, label: bool) -> None:
    """A vertical line where a failed flight ended (labelled on the first panel)."""
    t_end = run.t[-1] if run.samples else 0.0
    ax.axvline(t_end, color=FAILURE, linewidth=1.2, linestyle="-.")
    if label:
        ax.annotate(f"{run.status} at {t_end:.2f} s", xy=(t_end, 1.0), xycoords=("data", "axes fraction"),
                    xytext=(-4, -12), textcoords="offset points", ha="right", color=FAILURE, fontsize=9)


def _moves_in_plane(run: Run) -> bool:
    return all(a in run.referenced and np.ptp(run.x_ref[:, S.AXIS_INDEX[a]]) > MOVES for a in ("x", "y")) or (
        np.ptp(run.x[:, S.X]) > MOVES and np.ptp(run.x[:, S.Y]) > MOVES)


def _tracking_grid(n_axes: int) -> np.ndarray:
    """(n_axes + 1, 2) panels: an axis a row, then the thrust row set apart, leaving room for its legend."""
    gap = 0.65  # in: above the thrust row, for its legend and the time label of the error column
    top = TOP_IN + TITLE_LINE_IN  # a second title line: the RMSE and the conditions
    height = ROW_IN * (n_axes + 1) + top + BOTTOM_IN + gap
    fig = Figure(figsize=(WIDTH_IN, height), dpi=DPI)
    FigureCanvasAgg(fig)
    left, right = LEFT_IN / WIDTH_IN, 1.0 - 0.25 / WIDTH_IN
    split = (BOTTOM_IN + ROW_IN) / height
    upper = fig.add_gridspec(n_axes, 2, width_ratios=(3, 2), left=left, right=right, top=1.0 - top / height,
                             bottom=split + gap / height, hspace=0.18, wspace=0.2)
    lower = fig.add_gridspec(1, 2, width_ratios=(3, 2), left=left, right=right, top=split,
                             bottom=BOTTOM_IN / height, wspace=0.2)
    thrust = fig.add_subplot(lower[0, 0])
    grid = np.empty((n_axes + 1, 2), dtype=object)
    for r in range(n_axes):
        grid[r, 0] = fig.add_subplot(upper[r, 0], sharex=thrust)
        grid[r, 1] = fig.add_subplot(upper[r, 1], sharex=thrust)
    grid[-1, 0], grid[-1, 1] = thrust, fig.add_subplot(lower[0, 1])
    return grid


def tracking_figure(run: Run) -> Figure:
    """One row per referenced axis (value and reference | error), then rotor thrusts (| the x-y path)."""
    axes_names = list(run.referenced)
    grid = _tracking_grid(len(axes_names))
    fig = grid[0, 0].figure
    rows = _thin(run)
    t = run.t[rows]
    failed = _failed(run)
    errors = {axis: tracking_error(run, rows, S.AXIS_INDEX[axis]) for axis in axes_names}
    # per unit, so that every position error is drawn in the same unit (and every angle's)
    largest: dict[str, float] = {}
    for axis, e in errors.items():
        largest[UNITS[axis]] = max(largest.get(UNITS[axis], 0.0), float(np.nanmax(np.abs(e))) if e.size else 0.0)
    for r, axis in enumerate(axes_names):
        i = S.AXIS_INDEX[axis]
        ax, ex = grid[r]
        ax.plot(t, _value(run, rows, i), color=VEHICLE, linewidth=1.6, label="flown")
        ax.plot(t, run.x_ref[rows, i], color=REFERENCE, linestyle="--", linewidth=1.0, label="reference")
        _at_least(ax, MIN_SPAN)
        ax.set_ylabel(f"{axis} [{UNITS[axis]}]")
        factor, unit = error_scale(axis, largest[UNITS[axis]])
        ex.plot(t, factor * errors[axis], color=VEHICLE, linewidth=1.0)
        ex.axhline(0.0, color=REFERENCE, linewidth=0.8)
        ex.set_ylabel(f"{axis} error [{unit}]")
        if errors[axis].size and float(np.nanmax(np.abs(errors[axis]))) < ROUND_OFF:
            ex.text(0.5, 0.6, "zero to round-off", transform=ex.transAxes, ha="center", fontsize=9, color=LIMIT)
        for a in (ax, ex):
            a.grid(alpha=0.3)
            if failed:
                _mark_end(a, run, label=(r == 0 and a is ax))
        if r == 0:
            ax.legend(loc="lower left", bbox_to_anchor=(0.0, 1.0), ncols=2, fontsize=8, frameon=False)
            ex.set_title("flown - reference", fontsize=9, loc="left")
    thrust_ax, plane_ax = grid[-1]
    for k in range(4):
        thrust_ax.plot(t, run.thrust[rows, k], color=ROTOR_COLORS[k], linewidth=1.0, label=f"rotor {k + 1}")
    lo, hi = run.thrust_limits
    span = hi - lo
    shown = run.thrust[rows]
    low, high = (float(np.nanmin(shown)), float(np.nanmax(shown))) if shown.size else (lo, hi)
    near_limit = low < lo + NEAR_LIMIT * span or high > hi - NEAR_LIMIT * span
    label = f"limits {lo:.3g} and {hi:.3g} N" + ("" if near_limit else " (beyond the panel)")
    for value in (lo, hi):
        thrust_ax.axhline(value, color=LIMIT, linestyle=":", linewidth=1.4, label=label if value == lo else None)
    if near_limit:
        thrust_ax.set_ylim(lo - 0.08 * span, hi + 0.08 * span)
    else:  # far from both limits: the panel is the thrusts' own range, so that their changes can be read
        pad = max(0.1 * (high - low), 0.02 * span)
        thrust_ax.set_ylim(low - pad, high + pad)
    thrust_ax.set_ylabel("rotor thrust [N]")
    thrust_ax.set_xlabel("time [s]")
    thrust_ax.legend(loc="lower left", bbox_to_anchor=(0.0, 1.0), ncols=5, fontsize=8, frameon=False)
    thrust_ax.grid(alpha=0.3)
    if failed:
        _mark_end(thrust_ax, run, label=False)
    if _moves_in_plane(run):
        plane_ax.plot(run.x_ref[rows, S.X], run.x_ref[rows, S.Y], color=REFERENCE, linestyle="--", linewidth=1.0)
        plane_ax.plot(run.x[rows, S.X], run.x[rows, S.Y], color=VEHICLE, linewidth=1.2)
        if failed:
            plane_ax.plot(run.x[-1, S.X], run.x[-1, S.Y], marker="x", color=FAILURE, markersize=9)
        plane_ax.set_aspect("equal", adjustable="datalim")
        plane_ax.set_xlabel("x [m]")
        plane_ax.set_ylabel("y [m]")
        plane_ax.set_title("seen from above", fontsize=9, loc="left")
        plane_ax.grid(alpha=0.3)
    else:
        plane_ax.set_visible(False)
    for a in grid[:-1].flat:
        a.tick_params(labelbottom=False)
    grid[-2, 1].tick_params(labelbottom=True)
    grid[-2, 1].set_xlabel("time [s]")
    fig.suptitle(f"{run.scenario}: {run.label}, {run.status}" + (f" ({run.reason})" if run.reason else "")
                 + f"\n{_conditions(run)}", fontsize=11)
    return fig


def _conditions(run: Run) -> str:
    """One line: the RMSE of each referenced axis and what the flight flew in (vehicle, wind, aerodynamics,
    delivered-thrust changes), for a title."""
    rmse = run.metrics["rmse"]
    parts = []
    for axis in [*run.referenced, "position"]:
        value = rmse.get(axis)
        if value is not None:
            unit = UNITS.get(axis, "m")
            parts.append(f"{axis} {value * 1e3:.3g} m{unit}" if value < SMALL else f"{axis} {value:.3g} {unit}")
    text = "RMSE " + ", ".join(parts) if parts else "no RMSE"
    flew = [f"vehicle {run.vehicle_name}"]
    if run.air is not None and len(run.air) and np.abs(run.air).max() > 0:
        flew.append(f"air moving up to {np.linalg.norm(run.air, axis=1).max():.2g} m/s")
    elif run.wind is not None and len(run.wind) and np.abs(run.wind).max() > 0:
        flew.append(f"wind force up to {np.linalg.norm(run.wind, axis=1).max():.2g} N")
    if run.rotor_aero is not None:
        flew.append("rotor and frame aerodynamics")
    if run.delivered is not None:
        flew.append("rotor faults or battery")
    return f"{text}; {', '.join(flew)}"


def _at_least(ax, span: float) -> None:
    lo, hi = ax.get_ylim()
    if hi - lo < span:
        mid = 0.5 * (lo + hi)
        ax.set_ylim(mid - span / 2, mid + span / 2)


STYLES = ("-", "--", "-.", ":")
"""Line styles cycled over the controllers, with the colours: two that fly alike still read as two."""
SPREAD = 20.0
"""A row whose flights' largest errors differ by more than this factor is drawn on a symmetric log scale, linear
within the smallest of them (but over at most ``DECADES`` decades): millimetres stay readable beside centimetres."""
DECADES = 2
LABEL_CHARS = 28
"""Longest controller name in a legend; a longer one (an import path) keeps its end."""


def _label(name: str) -> str:
    return name if len(name) <= LABEL_CHARS else "..." + name[-(LABEL_CHARS - 3):]


def _rmse_text(run: Run | None) -> str:
    """The position RMSE of a run in mm (or m when large), for a legend; '-' when absent, the status if failed."""
    if run is None:
        return "-"
    if _failed(run):
        return str(run.status)
    value = run.metrics["rmse"].get("position")
    if value is None:
        return "-"
    return f"{value * 1e3:.3g}" if value < 1.0 else f"{value:.3g} m"


def compare_figure(runs: Sequence[Run], title: str) -> Figure:
    """The tracking error of every run: a row per referenced axis, a column per plant, a colour and a line style per
    controller, its position RMSE on each plant in the legend.

    The rows share their y-range across plants, so that a plant's larger error reads as larger; that range is set
    by the flights that completed (a failed flight's error runs off it, and is marked where it ended). A row whose
    flights differ by more than ``SPREAD`` in their largest error is drawn on a symmetric log scale.
    """
    referenced = list(runs[0].referenced) if runs else []
    plants = list(dict.fromkeys(r.plant for r in runs))
    controllers = list(dict.fromkeys(r.controller for r in runs))
    colors = {c: f"C{k % 10}" for k, c in enumerate(controllers)}
    styles = {c: STYLES[k % len(STYLES)] for k, c in enumerate(controllers)}
    # earlier controllers drawn wider too, so that two that fly alike (models 1 and 2) both stay visible
    last = max(1, len(controllers) - 1)
    widths = {c: 1.0 + 1.6 * (len(controllers) - 1 - k) / last for k, c in enumerate(controllers)}
    failures = {p: [f"{_label(r.controller)} {r.status}" for r in runs if r.plant == p and _failed(r)] for p in plants}
    by_key = {(r.controller, r.plant): r for r in runs}
    labels = [f"{_label(c)}: {' | '.join(_rmse_text(by_key.get((c, p))) for p in plants)}" for c in controllers]
    right_in = min(4.5, 0.4 + 0.075 * max(len(t) for t in labels + [" | ".join(plants) + " [mm]"]))
    fig, grid = _canvas(max(1, len(referenced)), max(1, len(plants)), right_in=right_in, wspace=0.06, hspace=0.12,
                        sharex=True, sharey="row")
    for r, axis in enumerate(referenced):
        i = S.AXIS_INDEX[axis]
        errors = {(run.controller, run.plant): tracking_error(run, _thin(run), i) for run in runs}
        good = [np.nanmax(np.abs(errors[(run.controller, run.plant)])) for run in runs
                if not _failed(run) and run.samples]
        largest = max(good) if good else max((np.nanmax(np.abs(e)) for e in errors.values() if e.size), default=0.0)
        factor, unit = error_scale(axis, largest)
        visible = [g for g in good if g > ROUND_OFF]
        spread = bool(visible) and max(visible) / min(visible) > SPREAD
        for c, plant in enumerate(plants):
            ax = grid[r, c]
            ax.axhline(0.0, color=REFERENCE, linewidth=0.8)
            for run in (x for x in runs if x.plant == plant):
                rows = _thin(run)
                e = factor * errors[(run.controller, run.plant)]
                ax.plot(run.t[rows], e, color=colors[run.controller], linewidth=widths[run.controller],
                        linestyle=styles[run.controller])
                if _failed(run) and run.samples:
                    ax.plot(run.t[-1], np.clip(e[-1], -1.05 * factor * largest, 1.05 * factor * largest),
                            marker="x", color=colors[run.controller], markersize=9, markeredgewidth=2)
            ax.grid(alpha=0.3)
            if r == 0:
                note = f"\n{', '.join(failures[plant])}" if failures[plant] else ""
                ax.set_title(f"on {plant}{note}", fontsize=10, color=FAILURE if note else "black")
            if c == 0:
                ax.set_ylabel(f"{axis} error [{unit}" + (", log]" if spread else "]"))
            if r == len(referenced) - 1:
                ax.set_xlabel("time [s]")
        if spread:
            linear = max(min(visible), max(visible) / 10**DECADES)
            grid[r, 0].set_yscale("symlog", linthresh=factor * linear, linscale=1.0)
            decades = 10.0 ** np.arange(np.ceil(np.log10(2 * factor * linear)), np.log10(1.1 * factor * largest))
            grid[r, 0].set_yticks(np.concatenate([-decades[::-1], [0.0], decades]))  # none in the linear band
        if largest > 0:
            grid[r, 0].set_ylim(-1.1 * factor * largest, 1.1 * factor * largest)
    handles = [grid[0, 0].plot([], [], color=colors[c], linewidth=2, linestyle=styles[c])[0] for c in controllers]
    fig.legend(handles, labels, loc="upper right", bbox_to_anchor=(1.0, 1.0 - TOP_IN / fig.get_figheight()),
               fontsize=9, title=f"position RMSE [mm]\n{' | '.join(plants)}", title_fontsize=9, frameon=False,
               handlelength=3.0)
    fig.suptitle(f"{title}: tracking error, flown - reference (x: where a failed flight ended)")
    return fig


def save_png(fig: Figure, path: Path) -> Path:
    """Write a figure to a PNG atomically."""
    return atomic_write(Path(path), lambda tmp: fig.savefig(tmp, format="png"))

