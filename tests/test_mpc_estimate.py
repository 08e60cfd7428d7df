"""What an MPC flight records of its filter (``ConstrainedMPC.estimate``, the base's attribute, in the Run's
``estimate``): the augmented filter's posterior of the 12-state, from the reset on.

Independent source: the recorded true states. On the linear plant without noise, the filter's model is the plant's
own, so its posterior is the state itself; with the ``noisy`` scenario's sensor noise it must filter it.
"""

from __future__ import annotations

import numpy as np

from quadsim.scenario import load_scenario
from quadsim.sim.flight import prepare_flight
from quadsim.sim.loop import fly
from quadsim.vehicle import state as S


def test_the_run_records_the_filters_estimate_from_the_first_sample():
    run = fly(prepare_flight(load_scenario("hover").with_overrides(duration=1.0), "mpc", "linear"))
    assert run.estimate is not None and run.estimate.shape == (run.samples, S.NX)
    np.testing.assert_allclose(run.estimate, run.x, rtol=0, atol=1e-12)


def test_the_estimate_filters_the_sensor_noise():
    """At the updates, the estimate's position error is under half the measurement's (RMS over the flight)."""
    run = fly(prepare_flight(load_scenario("noisy").with_overrides(duration=2.0), "mpc", "linear"))
    k = run.update_rows
    estimated = np.sqrt(np.mean((run.estimate[k][:, S.POSITION] - run.x[k][:, S.POSITION]) ** 2))
    measured = np.sqrt(np.mean((run.y[k][:, S.POSITION] - run.x[k][:, S.POSITION]) ** 2))
    assert measured > 0.01 and estimated < 0.5 * measured
