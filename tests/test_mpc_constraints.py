"""The MPC's paths that shipped flights do not reach: each constraint row binding, the soft rows giving, a failing
solver, the time budget.

Independent sources: quadprog (an exact dual active-set solver, called through qpsolvers here with the QP written
out from the controller's matrices, not through quadsim's backends) for the solutions; the predicted states
rebuilt by stepping the hover model (x+ = A x + B (M f - u_op) + E d) one sample at a time, not through the
condensed prediction matrices; python-control's ``dlqr`` for the fallback law.
"""

from __future__ import annotations

import dataclasses
import math

import control
import numpy as np
import pytest
import qpsolvers
from helpers import flown

from quadsim.controllers.base import DesignContext, ReferenceSamples
from quadsim.controllers.mpc import ConstrainedMPC, MPCOptions
from quadsim.controllers.mpc_qp import INF
from quadsim.scenario import load_scenario
from quadsim.sim.flight import prepare_flight
from quadsim.sim.loop import fly
from quadsim.sim.status import Status
from quadsim.vehicle import state as S

HORIZON = 20


def mpc(params, **options) -> ConstrainedMPC:
    return ConstrainedMPC(DesignContext(params=params, rate_hz=100.0, options=MPCOptions(**options)))


def hover_window(params, n: int = HORIZON + 1) -> tuple[np.ndarray, np.ndarray]:
    """A reference holding hover at (0, 0, 1): n states and n wrenches."""
    X = np.zeros((n, S.NX))
    X[:, S.Z] = 1.0
    U = np.tile([params.hover_thrust, 0.0, 0.0, 0.0], (n, 1))
    return X, U


def quadprog_solution(c: ConstrainedMPC, q, lower, upper) -> np.ndarray:
    """The QP min 1/2 z'Hz + q'z, lower <= A z <= upper, lb <= z <= ub of the controller's condensed formulation,
    solved by quadprog (rows with an infinite side dropped)."""
    qp = c.qp
    G, h = [], []
    for row, lo, hi in zip(qp.A, lower, upper):
        if hi < INF:
            G.append(row)
            h.append(hi)
        if lo > -INF:
            G.append(-row)
            h.append(-lo)
    ub = np.where(qp.ub >= INF, np.inf, qp.ub)
    z = qpsolvers.solve_qp(qp.H, q, np.array(G), np.array(h), lb=qp.lb, ub=ub, solver="quadprog")
    assert z is not None
    return z


def predicted(c: ConstrainedMPC, x0: np.ndarray, d: np.ndarray, thrusts: np.ndarray) -> np.ndarray:
    """x_1 .. x_N of the plan, stepped one sample at a time through the hover model."""
    p = c.problem
    x, out = x0.copy(), []
    for f in thrusts:
        x = p.A @ x + p.B @ (p.M @ f - p.u_op) + p.E @ d
        out.append(x)
    return np.array(out)


def solved(c: ConstrainedMPC, params, x0: np.ndarray, d: np.ndarray | None = None):
    """(daqp's z, quadprog's z, predicted states of daqp's plan) for state x0 and disturbance d, hover reference."""
    d = np.zeros(6) if d is None else d
    X, U = hover_window(params)
    q, lower, upper = (v.copy() for v in c.qp.vectors(x0, d, X[1:], U[:-1]))
    z = c.solve(q, lower, upper)
    assert z is not None
    exact = quadprog_solution(c, q, lower, upper)
    return z, exact, predicted(c, x0, d, c.qp.thrusts(z))


def designed(params, **options) -> ConstrainedMPC:
    return mpc(params, horizon=HORIZON, **options)


def start(params, **offsets) -> np.ndarray:
    x0 = hover_window(params)[0][0].copy()
    for name, value in offsets.items():
        x0[getattr(S, name.upper())] += value
    return x0


