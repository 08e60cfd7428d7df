"""What a built-in design computes at each update, read off the designed controller as plain matrices.

Every built-in design is, per update, a few rotations and products of fixed matrices (``quadsim.controllers``):

* a **preview law** (models 1-4 and 6, and model 5 on its estimate)::

      u = c0 - K h(x0) + sum_k GX_k h_k(xr_k) + sum_k GU_k h_k(ur_k)

  where x0 is the state (measured or estimated) with its free entries on the current reference and its yaw within
  pi of it, xr_k and ur_k are the reference rows of this update and its preview (k = 0 is now), and h is the
  heading form (``quadsim.vehicle.heading``) at the law's heading: world vectors turned by -psi_h, a reference
  row's tilt and torque vectors by psi_ref_k - psi_h. Models 1-4: GX = K, GU = I (u = u_ref - K (x - x_ref));
  model 6: its preview gains (``quadsim.controllers.rhc``);
* a **steady-state Kalman filter** (model 5 and the MPC): correct with the measured entries, predict with the
  command, both in the frame of the believed heading (``quadsim.controllers.kalman.KalmanFilter``);
* the **MPC** (``quadsim.controllers.mpc``): the condensed QP's vectors as one affine map of
  v = [h(x0), h(xr_1..xr_N), h(ur_0..ur_N-1), h(d), 1], its closed-form minimiser when no constraint binds, DAQP
  when one does, and the previous plan and a DLQR law as fallbacks.

``exported_law`` reads these off a designed controller. The Python controllers fold the reference into per-update
vectors before take-off; the exported law computes the same quantities from the reference window it is given at
each update, so their commands agree to rounding (the tests hold them to 1e-12 relative).
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np

from quadsim.controllers.base import Controller
from quadsim.controllers.kalman import KalmanFilter, KalmanLQR
from quadsim.controllers.lqr import StateFeedback
from quadsim.controllers.mpc import ConstrainedMPC
from quadsim.controllers.mpc_fold import FORCE_PAIR
from quadsim.controllers.mpc_qp import FORMULATIONS, INF, CondensedQP
from quadsim.controllers.rhc import RecedingHorizon
from quadsim.errors import UserError
from quadsim.vehicle import state as S
from quadsim.vehicle.heading import WORLD_PAIRS

FRAMES = ("world", "measured", "reference")
"""The law's frame: the thesis's world frame, or heading-aligned at the believed or the reference's yaw."""


@dataclass(frozen=True, eq=False)
class PreviewLaw:
    """``u = c0 - K h(x0) + GX [h(xr_0); ..] + GU [h(ur_0); ..]`` (module docstring); wrench units (N, N m).

    Attributes:
        K: (4, 12); GX: (4, 12 rows_x); GU: (4, 4 rows_u); c0: (4,).
    """

    K: np.ndarray
    GX: np.ndarray
    GU: np.ndarray
    c0: np.ndarray

    @property
    def rows_x(self) -> int:
        return self.GX.shape[1] // S.NX

    @property
    def rows_u(self) -> int:
        return self.GU.shape[1] // S.NU


@dataclass(frozen=True, eq=False)
class FilterLaw:
    """A steady-state Kalman filter ``x+ = A x + B u + c``, ``post = prior + L (y[measured] - prior[measured])``.

    Attributes:
        A (n, n), B (n, 4), c (n,), L (n, m); measured: (m,) the measured state indices; world_pairs: index pairs of
        the filter state that are world-frame horizontal vectors (turned into the believed heading's frame).
    """

    A: np.ndarray
    B: np.ndarray
    c: np.ndarray
    L: np.ndarray
    measured: np.ndarray
    world_pairs: tuple[tuple[int, int], ...]


