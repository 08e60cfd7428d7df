"""Reference trajectories: interpolation, per-axis waypoints, and the state reference derived from them."""

from __future__ import annotations

import numpy as np
import pytest

from quadsim.scenario import ReferenceSpec
from quadsim.sim.flight import prepare_flight
from quadsim.sim.reference import FigureEight, KeyframeAxis, Reference, build_reference
from quadsim.vehicle import state as S


def spec(**kw):
    return ReferenceSpec.model_validate(kw)


def test_linear_keyframes_ramp_and_hold():
    axis = KeyframeAxis((0.0, 10.0, 20.0), (0.0, 1.0, 1.0), "linear")
    v, dv, ddv = axis.sample(np.array([-1.0, 5.0, 15.0, 25.0]))
    assert v == pytest.approx([0.0, 0.5, 1.0, 1.0])
    assert dv == pytest.approx([0.0, 0.1, 0.0, 0.0])
    assert ddv == pytest.approx([0.0] * 4)


def test_smooth_keyframes_are_rest_to_rest_quintics():
    axis = KeyframeAxis((0.0, 2.0), (0.0, 1.0), "smooth")
    t = np.linspace(0.0, 2.0, 2001)
    v, dv, ddv = axis.sample(t)
    assert v[0] == 0.0 and v[-1] == pytest.approx(1.0) and v[1000] == pytest.approx(0.5)
    assert dv[0] == pytest.approx(0.0) and abs(dv[-2]) < 1e-5 and dv.max() == pytest.approx(15 / 16, rel=1e-3)
    assert np.gradient(v, t)[1:-1] == pytest.approx(dv[1:-1], abs=1e-4)  # derivatives are derivatives
    assert np.gradient(dv, t)[5:-5] == pytest.approx(ddv[5:-5], abs=1e-3)


def test_step_keyframes_jump():
    v, dv, _ = KeyframeAxis((0.0, 5.0), (0.0, 1.0), "step").sample(np.array([4.99, 5.0, 6.0]))
    assert v == pytest.approx([0.0, 1.0, 1.0]) and dv == pytest.approx([0.0] * 3)


def test_each_axis_interpolates_only_through_the_waypoints_that_name_it(params):
    ref = build_reference(spec(waypoints=[{"t": 0, "x": 0, "z": 0}, {"t": 10, "z": 1}, {"t": 20, "x": 2}]), params)
    traj = ref.sample(0.5, 41)
    assert traj.x[20, S.X] == pytest.approx(1.0)  # t = 10: halfway through x's 0 -> 2 ramp over 0..20 s
    assert traj.x[30, S.Z] == pytest.approx(1.0)  # z holds its last value
    assert traj.referenced == ("x", "z")
    assert sorted(traj.free) == [S.Y, S.PSI]  # y and psi are not referenced: free


def test_attitude_reference_follows_acceleration(params):
    g = params.gravity
    ref = Reference(axes={"z": KeyframeAxis((0.0,), (1.0,))},
                    figure_eight=FigureEight(1.0, 6.0, 1.0, (2.0, 1.0), 2.0), params=params)
    dt = 0.002
    traj = ref.sample(dt, 5000)
    xdd = np.gradient(traj.x[:, S.XDOT], dt)
    ydd = np.gradient(traj.x[:, S.YDOT], dt)
    assert traj.x[:, S.THETA] == pytest.approx(xdd / g, abs=2e-4)  # xddot = g theta
    assert traj.x[:, S.PHI] == pytest.approx(-ydd / g, abs=2e-4)  # yddot = -g phi
    assert np.abs(traj.x[:, S.THETA]).max() > 0.05  # a real manoeuvre
    Jx, Jy, _ = params.inertia
    assert traj.u[5:-5, 2] == pytest.approx(Jy * np.gradient(traj.x[:, S.THETADOT], dt)[5:-5], abs=1e-4)
    assert traj.u[:, 0] == pytest.approx(params.hover_thrust)  # level flight: thrust is the hover trim