def test_the_thrust_bounds_bind(params):
    """3 m below the reference and falling: the plan runs rotors at full thrust, within the bound."""
    c = designed(params, tilt_limit=1.0)
    z, exact, _ = solved(c, params, start(params, z=-3.0, zdot=-2.0))
    thrusts = c.qp.thrusts(z)
    assert thrusts.max() == pytest.approx(params.thrust_max, abs=1e-6)
    assert thrusts.min() >= params.thrust_min - 1e-9 and thrusts.max() <= params.thrust_max + 1e-9
    assert z == pytest.approx(exact, abs=1e-5)


def test_the_tilt_limit_binds(params):
    """0.3 m behind the reference: unconstrained the plan leans to 0.174 rad; limited to 0.15 rad, its predicted
    tilt peaks at the limit, with no slack (the limit can be met at a small cost in tracking)."""
    x0 = start(params, x=-0.3)
    _, _, states = solved(designed(params, tilt_limit=10.0), params, x0)
    assert np.abs(states[:, S.THETA]).max() > 0.17
    c = designed(params, tilt_limit=0.15)
    z, exact, states = solved(c, params, x0)
    assert z == pytest.approx(exact, abs=1e-5)
    assert z[-1] == pytest.approx(0.0, abs=1e-7)
    assert np.abs(states[:, S.THETA]).max() == pytest.approx(0.15, abs=1e-6)
    assert np.abs(states[:, S.PHI]).max() <= 0.15 + 1e-6


def test_the_rate_limit_binds(params):
    """1 m behind: unconstrained the plan pitches at 5.8 rad/s; with ``rate_limit`` 0.5 rad/s its predicted Euler
    rates peak at the limit, with no slack, and the tilt stays within its own limit."""
    x0 = start(params, x=-1.0)
    _, _, states = solved(designed(params), params, x0)
    assert np.abs(states[:, S.RATE]).max() > 5.0
    c = designed(params, rate_limit=0.5)
    z, exact, states = solved(c, params, x0)
    assert z == pytest.approx(exact, abs=1e-5)
    assert z[-1] == pytest.approx(0.0, abs=1e-7)
    assert np.abs(states[:, S.RATE]).max() == pytest.approx(0.5, abs=1e-6)
    assert np.abs(states[:, [S.PHI, S.THETA]]).max() <= 0.5 + 1e-6


def test_a_soft_limit_that_cannot_be_met_gives_by_the_slack(params):
    """Already pitched 0.4 rad and pitching on at 3 rad/s, with a 0.1 rad limit: no plan keeps within it at the
    next sample, so the shared slack takes the excess, and it is exactly the worst predicted excess."""
    c = designed(params, tilt_limit=0.1)
    z, exact, states = solved(c, params, start(params, theta=0.4, thetadot=3.0))
    assert z == pytest.approx(exact, abs=1e-5)
    excess = np.abs(states[:, [S.PHI, S.THETA]]).max() - 0.1
    assert excess > 0.3
    assert z[-1] == pytest.approx(excess, abs=1e-6)


def test_a_flown_manoeuvre_keeps_its_rates_within_the_limit():
    """The shipped 1 m step on the nonlinear plant: unlimited, the MPC pitches at up to 1.6 rad/s; with
    ``rate_limit`` 0.8 rad/s its flown Euler rates stay within the limit to 0.1 % and it settles on the step.
    (At 0.5 rad/s it does neither: MPCOptions.rate_limit says why.)"""
    free = flown("step", controller="mpc", plant="nonlinear")
    limited = flown("step", controller="mpc", plant="nonlinear", options={"rate_limit": 0.8})
    assert free.status is limited.status is Status.COMPLETED
    assert np.abs(free.x[:, S.RATE]).max() > 1.5
    assert 0.75 < np.abs(limited.x[:, S.RATE]).max() < 0.8 * 1.001
    settled = limited.t > limited.t[-1] - 1.0  # the last second
    assert np.abs(limited.x[settled, S.X] - 1.0).max() < 1e-4


