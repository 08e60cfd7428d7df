"""The MPC's affine maps of its state and reference, evaluated at any heading with the reference folded in ahead.

Everything the MPC computes at an update is affine in ``v = [x0, vec(Xr), vec(Ur), d, 1]``: the QP's linear term
and constraint bounds (``controllers.mpc_qp``), and the explicit step of an update where no constraint binds
(``UnconstrainedStep``). In the heading-aligned frame (``controllers.frame``) x0, d and the reference window are
rotated by the update's heading psi; with the reference in world form the map becomes, for rows Y of the map,

    Y v = sum_k cs_k (S_k xe + R_k(j)),        cs = (1, cos psi, sin psi)

where xe is the 18-vector of state estimate and disturbance as the Kalman filter holds them (world-frame position,
velocity and force; free entries aside), S_k = Y_state P_k are fixed, and R_k(j) is the reference's part of update
j. The reference is known before take-off, so R_k is computed for a block of updates at once, with one matrix
product per term over the block's windows, the first time an update of that block asks for it: per update there
is then one small product with xe and a sum of three rows.
"""

from __future__ import annotations

import numpy as np

from quadsim.vehicle import state as S
from quadsim.vehicle.heading import STATE_PAIRS, WORLD_PAIRS, WrenchPair, heading_maps

FORCE_PAIR = (S.NX, S.NX + 1)
"""The world-frame force disturbance's horizontal components in the 18-vector [x, d]."""
BLOCK = 512
"""Updates whose reference part is computed at once (a (512, 3, rows) array: about 1.5 MB for 120 rows)."""


class ReferenceFold:
    """An affine map of v = [x0, vec(Xr), vec(Ur), d, 1] (``Y``, columns in that order), at any heading.

    Args:
        Y: (rows, 12 + 12 N + 4 N + 6 + 1).
        N: the horizon; free: state indices that sit on their reference (their part moves to the reference's).
        heading: fold the heading-aligned frame in (False: the world-frame law, one term).
        pair: the vehicle's roll/pitch torque vector, for the reference wrenches' heading form.
    """

    def __init__(self, Y: np.ndarray, N: int, free: np.ndarray, heading: bool, pair: WrenchPair):
        nx, nd = S.NX, 6
        x0, xr = slice(0, nx), slice(nx, nx + N * nx)
        ur, d = slice(nx + N * nx, nx + N * nx + N * 4), slice(nx + N * nx + N * 4, nx + N * nx + N * 4 + nd)
        self.N, self.rows = N, Y.shape[0]
        state = np.hstack([Y[:, x0], Y[:, d]])
        self._state_x = state[:, :nx]
        self._window_x, self._window_u = np.ascontiguousarray(Y[:, xr]), np.ascontiguousarray(Y[:, ur])
        self._constant = Y[:, -1].copy()
        self.mask = np.ones(nx + nd)
        self.mask[np.asarray(free, dtype=int)] = 0.0
        maps18 = heading_maps(WORLD_PAIRS + (FORCE_PAIR,), nx + nd) if heading else (np.eye(nx + nd),)
        self.terms = len(maps18)
        self._state_terms = np.ascontiguousarray(np.vstack([state @ P * self.mask for P in maps18]))
        self._free_maps = [P[:nx, :nx] for P in maps18]
        self._window_maps = heading_maps(STATE_PAIRS) if heading else (np.eye(nx),)
        self._wrench_maps = pair.maps() if heading else (np.eye(4),)
        self._X = self._U = np.empty((0, 0))  # the flight's reference, from ``bind``
        self._start, self._end = 0, 0
        self._block = np.empty((0, self.terms, self.rows))  # rows [_start, _end) of the reference's part

    def bind(self, X: np.ndarray, U: np.ndarray, eager: bool = True) -> None:
        """The flight's reference: states (M + N, 12) and wrenches (M + N, 4), in world form under a heading.

        ``eager`` computes the first block now (before take-off) rather than at the first update."""
        self._X, self._U = X, U
        self._start, self._end = 0, 0
        if eager and len(X) > self.N:
            self._fill(0)

    def value(self, j: int, xe: np.ndarray, cs: np.ndarray) -> np.ndarray:
        """Y v at update j for the 18-vector xe (its free entries are ignored) and cs = (1, cos, sin)[:terms]."""
        rows = self._state_terms.dot(xe).reshape(self.terms, self.rows)
        rows += self.reference(j)
        return cs.dot(rows)

    def reference(self, j: int) -> np.ndarray:
        """(terms, rows): the reference's part of update j (its block computed on first use)."""
        if not self._start <= j < self._end:
            self._fill(j)
        return self._block[j - self._start]

    def _fill(self, j0: int) -> None:
        N, nx = self.N, S.NX
        j1 = min(j0 + BLOCK, len(self._X) - N)
        count = j1 - j0
        X, U = self._X[j0:j1 + N], self._U[j0:j1 + N - 1]
        free = (1.0 - self.mask[:nx]) * X[:count]  # the free entries' references stand in for the state's
        block = np.empty((count, self.terms, self.rows))
        for k in range(self.terms):
            P, W, F = self._window_maps[k], self._wrench_maps[k], self._free_maps[k]
            Xp, Up = X @ P.T, U @ W.T
            windows_x = np.lib.stride_tricks.sliding_window_view(Xp[1:], (N, nx))[:count, 0].reshape(count, -1)
            windows_u = np.lib.stride_tricks.sliding_window_view(Up, (N, 4))[:count, 0].reshape(count, -1)
            part = windows_x @ self._window_x.T
            part += windows_u @ self._window_u.T
            part += (free @ F.T) @ self._state_x.T
            if k == 0:
                part += self._constant
            block[:, k] = part
        self._block, self._start, self._end = block, j0, j1


def affine_map(vectors, N: int) -> np.ndarray:
    """(outputs, 12 + 16 N + 7): the matrix of a QP formulation's ``vectors(x0, d, Xr, Ur)``, which is affine in
    its arguments, with outputs concat(q, lower, upper); found by evaluating it at zero and at every unit vector."""
    nx, nd = S.NX, 6
    sizes = [nx, N * nx, N * 4, nd]

    def evaluate(v: np.ndarray) -> np.ndarray:
        x0, Xr, Ur, d = np.split(v, np.cumsum(sizes)[:-1])
        return np.concatenate([np.array(a, copy=True) for a in vectors(x0, d, Xr.reshape(N, nx), Ur.reshape(N, 4))])

    n = sum(sizes)
    base = evaluate(np.zeros(n))
    Y = np.empty((len(base), n + 1))
    unit = np.zeros(n)
    for i in range(n):
        unit[i] = 1.0
        Y[:, i] = evaluate(unit) - base
        unit[i] = 0.0
    Y[:, -1] = base
    return Y
