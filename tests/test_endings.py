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
    sc = load_scenario("hover").with_overrides(duration=30.0, initial={"velocity": [600.0, 0.0, 0.0]})
    run = fly(prepare_flight(sc, _Runaway, "linear"))
    assert run.status is Status.DIVERGED
    # checked every RUNAWAY_CHECK_EVERY samples: the run ends at the first check whose state is past the limit
    assert run.samples % E.RUNAWAY_CHECK_EVERY == 0
    assert np.linalg.norm(run.x[run.samples - E.RUNAWAY_CHECK_EVERY]) < E.RUNAWAY  # the check before passed
    unkept = run.x[-1].copy()  # the state the loop read at the failing check: one sample on, at constant speed
    unkept[S.X] += run.x[-1, S.XDOT] * run.sample_dt
    assert np.linalg.norm(unkept) >= E.RUNAWAY
    assert run.reason == f"state left the finite range at t = {run.samples * run.sample_dt:.3f} s"
