"""The constrained MPC's quadratic program, in a condensed and a sparse formulation.

Prediction model (ZOH hover model at the control period, rotor thrusts as inputs through the mixer M, and the
estimated disturbance d held constant over the horizon)::

    x_{j+1} = A x_j + B M f_j + c,        c = -B u_op + E d

Cost over the horizon N, with the reference shifted by the steady state that cancels d
(``xr_j + Tx d``, ``ur_j + Tu d``; see quadsim.controllers.mpc.target_shift)::

    sum_{j=1..N} (x_j - xr_j)' Q_j (x_j - xr_j) + sum_{j=0..N-1} (M f_j - ur_j)' R (M f_j - ur_j) + rho_q s^2 + rho_l s

with Q_N = P (the DARE solution). Constraints: every rotor thrust ``thrust_min <= f_j <= thrust_max`` (hard, simple
bounds on the decision variables), and soft limits ``|x_j[i]| <= limit_i + s`` on chosen state entries (roll and
pitch tilt, optionally Euler rates) with one slack ``s >= 0`` shared by all of them, so the problem is always
feasible.

Both formulations give the same minimiser. They are written as ``min 1/2 z' H z + q' z`` subject to
``lower <= A z <= upper`` and ``lb <= z <= ub``, and only q, lower and upper change between control updates:

* condensed: z = [f_0 .. f_{N-1}, s]; H is dense (4N + 1)^2, built once (DAQP's natural form);
* sparse: z = [f_0 .. f_{N-1}, x_1 .. x_N, s] with the dynamics as equality rows (OSQP's natural form, whose
  cost grows linearly with N).
"""

from __future__ import annotations

import copy
from abc import ABC, abstractmethod
from dataclasses import dataclass

import numpy as np
import scipy.sparse as sp

INF = 1.0e30
"""Bound used for "no bound" (DAQP and our backends treat |b| >= 1e30 as infinite)."""