def climbing(params, n: int) -> ReferenceSamples:
    """A reference climbing at 0.5 m/s from 1 m while drifting in x (no two rows alike): n rows at 100 Hz."""
    t = np.arange(n) * 0.01
    X = np.zeros((n, S.NX))
    X[:, S.Z], X[:, S.ZDOT] = 1.0 + 0.5 * t, 0.5
    X[:, S.X], X[:, S.XDOT] = 0.2 * t, 0.2
    U = np.tile([params.hover_thrust, 0.0, 0.0, 0.0], (n, 1))
    U[:, 0] += 0.01 * np.arange(n)  # a feed-forward that changes at every row
    return ReferenceSamples(X, U)


def _reset(c: ConstrainedMPC, params, n: int = 200) -> ReferenceSamples:
    reference = climbing(params, n + HORIZON)
    c.reset(reference.x[0].copy(), reference)
    return reference


def _recording_estimates(c: ConstrainedMPC) -> list[np.ndarray]:
    """The filter's corrected estimate at each update, as ``update`` uses it (a test double around the filter)."""
    estimates = []
    correct = c.kf.correct

    def recording(measured):
        estimates.append(correct(measured).copy())
        return estimates[-1]

    c.kf.correct = recording
    return estimates


def dlqr_law(c: ConstrainedMPC, est: np.ndarray, reference: ReferenceSamples, j: int) -> np.ndarray:
    """The fallback law, from python-control's DLQR gain on the MPC's model and weights, at a heading of 0 (the
    law frame and the world agree there): the wrench reference plus the disturbance's steady shift, minus the gain
    times the error to the shifted reference."""
    p = c.problem
    K, _, _ = control.dlqr(p.A, p.B, p.Q, p.R)
    shift = c._shift @ est[S.NX:]
    return reference.u[j] + shift[S.NX:] - K @ (est[:S.NX] - reference.x[j] - shift[:S.NX])


def lifted(params, thrust_min: float):
    """The vehicle with rotors that cannot idle below ``thrust_min`` (N): the thrust range no longer starts at 0."""
    return dataclasses.replace(params, thrust_min=thrust_min)


@pytest.mark.parametrize("frame, thrust_min", [({"heading_frame": True}, 0.0), ({"heading_frame": False}, 0.0),
                                               ({"heading": "reference"}, 0.0), ({"heading_frame": True}, 0.8)],
                         ids=["heading-frame", "world-frame", "reference-heading", "rotors-idling-at-0.8-N"])
def test_a_failing_solver_flies_the_last_plan_then_the_dlqr_law(params, frame, thrust_min):
    """The solver fails from update 5 on: updates 5 .. 5 + N - 2 fly the last plan's next moves (its thrusts,
    through the mixer), the rest the DLQR law on the estimate (python-control's gain), each counted; in the
    heading-aligned law frame, in the thesis's world frame, at the reference's heading (the direct plan, not the
    fold), and for rotors whose range does not start at 0 (the stored plan is normalised by the range's middle and
    half-width)."""
    params = lifted(params, thrust_min) if thrust_min else params
    c = designed(params, explicit_unconstrained=False, **frame)
    reference = _reset(c, params)
    real = c.solve
    plans = []

    def solve(q, lower, upper):
        if len(plans) >= 5:
            return None
        z = real(q, lower, upper)
        plans.append(c.qp.thrusts(z))
        return z

    c.solve = solve
    estimates = _recording_estimates(c)
    commands = []
    for j in range(5 + HORIZON + 3):
        y = reference.x[j].copy()
        y[S.X] -= 0.3  # an error to correct, so that the plan is not the reference's
        commands.append(c.update(j, j * 0.01, y))
    last = plans[-1]
    for age in range(1, HORIZON):
        assert commands[4 + age] == pytest.approx(c.problem.M @ last[age], abs=1e-12), age
    for j in range(4 + HORIZON, len(commands)):
        assert commands[j] == pytest.approx(dlqr_law(c, estimates[j], reference, j), rel=1e-9, abs=1e-12), j
    stats = c.stats()
    assert stats["mpc_fallbacks"] == len(commands) - 5
    assert stats["mpc_lqr_fallbacks"] == len(commands) - 5 - (HORIZON - 1)


