"""Linear design models: the analytic hover linearization, ZOH discretization and the thesis's subsystems.

All models use the thesis state order (``quadsim.vehicle.state.STATE_NAMES``) and deviations from an operating point:
``x_next = A (x - x_op) + B (u - u_op) + x_op`` for a discrete model, ``d/dt x = A (x - x_op) + B (u - u_op)``
for a continuous one. At hover the operating point is any position at rest, level, with ``u_op = [m g, 0, 0, 0]``;
since no entry of A acts on position or yaw, ``x_op`` is taken as zero and deviations equal absolute states for
those entries.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from scipy.linalg import expm

from quadsim.vehicle import state as S
from quadsim.vehicle.params import VehicleParams


@dataclass(frozen=True, eq=False)
class LinearModel:
    """A linear time-invariant model about an operating point.

    Attributes:
        A: (nx, nx) state matrix.
        B: (nx, nu) input matrix.
        C: (ny, nx) output matrix.
        dt: sample period in s; 0 means continuous time.
        x_op: (nx,) operating-point state.
        u_op: (nu,) operating-point input.
        states, inputs, outputs: names of the entries, in order.
    """

    A: np.ndarray
    B: np.ndarray
    C: np.ndarray
    dt: float
    x_op: np.ndarray
    u_op: np.ndarray
    states: tuple[str, ...]
    inputs: tuple[str, ...]
    outputs: tuple[str, ...] = field(default=())

    def __post_init__(self) -> None:
        nx, nu = self.A.shape[0], self.B.shape[1]
        if self.A.shape != (nx, nx) or self.B.shape[0] != nx or self.C.shape[1] != nx:
            raise ValueError(f"inconsistent shapes A{self.A.shape} B{self.B.shape} C{self.C.shape}")
        if len(self.states) != nx or len(self.inputs) != nu:
            raise ValueError("state/input names do not match the matrices")
        if not self.outputs:
            object.__setattr__(self, "outputs", tuple(f"y{i}" for i in range(self.C.shape[0])))

    @property
    def nx(self) -> int:
        return self.A.shape[0]

    @property
    def nu(self) -> int:
        return self.B.shape[1]

    @property
    def is_discrete(self) -> bool:
        return self.dt > 0.0

    @property
    def state_index(self) -> np.ndarray:
        """Indices of this model's states in the full thesis state vector."""
        return np.array([S.STATE_NAMES.index(n) for n in self.states])


def hover_model(params: VehicleParams, heading: float = 0.0) -> LinearModel:
    """Continuous hover linearization of the thesis's nonlinear model (Eq. 2.47-2.48, signs fixed).

    ``xddot = g theta``, ``yddot = -g phi``, ``zddot = dT / m``, and each Euler angle's second derivative is the
    matching torque over its principal inertia. Inputs [T, tau_x, tau_y, tau_z] about u_op = [m g, 0, 0, 0].

    ``heading`` (rad) is the yaw of the operating point: the tilt (theta, -phi), taken in the vehicle's heading
    frame, accelerates the vehicle along that frame's axes, so ``[xddot, yddot] = g Rz(heading) [theta, -phi]``
    (the model at any heading is the heading-0 model in rotated coordinates, ``quadsim.vehicle.heading``).
    """
    g, m = params.gravity, params.mass
    Jx, Jy, Jz = params.inertia
    A = np.zeros((S.NX, S.NX))
    for pos, vel in ((S.X, S.XDOT), (S.Y, S.YDOT), (S.Z, S.ZDOT), (S.PHI, S.PHIDOT), (S.THETA, S.THETADOT),
                     (S.PSI, S.PSIDOT)):
        A[pos, vel] = 1.0
    if heading == 0.0:  # the thesis's Eq. 2.47, entry for entry
        A[S.XDOT, S.THETA] = g
        A[S.YDOT, S.PHI] = -g
    else:
        c, s = np.cos(heading), np.sin(heading)
        A[S.XDOT, S.THETA], A[S.XDOT, S.PHI] = g * c, g * s
        A[S.YDOT, S.THETA], A[S.YDOT, S.PHI] = g * s, -g * c
    B = np.zeros((S.NX, S.NU))
    B[S.ZDOT, 0] = 1.0 / m
    B[S.PHIDOT, 1] = 1.0 / Jx
    B[S.THETADOT, 2] = 1.0 / Jy
    B[S.PSIDOT, 3] = 1.0 / Jz
    x_op = np.zeros(S.NX)
    x_op[S.PSI] = heading
    return LinearModel(
        A=A, B=B, C=np.eye(S.NX), dt=0.0,
        x_op=x_op, u_op=np.array([params.hover_thrust, 0.0, 0.0, 0.0]),
        states=S.STATE_NAMES, inputs=S.INPUT_NAMES, outputs=S.STATE_NAMES,
    )