@dataclass(frozen=True, eq=False)
class MPCProblem:
    """The time-invariant data of the MPC.

    Attributes:
        A (nx, nx), B (nx, 4): discrete model with wrench inputs; M (4, 4): wrench = M @ thrusts.
        u_op: (4,) hover wrench; E: (nx, nd) disturbance input; shift: (nx + 4, nd) reference shift per unit d.
        Q, R: stage weights on state error and wrench error; P: terminal weight; N: horizon (steps).
        thrust_min, thrust_max: per-rotor limits, N.
        soft_index: state entries with soft limits; soft_limit: their limits (same units).
        slack_quadratic, slack_linear: penalty rho_q s^2 + rho_l s on the shared slack.
    """

    A: np.ndarray
    B: np.ndarray
    M: np.ndarray
    u_op: np.ndarray
    E: np.ndarray
    shift: np.ndarray
    Q: np.ndarray
    R: np.ndarray
    P: np.ndarray
    N: int
    thrust_min: float
    thrust_max: float
    soft_index: np.ndarray
    soft_limit: np.ndarray
    slack_quadratic: float
    slack_linear: float

    @property
    def nx(self) -> int:
        return self.A.shape[0]

    def stage_weights(self) -> list[np.ndarray]:
        """Q_1 .. Q_N (the last is the terminal weight P)."""
        return [self.Q] * (self.N - 1) + [self.P]

    def prediction_constant(self, d: np.ndarray) -> np.ndarray:
        """c = -B u_op + E d (nx,)."""
        return -self.B @ self.u_op + self.E @ d

    def shifted(self, d: np.ndarray, Xr: np.ndarray, Ur: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """The references moved to the steady state that cancels d."""
        delta = self.shift @ d
        return Xr + delta[: self.nx], Ur + delta[self.nx:]


def prediction_matrices(A: np.ndarray, BM: np.ndarray, N: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(Phi, Gamma, Lambda) with [x_1; ..; x_N] = Phi x0 + Gamma [f_0; ..; f_{N-1}] + Lambda c."""
    nx, nu = BM.shape
    Phi = np.zeros((N * nx, nx))
    Gamma = np.zeros((N * nx, N * nu))
    Lam = np.zeros((N * nx, nx))
    power = np.eye(nx)
    powers = []
    running = np.zeros((nx, nx))
    for j in range(N):
        powers.append(power)
        running = running + power
        power = A @ power
        Phi[j * nx:(j + 1) * nx] = power
        Lam[j * nx:(j + 1) * nx] = running
    for j in range(N):
        for i in range(j + 1):
            Gamma[j * nx:(j + 1) * nx, i * nu:(i + 1) * nu] = powers[j - i] @ BM
    return Phi, Gamma, Lam


class _Formulation(ABC):
    """What both formulations share: the buffers ``vectors`` fills, and writing an affine map's output into them.

    Attributes:
        name: the formulation's name; n: the number of decision variables.
        lower, upper: the constraint rows' bounds; _q: the cost's linear term (the buffers the backends read).
    """

    name: str
    n: int
    lower: np.ndarray
    upper: np.ndarray
    _q: np.ndarray

    @abstractmethod
    def vectors(self, x0: np.ndarray, d: np.ndarray, Xr: np.ndarray, Ur: np.ndarray):
        """(q, lower, upper) of the QP from state x0, disturbance d and the references Xr (x_1..x_N), Ur
        (u_0..u_{N-1})."""

    @abstractmethod
    def thrusts(self, z: np.ndarray) -> np.ndarray:
        """(N, 4) rotor thrusts, N, of a solution z."""

    def load(self, values: np.ndarray):
        """(q, lower, upper) set from concat(q, lower, upper) (as ``controllers.mpc_fold.affine_map`` orders them),
        in the buffers the backends read."""
        q, lower, upper = self._q, self.lower, self.upper
        a, b = len(q), len(q) + len(lower)
        q[:] = values[:a]
        lower[:] = values[a:b]
        upper[:] = values[b:]
        return q, lower, upper


class CondensedQP(_Formulation):
    """z = [f_0 .. f_{N-1}, s]: the states are eliminated through the prediction matrices."""

    name = "condensed"

    def __init__(self, prob: MPCProblem):
        N, nx = prob.N, prob.nx
        nu = 4
        BM = prob.B @ prob.M
        Phi, Gamma, Lam = prediction_matrices(prob.A, BM, N)
        Qbar = np.zeros((N * nx, N * nx))
        for j, Qj in enumerate(prob.stage_weights()):
            Qbar[j * nx:(j + 1) * nx, j * nx:(j + 1) * nx] = Qj
        MRM = prob.M.T @ prob.R @ prob.M
        self.n = N * nu + 1
        H = np.zeros((self.n, self.n))
        H[:-1, :-1] = 2.0 * (Gamma.T @ Qbar @ Gamma + np.kron(np.eye(N), MRM))
        H[-1, -1] = 2.0 * prob.slack_quadratic
        self.H = 0.5 * (H + H.T)
        G = 2.0 * Gamma.T @ Qbar  # multiplies the stacked predictions' error
        Gu = 2.0 * np.kron(np.eye(N), prob.M.T @ prob.R)  # multiplies the stacked wrench references
        c_hover, nd = -prob.B @ prob.u_op, prob.E.shape[1]
        shift_x, shift_u = prob.shift[:nx], prob.shift[nx:]
        # soft rows: upper (value - s <= limit), then lower (value + s >= -limit)
        rows = np.array([j * nx + i for j in range(N) for i in prob.soft_index], dtype=int)
        k = len(rows)
        self.A = np.zeros((2 * k, self.n))
        self.A[:k, :-1] = Gamma[rows]
        self.A[:k, -1] = -1.0
        self.A[k:, :-1] = Gamma[rows]
        self.A[k:, -1] = 1.0
        # Everything that changes is linear in v = [x0, vec(Xr), vec(Ur), d, 1]: the cost's linear term
        # q_f = G (Phi x0 + Lam c - Xr) - Gu Ur (c = c_hover + E d, Xr and Ur shifted by d) and the free response
        # of the soft rows, Phi x0 + Lam c. One matrix-vector product gives both.
        G_d = G @ Lam @ prob.E - G @ np.tile(shift_x, (N, 1)) - Gu @ np.tile(shift_u, (N, 1))
        zeros = np.zeros
        cost = np.hstack([G @ Phi, -G, -Gu, G_d, (G @ Lam @ c_hover)[:, None]])
        free = np.hstack([Phi[rows], zeros((k, N * nx)), zeros((k, N * nu)), Lam[rows] @ prob.E,
                          (Lam[rows] @ c_hover)[:, None]])
        self._W = np.ascontiguousarray(np.vstack([cost, free]))
        self.cost_map, self.free_map, self.soft_gamma = cost, free, Gamma[rows]
        """q_f = cost_map v, the soft rows' free response free_map v, and their dependence on the thrusts."""
        self._v = np.zeros(nx + N * nx + N * nu + nd + 1)
        self._v[-1] = 1.0
        self._slices = (slice(0, nx), slice(nx, nx + N * nx), slice(nx + N * nx, nx + N * nx + N * nu),
                        slice(nx + N * nx + N * nu, -1))
        self._limits = np.tile(prob.soft_limit, N)
        self._k = k
        self._nq = N * nu
        # bounds, simple ones first (the layout DAQP takes): lb <= z <= ub, then lower <= A z <= upper
        self.bounds_upper = np.concatenate([np.full(N * nu, prob.thrust_max), [INF], np.full(2 * k, INF)])
        self.bounds_lower = np.concatenate([np.full(N * nu, prob.thrust_min), [0.0], np.full(2 * k, -INF)])
        self.ub, self.upper = self.bounds_upper[:self.n], self.bounds_upper[self.n:]
        self.lb, self.lower = self.bounds_lower[:self.n], self.bounds_lower[self.n:]
        self._q = np.empty(self.n)
        self._q[-1] = prob.slack_linear
        self.N = N

    def __deepcopy__(self, memo):
        """A copy whose bound views are views of the copy's own bound arrays (numpy copies a view as a new array,
        which would leave ``upper`` written where DAQP no longer reads)."""
        new = object.__new__(CondensedQP)
        memo[id(self)] = new
        for name, value in vars(self).items():
            setattr(new, name, copy.deepcopy(value, memo))
        new.ub, new.upper = new.bounds_upper[:new.n], new.bounds_upper[new.n:]
        new.lb, new.lower = new.bounds_lower[:new.n], new.bounds_lower[new.n:]
        for old, view in ((self.ub, new.ub), (self.upper, new.upper), (self.lb, new.lb), (self.lower, new.lower)):
            memo[id(old)] = view  # whoever else holds the original views gets the copy's
        return new

    def vectors(self, x0: np.ndarray, d: np.ndarray, Xr: np.ndarray, Ur: np.ndarray):
        """(q, lower, upper) for the current state x0 (nx), disturbance d, and the unshifted references
        Xr (N, nx) for x_1..x_N and Ur (N, 4) for u_0..u_{N-1}. The arrays are reused between calls."""
        v, (sx, sX, sU, sd) = self._v, self._slices
        v[sx] = x0
        v[sX] = Xr.reshape(-1)
        v[sU] = Ur.reshape(-1)
        v[sd] = d
        out = self._W @ v
        nq, k = self._nq, self._k
        self._q[:-1] = out[:nq]
        np.subtract(self._limits, out[nq:], out=self.upper[:k])
        np.subtract(-self._limits, out[nq:], out=self.lower[k:])
        return self._q, self.lower, self.upper

    def thrusts(self, z: np.ndarray) -> np.ndarray:
        """(N, 4) planned rotor thrusts of a solution."""
        return z[:-1].reshape(self.N, 4)


class UnconstrainedStep:
    """The QP's minimiser when no constraint binds, as a fixed affine map of the state, disturbance and reference.

    With every bound and soft limit inactive the slack is 0 (its linear penalty is positive) and the thrusts are
    ``z = -H_ff^-1 q_f``, affine in v = [x0, vec(Xr), vec(Ur), d, 1] like q_f itself; the soft rows' values follow
    as ``soft_gamma z + free_map v``. ``Y`` gives both, normalised so that the solution is the QP's exact minimiser
    if and only if every one of its first ``checked`` rows lies in [-1, 1]: thrust rows as (f - mid) / half of the
    rotors' range, soft rows as value / limit; its last four rows are the first move's wrench M f_0
    ([T, tau_x, tau_y, tau_z] in N and N m, not normalised). When a checked row leaves [-1, 1], a constraint binds
    and the solver is needed.
    """

    def __init__(self, qp: CondensedQP, prob: MPCProblem):
        N, nu = prob.N, 4
        Z = -np.linalg.solve(qp.H[:-1, :-1], qp.cost_map)
        soft = qp.soft_gamma @ Z + qp.free_map
        self.mid, self.half = 0.5 * (prob.thrust_max + prob.thrust_min), 0.5 * (prob.thrust_max - prob.thrust_min)
        scale = np.concatenate([np.full(N * nu, self.half), np.tile(prob.soft_limit, N)])
        offset = np.concatenate([np.full(N * nu, self.mid), np.zeros(len(soft))])
        checked = np.vstack([Z, soft])
        checked[:, -1] -= offset
        checked /= scale[:, None]
        self.Y = np.vstack([checked, prob.M @ Z[:nu]])
        self.checked, self.N = checked.shape[0], N

    def thrusts(self, normalised: np.ndarray) -> np.ndarray:
        """(N, 4) thrusts (N) of the first N * 4 normalised entries."""
        return normalised[:4 * self.N].reshape(self.N, 4) * self.half + self.mid


class SparseQP(_Formulation):
    """z = [f_0 .. f_{N-1}, x_1 .. x_N, s]: the dynamics are equality rows; everything is sparse."""

    name = "sparse"

    def __init__(self, prob: MPCProblem):
        N, nx, nu = prob.N, prob.nx, 4
        BM = prob.B @ prob.M
        nf, nX = N * nu, N * nx
        self.n = nf + nX + 1
        MRM = prob.M.T @ prob.R @ prob.M
        self.H = sp.block_diag([sp.kron(sp.eye(N), 2.0 * MRM)]
                               + [sp.csc_matrix(2.0 * Qj) for Qj in prob.stage_weights()]
                               + [sp.csc_matrix([[2.0 * prob.slack_quadratic]])], format="csc")
        # dynamics: x_{j+1} - A x_j - BM f_j = c (with x_0 given: x_1 - BM f_0 = A x0 + c)
        dyn_f = sp.kron(sp.eye(N), -BM)
        dyn_x = sp.eye(nX) - sp.kron(sp.eye(N, k=-1), prob.A)
        dyn = sp.hstack([dyn_f, dyn_x, sp.csc_matrix((nX, 1))])
        rows = np.array([j * nx + i for j in range(N) for i in prob.soft_index], dtype=int)
        k = len(rows)
        pick = sp.csr_matrix((np.ones(k), (np.arange(k), nf + rows)), shape=(k, self.n))
        slack = sp.csr_matrix((np.ones(k), (np.arange(k), np.full(k, self.n - 1))), shape=(k, self.n))
        self.A = sp.vstack([dyn, pick - slack, pick + slack], format="csc")
        limits = np.tile(prob.soft_limit, N)
        self.lower = np.concatenate([np.zeros(nX), np.full(k, -INF), -limits])
        self.upper = np.concatenate([np.zeros(nX), limits, np.full(k, INF)])
        self.lb = np.concatenate([np.full(nf, prob.thrust_min), np.full(nX, -INF), [0.0]])
        self.ub = np.concatenate([np.full(nf, prob.thrust_max), np.full(nX, INF), [INF]])
        self._A = prob.A
        self._prob = prob
        self._q = np.zeros(self.n)
        self._q[-1] = prob.slack_linear
        self._MR = -2.0 * prob.M.T @ prob.R
        self._Qs = [-2.0 * Qj for Qj in prob.stage_weights()]
        self._nf, self._nX, self._nx, self.N = nf, nX, nx, N

    def vectors(self, x0: np.ndarray, d: np.ndarray, Xr: np.ndarray, Ur: np.ndarray):
        """As ``CondensedQP.vectors``."""
        Xr, Ur = self._prob.shifted(d, Xr, Ur)
        c = self._prob.prediction_constant(d)
        q, nf, nx = self._q, self._nf, self._nx
        q[:nf] = (Ur @ self._MR.T).reshape(-1)
        for j, Qj in enumerate(self._Qs):
            q[nf + j * nx:nf + (j + 1) * nx] = Qj @ Xr[j]
        rhs = np.tile(c, self.N)
        rhs[:nx] += self._A @ x0
        self.lower[:self._nX] = rhs
        self.upper[:self._nX] = rhs
        return q, self.lower, self.upper

    def thrusts(self, z: np.ndarray) -> np.ndarray:
        return z[:self._nf].reshape(self.N, 4)


FORMULATIONS: dict[str, type[CondensedQP] | type[SparseQP]] = {"condensed": CondensedQP, "sparse": SparseQP}