@pytest.mark.parametrize("thrust_min", [0.0, 0.8], ids=["rotors-from-0", "rotors-idling-at-0.8-N"])
def test_a_failure_after_the_explicit_step_flies_the_explicit_plan(params, thrust_min):
    """The explicit step (no constraint binding) made the last plan; then a large error makes a constraint bind,
    the solver is called and fails: the next command is that plan's next move, un-normalised from the explicit
    step's own scaling (the rotors' range's middle and half-width, which differ from its half-sum when the range
    does not start at 0)."""
    params = lifted(params, thrust_min) if thrust_min else params
    c = designed(params)
    reference = _reset(c, params)
    c.solve = lambda q, lower, upper: None
    for j in range(3):
        c.update(j, j * 0.01, reference.x[j])
    assert c.stats()["mpc_fallbacks"] == 0  # the explicit step, every time
    for j in range(3, 30):  # 2 m off: as the estimate follows, a constraint binds and the solver is called
        planned = c._explicit.thrusts(c._plan)
        y = reference.x[j].copy()
        y[S.X] -= 2.0
        command = c.update(j, j * 0.01, y)
        if c.stats()["mpc_fallbacks"]:
            break
    assert c.stats()["mpc_fallbacks"] == 1
    assert command == pytest.approx(c.problem.M @ planned[1], abs=1e-12)


FREE_HORIZONTAL = """
duration = 4.0

[reference]
interpolation = "smooth"
waypoints = [ { t = 0.0, z = 1.0, psi = 0.3 }, { t = 2.0, z = 1.5 } ]
"""
"""A climb with x and y left free (no waypoint names them): their errors are not regulated."""


def test_the_reference_heading_flies_a_free_axis_as_the_measured_one(tmp_path):
    """x and y free: the direct plan sets the state's free entries on the reference (they do not enter the
    dynamics); it flies the measured heading's climb to a tenth of a millimetre, with no failed solve."""
    from helpers import scenario_file

    path = scenario_file(tmp_path, FREE_HORIZONTAL)
    measured = flown(path, controller="mpc", plant="nonlinear")
    direct = flown(path, controller="mpc", plant="nonlinear", options={"heading": "reference"})
    assert direct.status is Status.COMPLETED and direct.controller_stats["mpc_fallbacks"] == 0
    assert np.abs(direct.x[:, S.Z] - measured.x[:, S.Z]).max() < 1e-4
    assert abs(direct.x[-1, S.Z] - 1.5) < 0.01


def test_a_yaw_more_than_pi_from_the_reference_is_flown_the_short_way(params):
    """Heading 0.1 rad from the reference across the wrap (yaw pi - 0.05 against a reference of -pi + 0.05): the
    law sees the 0.1 rad the short way round, so it commands what it commands for the same attitude written as
    -pi - 0.05, on the explicit step's path and on the solver's (yaw has no dynamics: only the difference counts)."""
    for options in ({}, {"explicit_unconstrained": False}):
        commands = []
        for own in (math.pi - 0.05, -math.pi - 0.05):
            c = designed(params, **options)
            X, U = hover_window(params, 200 + HORIZON)
            X[:, S.PSI] = -math.pi + 0.05
            x0 = X[0].copy()
            x0[S.PSI] = own
            x0[S.X] -= 0.2  # and an error to correct, so that the command is not the reference's
            c.reset(x0.copy(), ReferenceSamples(X, U))
            commands.append(c.update(0, 0.0, x0))
        assert commands[0] == pytest.approx(commands[1], abs=1e-9), options
        assert abs(commands[0][3]) < 0.05  # N m: a small yaw torque, not one that turns the vehicle 6 rad


