"""What the images show, read back from the figures themselves (matplotlib's artists): an error panel per axis in
a unit its size reads in, limit lines that are labelled and not a rotor's colour, a failed flight marked where it
ended, a top view when the vehicle moves in x and y, compare errors with a column per plant and the legend outside
every panel, sweep panels with units, vectors by magnitude, no constant parameter, and the success region coloured
by RMSE."""

from __future__ import annotations

import numpy as np
import pytest
from helpers import flown, scenario_file
from matplotlib.colors import to_rgba

from quadsim.batch.sweep.plan import SweptParameter
from quadsim.outputs.plots import LIMIT, ROTOR_COLORS, compare_figure, tracking_figure
from quadsim.outputs.sweep_plots import DODGE, sweep_figures
from quadsim.scenario import load_scenario
from quadsim.vehicle import state as S

FAST_EIGHT = """
duration = 6.0
[reference]
interpolation = "smooth"
waypoints = [ { t = 0.0, x = 0.0, y = 0.0, z = 1.0, psi = 0.0 } ]
figure_eight = { start = 0.5, period = 5.0, cycles = 1, size = [1.0, 0.5] }
"""


@pytest.fixture(scope="module")
def eight(tmp_path_factory):
    path = scenario_file(tmp_path_factory.mktemp("plots"), FAST_EIGHT)
    return load_scenario(path)


def visible_axes(fig):
    return [a for a in fig.axes if a.get_visible()]