def test_a_roll_doublet_with_y_free_implies_a_sideways_hop_that_ends_at_rest(params):
    waypoints = [{"t": 0, "z": 1, "phi": 0}, {"t": 1, "phi": 0}, {"t": 1.2, "phi": 0.1}, {"t": 1.7, "phi": 0.1},
                 {"t": 2.1, "phi": -0.1}, {"t": 2.6, "phi": -0.1}, {"t": 2.8, "phi": 0}]
    traj = build_reference(spec(waypoints=waypoints), params).sample(0.001, 4000)
    ydot = traj.x[:, S.YDOT]
    assert ydot.min() == pytest.approx(-params.gravity * 0.1 * 0.7, rel=0.01)  # -g * integral(phi) at its peak
    assert abs(ydot[-1]) < 1e-3  # the doublet's integral is zero: at rest again
    assert traj.x[-1, S.Y] < -0.5  # displaced about 0.6 m towards -y (phi > 0 accelerates towards -y)
    assert S.Y in traj.free and "y" not in traj.referenced


def test_spline_keyframes_pass_through_every_waypoint_smoothly_and_rest_at_the_ends():
    times = (0.0, 1.0, 2.5, 3.0, 5.0)
    values = (0.0, 0.4, -0.2, 0.1, 1.0)
    axis = KeyframeAxis(times, values, "spline")
    v, dv, ddv = axis.sample(np.array(times))
    assert v == pytest.approx(values, abs=1e-12)
    assert dv[[0, -1]] == pytest.approx([0.0, 0.0]) and ddv[0] == pytest.approx(0.0, abs=1e-9)
    t = np.linspace(0.0, 5.0, 50001)
    v, dv, ddv = axis.sample(t)
    assert np.gradient(v, t)[1:-1] == pytest.approx(dv[1:-1], abs=1e-5)
    assert np.gradient(dv, t)[1:-1] == pytest.approx(ddv[1:-1], abs=1e-4)
    for tk in times[1:-1]:  # continuous acceleration at the waypoints, where 'smooth' would stop and 'linear' jump
        before, after = axis.sample(np.array([tk - 1e-7, tk + 1e-7]))[2]
        assert after == pytest.approx(before, abs=1e-5)
    held, rate, _ = axis.sample(np.array([-1.0, 9.0]))
    assert held == pytest.approx([0.0, 1.0]) and rate == pytest.approx([0.0, 0.0])
    # two waypoints: the rest-to-rest quintic of 'smooth'
    two = KeyframeAxis((0.0, 2.0), (0.0, 1.0), "spline").sample(t[:20001])
    assert two[0] == pytest.approx(KeyframeAxis((0.0, 2.0), (0.0, 1.0), "smooth").sample(t[:20001])[0], abs=1e-12)


@pytest.mark.slow
def test_a_dense_waypoint_path_flies_like_the_analytic_figure_eight(tmp_path):
    """The shipped figure-eight given as 50 ms waypoints (as a planner or a log would give it): with 'spline' it
    tracks within 1.5x of the figure_eight table, where 'linear' ramps lose the acceleration feed-forward."""
    from helpers import flown

    from quadsim.outputs import metrics as M
    from quadsim.scenario import load_scenario

    analytic = load_scenario("figure8")
    traj = prepare_flight(analytic, controller="model3", plant="mujoco").trajectory
    step = 5  # 50 ms at the 10 ms sample period
    points = [{"t": round(float(t), 6), "x": float(x), "y": float(y), "z": float(z)}
              for t, x, y, z in zip(traj.t[::step], traj.x[::step, S.X], traj.x[::step, S.Y], traj.x[::step, S.Z])
              if t <= analytic.duration]
    points[0]["psi"] = 0.0
    dense = {"waypoints": points, "interpolation": "spline", "figure_eight": None}
    for controller in ("model3", "mpc"):
        table = M.rmse(flown(analytic, controller=controller, plant="mujoco"))["position"]
        spline = M.rmse(flown(analytic.with_overrides(reference=dense), controller=controller, plant="mujoco"))
        ramps = M.rmse(flown(analytic.with_overrides(reference={**dense, "interpolation": "linear"}),
                             controller=controller, plant="mujoco"))
        assert spline["position"] < 1.5 * table, controller
        assert ramps["position"] > 5 * spline["position"], controller
