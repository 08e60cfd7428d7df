"""The hover linearization as MuJoCo computes it, in the thesis's coordinates.

``mjd_transitionFD`` differentiates one physics step in MuJoCo's tangent coordinates
``[dp_W (3), drot_B (3), v_W (3), w_B (3)]`` with respect to the rotor thrusts. With MuJoCo's semi-implicit Euler
step (``v' = v + h a(q, v, u)``, ``q' = q + h v'``) the velocity rows of the discrete Jacobians are exactly
``[h da/dq, I + h da/dv]`` and ``h da/du``, so the continuous-time accelerations' Jacobians are recovered without
an O(h) error; the kinematic rows are ``dq/dt = v`` by the free joint's definition. At level hover, rotation
tangent and Euler angles coincide to first order, as do body rates and Euler rates, so the result maps onto the
thesis state by a permutation, and onto wrench inputs through the mixer.
"""

from __future__ import annotations

import copy

import mujoco
import numpy as np

from quadsim.vehicle.mixer import Mixer
from quadsim.vehicle.params import VehicleParams, vehicle_body_id

# Thesis state entry i is tangent entry TANGENT_OF_STATE[i]; tangent = [p(0:3), rot(3:6), v(6:9), w(9:12)].
TANGENT_OF_STATE = np.array([0, 6, 1, 7, 2, 8, 3, 9, 4, 10, 5, 11])


def mujoco_hover_model(model: mujoco.MjModel, altitude: float = 1.0, eps: float = 1e-6,
                       heading: float = 0.0) -> tuple[np.ndarray, np.ndarray]:
    """Continuous (A, B) of a MuJoCo vehicle at level hover, thesis state order, wrench inputs about m g.

    Args:
        model: compiled world (vehicle and floor); copied, not modified.
        altitude: hover height of the centre of mass, m (high enough for no contact).
        eps: finite-difference perturbation.
        heading: yaw of the hover, rad. At any yaw, level, MuJoCo's body-frame rotation tangent and body rates are
            the Euler-angle deviations and rates to first order, so the same permutation applies.
    """
    m = copy.deepcopy(model)
    m.opt.integrator = mujoco.mjtIntegrator.mjINT_EULER
    params = VehicleParams.from_model(m)
    d = mujoco.MjData(m)
    body = vehicle_body_id(m)
    qadr = m.jnt_qposadr[m.body_jntadr[body]]
    d.qpos[qadr:qadr + 7] = [0.0, 0.0, altitude, np.cos(heading / 2), 0.0, 0.0, np.sin(heading / 2)]
    d.ctrl[:4] = params.hover_rotor_thrust
    mujoco.mj_forward(m, d)
    if d.ncon:
        raise ValueError(f"the vehicle touches something at altitude {altitude} m")
    nx = 2 * m.nv + m.na
    Ad, Bd = np.zeros((nx, nx)), np.zeros((nx, m.nu))
    mujoco.mjd_transitionFD(m, d, eps, True, Ad, Bd, None, None)
    h = m.opt.timestep
    nv = m.nv
    A_t = np.zeros((2 * nv, 2 * nv))
    A_t[:nv, nv:] = np.eye(nv)
    A_t[nv:, :nv] = Ad[nv:2 * nv, :nv] / h
    A_t[nv:, nv:] = (Ad[nv:2 * nv, nv:2 * nv] - np.eye(nv)) / h
    B_t = np.zeros((2 * nv, m.nu))
    B_t[nv:, :] = Bd[nv:2 * nv, :] / h
    A = A_t[np.ix_(TANGENT_OF_STATE, TANGENT_OF_STATE)]
    B_rotor = B_t[TANGENT_OF_STATE, :4]
    B = B_rotor @ np.linalg.inv(Mixer.from_params(params).matrix)
    return A, B
