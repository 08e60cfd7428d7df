"""Any heading: wrapped yaw, the heading-aligned frame, the designs' yaw symmetry, and multi-turn references.

Independent sources: MuJoCo's own linearization (``mjd_transitionFD``) at a yawed hover for the rotated hover
model; the rotation matrix of thesis Eq. 2.4 (``quadsim.vehicle.state``, checked against scipy in test_state) for
the attitude a reference needs; and the rigid body's symmetry itself (a scenario and its rotation fly the same).
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from helpers import fast_cases, flown, scenario_file

from quadsim.controllers import registry
from quadsim.errors import UserError
from quadsim.outputs import metrics as M
from quadsim.scenario import load_scenario
from quadsim.sim.flight import prepare_flight
from quadsim.sim.status import Status
from quadsim.vehicle import state as S
from quadsim.vehicle.fdlinear import mujoco_hover_model
from quadsim.vehicle.heading import (
    STATE_PAIRS,
    WrenchPair,
    follow,
    heading_maps,
    rotate_state,
    wrap_angle,
    yaw_difference,
)
from quadsim.vehicle.linear import hover_model

CONTROLLERS = [e.name for e in registry.BUILT_IN]


def test_yaw_differences_wrap_into_half_open_interval():
    assert wrap_angle(math.pi + 0.1) == pytest.approx(-math.pi + 0.1)
    assert wrap_angle(-math.pi - 0.1) == pytest.approx(math.pi - 0.1)
    assert wrap_angle(math.pi) == pytest.approx(-math.pi)  # [-pi, pi)
    assert yaw_difference(3.9, 3.9 - 2 * math.pi) == pytest.approx(0.0, abs=1e-12)  # the same heading
    assert yaw_difference(-3.1, 3.1) == pytest.approx(2 * math.pi - 6.2)  # across pi: the short way
    a = np.array([0.2, 7.0, -7.0])
    assert yaw_difference(a, 0.0) == pytest.approx([0.2, 7.0 - 2 * math.pi, -7.0 + 2 * math.pi])
    assert follow(-2.3, 3.9) == pytest.approx(-2.3 + 2 * math.pi)  # drawn next to an unwrapped reference


def test_heading_maps_rotate_world_and_tilt_vectors():
    rng = np.random.default_rng(0)
    x = rng.normal(size=12)
    psi = 0.8
    c, s = math.cos(psi), math.sin(psi)
    P0, P1, P2 = heading_maps(STATE_PAIRS)
    h = (P0 + c * P1 + s * P2) @ x
    R = np.array([[c, s], [-s, c]])  # Rz(-psi): world to heading
    assert h[[S.X, S.Y]] == pytest.approx(R @ x[[S.X, S.Y]])
    assert h[[S.XDOT, S.YDOT]] == pytest.approx(R @ x[[S.XDOT, S.YDOT]])
    tilt = R @ np.array([x[S.THETA], -x[S.PHI]])  # the tilt vector is (theta, -phi)
    assert (h[S.THETA], -h[S.PHI]) == pytest.approx(tuple(tilt))
    assert h[[S.Z, S.ZDOT, S.PSI, S.PSIDOT]] == pytest.approx(x[[S.Z, S.ZDOT, S.PSI, S.PSIDOT]])
    assert rotate_state(x, -psi) == pytest.approx(h)
    pair = WrenchPair(0.007, 0.011)
    u = np.array([6.0, 0.02, -0.05, 0.01])
    assert pair.rotate(pair.rotate(u, 0.4), -0.4) == pytest.approx(u, abs=1e-15)
    turned = pair.rotate(u, math.pi / 2)  # (tau_y / Jy, -tau_x / Jx) turned by 90 degrees
    assert turned[2] / 0.011 == pytest.approx(u[1] / 0.007) and -turned[1] / 0.007 == pytest.approx(u[2] / 0.011)


@pytest.mark.parametrize("heading", [0.9, -2.4])
def test_hover_model_at_a_heading_equals_mujocos_linearization(world, params, heading):
    """MuJoCo linearized at a yawed hover is the heading-0 model rotated: xddot = g (cos psi theta + sin psi phi)."""
    model = hover_model(params, heading)
    A_mj, B_mj = mujoco_hover_model(world, heading=heading)
    assert np.abs(A_mj - model.A).max() < 1e-6 * np.abs(model.A).max()
    assert np.abs(B_mj - model.B).max() < 1e-6 * np.abs(model.B).max()
    g = params.gravity
    assert model.A[S.XDOT, S.THETA] == pytest.approx(g * math.cos(heading))
    assert model.A[S.YDOT, S.THETA] == pytest.approx(g * math.sin(heading))


def test_reference_attitude_is_what_the_heading_needs(params):
    """At a yawed reference the derived tilt, turned into the world by Rz(psi) of thesis Eq. 2.4, gives the
    reference's acceleration (xddot = g theta, yddot = -g phi in the heading frame); the exact body z axis of
    Eq. 2.4 agrees to the small-angle error."""
    sc = load_scenario("figure8_fast").with_overrides(duration=8.0).rotated(1.1)
    flight = prepare_flight(sc, controller="model3", plant="nonlinear")
    traj = flight.trajectory
    g = params.gravity
    acc = np.gradient(traj.x[:, [S.XDOT, S.YDOT]], flight.sample_dt, axis=0)
    assert np.abs(acc).max() > 2.0  # a real manoeuvre
    for k in range(5, 795, 37):
        phi, theta, psi = traj.x[k, S.PHI], traj.x[k, S.THETA], traj.x[k, S.PSI]
        assert psi == pytest.approx(1.1)
        Rz = S.rotation_matrix(0.0, 0.0, psi)[:2, :2]
        assert g * Rz @ [theta, -phi] == pytest.approx(acc[k], abs=2e-3)
        lean = g * S.rotation_matrix(phi, theta, psi)[:2, 2]
        assert lean == pytest.approx(acc[k], abs=0.1 * np.linalg.norm(acc[k]) + 1e-3)


def yawed_figure_eight() -> object:
    base = load_scenario("figure8_fast")
    wind = {"force": [0.3, -0.2, 0.0], "gusts": [{"t": 3.0, "duration": 1.0, "force": [0.0, 0.6, 0.0]}]}
    return base.with_overrides(duration=8.0, wind=wind)


@pytest.mark.slow
@pytest.mark.parametrize("plant, tolerance", [("nonlinear", 1e-6), ("linear", 1e-6), ("mujoco", 0.01)])
def test_every_design_flies_a_rotated_scenario_as_the_original(plant, tolerance):
    """Positions, the figure-eight and the wind rotated, the heading offset: the same tracking, to round-off."""
    base = yawed_figure_eight()
    for controller in CONTROLLERS:
        reference = M.rmse(flown(base, controller=controller, plant=plant))
        assert reference["position"] > 1e-7, controller  # a real manoeuvre, not a hover
        for angle in (0.7, 2.6, -2.0):
            run = flown(base.rotated(angle), controller=controller, plant=plant)
            assert run.status is Status.COMPLETED, (controller, angle, run.reason)
            rmse = M.rmse(run)
            assert rmse["position"] == pytest.approx(reference["position"], rel=tolerance), (controller, angle)
            assert rmse["psi"] == pytest.approx(reference["psi"], rel=max(tolerance, 1e-6), abs=1e-9)


def test_the_reference_heading_is_yaw_symmetric_too():
    base = yawed_figure_eight()
    options = {"heading": "reference"}
    for controller in ("model3", "model5", "mpc"):
        reference = M.rmse(flown(base, controller=controller, plant="nonlinear", options=options))["position"]
        turned = M.rmse(flown(base.rotated(2.2), controller=controller, plant="nonlinear", options=options))["position"]
        assert turned == pytest.approx(reference, rel=1e-6), controller


def test_the_thesis_world_frame_law_breaks_at_a_heading_and_the_heading_aware_one_does_not():
    sc = yawed_figure_eight().with_overrides(wind={"force": [0.0, 0.0, 0.0], "gusts": []}).rotated(1.2)
    aware = flown(sc, controller="model3", plant="mujoco")
    world = flown(sc, controller="model3", plant="mujoco", options={"heading_frame": False})
    assert aware.status is Status.COMPLETED and M.rmse(aware)["position"] < 0.05
    assert world.status is not Status.COMPLETED or M.rmse(world)["position"] > 5 * M.rmse(aware)["position"]


HOLD_THEN_MOVE = """
    duration = 12.0
    [reference]
    interpolation = "smooth"
    waypoints = [
      { t = 0.0, x = 0.0, y = 0.0, z = 1.0, psi = 1.5 },
      { t = 3.0, x = 0.0, y = 0.0 },
      { t = 7.0, x = 1.0, y = 0.0 },
    ]
    """

ACROSS_PI = """
    duration = 14.0
    [reference]
    interpolation = "smooth"
    waypoints = [
      { t = 0.0, x = 0.0, y = 0.0, z = 1.0, psi = 3.0 },
      { t = 2.0, x = 0.0, y = 0.0, psi = 3.0 },
      { t = 9.0, x = 1.5, y = -1.0, psi = 3.9 },
    ]
    """

MULTI_TURN = """
    duration = 26.0
    [reference]
    interpolation = "smooth"
    waypoints = [
      { t = 0.0, x = 0.0, y = 0.0, z = 1.0, psi = 0.0 },
      { t = 2.0, x = 0.0, y = 0.0, psi = 0.0 },
      { t = 12.0, x = 1.0, y = 1.0, psi = 6.5 },
      { t = 22.0, x = 0.0, y = 0.0, psi = 13.0 },
    ]
    """


@pytest.mark.parametrize("text", fast_cases([HOLD_THEN_MOVE, ACROSS_PI, MULTI_TURN], "across-pi",
                                             ids=["hold-1.5-move", "across-pi", "two-turns"]))
def test_every_design_holds_a_heading_and_turns_across_pi_while_moving(tmp_path, text):
    path = scenario_file(tmp_path, text)
    for controller in CONTROLLERS:
        run = flown(path, controller=controller, plant="mujoco")
        assert run.status is Status.COMPLETED, (controller, run.reason)
        m = M.metrics(run)
        assert m["max_abs_error"]["position"] < 0.15, (controller, m["max_abs_error"])
        assert m["final_position_error_m"] < 0.02, controller
        final_yaw = yaw_difference(run.x[-1, S.PSI], run.x_ref[-1, S.PSI])
        assert abs(final_yaw) < 0.01 and m["rmse"]["psi"] < 0.2, (controller, final_yaw, m["rmse"]["psi"])


def test_the_measured_yaw_is_wrapped_and_the_metrics_are_not_fooled(tmp_path):
    run = flown(scenario_file(tmp_path, MULTI_TURN), controller="model3", plant="mujoco")
    assert np.abs(run.x[:, S.PSI]).max() <= math.pi  # MuJoCo's quaternion gives a wrapped yaw
    assert run.x_ref[-1, S.PSI] == pytest.approx(13.0)  # the reference keeps turning
    raw = run.x[:, S.PSI] - run.x_ref[:, S.PSI]
    assert np.abs(raw).max() > 6.0 and M.rmse(run)["psi"] < 0.05  # scored on the wrapped difference


def with_yaw_ramp(name: str, t0: float, t1: float, psi1: float):
    """A shipped scenario whose heading ramps from 0 at t0 to psi1 at t1 (s, rad)."""
    sc = load_scenario(name)
    ref = sc.reference.model_dump()
    blank = {k: None for k in ("x", "y", "z", "phi", "theta")}
    ref["waypoints"] = [w for w in ref["waypoints"] if w["t"] < t0] + [{"t": t0, "psi": 0.0, **blank},
                                                                        {"t": t1, "psi": psi1, **blank}]
    kept = [w for w in sc.reference.waypoints if w.t >= t0]
    assert not kept, "the ramp must start after the scenario's own waypoints"
    return sc.with_overrides(reference=ref)


def figure_eight_facing(psi: float):
    """The shipped figure-eight, unchanged, flown facing a fixed heading (the figure itself is not turned)."""
    sc = load_scenario("figure8")
    ref = sc.reference.model_dump()
    for w in ref["waypoints"]:
        if w["psi"] is not None:
            w["psi"] = psi
    return sc.with_overrides(reference=ref)


@pytest.mark.slow
@pytest.mark.parametrize("name, make", [
    ("figure8", lambda: figure_eight_facing(1.0)),
    ("gust", lambda: with_yaw_ramp("gust", 3.0, 10.0, 1.5)),
    ("mismatch", lambda: with_yaw_ramp("mismatch", 13.0, 19.0, 1.0)),
], ids=["figure8-facing-1rad", "gust-yaw-ramp", "mismatch-yaw-ramp"])
def test_shipped_flights_at_a_heading_and_with_a_yaw_ramp_fly_as_at_heading_0(name, make):
    """Facing 1 rad, or turning during a gust or under mismatch, costs every design next to nothing."""
    turned = make()
    for controller in CONTROLLERS:
        base = M.metrics(flown(name, controller=controller, plant="mujoco"))
        run = flown(turned, controller=controller, plant="mujoco")
        assert run.status is Status.COMPLETED, (controller, run.reason)
        m = M.metrics(run)
        assert m["max_abs_error"]["position"] < 1.15 * base["max_abs_error"]["position"] + 0.005, controller
        assert m["rmse"]["position"] < 1.15 * base["rmse"]["position"] + 0.002, controller
        assert abs(yaw_difference(run.x[-1, S.PSI], run.x_ref[-1, S.PSI])) < 0.01, controller


def test_the_measured_heading_beats_the_references_when_the_yaw_is_off(tmp_path):
    """Starting 1 rad off the reference's heading while moving: tilting by the reference's heading points the
    thrust the wrong way until the yaw has caught up; by the measured heading it points where it must."""
    path = scenario_file(tmp_path, HOLD_THEN_MOVE.replace("duration = 12.0", "duration = 12.0\n[initial]\n"
                                                          "attitude_offset = [0.0, 0.0, -1.0]\nvelocity = [0.8, 0.0, 0.0]"))
    measured = M.rmse(flown(path, controller="model4", plant="mujoco"))["position"]
    reference = M.rmse(flown(path, controller="model4", plant="mujoco", options={"heading": "reference"}))["position"]
    assert measured < 0.8 * reference


def test_a_free_axis_with_its_attitude_at_a_turning_heading_is_refused(tmp_path):
    path = scenario_file(tmp_path, """
        duration = 5.0
        [reference]
        waypoints = [ { t = 0.0, x = 0.0, z = 1.0, phi = 0.0, psi = 0.0 }, { t = 2.0, phi = 0.1, psi = 0.5 } ]
        """)
    with pytest.raises(UserError) as err:
        prepare_flight(load_scenario(path))
    assert str(err.value).startswith(f"{path}: reference: y is free and phi is referenced")


def test_a_rotation_that_cannot_be_written_is_refused():
    with pytest.raises(ValueError, match="names only one of x and y"):
        load_scenario("thesis").with_overrides(reference={**load_scenario("thesis").reference.model_dump(),
                                                          "waypoints": [{"t": 0.0, "x": 0.0, "psi": 0.0}]}).rotated(1.0)
    with pytest.raises(ValueError, match="no waypoint names psi"):
        load_scenario("thesis").rotated(1.0)