def test_a_budget_that_every_solve_misses_flies_the_dlqr_law(params):
    """``time_budget`` far below any solve: no plan is ever on time, so every update is the DLQR fallback (the
    explicit step too is late), counted as both kinds of fallback."""
    c = designed(params, time_budget=1e-12)
    reference = _reset(c, params)
    estimates = _recording_estimates(c)
    for j in range(10):
        y = reference.x[j].copy()
        y[S.Z] -= 0.2
        command = c.update(j, j * 0.01, y)
        assert command == pytest.approx(dlqr_law(c, estimates[j], reference, j), rel=1e-9)
    assert c.stats() == {"mpc_fallbacks": 10.0, "mpc_lqr_fallbacks": 10.0}
    assert command[0] > reference.u[9][0]  # 0.2 m low: it climbs harder than the reference's feed-forward


def test_the_reference_heading_flies_the_direct_plan(params):
    """``heading = "reference"`` takes the direct path (the plan from the rotated state and reference window, not
    the fold): on figure8_fast at heading 0, where the two headings differ by the yaw error alone, it flies the
    measured heading's flight to a tenth of a millimetre, and at a heading of 1 rad it flies it too."""
    sc = load_scenario("figure8_fast").with_overrides(duration=4.0)
    measured = flown(sc, controller="mpc", plant="nonlinear")
    direct = flown(sc, controller="mpc", plant="nonlinear", options={"heading": "reference"})
    assert np.abs(direct.x[:, S.POSITION] - measured.x[:, S.POSITION]).max() < 1e-4
    turned = flown(sc.rotated(1.0), controller="mpc", plant="nonlinear", options={"heading": "reference"})
    assert turned.status is Status.COMPLETED
    error = turned.x[:, S.POSITION] - turned.x_ref[:, S.POSITION]
    assert np.sqrt((error**2).sum(axis=1).mean()) < 0.02


@pytest.mark.parametrize("explicit", [True, False], ids=["explicit-step", "solver"])
def test_a_budget_that_the_solves_meet_changes_nothing(params, explicit):
    """A generous budget: the same flight as without one, and no fallback, on the explicit step's path and on the
    solver's."""
    sc = load_scenario("step").with_overrides(duration=3.0)
    options = {"explicit_unconstrained": explicit}
    a = flown(sc, controller="mpc", plant="nonlinear", options=options)
    b = flown(sc, controller="mpc", plant="nonlinear", options={**options, "time_budget": 10.0})
    assert b.controller_stats["mpc_fallbacks"] == 0
    assert np.array_equal(a.thrust, b.thrust)


class FakeClock:
    """``time.perf_counter`` for the MPC module, advanced only by the test (s): a budget decided by the test's own
    arithmetic, not by how busy the machine is."""

    def __init__(self, now: float = 100.0):
        self.now = now

    def __call__(self) -> float:
        return self.now


def on_a_fake_clock(monkeypatch, c: ConstrainedMPC, solve_s: float, fill_s: float = 0.0,
                    explicit_s: float = 0.0) -> list[int]:
    """Give ``c`` a fake clock on which a solve takes ``solve_s``, filling a block of the QP's reference part
    ``fill_s`` and the explicit step's evaluation ``explicit_s``; returns the list of updates that solved."""
    import quadsim.controllers.mpc as module

    clock = FakeClock()
    monkeypatch.setattr(module.time, "perf_counter", clock)
    solves: list[int] = []
    real_solve, real_fill = c.solve, c._fold_qp._fill

    def solve(q, lower, upper):
        clock.now += solve_s
        solves.append(1)
        return real_solve(q, lower, upper)

    def fill(j):
        clock.now += fill_s
        return real_fill(j)

    c.solve, c._fold_qp._fill = solve, fill
    c._fold_qp.bind(c._ref_x, c._ref_u, eager=False)  # its first block is filled at the first update, on the clock
    if c._fold is not None:
        real_value = c._fold.value

        def value(j, xe, cs):
            clock.now += explicit_s
            return real_value(j, xe, cs)

        c._fold.value = value
    return solves


