"""What reaches the plant of each rotor command: the scenario's rotor faults (``quadsim.sim.faults``), then the
battery's thrust ceiling (``quadsim.vehicle.battery``), sample by sample.

The battery is drawn by the electrical power of the commands the plant is given: their ideal power by momentum
theory (thesis Eq. 2.24, with the plant's thrust scale) over the pack's ``efficiency``, held over the sample.
Its loaded voltage sets the most each rotor delivers over the next sample (``Battery.thrust_ceiling``). A pack that
cannot go on raises ``BatteryEmpty``, which ends the flight (``quadsim.sim.endings.battery_empty``). Units: N, W, V,
A, s.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from quadsim.sim.faults import RotorFaults
from quadsim.vehicle.battery import Battery
from quadsim.vehicle.params import VehicleParams


class Supply:
    """The rotor commands the plant is given in a flight with faults or a battery, and the battery's record.

    Args:
        faults: the flight's rotor faults, or None; battery: the scenario's ``BatterySpec``, or None.
        params: the simulated vehicle (its rotors' size and thrust limit); thrust_scale: the plant's.
        sample_dt: s; n: samples in the flight.
    Attributes:
        delivered: (n, 4) what the plant was given, N; record: (n,) arrays of the pack's state of charge,
        terminal voltage (V) and electrical power (W) over each sample (None without a battery).
    """

    def __init__(self, faults: RotorFaults | None, battery, params: VehicleParams, thrust_scale: float,
                 sample_dt: float, n: int):
        self._faults = faults
        self._params, self._scale, self._dt = params, thrust_scale, sample_dt
        self.delivered = faults.delivered if faults is not None else np.zeros((n, 4))
        self.pack: Battery | None = None
        self.record: tuple[np.ndarray, np.ndarray, np.ndarray] | None = None
        if battery is not None:
            self.pack = Battery(battery.cells, battery.capacity, battery.resistance, soc=battery.initial_soc)
            self._efficiency = battery.efficiency
            self.record = (np.zeros(n), np.zeros(n), np.zeros(n))
            self._ceiling = self.pack.thrust_ceiling(params.thrust_max)

    def deliver(self, k: int, thrusts: np.ndarray) -> np.ndarray:
        """The commands the plant is given at sample k for the mixer's ``thrusts`` (N); raises ``BatteryEmpty``."""
        row = self._faults.deliver(k, thrusts) if self._faults is not None else thrusts
        pack, record = self.pack, self.record
        if pack is None or record is None:
            return row
        out = self.delivered[k]
        np.minimum(row, self._ceiling, out=out)
        power = float(self._params.ideal_power(out * self._scale)) / self._efficiency
        try:
            pack.draw(power, self._dt)
        finally:  # the sample it ended at, recorded too
            record[0][k], record[1][k], record[2][k] = max(pack.soc, 0.0), pack.voltage, power
        self._ceiling = pack.thrust_ceiling(self._params.thrust_max)
        return out


@dataclass(frozen=True)
class SupplyPlan:
    """A flight's supply as known before take-off (built with the flight, ``quadsim.sim.flight.build_flight``);
    ``start`` makes the ``Supply`` of one flight of it, with a state of its own (the faults' progress, the pack's
    charge, the records), so that a flight flown again starts afresh.

    Attributes:
        faults: the scenario's ``FaultSpec`` list; battery: its ``BatterySpec``, or None; params: the vehicle the
            rotors' power is reckoned for; thrust_scale: the plant's; sample_dt: s; n: samples in the flight.
    """

    faults: Sequence[Any]
    battery: Any
    params: VehicleParams
    thrust_scale: float
    sample_dt: float
    n: int

    def start(self) -> Supply:
        faults = RotorFaults(self.faults, self.sample_dt, self.n) if self.faults else None
        return Supply(faults, self.battery, self.params, self.thrust_scale, self.sample_dt, self.n)
