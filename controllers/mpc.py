"""Constrained, offset-free linear MPC on the hover model: the controller a practitioner would fly.

* **Constraints.** The decision variables are the four rotor thrusts over the horizon, bounded by the rotors'
  [Tmin, Tmax] (hard); roll and pitch are kept within ``tilt_limit`` and, optionally, the Euler rates within
  ``rate_limit`` as soft constraints with a heavily penalised slack, so the QP is always feasible
  (``quadsim.controllers.mpc_qp``). The commands therefore never need the mixer to clip.
* **Tracking with preview.** The reference state and wrench over the whole horizon enter the cost; the terminal
  weight is the DARE solution, so without active constraints the law is the DLQR/RHC preview law.
* **Offset-free.** A Kalman filter estimates, beside the 12-state, six constant disturbances: a world-frame force
  and a body torque, ``x+ = A x + B (u - u_op) + E d``, ``d+ = d`` (the disturbance-model approach of
  Pannocchia and Rawlings, AIChE J. 49(2), 2003, and Maeder, Borrelli and Morari, Automatica 45(10), 2009). The
  estimate enters the prediction, and the reference is shifted by the steady state that cancels it
  (``target_shift``): a heavier vehicle, weaker rotors or a steady wind leave no steady-state error.
* **Never crashes the flight.** A solve that fails, or takes longer than its time budget (when one is set), is
  replaced by the previous plan, shifted by the steps since it was made, and when that runs out by a DLQR
  fallback (its wrench is then saturated by the mixer). Both are counted (``mpc_fallbacks``,
  ``mpc_lqr_fallbacks``).
"""

from __future__ import annotations

import math
import time
from typing import Annotated, Literal

import numpy as np
from pydantic import Field, field_validator

from quadsim.controllers.base import Controller, DesignContext, LinearLaw, ReferenceSamples, tracking_error
from quadsim.controllers.design import DesignOptions, Positive, dlqr, vehicle_scale
from quadsim.controllers.frame import law_frame
from quadsim.controllers.kalman import Channel, KalmanFilter, measurement_model, process_noise
from quadsim.controllers.mpc_fold import ReferenceFold, affine_map
from quadsim.controllers.mpc_qp import FORMULATIONS, CondensedQP, MPCProblem, UnconstrainedStep
from quadsim.controllers.qp_backends import make_backend
from quadsim.errors import DesignError
from quadsim.vehicle import state as S
from quadsim.vehicle.heading import (
    WORLD_PAIRS,
    WrenchPair,
    reference_world_form,
    rotate_horizontal,
    rotate_state,
    yaw_difference,
)
from quadsim.vehicle.linear import hover_model, zoh_matrices
from quadsim.vehicle.mixer import Mixer