def zoh_matrices(A: np.ndarray, B: np.ndarray, dt: float) -> tuple[np.ndarray, np.ndarray]:
    """Exact zero-order-hold discretization: (Ad, Bd) = (e^{A dt}, int_0^dt e^{A s} ds B)."""
    nx, nu = B.shape
    M = np.zeros((nx + nu, nx + nu))
    M[:nx, :nx] = A
    M[:nx, nx:] = B
    E = expm(M * dt)
    return E[:nx, :nx], E[:nx, nx:]


def discretize(model: LinearModel, dt: float) -> LinearModel:
    """ZOH discretization of a continuous model at period dt (s)."""
    if model.is_discrete:
        raise ValueError("model is already discrete")
    if not dt > 0.0:
        raise ValueError(f"sample period must be > 0 s, got {dt}")
    Ad, Bd = zoh_matrices(model.A, model.B, dt)
    return LinearModel(Ad, Bd, model.C, dt, model.x_op, model.u_op, model.states, model.inputs, model.outputs)


def submodel(full: LinearModel, states: tuple[str, ...], inputs: tuple[str, ...]) -> LinearModel:
    """A subsystem of a continuous full model: some of its states, driven by inputs or by other states.

    An input name that is one of the full model's states (phi, theta) turns that state into an input of the
    subsystem: its column of A becomes a column of B, as in the thesis's x-y model (Eq. 3.1) where the attitude
    drives the translation. The operating point of a state-input is 0 (level hover).
    """
    si = [full.states.index(s) for s in states]
    cols, u_op = [], []
    for name in inputs:
        if name in full.states:
            cols.append(full.A[si, full.states.index(name)])
            u_op.append(full.x_op[full.states.index(name)])
        else:
            j = full.inputs.index(name)
            cols.append(full.B[si, j])
            u_op.append(full.u_op[j])
    A = full.A[np.ix_(si, si)]
    B = np.column_stack(cols)
    return LinearModel(A, B, np.eye(len(si)), full.dt, full.x_op[si], np.array(u_op), states, inputs, states)


XY_STATES = ("x", "xdot", "y", "ydot")
Z_STATES = ("z", "zdot")
ATTITUDE_STATES = ("phi", "phidot", "theta", "thetadot", "psi", "psidot")
TRANSLATION_STATES = ("x", "xdot", "y", "ydot", "z", "zdot")


def xy_model(params: VehicleParams) -> LinearModel:
    """Thesis model 1's x-y subsystem (Eq. 3.1, signs fixed): states x, xdot, y, ydot; inputs phi, theta (rad)."""
    return submodel(hover_model(params), XY_STATES, ("phi", "theta"))


def z_model(params: VehicleParams) -> LinearModel:
    """Thesis model 1's vertical subsystem (Eq. 3.2): states z, zdot; input T (N) about m g."""
    return submodel(hover_model(params), Z_STATES, ("T",))


def attitude_model(params: VehicleParams) -> LinearModel:
    """Thesis's attitude subsystem (Eq. 3.3): Euler angles and rates; inputs tau_x, tau_y, tau_z (N m)."""
    return submodel(hover_model(params), ATTITUDE_STATES, ("tau_x", "tau_y", "tau_z"))


def translation_model(params: VehicleParams) -> LinearModel:
    """Thesis model 2's translation subsystem: x, y, z and their rates; inputs phi, theta (rad) and T (N)."""
    return submodel(hover_model(params), TRANSLATION_STATES, ("phi", "theta", "T"))