def test_tracking_has_an_error_panel_per_axis_in_a_readable_unit_and_a_top_view(eight):
    run = flown(eight, controller="model3", plant="nonlinear")
    fig = tracking_figure(run)
    labels = [a.get_ylabel() for a in visible_axes(fig)]
    for axis in run.referenced:
        assert f"{axis} [{S.UNITS[axis]}]" in labels
        unit = "mm" if S.UNITS[axis] == "m" else "mrad"  # errors of millimetres and milliradians
        assert f"{axis} error [{unit}]" in labels
    error_ax = next(a for a in fig.axes if a.get_ylabel() == "x error [mm]")
    drawn = error_ax.lines[0].get_ydata()
    i = S.X
    expected = 1e3 * (run.x[:, i] - run.x_ref[:, i])[::max(1, run.samples // 3000)]
    np.testing.assert_allclose(drawn, expected)  # flown minus reference, not the other way round
    top = next(a for a in fig.axes if a.get_xlabel() == "x [m]")
    assert top.get_visible() and top.get_ylabel() == "y [m]"


def test_thrust_limits_are_labelled_lines_apart_from_the_rotors_colours(eight):
    fig = tracking_figure(flown(eight, controller="model3", plant="linear"))
    thrust = next(a for a in fig.axes if a.get_ylabel() == "rotor thrust [N]")
    limits = [ln for ln in thrust.lines if ln.get_linestyle() == ":"]
    assert len(limits) == 2 and all(to_rgba(ln.get_color()) == to_rgba(LIMIT) for ln in limits)
    assert to_rgba(LIMIT) not in {to_rgba(c) for c in ROTOR_COLORS}
    legend = [t.get_text() for t in thrust.get_legend().get_texts()]
    assert legend[:4] == ["rotor 1", "rotor 2", "rotor 3", "rotor 4"] and legend[4].startswith("limits 0 and 6")


def test_a_crash_is_marked_where_it_ended_and_a_hover_has_no_top_view(tmp_path):
    crash = flown("step", controller="model1", plant="nonlinear")
    assert crash.status.value == "crashed"
    fig = tracking_figure(crash)
    marks = [ln for a in fig.axes for ln in a.lines if ln.get_linestyle() == "-." and len(set(ln.get_xdata())) == 1]
    assert marks and all(ln.get_xdata()[0] == pytest.approx(crash.t[-1]) for ln in marks)
    assert any(f"crashed at {crash.t[-1]:.2f} s" in t.get_text() for a in fig.axes for t in a.texts)
    hover = tracking_figure(flown("hover", controller="model3", plant="linear"))
    assert not any(a.get_xlabel() == "x [m]" and a.get_visible() for a in hover.axes)


def test_compare_plots_errors_a_column_per_plant_a_colour_per_controller_legend_outside(eight):
    runs = [flown(eight, controller=c, plant=p) for c in ("model3", "mpc") for p in ("linear", "nonlinear")]
    fig = compare_figure(runs, "eight")
    axes = visible_axes(fig)
    assert len(axes) == len(runs[0].referenced) * 2
    assert [a.get_title() for a in axes[:2]] == ["on linear", "on nonlinear"]
    row = axes[:2]  # a row shares its range, so that the larger error on the nonlinear plant reads as larger
    assert row[0].get_ylim() == row[1].get_ylim()
    drawn = [ln for ln in axes[0].lines if len(ln.get_xdata()) > 2]
    assert len({to_rgba(ln.get_color()) for ln in drawn}) == 2  # one per controller (the plants are columns)
    assert len({ln.get_linestyle() for ln in drawn}) == 2  # and a style each: coincident results stay two lines
    legend = fig.legends[0]

    def mm(c, p):
        return f"{next(r for r in runs if r.controller == c and r.plant == p).metrics['rmse']['position'] * 1e3:.3g}"

    assert [t.get_text() for t in legend.get_texts()] == [f"{c}: {mm(c, 'linear')} | {mm(c, 'nonlinear')}"
                                                          for c in ("model3", "mpc")]
    assert legend.get_title().get_text() == "position RMSE [mm]\nlinear | nonlinear"
    # model 3 on the linear design model is orders of magnitude better than on the rigid body: a log scale shows both
    biggest = [max(abs(ln.get_ydata()).max() for ln in a.lines if len(ln.get_xdata()) > 2) for a in axes[:2]]
    assert max(biggest) / min(biggest) > 20 and axes[0].get_yscale() == "symlog"
    fig.canvas.draw()
    box = legend.get_window_extent()
    assert not any(box.overlaps(a.get_window_extent()) for a in axes)


def rows_of(wind: bool) -> list[dict]:
    rng = np.random.default_rng(0)
    rows = []
    for k in range(12):
        fx, fy = rng.uniform(-1.5, 1.5, 2)
        mass = rng.uniform(0.8, 1.2)
        for c, gain in (("model3", 1.0), ("mpc", 0.05)):
            rmse = gain * (0.02 + 0.1 * np.hypot(fx, fy) if wind else 0.02 + abs(mass - 1.0))
            rows.append({"controller": c, "status": "crashed" if (c == "model3" and k == 0) else "completed",
                         "rmse_position": rmse, "wind.force.x": fx, "wind.force.y": fy, "wind.force.z": 0.0,
                         "plant.mass_scale": mass, "plant.thrust_scale": 1.0})
    return rows


def test_sweep_panels_carry_units_plot_vectors_by_magnitude_and_skip_what_never_varies():
    params = [SweptParameter("plant.mass_scale", ("plant.mass_scale",), "x nominal"),
              SweptParameter("plant.thrust_scale", ("plant.thrust_scale",), "x nominal"),  # constant: no panel
              SweptParameter("wind.force", ("wind.force.x", "wind.force.y", "wind.force.z"), "N")]
    figures = sweep_figures(rows_of(wind=True), ["model3", "mpc"], params)
    panels = visible_axes(figures["rmse_vs_parameters"])
    assert [a.get_xlabel() for a in panels] == ["plant.mass_scale [x nominal]", "|wind.force| [N]"]
    rows = [r for r in rows_of(wind=True) if r["controller"] == "mpc"]
    median = np.median([r["rmse_position"] for r in rows]) * 1e3
    wind = next(c for c in panels[1].collections if c.get_label() == f"mpc: median {median:.3g} mm")
    magnitude = np.array([np.hypot(r["wind.force.x"], r["wind.force.y"]) for r in rows])  # against the magnitude
    every = np.hypot([r["wind.force.x"] for r in rows_of(wind=True)], [r["wind.force.y"] for r in rows_of(wind=True)])
    dodge = 0.5 * DODGE * np.ptp(every)  # the second of two controllers, set half a step right of the value
    np.testing.assert_allclose(wind.get_offsets()[:, 0], magnitude + dodge)


def test_the_success_region_is_coloured_by_rmse_and_marks_failures():
    params = [SweptParameter("wind.force", ("wind.force.x", "wind.force.y", "wind.force.z"), "N")]
    rows = rows_of(wind=True)
    fig = sweep_figures(rows, ["model3", "mpc"], params)["success_region"]
    model3 = visible_axes(fig)[0]
    assert model3.get_xlabel() == "wind.force.x [N]" and model3.get_ylabel() == "wind.force.y [N]"
    points, failed = model3.collections
    mine = [r for r in rows if r["controller"] == "model3"]
    np.testing.assert_allclose(points.get_array(), [r["rmse_position"] for r in mine if r["status"] == "completed"])
    assert len(failed.get_offsets()) == 1 and "11 of 12 completed" in model3.get_title()
    colours = points.to_rgba(points.get_array())
    assert np.ptp(colours[:, :3], axis=0).max() > 0.2  # the points are not all one colour
