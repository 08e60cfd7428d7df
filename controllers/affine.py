"""Laws that are affine in the measurement, with the whole reference folded in before take-off.

Models 1-4 (``u = u_ref - K (y - x_ref)``) and the precomputed receding horizon of model 6 are all of the form

    u_j = f_j(reference) - K h(psi_h) z(y)

where f_j is affine in the reference around update j, z sets the free entries of the measurement aside, and
h(psi_h) is the heading form of the measurement at the frame's yaw psi_h (``controllers.frame``). Because the
reference is known before take-off and its heading form is ``P0 + cos(psi_h) P1 + sin(psi_h) P2`` of its world
form (``quadsim.vehicle.heading``), f_j(psi_h) = a_j + cos(psi_h) b_j + sin(psi_h) d_j with three vectors per
update computed at ``reset``: an update is a few scalar rotations, one 4x12 matrix-vector product and a yaw check.
"""

from __future__ import annotations

import math
from collections.abc import Callable

import numpy as np

from quadsim.controllers.base import Controller, LinearLaw
from quadsim.controllers.frame import LawFrame
from quadsim.vehicle import state as S
from quadsim.vehicle.heading import (
    WORLD_PAIRS,
    Projection,
    WrenchPair,
    heading_maps,
    projections,
    reference_world_form,
    yaw_difference,
)

Feedforward = Callable[[Projection, np.ndarray, np.ndarray], np.ndarray]
"""``feedforward(P, X, U) -> (M, 4)``: the law's reference terms for every update, evaluated on the map P of the
world-form reference states X (M', 12) and wrenches U (M', 4) (rows beyond M are the preview)."""


class AffineLaw(Controller):
    """``u_j = a_j + cos(psi_h) b_j + sin(psi_h) d_j - K h(psi_h) z(y)``, with a wrapped yaw error.

    Args:
        K: (4, 12) gain on the heading-form state error.
        free: state indices the law does not regulate (their error is set to zero before any rotation).
        frame: the law's frame; pair: the vehicle's roll/pitch torque vector (``quadsim.vehicle.heading``).
    """

    def __init__(self, K: np.ndarray, free: np.ndarray, frame: LawFrame, pair: WrenchPair):
        self.frame, self.pair = frame, pair
        free = np.asarray(free, dtype=int)
        self.free = free
        self.K_tracking = np.ascontiguousarray(K, dtype=float).copy()
        # free z and psi are never rotated: their columns go. Free x and y are zeroed in the world, before the
        # rotation mixes them, so their columns stay (unless the law is the world-frame one).
        zeroed = free if not frame.enabled else np.array([i for i in free if i not in (S.X, S.Y)], dtype=int)
        self.K_tracking[:, zeroed] = 0.0
        self._free_x, self._free_y = bool(S.X in free), bool(S.Y in free)
        self._k_psi = self.K_tracking[:, S.PSI].copy()
        # the measured heading's hot path: K h(psi) z y = (K P0 z + c K P1 z + s K P2 z) y, one (12, 12) product
        z = np.ones(S.NX)
        z[[i for i in free if i in (S.X, S.Y)]] = 0.0
        self._K_stack = np.ascontiguousarray(np.vstack([self.K_tracking @ P * z for P in heading_maps(WORLD_PAIRS)]))
        self._cs = np.ones(3)
        self._a = self._abd = np.zeros((0, 4))
        self._psi_ref: list[float] = []
        self._yh = np.zeros(S.NX)

    def zero_free(self, x: np.ndarray) -> np.ndarray:
        """A copy of states (..., 12) with the free entries zeroed (z(y) of the module docstring)."""
        out = np.array(x, dtype=float, copy=True)
        out[..., self.free] = 0.0
        return out

    def bind(self, feedforward: Feedforward, x_ref: np.ndarray, u_ref: np.ndarray) -> None:
        """Fold the reference (states (M', 12), wrenches (M', 4), thesis form) into a_j, b_j, d_j."""
        self._psi_ref = x_ref[:, S.PSI].tolist()
        maps = projections(self.pair)
        if not self.frame.enabled:
            self._a = np.ascontiguousarray(feedforward(maps["identity"], x_ref, u_ref))
            return
        X, U = reference_world_form(x_ref, u_ref, self.pair)
        constant = feedforward(maps["zero"], X, U)
        self._a = feedforward(maps["fixed"], X, U)
        self._abd = np.ascontiguousarray(np.hstack([self._a, feedforward(maps["cos"], X, U) - constant,
                                                    feedforward(maps["sin"], X, U) - constant]))

    def update(self, j: int, t: float, y: np.ndarray) -> np.ndarray:
        frame = self.frame
        own = y.item(S.PSI)
        # ndarray.dot, not @: for these small arrays the matmul ufunc costs about 0.4 us more per call
        if not frame.enabled:
            u = self._a[j] - self.K_tracking.dot(y)
        elif frame.measured:
            cs = self._cs
            cs[1], cs[2] = math.cos(own), math.sin(own)
            u = cs.dot((self._abd[j] - self._K_stack.dot(y)).reshape(3, 4))
        else:
            yh = self._yh
            yh[:] = y
            if self._free_x:
                yh[S.X] = 0.0
            if self._free_y:
                yh[S.Y] = 0.0
            psi = self._psi_ref[j]
            c, s = math.cos(psi), math.sin(psi)
            frame.vehicle_state(yh, own, c, s)
            abd = self._abd[j]
            u = abd[:4] + c * abd[4:8] + s * abd[8:] - self.K_tracking.dot(yh)
        e = own - self._psi_ref[j]
        if not -math.pi <= e < math.pi:  # the fold assumed y's yaw within pi of the reference's
            u += self._k_psi * (e - yaw_difference(e, 0.0))
        return u

    def linear_law(self) -> LinearLaw:
        """``w = -K e``: at heading 0 every frame of the law is the world's."""
        return LinearLaw.static(-self.K_tracking)