class MPCOptions(DesignOptions):
    """The MPC's options: stage weights by Bryson's rule (as the thesis models), plus these."""

    horizon: Annotated[int, Field(ge=1, le=500)] = 20
    """N, prediction steps (at the default 100 Hz: 0.2 s, with the DARE terminal cost beyond)"""
    solver: str = "daqp"
    """'daqp', 'osqp' or 'qpsolvers:NAME' (any solver qpsolvers has here)"""
    formulation: Literal["condensed", "sparse"] | None = None
    """None picks the solver's natural one: condensed for daqp and qpsolvers, sparse for osqp"""
    tilt_limit: Positive = 0.5
    """rad, soft limit on |phi| and |theta| over the horizon"""
    rate_limit: Positive | None = None
    """rad/s, optional soft limit on the Euler rates (sharing the tilt limit's slack and penalty). Half of what a
    manoeuvre wants holds (the 1 m step wants 1.6 rad/s: 0.8 holds to 0.1 %, tested). A third does not: at 0.5
    rad/s the default penalty lets the row give to 0.93 rad/s, and with ``slack_linear = 1e5`` it holds but the
    0.2 s horizon cannot see far enough to brake in time, and the vehicle swings metres past the step (measured);
    lengthen the horizon with the limit"""
    slack_quadratic: Positive = 1.0e4
    """rho_q of the penalty rho_q s^2 + rho_l s on the soft constraints' slack s (rad or rad/s)"""
    slack_linear: Positive = 1.0e3
    """rho_l of that penalty"""
    time_budget: Positive | None = None
    """s of wall time; a solve that takes longer counts as failed. Off by default: a wall-clock budget makes a
    simulated flight depend on how busy the machine is (set it to study real-time behaviour)"""
    explicit_unconstrained: bool = True
    """when no constraint binds, take the QP's minimiser from its closed form (the same solution, without the
    solver); false calls the solver at every update (to compare solvers)"""
    offset_free: bool = True
    """estimate force and torque disturbances and remove their steady-state effect"""
    measure: Annotated[list[Channel], Field(min_length=1)] | None = None
    """the sensor channels its filter uses; default: every channel the scenario's sensors provide"""
    min_noise_std: Positive = 1e-3
    """floor on each measurement's standard deviation (SI units), so R stays positive definite"""
    process_accel: Positive = 0.1
    """m/s^2, standard deviation (per sqrt(s)) of the white acceleration disturbance the filter expects"""
    process_angular_accel: Positive = 0.5
    """rad/s^2, the same on the angular channels"""
    disturbance_force: Positive | None = None
    """N per sqrt(s): how fast the filter lets the force disturbance wander (default 0.5 N x m / 0.68 kg, the
    Hummingbird's scaled by the vehicle's mass)"""
    disturbance_torque: Positive | None = None
    """N m per sqrt(s), the same for the torque disturbance (default 0.01 N m x J / J of the Hummingbird, per axis)"""

    @field_validator("solver")
    @classmethod
    def _known_solver(cls, value: str) -> str:
        if value not in ("daqp", "osqp") and not (value.startswith("qpsolvers:") and len(value) > 10):
            raise ValueError(f"solver must be 'daqp', 'osqp' or 'qpsolvers:NAME', got {value!r}")
        return value


