"""RotorPy's SE3 geometric controller (an independent implementation, knowing nothing of quadsim's Euler order,
signs or frames) flown through quadsim's public contract: the measurement as a flight stack reads it
(``quadsim.state.flight_stack``) and the reference with its acceleration (``ReferenceSamples.acceleration``).
It tracks only if quadsim's quaternion, body rates, frames and reference derivatives are what they claim to be."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

import quadsim
from quadsim import state as S

pytest.importorskip("rotorpy")

ROOT = __import__("pathlib").Path(__file__).resolve().parents[1]
SE3 = f"{ROOT / 'examples' / 'rotorpy_se3.py'}:SE3"
BOUND = {"figure8": 0.01, "figure8_fast": 0.15}
"""m: position RMSE the SE3 law holds on each plant (measured 3.5 mm and 71 mm)."""


@pytest.mark.slow
@pytest.mark.parametrize("scenario", sorted(BOUND))
@pytest.mark.parametrize("plant", ["linear", "nonlinear", "mujoco"])
def test_rotorpy_se3_flies_the_figure_eights_on_every_plant(scenario, plant):
    run = quadsim.fly(scenario, SE3, plant=plant)
    assert run.status == "completed", run.reason
    assert run.metrics["rmse"]["position"] < BOUND[scenario]


def test_with_a_sign_flipped_it_does_not_fly(monkeypatch):
    """The same law given the body rates with the wrong sign: what a convention error would do, and what the test
    above would catch."""
    true = S.flight_stack

    def flipped(y):
        now = true(y)
        return now._replace(body_rates=-now.body_rates)

    monkeypatch.setattr(S, "flight_stack", flipped)
    run = quadsim.fly("figure8", SE3, plant="nonlinear")
    assert run.status != "completed" or run.metrics["rmse"]["position"] > 10 * BOUND["figure8"]


def test_the_flight_stack_view_matches_scipy_and_the_rotation_it_differentiates():
    """The quaternion is scipy's for the ZYX Euler angles; the body rates are R^T dR/dt, differentiated."""
    rng = np.random.default_rng(3)
    for _ in range(20):
        y = rng.uniform(-1.0, 1.0, S.NX)
        w, x, yq, z = S.flight_stack(y).quaternion
        expected = Rotation.from_euler("ZYX", [y[S.PSI], y[S.THETA], y[S.PHI]]).as_quat()  # (x, y, z, w)
        assert np.allclose([x, yq, z, w], expected * np.sign(expected[3] * w), atol=1e-12)
        h = 1e-6
        angles = y[[S.PHI, S.THETA, S.PSI]]
        rates = y[[S.PHIDOT, S.THETADOT, S.PSIDOT]]
        R0, R1 = (S.rotation_matrix(*(angles + k * h * rates)) for k in (-1, 1))
        spin = S.rotation_matrix(*angles).T @ (R1 - R0) / (2 * h)
        assert np.allclose(S.flight_stack(y).body_rates, [spin[2, 1], spin[0, 2], spin[1, 0]], atol=1e-6)


def test_the_reference_acceleration_is_the_path_s_second_derivative():
    from quadsim.scenario import load_scenario
    from quadsim.sim.flight import prepare_flight

    flight = prepare_flight(load_scenario("figure8"), "model3")
    ref = flight.reference_samples()
    dt = 1.0 / flight.rate_hz
    for k, v in enumerate((S.XDOT, S.YDOT, S.ZDOT)):
        numeric = np.gradient(ref.x[:, v], dt)
        # central differences at 100 Hz, off by O(dt^2) of the jerk's changes where the blends join
        assert np.abs(ref.acceleration[5:-5, k] - numeric[5:-5]).max() < 0.01 * max(1.0, np.abs(numeric).max())
    assert np.abs(ref.acceleration[:, :2]).max() > 0.3  # the eight does accelerate


SPLINE = """duration = 8.0
[reference]
interpolation = "spline"
waypoints = [{ t = 0.0, x = 0.0, y = 0.0, z = 1.0, psi = 0.0 }, { t = 2.0, x = 1.0, y = 0.5, z = 1.5 },
             { t = 4.0, x = 0.0, y = 1.0, z = 1.0 }, { t = 6.0, x = -1.0, y = 0.0, z = 1.2 }]
"""


@pytest.mark.parametrize("scenario", ["figure8", "figure8_fast", "spline"])
def test_the_reference_jerk_is_the_acceleration_s_derivative(scenario, tmp_path):
    """Exact (analytic) jerk of the figure-eight, of smooth waypoints and of a spline through waypoints, against
    central differences of the exact acceleration at the control period: everywhere but the samples beside a jump
    (a smooth blend's jerk starts and ends each segment at 60 dv / T^3, not 0)."""
    from quadsim.scenario import load_scenario
    from quadsim.sim.flight import prepare_flight

    if scenario == "spline":
        (tmp_path / "spline.toml").write_text(SPLINE)
        scenario = str(tmp_path / "spline.toml")
    flight = prepare_flight(load_scenario(scenario), "model3")
    ref = flight.reference_samples()
    numeric = np.gradient(ref.acceleration, 1.0 / flight.rate_hz, axis=0)
    scale = np.abs(numeric).max()
    error = np.abs(ref.jerk - numeric).max(axis=1)
    assert scale > 0.1 and np.quantile(error, 0.99) < 0.02 * scale  # it changes its acceleration, as its jerk says