@dataclass(frozen=True, eq=False)
class MPCLaw:
    """The constrained MPC's per-update data (``quadsim.controllers.mpc_qp.CondensedQP``, N steps, k soft rows).

    Attributes:
        W: (4N + k, nv) q_f (its first 4N rows) and the soft rows' free response, affine in
            v = [x0 (12), xr_1..xr_N (12 N), ur_0..ur_N-1 (4 N), d (6), 1].
        Z: (4N, 4N) the closed-form minimiser's map, thrusts = Z q_f (``-H_ff^-1``); gamma: (k, 4N) the soft rows'
            dependence on the thrusts; H: (4N+1, 4N+1) and A: (2k, 4N+1) the QP (DAQP's layout, simple bounds first).
        limits: (k,) the soft limits; mixer: (4, 4) wrench = mixer @ thrusts; thrust_min, thrust_max: N.
        K_lqr: (4, 12) the DLQR fallback; shift: (16, 6) the steady state that cancels a disturbance.
        slack_linear: the slack's linear weight; explicit: take the closed form when nothing binds.
    """

    W: np.ndarray
    Z: np.ndarray
    gamma: np.ndarray
    H: np.ndarray
    A: np.ndarray
    limits: np.ndarray
    mixer: np.ndarray
    thrust_min: float
    thrust_max: float
    K_lqr: np.ndarray
    shift: np.ndarray
    slack_linear: float
    explicit: bool

    @property
    def horizon(self) -> int:
        return self.Z.shape[0] // 4


@dataclass(frozen=True, eq=False)
class ExportedLaw:
    """A design as the exported C computes it.

    Attributes:
        design: the controller's name; rate_hz: its update rate; preview: reference rows beyond the current one.
        frame: one of ``FRAMES``; free: state indices that sit on their reference; Jx, Jy: kg m^2, the nominal
            roll and pitch inertia (the torque vector's heading form).
        law: the preview law (None for the MPC); filter: the Kalman filter, if any; mpc: the MPC's data, if it is
            the MPC.
    """

    design: str
    rate_hz: float
    preview: int
    frame: str
    free: np.ndarray
    Jx: float
    Jy: float
    law: PreviewLaw | None = None
    filter: FilterLaw | None = None
    mpc: MPCLaw | None = None


def multiply_adds(law: ExportedLaw) -> tuple[int, int]:
    """(multiply-adds, sines and cosines) of one update of the exported C: its matrix-vector products and its
    rotations' trigonometry. For the MPC with its closed form (``explicit``), an update where no constraint binds;
    an update that calls DAQP (every update of an MPC without the closed form) adds the solver's iterations, not
    counted here."""
    def nnz(matrix: np.ndarray) -> int:  # the export stores these maps by their nonzero entries (export.csource)
        return int(np.count_nonzero(matrix))

    frame = {"world": 0, "measured": 2, "reference": 4}[law.frame]  # the law frame's sines and cosines
    macs, trig = 0, 0
    if law.filter is not None:
        f = law.filter
        macs += nnz(f.L) + nnz(f.A) + nnz(f.B)
        trig += 4  # the correction's and the prediction's turn by the yaw, taken with or without world pairs
    if law.law is not None:
        p = law.law
        macs += p.K.size + nnz(p.GX) + nnz(p.GU)
        trig += frame + (2 * max(p.rows_x, p.rows_u) if frame else 0)
    if law.mpc is not None:
        q = law.mpc
        macs += nnz(q.W) + q.mixer.size  # the QP's vectors; the wrench of the plan's first thrusts
        if q.explicit:
            macs += q.Z.size + nnz(q.gamma)  # the closed-form minimiser and its soft constraints
        trig += frame + (2 * (q.horizon + 1) if frame else 0)
    return macs, trig


