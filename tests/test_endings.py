"""How a flight ends early: each named check of quadsim/sim/endings.py at its boundary, and the loop giving the
Run the status and reason of the check that answered (a runaway state, a tip-over, a non-finite command, a plant
fault, a stop thrown in).

The boundaries are the module's own documented ones (a state norm of RUNAWAY, the body z axis at the horizon); the
loop's are checked against the recorded arrays themselves (the kept samples, the time in the reason).
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from quadsim.errors import PlantFault
from quadsim.scenario import load_scenario
from quadsim.sim import endings as E
from quadsim.sim.flight import prepare_flight
from quadsim.sim.loop import fly
from quadsim.sim.status import Status
from quadsim.vehicle import state as S


def _state(norm: float) -> np.ndarray:
    x = np.zeros(S.NX)
    x[S.X] = norm
    return x


def test_a_state_diverges_at_the_runaway_norm_and_not_below():
    below, at = _state(E.RUNAWAY * (1 - 1e-9)), _state(E.RUNAWAY)
    assert E.diverged(1.0, below, 2.0) is None
    ending = E.diverged(1.0, at, 2.0)
    assert ending == (Status.DIVERGED, "state left the finite range at t = 2.000 s")
    assert E.diverged(1.0, _state(-E.RUNAWAY), 0.0) is not None  # a norm: either sign


@pytest.mark.parametrize("up, x", [(math.nan, _state(0.0)), (math.inf, _state(0.0)), (1.0, _state(math.nan)),
                                   (1.0, _state(math.inf))])
def test_a_non_finite_state_or_tilt_diverges(up, x):
    assert E.diverged(up, x, 0.25).status is Status.DIVERGED


def test_tipping_over_is_the_body_z_axis_at_or_below_the_horizon():
    assert E.tipped_over(1e-12, 1.0) is None
    assert E.tipped_over(0.0, 1.0) == (Status.CRASHED, "tilted past 90 degrees at t = 1.000 s")
    assert E.tipped_over(-0.5, 3.25).reason.endswith("at t = 3.250 s")


def test_the_other_endings_say_their_cause_and_time():
    assert E.non_finite_command(0.5) == (Status.DIVERGED, "controller returned a non-finite command at t = 0.500 s")
    fault = PlantFault(Status.CRASHED, "hit the ground at 3.1 m/s")
    assert E.plant_fault(fault, 1.2) == (Status.CRASHED, "hit the ground at 3.1 m/s at t = 1.200 s")
    assert E.interrupted(0.4) == (Status.INTERRUPTED, "stopped at t = 0.400 s")
    assert E.interrupted(0.4, "the caller stopped") == (Status.INTERRUPTED, "the caller stopped at t = 0.400 s")
    assert E.COMPLETED == (Status.COMPLETED, "")


class _Runaway:
    """A wrench that keeps the vehicle level but pushes it sideways ever harder, as a bad law would: the position
    passes RUNAWAY long before anything tips."""

    def __init__(self, ctx):
        self.m_g = ctx.params.hover_thrust

    def update(self, j, t, y):
        return [self.m_g, 0.0, 0.0, 0.0]


def test_the_loop_ends_a_runaway_at_the_first_check_past_the_limit():
    # the linear plant integrates exactly, without a ground: a start at 1e4 m/s sideways leaves RUNAWAY at once
    sc = load_scenario("hover").with_overrides(duration=2.0, initial={"velocity": [E.RUNAWAY, 0.0, 0.0]})
    run = fly(prepare_flight(sc, _Runaway, "linear"))
    assert run.status is Status.DIVERGED and run.reason == "state left the finite range at t = 0.000 s"
    assert run.samples == 0  # the runaway state is not kept


def test_the_loop_ends_a_later_runaway_at_a_check_sample():
    sc = load_scenario("hover").with_overrides(duration=30.0, initial={"velocity": [600.0, 0.0, 0.0]},
                                               limits={"max_position_error": 1e4, "max_speed": 1e3})
    run = fly(prepare_flight(sc, _Runaway, "linear"))
    assert run.status is Status.DIVERGED
    # checked every RUNAWAY_CHECK_EVERY samples: the run ends at the first check whose state is past the limit
    assert run.samples % E.RUNAWAY_CHECK_EVERY == 0
    assert np.linalg.norm(run.x[run.samples - E.RUNAWAY_CHECK_EVERY]) < E.RUNAWAY  # the check before passed
    unkept = run.x[-1].copy()  # the state the loop read at the failing check: one sample on, at constant speed
    unkept[S.X] += run.x[-1, S.XDOT] * run.sample_dt
    assert np.linalg.norm(unkept) >= E.RUNAWAY
    assert run.reason == f"state left the finite range at t = {run.samples * run.sample_dt:.3f} s"


def test_the_envelope_is_the_distance_over_referenced_axes_and_the_speed():
    x_ref = np.zeros((3, S.NX))
    x_ref[2, S.X] = 100.0  # the reference of sample 2 is far away: the distance is to it
    envelope = E.Envelope(x_ref, np.array([S.Y]), max_position_error=5.0, max_speed=20.0)  # y free
    x = np.zeros(S.NX)
    x[S.X], x[S.Z] = 3.0, 4.0  # 5 m exactly: inside
    assert not envelope.left(1, x) and envelope.lost(1, x, 0.5) is None
    x[S.Y] = 1e3  # a free axis is not regulated: no error
    assert not envelope.left(1, x)
    x[S.Z] = 4.0 + 1e-9
    assert envelope.left(1, x)
    assert envelope.lost(1, x, 0.5) == (Status.LOST, "5 m from the reference (limits.max_position_error = 5 m) "
                                                     "at t = 0.500 s")
    fast = np.zeros(S.NX)
    fast[S.X] = 100.0  # on sample 2's reference
    fast[S.XDOT], fast[S.ZDOT] = 12.0, -16.0 - 1e-9  # just over 20 m/s, downwards counts too
    assert envelope.left(2, fast)
    ending = envelope.lost(2, fast, 1.0)
    assert ending.status is Status.LOST
    assert ending.reason == "flying at 20 m/s (limits.max_speed = 20 m/s) at t = 1.000 s"
    fast[S.ZDOT] = -16.0  # 20 m/s exactly: inside
    assert not envelope.left(2, fast) and envelope.lost(2, fast, 1.0) is None
    assert envelope.lost(1, fast, 1.0).status is Status.LOST  # sample 1's reference is 100 m away


class _Climber(_Runaway):
    """Hover thrust plus 20 %: the vehicle climbs away from a hover reference, as a saturated law does."""

    def update(self, j, t, y):
        return [1.2 * self.m_g, 0.0, 0.0, 0.0]


def test_a_flight_that_flies_away_is_lost_within_a_second_of_crossing_the_bound():
    sc = load_scenario("hover").with_overrides(duration=60.0, limits={"max_position_error": 5.0})
    run = fly(prepare_flight(sc, _Climber, "nonlinear"))
    assert run.status is Status.LOST and run.status.failed
    error = np.abs(run.x[:, S.Z] - run.x_ref[:, S.Z])
    crossed = int(np.argmax(error > 5.0))
    assert error[crossed] > 5.0 and error[:crossed].max() <= 5.0
    assert 0 <= run.t[-1] - run.t[crossed] < 1.0
    assert run.reason.endswith(f"at t = {run.t[-1]:.3f} s") and "limits.max_position_error = 5 m" in run.reason
    assert error[-1] > 5.0  # the last sample is the one that was found outside, kept


@pytest.mark.slow
def test_a_lost_flight_fails_the_command_with_its_files_written(tmp_path):
    from helpers import quadsim, scenario_file

    path = scenario_file(tmp_path, """
        duration = 20.0
        [reference]
        waypoints = [ { t = 0.0, x = 0.0, y = 0.0, z = 1.0, psi = 0.0 } ]
        [plant]
        kind = "linear"
        [initial]
        velocity = [30.0, 0.0, 0.0]
    """)
    proc = quadsim("run", path, "--out", tmp_path / "out", "--no-recording")
    assert proc.returncode == 3, proc.stderr
    document = __import__("json").loads((tmp_path / "out" / "metrics.json").read_text())
    assert document["status"] == "lost" and document["reason"] == \
        "flying at 30 m/s (limits.max_speed = 20 m/s) at t = 0.000 s"
    assert "lost" in proc.stdout


def test_with_30_ms_of_latency_a_flyaway_on_figure8_fast_is_lost_within_a_second():
    """The issue's measurement: model 3 on MuJoCo saturates and climbs away; it used to be called completed."""
    sc = load_scenario("figure8_fast").with_overrides(sensors={"latency": 0.03})
    run = fly(prepare_flight(sc, "model3", "mujoco"))
    assert run.status is Status.LOST
    error = np.linalg.norm(run.x[:, S.POSITION] - run.x_ref[:, S.POSITION], axis=1)
    crossed = int(np.argmax(error > sc.limits.max_position_error))
    assert error[crossed] > 5.0 and 0 <= run.t[-1] - run.t[crossed] < 1.0
