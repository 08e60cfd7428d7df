"""Rotor faults (``[[faults]]``, ``quadsim.sim.faults``): a rotor at effectiveness e delivers e times its command on
every plant, a stuck rotor holds its thrust to the bit, bad faults are refused naming the key, a sweep varies them.

The independent check that the plants fly what is delivered, not what was commanded: in steady hover after the
fault, the delivered thrusts carry the weight (their sum is m g) and their yaw torques cancel, while the commanded
ones, asked for more from the weak rotor, do neither.
"""

from __future__ import annotations

import numpy as np
import pytest
from helpers import flown, scenario_file

from quadsim.errors import UserError
from quadsim.scenario import load_scenario

START = 5.0
WEAK = [{"t": START, "rotor": 2, "effectiveness": 0.7}]


@pytest.fixture(scope="module")
def hover():
    return load_scenario("hover")


@pytest.mark.parametrize("plant", ["linear", "nonlinear", "mujoco"])
def test_a_weak_rotor_delivers_its_fraction_and_the_plant_flies_what_is_delivered(hover, params, plant):
    run = flown(hover.with_overrides(faults=WEAK), controller="model3", plant=plant)
    assert run.status.value == "completed" and run.delivered is not None
    k = int(round(START / run.sample_dt))
    assert np.array_equal(run.delivered[:k], run.thrust[:k])  # nothing before the fault
    assert np.array_equal(run.delivered[k:, 1], run.thrust[k:, 1] * 0.7)  # e times the command, exactly
    assert np.array_equal(run.delivered[k:, [0, 2, 3]], run.thrust[k:, [0, 2, 3]])
    delivered, commanded = run.delivered[-1], run.thrust[-1]
    weight = params.mass * params.gravity
    assert delivered.sum() == pytest.approx(weight, rel=1e-4)  # the delivered thrust carries the vehicle
    assert commanded.sum() > weight * 1.05  # the command asks the weak rotor for more
    signs = np.array(params.yaw_signs)
    assert abs(signs @ delivered) < 1e-4 * weight  # the delivered yaw torques cancel: psi holds
    assert abs(signs @ commanded) > 0.05 * weight


def test_a_stuck_rotor_holds_its_thrust_to_the_bit(hover):
    run = flown(hover.with_overrides(faults=[{"t": START, "rotor": 3, "stuck": True}],
                                     initial={"position_offset": [0.3, 0.0, 0.0]}), controller="mpc")
    k = int(round(START / run.sample_dt))
    assert np.all(run.delivered[k:, 2] == run.thrust[k, 2])
    assert np.ptp(run.thrust[k:, 2]) > 1e-3  # while its command moved


def test_the_offset_free_mpc_takes_up_a_rotor_at_70_percent(hover):
    run = flown(hover.with_overrides(faults=WEAK), controller="mpc", plant="mujoco")
    assert run.status.value == "completed" and run.metrics["final_position_error_m"] < 0.01


def test_a_lost_rotor_brings_a_linear_design_down(hover):
    run = flown(hover.with_overrides(faults=[{"t": START, "rotor": 2, "effectiveness": 0.0}]), controller="model3",
                plant="mujoco")
    assert run.status.value == "crashed"


def test_a_flight_without_faults_records_no_delivered_thrusts(hover):
    assert flown(hover, controller="model3", plant="linear").delivered is None


@pytest.mark.parametrize(("fault", "message"), [
    ("t = 1.0\nrotor = 5\neffectiveness = 0.5", "faults[0].rotor: must be less than or equal to 4, got 5"),
    ("t = 20.0\nrotor = 1\neffectiveness = 0.5", "faults[0].t: 20 s is not before the end of the flight (duration = "
                                                  "15 s)"),
    ("t = 1.0\nrotor = 1\neffectiveness = 1.5", "faults[0].effectiveness: must be less than or equal to 1"),
    ("t = 1.0\nrotor = 1", "faults[0]: a fault is either effectiveness = a fraction in [0, 1] or stuck = true"),
    ("t = 1.0\nrotor = 1\neffectiveness = 0.5\nstuck = true", "faults[0]: a fault is either"),
    ("t = 1.0\nrotor = 1\neffectiveness = 0.5\n[[faults]]\nt = 1.0\nrotor = 1\nstuck = true",
     "faults[1]: rotor 1 already has a fault at t = 1 s (faults[0]); give one per rotor and time"),
])
def test_bad_faults_are_refused_in_one_line_naming_the_key(tmp_path, fault, message):
    path = scenario_file(tmp_path, "duration = 15.0\n[reference]\nwaypoints = [{ t = 0.0, x = 0.0, y = 0.0, "
                                   "z = 1.0, psi = 0.0 }]\n[[faults]]\n" + fault + "\n")
    with pytest.raises(UserError) as caught:
        load_scenario(path)
    assert str(caught.value).startswith(f"{path}: {message}") and "\n" not in str(caught.value)


