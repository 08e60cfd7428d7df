"""The constrained, offset-free MPC: its QP against the unconstrained law and an exact solver, and in flight."""

from __future__ import annotations

import numpy as np
import pytest
from helpers import flown

from quadsim.controllers.base import DesignContext
from quadsim.controllers.mpc import ConstrainedMPC, MPCOptions, target_shift
from quadsim.controllers.mpc_qp import CondensedQP, SparseQP
from quadsim.controllers.qp_backends import make_backend
from quadsim.controllers.rhc import preview_gains
from quadsim.outputs import metrics as M
from quadsim.scenario import load_scenario
from quadsim.sim.flight import prepare_flight
from quadsim.sim.loop import fly
from quadsim.sim.reference import FigureEight, KeyframeAxis, Reference
from quadsim.sim.status import Status
from quadsim.vehicle import state as S


def mpc(params, **options):
    return ConstrainedMPC(DesignContext(params=params, rate_hz=100.0, options=MPCOptions(**options)))


@pytest.fixture(scope="module")
def window(params):
    """A figure-eight reference window (21 samples at 100 Hz) in the middle of a loop."""
    ref = Reference(axes={"z": KeyframeAxis((0.0,), (1.0,))}, figure_eight=FigureEight(0.0, 4.0, 2.0, (2.0, 1.0), 1.0),
                    params=params)
    traj = ref.sample(0.01, 400)
    return traj.x[200:221].copy(), traj.u[200:221].copy()


def first_move(controller, solver, formulation, x0, d, window):
    qp = {"condensed": CondensedQP, "sparse": SparseQP}[formulation](controller.problem)
    backend = make_backend(solver, qp)
    Xr, Ur = window
    z = backend.solve(*qp.vectors(x0, d, Xr[1:], Ur[:-1]))
    assert z is not None
    return qp.thrusts(z)[0]


def test_unconstrained_mpc_equals_the_rhc_preview_law(params, window):
    c = mpc(params, tilt_limit=10.0)
    p = c.problem
    Xr, Ur = window
    x0 = Xr[0] + 0.01 * np.random.default_rng(1).normal(size=12)  # near the reference: no limit active
    K0, Gx, Gu = preview_gains(p.A, p.B, p.Q, p.R, p.P, p.N)
    u_rhc = p.u_op - K0 @ x0 + sum(Gx[j] @ Xr[j] for j in range(p.N + 1)) + sum(Gu[j] @ (Ur[j] - p.u_op) for j in range(p.N))
    for solver, form in (("daqp", "condensed"), ("osqp", "sparse"), ("qpsolvers:quadprog", "condensed")):
        f0 = first_move(c, solver, form, x0, np.zeros(6), window)
        assert p.M @ f0 == pytest.approx(u_rhc, abs=2e-5), solver


def test_constrained_first_moves_agree_with_an_exact_solver(params, window):
    c = mpc(params, tilt_limit=0.3)
    Xr, _ = window
    x0 = Xr[0].copy()
    x0[S.X] -= 2.0  # 2 m behind: full thrust on some rotors, tilt at its limit
    x0[S.ZDOT] = -1.0
    d = np.array([0.3, -0.2, 0.5, 0.0, 0.001, 0.0])
    exact = first_move(c, "qpsolvers:quadprog", "condensed", x0, d, window)
    assert exact.max() == pytest.approx(c.problem.thrust_max, abs=1e-6) or exact.min() == pytest.approx(0.0, abs=1e-6)
    for solver, form in (("daqp", "condensed"), ("osqp", "sparse"), ("osqp", "condensed")):
        assert first_move(c, solver, form, x0, d, window) == pytest.approx(exact, abs=1e-6), (solver, form)


def test_target_shift_cancels_a_disturbance(params):
    c = mpc(params)
    p = c.problem
    shift = target_shift(p.A, p.B, p.E)
    d = np.array([0.5, -0.3, -1.2, 0.01, 0.0, -0.002])  # N and N m
    dx, du = shift[:12] @ d, shift[12:] @ d
    assert (p.A @ dx + p.B @ du + p.E @ d) == pytest.approx(dx, abs=1e-12)  # a steady state
    assert dx[[S.X, S.Y, S.Z, S.PSI]] == pytest.approx(0.0, abs=1e-12)  # with the tracked outputs unchanged
    assert dx[S.THETA] == pytest.approx(-0.5 / (params.mass * params.gravity), rel=1e-6)  # lean into the wind
    assert du[0] == pytest.approx(1.2, rel=1e-6)  # and carry the extra weight


def test_aggressive_step_mpc_respects_the_rotors_while_model3_clips():
    mpc_run = flown("step", controller="mpc", plant="mujoco")
    lqr_run = flown("step", controller="model3", plant="mujoco")
    assert mpc_run.status is lqr_run.status is Status.COMPLETED
    assert M.metrics(mpc_run)["saturation_fraction"] == 0.0
    assert mpc_run.thrust.min() >= -1e-6 and mpc_run.thrust.max() <= 6.003 + 1e-6
    assert mpc_run.thrust.max() > 5.9  # it does use the whole range
    assert M.metrics(lqr_run)["saturation_fraction"] > 0.0
    settled = mpc_run.t > 9.0
    assert np.abs(mpc_run.x[settled, S.X] - 1.0).max() < 0.01