def exported_law(controller: Controller, design: str, rate_hz: float) -> ExportedLaw:
    """The ``ExportedLaw`` of a designed built-in controller; ``UserError`` (one line) for one with no C form."""
    if isinstance(controller, KalmanLQR):
        base = _common(controller.law, design, rate_hz, controller.preview)
        return replace(base, law=_preview_law(controller.law), filter=_filter(controller.kf, WORLD_PAIRS))
    if isinstance(controller, (StateFeedback, RecedingHorizon)):
        return replace(_common(controller, design, rate_hz, controller.preview), law=_preview_law(controller))
    if isinstance(controller, ConstrainedMPC):
        return _mpc_law(controller, design, rate_hz)
    raise UserError(f"controller {design}: has no C form (quadsim exports its built-in designs, models 1-6 and "
                    "the MPC)")


def _frame_name(frame) -> str:
    if not frame.enabled:
        return "world"
    return "measured" if frame.measured else "reference"


def _common(law, design: str, rate_hz: float, preview: int) -> ExportedLaw:
    return ExportedLaw(design=design, rate_hz=float(rate_hz), preview=int(preview), frame=_frame_name(law.frame),
                       free=np.asarray(law.free, dtype=int), Jx=float(law.pair.Jx), Jy=float(law.pair.Jy))


def _preview_law(law) -> PreviewLaw:
    if isinstance(law, RecedingHorizon):
        GU = law.Gu
        blocks = GU.reshape(S.NU, -1, S.NU).sum(axis=1)  # sum_k GU_k
        return PreviewLaw(K=law.K0.copy(), GX=law.Gx.copy(), GU=GU.copy(), c0=law.u_op - blocks @ law.u_op)
    return PreviewLaw(K=law.K.copy(), GX=law.K.copy(), GU=np.eye(S.NU), c0=np.zeros(S.NU))


def _filter(kf: KalmanFilter, world_pairs) -> FilterLaw:
    pairs = tuple(world_pairs) if kf.heading_frame else ()
    return FilterLaw(A=kf.A.copy(), B=kf.B.copy(), c=kf._c.copy(), L=kf.L.copy(),
                     measured=np.asarray(kf.measured, dtype=int), world_pairs=pairs)


def _mpc_law(mpc: ConstrainedMPC, design: str, rate_hz: float) -> ExportedLaw:
    if mpc.backend.name != "daqp" or not isinstance(mpc.qp, CondensedQP):
        formulation = next(name for name, kind in FORMULATIONS.items() if isinstance(mpc.qp, kind))
        raise UserError(f"controller {design}: the export solves the MPC's condensed QP with DAQP; solver = "
                        f"{mpc.backend.name!r} with formulation = {formulation!r} has no C form here (use solver = "
                        "'daqp' and formulation = 'condensed', the defaults)")
    if not mpc._unbudgeted:
        raise UserError(f"controller {design}: time_budget has no C form (the exported MPC has no clock); export it "
                        "without that option")
    qp, prob = mpc.qp, mpc.problem
    nq = qp._nq
    H = np.ascontiguousarray(qp.H)
    data = MPCLaw(W=np.ascontiguousarray(qp._W), Z=-np.linalg.inv(H[:nq, :nq]), gamma=qp.soft_gamma.copy(), H=H,
                  A=np.ascontiguousarray(qp.A), limits=qp._limits.copy(), mixer=mpc._M.copy(),
                  thrust_min=float(prob.thrust_min), thrust_max=float(prob.thrust_max), K_lqr=mpc._K_lqr.copy(),
                  shift=mpc._shift.copy(), slack_linear=float(prob.slack_linear), explicit=mpc._explicit is not None)
    assert qp.bounds_upper[nq] >= INF and qp.bounds_lower[nq] == 0.0  # the slack: s >= 0, unbounded above
    frame = mpc.frame
    return ExportedLaw(design=design, rate_hz=float(rate_hz), preview=int(mpc.preview), frame=_frame_name(frame),
                       free=np.asarray(mpc._free, dtype=int), Jx=float(mpc._pair.Jx), Jy=float(mpc._pair.Jy),
                       filter=_filter(mpc.kf, WORLD_PAIRS + (FORCE_PAIR,)), mpc=data)
