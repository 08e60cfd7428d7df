"""Derived linear models: analytic hover linearization vs MuJoCo, ZOH vs python-control, subsystems."""

from __future__ import annotations

import control
import numpy as np
import pytest

from quadsim.vehicle import state as S
from quadsim.vehicle.fdlinear import mujoco_hover_model
from quadsim.vehicle.linear import attitude_model, discretize, hover_model, translation_model, xy_model, z_model


def test_hover_model_signs_and_values(params):
    model = hover_model(params)
    g, m = params.gravity, params.mass
    assert model.A[S.XDOT, S.THETA] == pytest.approx(g)     # xddot = g theta
    assert model.A[S.YDOT, S.PHI] == pytest.approx(-g)      # yddot = -g phi
    assert np.count_nonzero(model.A) == 8                   # six integrator chains plus the two couplings
    assert model.B[S.ZDOT, 0] == pytest.approx(1 / m)
    assert np.diag(model.B[[S.PHIDOT, S.THETADOT, S.PSIDOT], 1:]) == pytest.approx(1 / np.array(params.inertia))
    assert np.count_nonzero(model.B) == 4
    assert model.u_op == pytest.approx([m * g, 0, 0, 0])


def test_analytic_model_equals_mujoco_finite_differences(world, params):
    model = hover_model(params)
    A_mj, B_mj = mujoco_hover_model(world)
    assert np.abs(A_mj - model.A).max() < 1e-6 * np.abs(model.A).max()
    assert np.abs(B_mj - model.B).max() < 1e-6 * np.abs(model.B).max()


@pytest.mark.parametrize("dt", [0.002, 0.01, 0.1])
def test_zoh_discretization_matches_python_control(params, dt):
    model = hover_model(params)
    ours = discretize(model, dt)
    theirs = control.c2d(control.ss(model.A, model.B, model.C, np.zeros((12, 4))), dt, method="zoh")
    assert ours.A == pytest.approx(theirs.A, abs=1e-12)
    assert ours.B == pytest.approx(theirs.B, abs=1e-12)
    assert ours.dt == dt and ours.u_op == pytest.approx(model.u_op)


def test_subsystems_are_the_thesis_models_with_signs_fixed(params):
    g, m = params.gravity, params.mass
    Jx, Jy, Jz = params.inertia
    xy = xy_model(params)  # Eq. 3.1, inputs [phi, theta]
    assert xy.B == pytest.approx(np.array([[0, 0], [0, g], [0, 0], [-g, 0]]))
    assert xy.A == pytest.approx(np.array([[0, 1, 0, 0], [0, 0, 0, 0], [0, 0, 0, 1], [0, 0, 0, 0]]))
    z = z_model(params)  # Eq. 3.2
    assert z.B == pytest.approx(np.array([[0], [1 / m]])) and z.u_op == pytest.approx([m * g])
    att = attitude_model(params)  # Eq. 3.3
    assert att.B[[1, 3, 5]] == pytest.approx(np.diag([1 / Jx, 1 / Jy, 1 / Jz]))
    tr = translation_model(params)  # model 2's translation, inputs [phi, theta, T]
    assert tr.B == pytest.approx(np.array([[0, 0, 0], [0, g, 0], [0, 0, 0], [-g, 0, 0], [0, 0, 0], [0, 0, 1 / m]]))
    assert list(tr.state_index) == [S.X, S.XDOT, S.Y, S.YDOT, S.Z, S.ZDOT]
    with pytest.raises(ValueError, match="already discrete"):
        discretize(discretize(hover_model(params), 0.1), 0.1)


@pytest.mark.parametrize("heading", [0.3, 1.0, -2.0])
def test_the_hover_model_at_a_heading_is_mujocos_linearization_there(world, params, heading):
    """At a yaw other than 0 the tilts act along the turned axes: xddot = g (cos psi theta + sin psi phi), yddot =
    g (sin psi theta - cos psi phi); independent source: MuJoCo's finite differences at that heading."""
    model = hover_model(params, heading)
    A_mj, B_mj = mujoco_hover_model(world, heading=heading)
    assert np.abs(A_mj - model.A).max() < 1e-6 * np.abs(model.A).max()
    assert np.abs(B_mj - model.B).max() < 1e-6 * np.abs(model.B).max()
    assert model.x_op[S.PSI] == heading and model.outputs == S.STATE_NAMES


def test_discretizing_refuses_a_model_already_discrete_or_a_period_that_is_not_positive(params):
    """A zero-order hold needs a continuous model and a positive period; each refusal says which."""
    model = hover_model(params)
    with pytest.raises(ValueError, match=r"^sample period must be > 0 s, got 0.0$"):
        discretize(model, 0.0)
    with pytest.raises(ValueError, match=r"^model is already discrete$"):
        discretize(discretize(model, 0.01), 0.01)


def test_a_linear_model_refuses_matrices_and_names_that_do_not_fit_and_names_its_outputs():
    """A model whose A, B and C do not share its state count, or whose names do not match them, is refused with
    the shapes; a model given no output names calls C's rows y0, y1, ..."""
    from quadsim.vehicle.linear import LinearModel

    A, B, C = np.zeros((2, 2)), np.ones((2, 1)), np.eye(2)
    model = LinearModel(A, B, C, 0.0, np.zeros(2), np.zeros(1), ("a", "b"), ("u",), ())
    assert model.outputs == ("y0", "y1") and (model.nx, model.nu) == (2, 1)
    with pytest.raises(ValueError, match=r"^inconsistent shapes A\(2, 3\) B\(2, 1\) C\(2, 2\)$"):
        LinearModel(np.zeros((2, 3)), B, C, 0.0, np.zeros(2), np.zeros(1), ("a", "b"), ("u",), ())
    with pytest.raises(ValueError, match=r"^inconsistent shapes A\(2, 2\) B\(3, 1\) C\(2, 2\)$"):
        LinearModel(A, np.ones((3, 1)), C, 0.0, np.zeros(2), np.zeros(1), ("a", "b"), ("u",), ())
    assert LinearModel(A, B, np.ones((1, 2)), 0.0, np.zeros(2), np.zeros(1), ("a", "b"), ("u",), ()).outputs == ("y0",)
    for states, inputs in ((("a",), ("u",)), (("a", "b"), ("u", "v"))):
        with pytest.raises(ValueError, match=r"^state/input names do not match the matrices$"):
            LinearModel(A, B, C, 0.0, np.zeros(2), np.zeros(1), states, inputs, ())


def test_a_discretized_or_sub_model_keeps_the_operating_point_and_names_it_came_from(params):
    """``x_next = A (x - x_op) + B (u - u_op) + x_op`` needs the operating point of the model it was made from: a
    zero-order hold keeps the hover's (at its heading), and the translation subsystem takes the hover's states and,
    for its tilt inputs, their operating values (level: 0)."""
    model = hover_model(params, 0.4)
    zoh = discretize(model, 0.01)
    assert np.array_equal(zoh.x_op, model.x_op) and zoh.x_op[S.PSI] == 0.4 and zoh.outputs == model.outputs
    xy = xy_model(params)
    full = hover_model(params)
    assert np.array_equal(xy.x_op, full.x_op[list(xy.state_index)]) and xy.outputs == xy.states
    assert xy.inputs == ("phi", "theta") and np.array_equal(xy.u_op, [0.0, 0.0]) and xy.dt == full.dt == 0.0
