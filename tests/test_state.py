"""Euler-angle conventions and conversions (thesis Eq. 2.4, 2.8, 2.9) against scipy's rotations."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from quadsim.vehicle import state as S


@pytest.mark.parametrize("seed", range(5))
def test_euler_quaternion_and_matrix_agree_with_scipy(seed):
    phi, theta, psi = np.random.default_rng(seed).uniform([-3, -1.5, -3], [3, 1.5, 3])
    q = S.euler_to_quat(phi, theta, psi)
    rot = Rotation.from_quat(q, scalar_first=True)
    assert rot.as_euler("ZYX") == pytest.approx([psi, theta, phi], abs=1e-12)
    assert S.quat_to_euler(*q) == pytest.approx((phi, theta, psi), abs=1e-12)
    assert S.rotation_matrix(phi, theta, psi) == pytest.approx(rot.as_matrix(), abs=1e-12)


def test_level_attitude_signs_match_the_thesis_linearization():
    # a positive pitch tilts thrust toward +x (xddot = g theta); a positive roll toward -y (yddot = -g phi)
    assert S.rotation_matrix(0.0, 0.1, 0.0)[:, 2] == pytest.approx([np.sin(0.1), 0.0, np.cos(0.1)])
    assert S.rotation_matrix(0.1, 0.0, 0.0)[:, 2] == pytest.approx([0.0, -np.sin(0.1), np.cos(0.1)])


@pytest.mark.parametrize("seed", range(5))
def test_euler_rates_are_the_derivative_of_the_angles_under_body_rates(seed):
    rng = np.random.default_rng(seed)
    phi, theta, psi = rng.uniform([-1, -1, -3], [1, 1, 3])
    w_B = rng.normal(size=3)
    h = 1e-6
    R0 = Rotation.from_euler("ZYX", [psi, theta, phi])
    R1 = R0 * Rotation.from_rotvec(w_B * h)  # body-frame angular velocity: right multiplication
    psi1, theta1, phi1 = R1.as_euler("ZYX")
    numeric = (np.array([phi1, theta1, psi1]) - [phi, theta, psi]) / h
    rates = S.body_rates_to_euler_rates(phi, theta, *w_B)
    assert rates == pytest.approx(numeric, rel=1e-4, abs=1e-4)
    assert S.euler_rates_to_body_rates(phi, theta, *rates) == pytest.approx(w_B, abs=1e-12)