def disturbance_model(params, dt: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(A, B, E): ZOH hover model with wrench inputs B and disturbance inputs E for d = [F_W (N), tau_B (N m)]."""
    model = hover_model(params)
    Ec = np.zeros((S.NX, 6))
    Ec[S.VELOCITY, np.arange(3)] = 1.0 / params.mass
    Ec[S.RATE, np.arange(3, 6)] = 1.0 / np.asarray(params.inertia)
    Ad, BE = zoh_matrices(model.A, np.hstack([model.B, Ec]), dt)
    return Ad, BE[:, :4], BE[:, 4:]


def target_shift(A: np.ndarray, B: np.ndarray, E: np.ndarray) -> np.ndarray:
    """T (16, 6): the steady state (dx_s, du_s) = T d that cancels a disturbance with x, y, z and psi unchanged.

    Solves ``(I - A) dx - B du = E d`` and ``Cr dx = 0`` (Cr picks x, y, z, psi): a force is held by tilt and
    thrust, a torque by torque.
    """
    nx, nu = B.shape
    Cr = np.zeros((4, nx))
    Cr[np.arange(4), [S.X, S.Y, S.Z, S.PSI]] = 1.0
    K = np.block([[np.eye(nx) - A, -B], [Cr, np.zeros((4, nu))]])
    rhs = np.vstack([E, np.zeros((4, E.shape[1]))])
    return np.linalg.solve(K, rhs)


def disturbance_walks(opts: MPCOptions, params) -> tuple[float, np.ndarray]:
    """How fast the filter lets the disturbances wander, N and N m per sqrt(s) (body axes x, y, z for the torque):
    the options, or the Hummingbird's 0.5 N and 0.01 N m scaled by the vehicle's mass and moments of inertia."""
    force = opts.disturbance_force if opts.disturbance_force is not None else 0.5 * vehicle_scale(params, "mass")
    if opts.disturbance_torque is not None:
        return force, np.full(3, opts.disturbance_torque)
    return force, np.array([0.01 * vehicle_scale(params, axis) for axis in range(3)])


class ConstrainedMPC(Controller):
    """Offset-free MPC with rotor-thrust and tilt constraints (module docstring).

    Attributes:
        problem: the QP data; qp: its formulation; backend: the solver; kf: the augmented Kalman filter.
        estimate: (12,) the state estimate; disturbance: (6,) the force/torque disturbance estimate.
    """

    def __init__(self, ctx: DesignContext):
        opts: MPCOptions = ctx.options
        params = ctx.params
        A, B, E = disturbance_model(params, ctx.dt)
        states = S.STATE_NAMES
        Q, R = opts.matrices(states, S.INPUT_NAMES, params)
        K_lqr, P = dlqr(A, B, Q, R)
        mixer = Mixer.from_params(params)
        soft = [S.PHI, S.THETA]
        limits = [opts.tilt_limit, opts.tilt_limit]
        if opts.rate_limit is not None:
            soft += list(S.RATE)
            limits += [opts.rate_limit] * 3
        u_op = np.array([params.hover_thrust, 0.0, 0.0, 0.0])
        shift = target_shift(A, B, E) if opts.offset_free else np.zeros((S.NX + 4, 6))
        self.problem = MPCProblem(A=A, B=B, M=mixer.matrix, u_op=u_op, E=E, shift=shift, Q=Q, R=R, P=P,
                                  N=opts.horizon, thrust_min=params.thrust_min, thrust_max=params.thrust_max,
                                  soft_index=np.array(soft), soft_limit=np.array(limits),
                                  slack_quadratic=opts.slack_quadratic, slack_linear=opts.slack_linear)
        formulation = opts.formulation or ("sparse" if opts.solver == "osqp" else "condensed")
        self.qp = FORMULATIONS[formulation](self.problem)
        self.time_budget = opts.time_budget if opts.time_budget is not None else float("inf")
        self._unbudgeted = opts.time_budget is None
        try:
            self.backend = make_backend(opts.solver, self.qp, opts.time_budget)
        except (ValueError, ImportError) as exc:
            raise DesignError(str(exc)) from None

        self._u_op = u_op
        self._shift = shift
        self._K_lqr = K_lqr
        self._M = mixer.matrix
        self._tmin, self._tmax = params.thrust_min, params.thrust_max

        self.measures, measured, V = measurement_model(ctx, opts.measure, opts.min_noise_std)
        n = S.NX + 6
        A_aug = np.eye(n)
        A_aug[:S.NX, :S.NX] = A
        A_aug[:S.NX, S.NX:] = E
        B_aug = np.vstack([B, np.zeros((6, 4))])
        W = np.zeros((n, n))
        W[:S.NX, :S.NX] = process_noise(hover_model(params).A, ctx.dt, opts.process_accel, opts.process_angular_accel)
        if opts.offset_free:
            force, torque = disturbance_walks(opts, params)
            W[S.NX:S.NX + 3, S.NX:S.NX + 3] = np.eye(3) * force**2 * ctx.dt
            W[S.NX + 3:, S.NX + 3:] = np.diag(torque) ** 2 * ctx.dt
        else:
            W[S.NX:, S.NX:] = np.eye(6) * 1e-12  # disturbances pinned at zero
        force_pair = (S.NX, S.NX + 1)  # the world-frame force disturbance's horizontal components
        self.kf = KalmanFilter(A_aug, B_aug, self._u_op, measured, W, V, opts.heading_frame,
                               WORLD_PAIRS + (force_pair,))
        self.frame = law_frame(opts)
        self._pair = WrenchPair(*params.inertia[:2])

        self.preview = opts.horizon
        self._free = ctx.free
        self.fallbacks = 0
        self.lqr_fallbacks = 0
        self.timings: list | None = None
        """Set to a list to have every update append its pieces' times (estimator, vectors, solve, mapping to
        thrusts, prediction), ns; benchmarks/mpc_solvers.py does."""
        # Both the explicit step and the QP's vectors are affine in the state, disturbance and reference: folded
        # (controllers.mpc_fold) they cost one small product per update at the measured heading. The reference's
        # heading would need the state's tilt turned too: that choice, and a failed solve's fallbacks, take the
        # direct path (_heading_form).
        self._fold: ReferenceFold | None = None
        self._fold_qp: ReferenceFold | None = None
        self._explicit: UnconstrainedStep | None = None  # the closed-form step (quadsim.export reads it too)
        self._checked = 0  # the explicit step's rows that are thrusts, checked against their limits (with _fold)
        if not self.frame.enabled or self.frame.measured:
            self._fold_qp = ReferenceFold(affine_map(self.qp.vectors, opts.horizon), opts.horizon, self._free,
                                          self.frame.enabled, self._pair)
            if opts.explicit_unconstrained:
                condensed = self.qp if isinstance(self.qp, CondensedQP) else CondensedQP(self.problem)
                self._explicit = UnconstrainedStep(condensed, self.problem)
                self._checked = self._explicit.checked
                self._fold = ReferenceFold(self._explicit.Y, opts.horizon, self._free, self.frame.enabled,
                                           self._pair)
            self._cs = np.ones(self._fold_qp.terms)
            self._xe = np.zeros(S.NX + 6)

    @property
    def disturbance(self) -> np.ndarray:
        return self.kf.estimate[S.NX:]

    def reset(self, x0: np.ndarray, reference: ReferenceSamples) -> None:
        self.kf.reset(x0)
        self.estimate = self.kf.estimate[:S.NX]  # the filter's latest posterior of the 12-state (the base's attribute)
        self._psi_ref = reference.x[:, S.PSI].copy()
        self._psi_list = self._psi_ref.tolist()
        if self.frame.enabled:  # kept in world form: any update rotates its window into its own frame
            self._ref_x, self._ref_u = reference_world_form(reference.x, reference.u, self._pair)
        else:
            self._ref_x, self._ref_u = reference.x, reference.u
        self._plan: np.ndarray | None = None  # the last plan, normalised as UnconstrainedStep's rows ((f - mid) / half)
        self._plan_age = 0
        self.fallbacks = self.lqr_fallbacks = 0
        for fold, eager in ((self._fold, True), (self._fold_qp, self._fold is None)):
            if fold is not None:  # the QP's fold waits for a constraint to bind, unless it is needed every update
                fold.bind(self._ref_x, self._ref_u, eager)

    def update(self, j: int, t: float, y: np.ndarray) -> np.ndarray:
        timings, clock = self.timings, time.perf_counter_ns
        marks = [clock()] if timings is not None else None
        est = self.kf.correct(y)
        self.estimate = est[:S.NX]
        if self._fold is not None:
            self._fold.reference(j)  # a new block of the reference's part, if this update starts one: not solve time
        if marks is not None:
            marks.append(clock())
        start = time.perf_counter()
        wrench = None
        if self._fold_qp is not None:
            xe, cs = self._xe, self._cs
            xe[:] = est
            own, psi_ref = est.item(S.PSI), self._psi_list[j]
            error = own - psi_ref
            if not -math.pi <= error < math.pi:  # within pi of the reference (yaw has no dynamics)
                xe[S.PSI] = psi_ref + yaw_difference(own, psi_ref)
            if len(cs) == 3:
                cs[1], cs[2] = math.cos(own), math.sin(own)
            if self._fold is not None:
                normalised = self._fold.value(j, xe, cs)
                if marks is not None:
                    marks.append(clock())
                checked = normalised[:self._checked]
                on_time = self._unbudgeted or time.perf_counter() - start <= self.time_budget
                if on_time and checked.max() <= 1.0 and checked.min() >= -1.0:  # no constraint binds: the optimum
                    self._plan, self._plan_age = checked, 0
                    wrench = normalised[self._checked:]
                    if marks is not None:
                        marks += [clock(), clock()]
        if wrench is None:
            wrench = self._solve_and_map(j, est, marks, start)
        self.kf.predict(wrench)
        if marks is not None and timings is not None:
            marks.append(clock())
            timings.append(np.diff(marks))
        return wrench

    def linear_law(self) -> LinearLaw:
        """The unconstrained optimum's first move (what the MPC flies while no constraint binds, as about hover)
        on the augmented filter's posterior of the state and the disturbance; the law's state is the filter's
        prior (18)."""
        step = self._explicit or UnconstrainedStep(CondensedQP(self.problem), self.problem)
        wrench = step.Y[-4:]  # of v = [x0, vec(Xr), vec(Ur), d, 1]
        nd = self.problem.E.shape[1]
        G = np.hstack([wrench[:, :S.NX], wrench[:, -nd - 1:-1]])
        kf = self.kf
        return LinearLaw.on_a_filter(kf.A, kf.B, kf.L, kf.C, G)

    def _solve_and_map(self, j: int, est: np.ndarray, marks, start: float) -> np.ndarray:
        """The update when a constraint binds (or the explicit step is off): the QP, its fallbacks, the wrench."""
        clock = time.perf_counter_ns
        if self._fold_qp is not None:
            filling = time.perf_counter()
            self._fold_qp.reference(j)  # a new block of the reference's part, if needed: not solve time
            start += time.perf_counter() - filling
            q, lower, upper = self.qp.load(self._fold_qp.value(j, self._xe, self._cs))
            if marks is not None and len(marks) == 2:
                marks.append(clock())
            z = self.solve(q, lower, upper)
            plan = None if z is None else self.qp.thrusts(z)
        else:  # the reference not folded: the plan from the state and the reference window as they are
            x0, d, X, U = self._direct_vectors(j, est)
            if marks is not None and len(marks) == 2:
                marks.append(clock())
            plan = self.plan(x0, d, X[1:], U)
        late = time.perf_counter() - start > self.time_budget
        if marks is not None:
            marks.append(clock())
        mid, half = 0.5 * (self._tmin + self._tmax), 0.5 * (self._tmax - self._tmin)
        N = self.preview
        if plan is not None and not late:
            self._plan, self._plan_age = ((plan - mid) / half).reshape(-1), 0
            wrench = self._M.dot(plan[0].clip(self._tmin, self._tmax))
        else:
            self.fallbacks += 1
            self._plan_age += 1
            if self._plan is not None and self._plan_age < N:
                i = self._plan_age
                planned = self._plan[4 * i:4 * i + 4] * half + mid
                wrench = self._M.dot(planned.clip(self._tmin, self._tmax))
            else:
                self.lqr_fallbacks += 1
                self._plan = None
                x0, d, Xr, Ur = self._direct_vectors(j, est)
                shift = self._shift @ d
                wrench = (Ur[0] + shift[S.NX:]) - self._K_lqr @ (x0 - Xr[0] - shift[:S.NX])
        if marks is not None:
            marks.append(clock())
        return wrench

    def _direct_vectors(self, j: int, est: np.ndarray):
        """(x0, d, X, U) of update j computed directly (no fold), in the law's frame: the state, the disturbance,
        the reference window X = x_j..x_j+N and U = u_j..u_j+N-1 (``qp.vectors`` takes X[1:])."""
        x_hat, d_hat = est[:S.NX], est[S.NX:]
        N = self.preview
        if self.frame.enabled:
            x0, d, X, U = self._heading_form(j, x_hat, d_hat)
        else:
            x0 = self._ref_x[j] + tracking_error(x_hat, self._ref_x[j], self._free)
            d, X, U = d_hat, self._ref_x[j:j + N + 1], self._ref_u[j:j + N]
        return x0, d, X, U

    def _heading_form(self, j: int, x_hat: np.ndarray, d_hat: np.ndarray):
        """(x0, d, Xr, Ur) in the frame of this update's heading: the state with its free entries on the
        reference and its yaw within pi of it, the disturbance, and the reference window x_j..x_j+N, u_j..u_j+N-1."""
        N = self.preview
        Xw, Uw = self._ref_x[j:j + N + 1], self._ref_u[j:j + N]
        own = x_hat.item(S.PSI)
        psi = self.frame.heading(own, self._psi_ref[j])
        c, s = math.cos(psi), math.sin(psi)
        x0 = x_hat.copy()
        x0[S.PSI] = self._psi_ref[j] + yaw_difference(own, self._psi_ref[j])
        x0[self._free] = Xw[0][self._free]  # free entries sit on their reference (they do not enter the dynamics)
        self.frame.vehicle_state(x0, own, c, s)
        d = d_hat.copy()
        rotate_horizontal(d, (0, 1), c, s)
        return x0, d, rotate_state(Xw, -psi), self._pair.rotate(Uw, -psi)

    def plan(self, x0: np.ndarray, d: np.ndarray, Xr: np.ndarray, Ur: np.ndarray) -> np.ndarray | None:
        """(N, 4) planned rotor thrusts from state x0, disturbance d and the references Xr (x_1..x_N), Ur
        (u_0..u_{N-1}); None when the solver fails."""
        z = self.solve(*self.qp.vectors(x0, d, Xr, Ur))
        return None if z is None else self.qp.thrusts(z)

    def solve(self, q, lower, upper):
        """One QP solve (a seam for fault-injection tests); None when the solver fails."""
        return self.backend.solve(q, lower, upper)

    def stats(self) -> dict[str, float]:
        return {"mpc_fallbacks": float(self.fallbacks), "mpc_lqr_fallbacks": float(self.lqr_fallbacks)}


def make_mpc(ctx: DesignContext) -> ConstrainedMPC:
    return ConstrainedMPC(ctx)
