"""The battery (``[battery]``, ``quadsim.vehicle.battery``): its open-circuit curve as published, its voltage under
a constant load against an independent integration, the energy it gives against the rotors' power, the thrust
ceiling its voltage sets, and a pack that empties ending the flight.

Independent sources: Chen and Rincon-Mora (IEEE Trans. Energy Conversion 21(2), 2006) for the open-circuit curve's
values; scipy's adaptive ``solve_ivp`` for the discharge under a constant power; momentum theory evaluated here for
the rotors' power.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from helpers import first_samples, flown
from scipy.integrate import solve_ivp

from quadsim.outputs.metrics import metrics
from quadsim.scenario import load_scenario
from quadsim.vehicle.battery import Battery, BatteryEmpty, cell_voltage

PACK = {"cells": 3, "capacity": 2.1, "resistance": 0.05}


def test_the_open_circuit_curve_is_chen_and_rincon_moras():
    assert cell_voltage(1.0) == pytest.approx(-1.031 * math.exp(-35.0) + 3.685 + 0.2156 - 0.1178 + 0.3201, rel=1e-12)
    assert cell_voltage(1.0) == pytest.approx(4.10, abs=0.005) and cell_voltage(0.0) == pytest.approx(2.654, abs=1e-3)
    socs = np.linspace(0.0, 1.0, 101)
    assert np.all(np.diff([cell_voltage(s) for s in socs]) > 0.0)  # charge raises the voltage everywhere


def test_the_voltage_under_a_constant_load_follows_the_discharge():
    """3S, 2.1 A h, 0.05 ohm, 60 W for 20 min, stepped at 10 ms, against the same pack integrated by solve_ivp."""
    power, dt, steps = 60.0, 0.01, 120_000
    pack = Battery(**PACK)
    voltages = []
    for _ in range(steps):
        pack.draw(power, dt)
        voltages.append(pack.voltage)

    def terminal(soc: float) -> float:
        voc = 3 * cell_voltage(soc)
        return 0.5 * (voc + math.sqrt(voc * voc - 4 * PACK["resistance"] * power))

    solution = solve_ivp(lambda t, s: [-power / terminal(s[0]) / (3600 * PACK["capacity"])], (0.0, steps * dt),
                         [1.0], rtol=1e-10, atol=1e-12, dense_output=True)
    t = np.arange(steps) * dt  # each step's voltage is that of the charge at its start
    expected = np.array([terminal(s) for s in solution.sol(t)[0]])
    assert np.abs(np.array(voltages) - expected).max() < 1e-4
    assert voltages[0] - voltages[-1] > 0.5  # it did discharge noticeably
    assert pack.soc == pytest.approx(solution.y[0, -1], abs=1e-6)
    assert 0.0 < pack.soc < 0.9


def test_an_empty_pack_and_an_impossible_load_are_refused():
    pack = Battery(**PACK, soc=1e-9)
    with pytest.raises(BatteryEmpty, match="cannot deliver|empty"):
        for _ in range(10):
            pack.draw(60.0, 1.0)
    with pytest.raises(BatteryEmpty, match=r"cannot deliver 1e\+06 W"):
        Battery(**PACK).draw(1e6, 0.01)


def test_a_pack_delivers_right_up_to_its_greatest_power():
    """The terminal voltage solves V^2 - Voc V + R P = 0 (its upper root): just below the greatest power Voc^2 / 4R,
    where the discriminant is 0.25 V^2, the pack still delivers, at V = (Voc + 0.5) / 2; above it, it cannot."""
    pack = Battery(**PACK)
    voc = pack.open_circuit()
    pack.draw((voc**2 - 0.25) / (4 * PACK["resistance"]), 1e-6)
    assert pack.voltage == pytest.approx(0.5 * (voc + 0.5), rel=1e-12)
    with pytest.raises(BatteryEmpty, match="cannot deliver"):
        Battery(**PACK).draw((voc**2 + 0.25) / (4 * PACK["resistance"]), 1e-6)


def test_the_energy_drawn_is_the_rotors_power_over_the_efficiency(params):
    run = flown(load_scenario("figure8").with_overrides(battery=PACK), controller="model3")
    assert run.status.value == "completed" and run.battery is not None and run.delivered is not None
    ideal = np.sum(run.delivered**1.5, axis=1) / math.sqrt(2 * params.air_density * math.pi * params.rotor_radius**2)
    assert run.battery[:, 2] == pytest.approx(ideal / 0.5, rel=1e-12)
    drawn = run.metrics["battery"]["energy_drawn_J"]
    assert drawn == pytest.approx(np.sum(ideal / 0.5) * run.sample_dt, rel=1e-12)
    soc, voltage = run.battery[:, 0], run.battery[:, 1]
    charge = np.sum(run.battery[:, 2] / voltage) * run.sample_dt / 3600  # A h drawn
    assert 1.0 - soc[-1] == pytest.approx(charge / 2.1, rel=1e-9)
    assert run.metrics["battery"]["final_soc"] == soc[-1] and run.metrics["battery"]["min_voltage_V"] == voltage.min()
    empty = metrics(first_samples(run, 0))["battery"]  # stopped before its first sample: nothing drawn, nothing known
    assert set(empty) == {"final_soc", "min_voltage_V", "energy_drawn_J"} and empty["energy_drawn_J"] == 0.0
    assert math.isnan(empty["final_soc"]) and math.isnan(empty["min_voltage_V"])


def test_a_sagging_pack_caps_the_thrust(params):
    """Nearly empty and with a worn pack's resistance, the loaded voltage caps every rotor at Tmax (V / V_full)^2 (the
    voltage of the sample before): figure8_fast asks for more than that, is given no more, and tracks worse."""
    worn = {**PACK, "initial_soc": 0.05, "resistance": 0.3}
    run = flown(load_scenario("figure8_fast").with_overrides(battery=worn), controller="model3")
    fresh = flown(load_scenario("figure8_fast").with_overrides(battery=PACK), controller="model3")
    assert run.status.value == "completed" and run.metrics["rmse"]["position"] > fresh.metrics["rmse"]["position"]
    full = 3 * cell_voltage(1.0)
    ceiling = params.thrust_max * (run.battery[:-1, 1] / full) ** 2
    assert np.all(run.delivered[1:] <= ceiling[:, None] * (1 + 1e-12))
    capped = run.thrust[1:] > ceiling[:, None]
    assert capped.any() and np.array_equal(run.delivered[1:][capped], np.broadcast_to(ceiling[:, None],
                                                                                      capped.shape)[capped])


def test_a_pack_that_empties_ends_the_flight_with_its_reason():
    run = flown(load_scenario("hover").with_overrides(battery={**PACK, "capacity": 0.01}), controller="model3")
    assert run.status.value == "crashed"
    assert run.reason.startswith("the battery is empty (state of charge 0.0%) at t = ")
    assert run.reason.endswith("s: the rotors stop")
    assert run.battery[-1, 0] == 0.0 and run.samples < 15 / run.sample_dt


def test_no_battery_no_record():
    run = flown("hover", controller="model3", plant="linear")
    assert run.battery is None and run.metrics["battery"] is None


def test_the_curve_below_a_fifth_of_charge_where_its_exponential_term_matters():
    """Chen and Rincon-Mora's exponential term carries the knee below 20 %: at 5 % and 10 % of charge."""
    for soc in (0.05, 0.1):
        paper = -1.031 * math.exp(-35.0 * soc) + 3.685 + 0.2156 * soc - 0.1178 * soc**2 + 0.3201 * soc**3
        assert cell_voltage(soc) == pytest.approx(paper, rel=1e-14)
    assert cell_voltage(0.05) == pytest.approx(3.5163, abs=1e-4)


def test_a_pack_at_no_charge_is_empty():
    with pytest.raises(BatteryEmpty, match=r"^the battery is empty \(state of charge 0.0%\)$"):
        Battery(**PACK, soc=0.0).draw(1.0, 0.01)


def test_weaker_rotors_draw_the_power_of_what_they_deliver(params):
    """plant.thrust_scale = 0.8: the rotors deliver 0.8 of their commands, and the pack gives the power of that."""
    run = flown(load_scenario("hover").with_overrides(battery=PACK, plant={"thrust_scale": 0.8}), controller="model3",
                plant="linear")
    area = math.pi * params.rotor_radius**2
    ideal = np.sum((0.8 * run.delivered) ** 1.5, axis=1) / math.sqrt(2 * params.air_density * area)
    assert run.battery[:, 2] == pytest.approx(ideal / 0.5, rel=1e-12)