@pytest.mark.parametrize("solve_s, late", [(0.3, False), (0.5, False), (0.6, True)])
def test_a_solve_is_late_only_when_it_takes_longer_than_the_budget(params, monkeypatch, solve_s, late):
    """A 0.5 s budget on a clock where each solve takes ``solve_s`` and filling the reference's block takes 1 s
    (which is not solve time): 0.3 s and exactly 0.5 s are on time and flown; 0.6 s is late, and the update flies
    the DLQR law instead."""
    c = designed(params, explicit_unconstrained=False, time_budget=0.5)
    reference = _reset(c, params)
    on_a_fake_clock(monkeypatch, c, solve_s, fill_s=1.0)
    y = reference.x[0].copy()
    y[S.X] -= 0.3
    c.update(0, 0.0, y)
    assert c.stats()["mpc_fallbacks"] == (1.0 if late else 0.0)


@pytest.mark.parametrize("explicit_s, solved", [(0.5, False), (0.6, True)])
def test_the_explicit_step_is_taken_only_on_time(params, monkeypatch, explicit_s, solved):
    """With no constraint binding, the explicit step is the update's answer when it is ready within the budget
    (exactly 0.5 s of 0.5 s is); when it is late the solver is asked instead."""
    c = designed(params, time_budget=0.5)
    reference = _reset(c, params)
    solves = on_a_fake_clock(monkeypatch, c, 0.0, explicit_s=explicit_s)
    c.update(0, 0.0, reference.x[0].copy())
    assert len(solves) == (1 if solved else 0)


def test_daqp_is_given_the_budget_as_its_own_time_limit(params):
    """DAQP stops a solve at the budget (its ``time_limit``, s) rather than running on to an answer that would be
    dropped as late; without a budget it has none (0)."""
    assert designed(params, time_budget=0.004).backend._model.settings["time_limit"] == pytest.approx(0.004)
    assert designed(params).backend._model.settings["time_limit"] == 0.0


def test_osqp_plans_on_the_sparse_formulation_unless_told(params):
    """OSQP's default is the sparse formulation (its ADMM exploits the structure); DAQP needs the condensed one."""
    assert designed(params, solver="osqp").qp.name == "sparse"
    assert designed(params, solver="osqp", formulation="condensed").qp.name == "condensed"
    assert designed(params).qp.name == "condensed"


@pytest.mark.parametrize("formulation", ["sparse", "condensed"])
def test_osqp_flies_the_tilt_limit_as_daqp_does(params, formulation):
    """0.3 m behind with a 0.15 rad tilt limit (the row binds, test_the_tilt_limit_binds): OSQP, which reads the
    constraint bounds the update passes it (DAQP reads them in place), commands what DAQP does, to its tolerance."""
    commands = []
    for solver in ("daqp", "osqp"):
        extra = {"formulation": formulation} if solver == "osqp" else {}
        c = designed(params, tilt_limit=0.15, explicit_unconstrained=False, solver=solver, **extra)
        reference = _reset(c, params)
        y = reference.x[0].copy()
        y[S.X] -= 0.3
        commands.append(c.update(0, 0.0, y))
    assert c.stats()["mpc_fallbacks"] == 0
    assert commands[1] == pytest.approx(commands[0], abs=1e-4)


def test_the_explicit_step_exists_only_when_asked_for(params):
    """What ``quadsim export`` reads to decide whether the C takes the closed-form step before calling DAQP."""
    assert designed(params)._explicit is not None
    assert designed(params, explicit_unconstrained=False)._explicit is None
    assert designed(params, heading="reference")._explicit is None  # the direct plan has no fold to take it from


def test_a_fresh_design_has_counted_no_fallbacks(params):
    assert designed(params).stats() == {"mpc_fallbacks": 0.0, "mpc_lqr_fallbacks": 0.0}


