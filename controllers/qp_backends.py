"""QP solvers behind one small interface, each set up once and reused every control update.

A backend is built from a QP formulation (``quadsim.controllers.mpc_qp``): ``min 1/2 z'Hz + q'z`` subject to
``lower <= A z <= upper`` and ``lb <= z <= ub``, where only q, lower and upper change between solves.
``solve(q, lower, upper)`` returns the solution, or None when the solver did not report success.

* ``daqp``: DAQP's dual active-set method on the dense (condensed) problem, through its persistent ``Model``
  workspace, warm-started from the previous active set.
* ``osqp``: OSQP's ADMM, set up once with the sparse matrices; each solve updates the vectors and warm-starts
  from the previous primal and dual solution.
* ``qpsolvers:NAME``: any solver qpsolvers knows (``qpsolvers.available_solvers``); it builds a new problem at
  every call, so it is for experiments and cross-checks, not for speed.

A deep copy of a DAQP or OSQP backend is a new one set up on the copy of its QP (their workspaces cannot be
copied): it starts cold, as the original did before its first solve (``quadsim.sim.build_cache`` copies
controllers only then).
"""

from __future__ import annotations

import copy

import numpy as np
import scipy.sparse as sp

from quadsim.controllers.mpc_qp import INF


class DaqpBackend:
    name = "daqp"

    def __init__(self, qp, time_limit: float | None = None):
        import daqp

        if sp.issparse(qp.H):
            raise ValueError("DAQP needs the condensed (dense) formulation")
        self._qp, self._time_limit = qp, time_limit
        self._model = daqp.Model()
        # the condensed QP keeps its bounds in DAQP's layout (simple bounds first), updated in place
        self._bu, self._bl = qp.bounds_upper, qp.bounds_lower
        sense = np.zeros(len(self._bu), dtype=np.int32)
        flag, _ = self._model.setup(np.ascontiguousarray(qp.H), np.zeros(qp.n), np.ascontiguousarray(qp.A),
                                    self._bu, self._bl, sense)
        if flag < 0:
            raise ValueError(f"DAQP setup failed (exit flag {flag})")
        # H is positive definite (R > 0 and a quadratic slack weight), so no proximal regularisation: measured
        # 15% faster per update than DAQP's automatic choice
        settings = {"eps_prox": 0.0}
        if time_limit:
            settings["time_limit"] = time_limit
        self._model.settings = settings

    def __deepcopy__(self, memo):
        return DaqpBackend(copy.deepcopy(self._qp, memo), self._time_limit)

    def solve(self, q, lower, upper):
        # lower and upper are views into the QP's bound arrays, already in place
        self._model.update(f=q, bupper=self._bu, blower=self._bl)
        x, _, flag, _ = self._model.solve()
        return x if flag >= 1 else None


class OsqpBackend:
    name = "osqp"

    def __init__(self, qp, time_limit: float | None = None, eps: float = 1e-6):
        import osqp

        self._qp, self._time_limit, self._eps = qp, time_limit, eps
        n = qp.n
        A = sp.vstack([sp.csc_matrix(qp.A), sp.eye(n, format="csc")], format="csc")
        self._l = np.concatenate([qp.lower, qp.lb])
        self._u = np.concatenate([qp.upper, qp.ub])
        self._m = qp.A.shape[0]
        self._solver = osqp.OSQP()
        settings = dict(verbose=False, eps_abs=eps, eps_rel=eps, polishing=True, warm_starting=True,
                        max_iter=20000)
        if time_limit:
            settings["time_limit"] = time_limit
        self._solver.setup(sp.triu(sp.csc_matrix(qp.H), format="csc"), np.zeros(n), A,
                           np.maximum(self._l, -INF), np.minimum(self._u, INF), **settings)

    def __deepcopy__(self, memo):
        return OsqpBackend(copy.deepcopy(self._qp, memo), self._time_limit, self._eps)

    def solve(self, q, lower, upper):
        m = self._m
        self._l[:m] = lower
        self._u[:m] = upper
        self._solver.update(q=q, l=self._l, u=self._u)
        result = self._solver.solve(raise_error=False)
        status = str(result.info.status).lower()
        return result.x if status in ("solved", "osqp_solved") else None


class QpsolversBackend:
    def __init__(self, qp, solver: str):
        import qpsolvers

        if solver not in qpsolvers.available_solvers:
            available = ", ".join(qpsolvers.available_solvers)
            raise ValueError(f"qpsolvers has no solver {solver!r} here (available: {available})")
        self.name = f"qpsolvers:{solver}"
        self._solver = solver
        self._H = qp.H
        A = qp.A.toarray() if sp.issparse(qp.A) else np.asarray(qp.A)
        self._A = A
        self._lb = np.where(qp.lb <= -INF, -np.inf, qp.lb)
        self._ub = np.where(qp.ub >= INF, np.inf, qp.ub)

    def solve(self, q, lower, upper):
        import qpsolvers

        equal = lower == upper
        upper_rows = ~equal & (upper < INF)
        lower_rows = ~equal & (lower > -INF)
        G = np.vstack([self._A[upper_rows], -self._A[lower_rows]])
        h = np.concatenate([upper[upper_rows], -lower[lower_rows]])
        kwargs = {}
        if equal.any():
            kwargs = {"A": self._A[equal], "b": upper[equal]}
        return qpsolvers.solve_qp(self._H, q, G, h, lb=self._lb, ub=self._ub, solver=self._solver, **kwargs)


def make_backend(solver: str, qp, time_limit: float | None = None):
    """The backend named ``daqp``, ``osqp`` or ``qpsolvers:NAME`` for a QP formulation."""
    if solver == "daqp":
        return DaqpBackend(qp, time_limit)
    if solver == "osqp":
        return OsqpBackend(qp, time_limit)
    if solver.startswith("qpsolvers:"):
        return QpsolversBackend(qp, solver.split(":", 1)[1])
    raise ValueError(f"unknown solver {solver!r} (expected daqp, osqp or qpsolvers:NAME)")