def test_a_sweep_varies_a_faults_effectiveness(tmp_path):
    from quadsim.batch.sweep.plan import sample_points, sample_scenario
    from quadsim.batch.sweep.spec import load_sweep

    scenario = scenario_file(tmp_path, "duration = 8.0\n[reference]\nwaypoints = [{ t = 0.0, x = 0.0, y = 0.0, z = 1.0, "
                                       "psi = 0.0 }]\n[[faults]]\nt = 2.0\nrotor = 2\neffectiveness = 0.9\n")
    sweep_file = tmp_path / "weak.toml"
    sweep_file.write_text(f'scenario = "{scenario.name}"\ncontrollers = ["mpc"]\n'
                          '[vary."faults.0.effectiveness"]\ndistribution = "grid"\nvalues = [1.0, 0.6]\n')
    sweep = load_sweep(sweep_file)
    values = [sample_scenario(sweep, p, i).faults[0].effectiveness for i, p in enumerate(sample_points(sweep.spec))]
    assert values == [1.0, 0.6]
    sweep_file.write_text(sweep_file.read_text().replace("faults.0.", "faults.1."))
    with pytest.raises(UserError, match=r"weak.toml: vary.\"faults.1.effectiveness\".values: .*the scenario has no "
                                        r"fault 1 with an effectiveness to vary \(it has faults.0\)"):
        load_sweep(sweep_file)


def test_a_weak_rotor_that_then_sticks_holds_what_it_delivered(hover):
    """rotor 2 at 50 % from t = 2 s, stuck from t = 4 s: it holds half of its command at 4 s; a fault at t = 0
    acts from the first sample."""
    faults = [{"t": 2.0, "rotor": 2, "effectiveness": 0.5}, {"t": 4.0, "rotor": 2, "stuck": True},
              {"t": 0.0, "rotor": 4, "effectiveness": 0.9}]
    run = flown(hover.with_overrides(faults=faults, initial={"position_offset": [0.2, 0.1, 0.0]}), controller="mpc",
                plant="nonlinear")
    k2, k4 = (int(round(t / run.sample_dt)) for t in (2.0, 4.0))
    assert np.array_equal(run.delivered[:, 3], run.thrust[:, 3] * 0.9)  # from the first sample on
    assert np.array_equal(run.delivered[k2:k4, 1], run.thrust[k2:k4, 1] * 0.5)
    assert np.all(run.delivered[k4:, 1] == run.thrust[k4, 1] * 0.5)


def test_a_later_fault_on_a_stuck_rotor_frees_it():
    """A fault replaces the one before it on the same rotor: a rotor stuck at 1 s and given an effectiveness of 0.5
    at 2 s delivers half of each command from then on, no longer the thrust it was stuck at."""
    from types import SimpleNamespace

    from quadsim.sim.faults import RotorFaults

    faults = [SimpleNamespace(t=1.0, rotor=2, effectiveness=1.0, stuck=True),
              SimpleNamespace(t=2.0, rotor=2, effectiveness=0.5, stuck=False)]
    rotors = RotorFaults(faults, 0.5, 6)
    commands = [np.full(4, 1.0 + k) for k in range(6)]  # 1, 2, ... N: each sample asks for more
    delivered = [rotors.deliver(k, c).copy() for k, c in enumerate(commands)]
    assert [d[1] for d in delivered] == [1.0, 2.0, 3.0, 3.0, 2.5, 3.0]  # stuck at 3 N from 1 s, then half of 5, 6
    assert all(d[0] == c[0] for d, c in zip(delivered, commands))  # the other rotors untouched