def test_the_filter_reads_only_the_channels_it_is_told_to(params):
    """``measure = ["position", "attitude"]``: the filter ignores the velocity and rate entries of the
    measurement (NaN here, as for a sensor the scenario lacks) and its estimate stays finite."""
    c = designed(params, measure=["position", "attitude"])
    assert c.measures == ("position", "attitude")
    reference = _reset(c, params)
    y = reference.x[0].copy()
    y[S.VELOCITY] = np.nan
    y[S.RATE] = np.nan
    assert np.isfinite(c.update(0, 0.0, y)).all()
    assert np.isfinite(c.estimate).all()


def test_the_law_frame_is_the_options_one(params):
    assert not designed(params, heading_frame=False).frame.enabled
    frame = designed(params, heading="reference").frame
    assert frame.enabled and not frame.measured


def test_the_disturbances_enter_as_a_force_on_the_mass_and_a_torque_on_the_inertia(params):
    """The disturbance model's input matrix, against the rigid-body equations: over one sample dt a world force F
    (N) adds F dt / m to the velocity and F dt^2 / (2 m) to the position; a body torque tau (N m) adds tau dt / J
    to the body rate and tau dt^2 / (2 J) to the angle (the hover model's angles and rates are the same at hover,
    and nothing else drives them within a sample to first order)."""
    from quadsim.controllers.mpc import disturbance_model

    dt = 0.01
    _, _, E = disturbance_model(params, dt)
    J = np.asarray(params.inertia)
    assert E[S.VELOCITY, [0, 1, 2]] == pytest.approx(np.full(3, dt / params.mass), rel=1e-12)
    assert E[S.POSITION, [0, 1, 2]] == pytest.approx(np.full(3, dt**2 / (2 * params.mass)), rel=1e-12)
    assert E[S.RATE, [3, 4, 5]] == pytest.approx(dt / J, rel=1e-12)
    assert E[S.ATTITUDE, [3, 4, 5]] == pytest.approx(dt**2 / (2 * J), rel=1e-12)


def test_without_offset_free_a_heavier_vehicle_keeps_its_offset():
    """``offset_free = false``: the disturbance states are pinned at zero (no force or torque is estimated) and
    the reference is not shifted, so the mismatch scenario's heavier vehicle and steady wind leave a steady error,
    as every design without integral action does; offset-free, the same flight ends within 2 cm."""
    flight = prepare_flight(load_scenario("mismatch"), controller="mpc", plant="nonlinear",
                            options={"offset_free": False})
    plain = fly(flight)
    free = flown("mismatch", controller="mpc", plant="nonlinear")
    assert np.abs(flight.controller.disturbance).max() < 0.02  # N, N m: pinned, against 0.5 N of wind alone
    assert not flight.controller._shift.any()  # and what little is estimated does not shift the reference
    assert plain.status is free.status is Status.COMPLETED
    final = [np.linalg.norm(r.x[-1, S.POSITION] - r.x_ref[-1, S.POSITION]) for r in (plain, free)]
    assert final[0] > 0.05 and final[1] < 0.02


@pytest.mark.parametrize("options", [{}, {"explicit_unconstrained": False}, {"heading": "reference"}],
                         ids=["explicit-step", "solver", "direct-plan"])
def test_each_update_times_its_five_pieces_when_asked(params, options):
    """``timings`` (what benchmarks/mpc_solvers.py reads): every update appends the nanoseconds of its estimator,
    its QP vectors (or the explicit step), its solve, its mapping to thrusts and its prediction, on the explicit
    step's path, on the solver's and on the direct plan's (the reference's heading)."""
    c = designed(params, **options)
    reference = _reset(c, params)
    c.timings = []
    y = reference.x[0].copy()
    y[S.X] -= 0.1
    for j in range(3):
        c.update(j, j * 0.01, y)
    assert len(c.timings) == 3
    assert all(t.shape == (5,) and t.dtype.kind == "i" and (t >= 0).all() for t in c.timings)