def test_fast_figure_eight_mpc_beats_model3_within_centimetres():
    mpc_rmse = M.rmse(flown("figure8_fast", controller="mpc", plant="mujoco"))["position"]
    lqr_rmse = M.rmse(flown("figure8_fast", controller="model3", plant="mujoco"))["position"]
    assert mpc_rmse < 0.02  # measured 1.3 cm at up to 27 degrees of tilt
    assert mpc_rmse < 0.6 * lqr_rmse  # model 3: 3.0 cm


def test_mismatch_and_wind_leave_no_offset_for_mpc_only():
    mpc_m = M.metrics(flown("mismatch", controller="mpc", plant="mujoco"))
    lqr_m = M.metrics(flown("mismatch", controller="model3", plant="mujoco"))
    assert mpc_m["final_position_error_m"] < 0.02
    assert lqr_m["final_position_error_m"] > 0.05  # measured 0.14 m
    assert mpc_m["saturation_fraction"] == 0.0


def test_a_failing_solver_falls_back_and_the_flight_completes(monkeypatch):
    flight = prepare_flight(load_scenario("mismatch").with_overrides(duration=8.0), controller="mpc", plant="mujoco",
                            options={"explicit_unconstrained": False})  # the solver at every update: it can fail
    controller = flight.controller
    real_solve = controller.solve
    calls = {"n": 0}

    def flaky(q, lower, upper):
        calls["n"] += 1
        if 200 <= calls["n"] < 260:  # 0.6 s of failures: the shifted plan runs out and DLQR takes over
            return None
        return real_solve(q, lower, upper)

    monkeypatch.setattr(controller, "solve", flaky)
    run = fly(flight)
    assert run.status is Status.COMPLETED
    assert run.controller_stats["mpc_fallbacks"] == 60
    assert run.controller_stats["mpc_lqr_fallbacks"] == 60 - 19  # 19 steps of the shifted plan (N = 20), then DLQR
    assert M.metrics(run)["final_position_error_m"] < 0.02


def test_a_solve_past_its_budget_counts_as_failed():
    run = flown(load_scenario("hover").with_overrides(duration=4.0), controller="mpc", plant="mujoco",
                options={"time_budget": 1e-9})
    assert run.status is Status.COMPLETED
    assert run.controller_stats["mpc_fallbacks"] == len(run.update_rows)  # every solve was late


def test_solvers_fly_the_same_flight(params):
    sc = load_scenario("gust").with_overrides(duration=7.0)
    a = flown(sc, controller="mpc", plant="mujoco")
    b = flown(sc, controller="mpc", plant="mujoco", options={"solver": "osqp"})
    assert np.abs(a.x - b.x).max() < 1e-4
    assert b.controller_stats["mpc_fallbacks"] == 0


def test_bad_mpc_options_are_refused(tmp_path):
    from quadsim.errors import UserError

    sc = load_scenario("hover")
    with pytest.raises(UserError, match="solver must be 'daqp', 'osqp' or 'qpsolvers:NAME'"):
        prepare_flight(sc, controller="mpc", options={"solver": "gurobi"})
    with pytest.raises(UserError, match="qpsolvers has no solver 'nonesuch'"):
        prepare_flight(sc, controller="mpc", options={"solver": "qpsolvers:nonesuch"})
    with pytest.raises(UserError, match="horizon: must be greater than or equal to 1"):
        prepare_flight(sc, controller="mpc", options={"horizon": 0})


@pytest.mark.extended
def test_the_explicit_step_and_the_solver_fly_the_same_flights():
    """Where no constraint binds the QP's minimiser has a closed form; where one binds (the step saturates the
    rotors) the solver takes over: the flights agree with the solver called at every update."""
    for name in ("figure8_fast", "step"):
        sc = load_scenario(name).with_overrides(duration=8.0)
        fast = flown(sc, controller="mpc", plant="mujoco")
        solver = flown(sc, controller="mpc", plant="mujoco", options={"explicit_unconstrained": False})
        assert np.abs(fast.x - solver.x).max() < 1e-9, name
        assert np.abs(fast.thrust - solver.thrust).max() < 1e-9, name


def test_the_folded_qp_vectors_equal_the_direct_ones_at_any_heading(params):
    """The QP's linear term and bounds from the fold (state and reference pre-multiplied, controllers.mpc_fold)
    equal those built directly from the rotated state, disturbance and reference window."""
    sc = load_scenario("figure8_fast").with_overrides(duration=4.0).rotated(0.9)
    flight = prepare_flight(sc, controller="mpc", plant="nonlinear")
    c = flight.controller
    c.reset(flight.x0.copy(), flight.reference_samples())
    rng = np.random.default_rng(3)
    for j in (0, 37, 250):
        est = np.concatenate([flight.reference_samples().x[j], rng.normal(scale=0.3, size=6)])
        est[:12] += rng.normal(scale=0.05, size=12)
        est[S.PSI] += 2 * np.pi  # a yaw a turn away: the fold must wrap it like the direct path
        xe = est.copy()
        own, psi_ref = est[S.PSI], c._psi_list[j]
        xe[S.PSI] = psi_ref + ((own - psi_ref + np.pi) % (2 * np.pi) - np.pi)
        cs = np.array([1.0, np.cos(own), np.sin(own)])
        folded = [v.copy() for v in c.qp.load(c._fold_qp.value(j, xe, cs))]
        x0, d, X, U = c._direct_vectors(j, est)
        direct = [v.copy() for v in c.qp.vectors(x0, d, X[1:], U)]
        for a, b in zip(folded, direct):
            finite = np.abs(b) < 1e29
            assert a[finite] == pytest.approx(b[finite], rel=1e-9, abs=1e-9)