class AffineBatch:
    """The affine laws of several flights updated together: ``AffineLaw.update`` over a batch, one product each.

    Every law must have been reset (its reference folded in) and share the others' frame and number of updates;
    each keeps its own gain and reference. Row i of an update is law i's ``update`` of row i of the states, up to the
    order in which the matrix products sum (a few units in the last place).

    Args:
        laws: the flights' laws, in the batch's order, sharing ``AffineBatch.shared``.
    """

    def __init__(self, laws: list[AffineLaw]):
        if len({AffineBatch.shared(law) for law in laws}) != 1 or AffineBatch.shared(laws[0]) is None:
            raise ValueError("an AffineBatch's laws are AffineLaws of one frame and one number of updates")
        self.world = not laws[0].frame.enabled
        self.K = np.stack([law.K_tracking for law in laws])  # (B, 4, 12)
        self.K_stack = np.stack([law._K_stack for law in laws])  # (B, 12, 12)
        self.terms = np.stack([law._a if self.world else law._abd for law in laws], axis=1)  # (M, B, 4 or 12)
        self.psi_ref = np.array([law._psi_ref[:len(self.terms)] for law in laws]).T  # (M, B)
        self.k_psi = np.stack([law._k_psi for law in laws])  # (B, 4)
        self._cs = np.ones((len(laws), 3))

    @staticmethod
    def shared(controller: object) -> tuple[bool, int] | None:
        """What the laws of one batch share (their frame, their number of folded updates), or None for a controller
        no batch updates: one that is not an ``AffineLaw`` with the base's update, reset, in a frame the batch
        computes (the world's or the measured heading's; a law in the reference's heading is updated alone)."""
        if not (isinstance(controller, AffineLaw) and type(controller).update is AffineLaw.update):
            return None
        frame, terms = controller.frame, controller._a if not controller.frame.enabled else controller._abd
        if frame.enabled and not frame.measured or not len(terms):
            return None
        return frame.enabled, len(terms)

    def update(self, j: int, rows: np.ndarray, y: np.ndarray) -> np.ndarray:
        """Update j's wrenches (len(rows), 4) of the laws ``rows`` (indices into the batch) given their measured
        states y (len(rows), 12)."""
        if self.world:
            u = self.terms[j, rows] - np.einsum("bij,bj->bi", self.K[rows], y)
        else:
            psi = y[:, S.PSI]
            cs = self._cs[: len(rows)]
            np.cos(psi, out=cs[:, 1])
            np.sin(psi, out=cs[:, 2])
            v = (self.terms[j, rows] - np.einsum("bij,bj->bi", self.K_stack[rows], y)).reshape(-1, 3, 4)
            u = np.einsum("bk,bkl->bl", cs, v)
        e = y[:, S.PSI] - self.psi_ref[j, rows]
        wrapped = np.flatnonzero(~((-math.pi <= e) & (e < math.pi)))  # the fold assumed yaws within pi
        for w in wrapped.tolist():
            u[w] += self.k_psi[rows[w]] * (e[w] - yaw_difference(float(e[w]), 0.0))
        return u
