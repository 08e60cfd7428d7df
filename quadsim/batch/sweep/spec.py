"""A sweep file: its schema (the keys a sweep may vary and their distributions), read and checked against its
scenario before anything is flown or written."""

from __future__ import annotations

import hashlib
import json
import re
from dataclasses import dataclass
from pathlib import Path
from typing import Annotated, Any, Literal

import numpy as np
from pydantic import BaseModel, ConfigDict, Field, ValidationError, model_validator

from quadsim.errors import UserError
from quadsim.resources import scenarios_dir
from quadsim.scenario import PlantKind, Scenario, load_scenario, resolve_scenario
from quadsim.validation import MAX_NAME_LENGTH, describe_error, did_you_mean, read_toml, resolve_named_file

VARIABLE = {
    "plant.mass_scale": 1, "plant.inertia_scale": 1, "plant.thrust_scale": 1, "plant.motor_tau": 1,
    "plant.motor_tau_up": 1, "plant.motor_tau_down": 1,
    "wind.force": 3, "wind.velocity": 3,
    "aero.c_D": 3, "aero.k_d": 1, "aero.k_z": 1, "aero.k_h": 1, "aero.k_flap": 1,
    "noise.position": 1, "noise.velocity": 1, "noise.attitude": 1, "noise.rate": 1,
    "initial.position_offset": 3, "initial.velocity": 3, "initial.attitude_offset": 3,
    "sensors.position.dropout_probability": 1,
    **{f"sensors.imu.{sensor}_{figure}": 1 for sensor in ("gyro", "accel")
       for figure in ("noise_density", "random_walk", "turn_on_bias")},
}
"""The scenario keys a sweep may vary, and how many numbers each holds."""
UNITS = {
    "plant.mass_scale": "x nominal", "plant.inertia_scale": "x nominal", "plant.thrust_scale": "x nominal",
    "plant.motor_tau": "s", "plant.motor_tau_up": "s", "plant.motor_tau_down": "s",
    "wind.force": "N", "wind.velocity": "m/s",
    "aero.c_D": "N/(m/s)^2", "aero.k_d": "N/(rad/s m/s)", "aero.k_z": "N/(rad/s m/s)", "aero.k_h": "N/(m/s)^2",
    "aero.k_flap": "N m/(rad/s m/s)",
    "noise.position": "m", "noise.velocity": "m/s", "noise.attitude": "rad", "noise.rate": "rad/s",
    "initial.position_offset": "m", "initial.velocity": "m/s", "initial.attitude_offset": "rad",
    "sensors.position.dropout_probability": "fraction",
    "sensors.imu.gyro_noise_density": "rad/s/sqrt(Hz)", "sensors.imu.gyro_random_walk": "rad/s^2/sqrt(Hz)",
    "sensors.imu.gyro_turn_on_bias": "rad/s", "sensors.imu.accel_noise_density": "m/s^2/sqrt(Hz)",
    "sensors.imu.accel_random_walk": "m/s^3/sqrt(Hz)", "sensors.imu.accel_turn_on_bias": "m/s^2",
}
"""The unit of each parameter a sweep may vary (for plots and tables)."""
FAULT_KEY = re.compile(r"^faults\.(\d+)\.effectiveness$")
"""A sweep may also vary the effectiveness of the scenario's fault i (``faults.i.effectiveness``: 1 number, a
fraction), a fault the scenario gives with an effectiveness."""
COMPONENTS = ("x", "y", "z")


def size_of(key: str) -> int:
    """How many numbers a sweep parameter holds."""
    return 1 if FAULT_KEY.match(key) else VARIABLE[key]


def unit_of(key: str) -> str:
    """The unit of a sweep parameter."""
    return "fraction" if FAULT_KEY.match(key) else UNITS[key]


def with_values(scenario: Scenario, values: dict[str, Any]) -> Scenario:
    """The scenario with sweep parameters set (``{"plant.mass_scale": 1.2, "faults.0.effectiveness": 0.5}``;
    a vector as a list), validated as a file is (UserError naming the key)."""
    sections: dict[str, Any] = {}
    faults = [f.model_dump() for f in scenario.faults]
    for key, value in values.items():
        fault = FAULT_KEY.match(key)
        if fault:
            i = int(fault.group(1))
            if i >= len(faults) or faults[i]["effectiveness"] is None:
                have = ", ".join(f"faults.{j}" for j, f in enumerate(faults) if f["effectiveness"] is not None)
                raise UserError(f"{key}: the scenario has no fault {i} with an effectiveness to vary"
                                + (f" (it has {have})" if have else " (it has none)"))
            faults[i]["effectiveness"] = value
            sections["faults"] = faults
            continue
        section, *path = key.split(".")
        if section == "sensors":  # a table inside [sensors]: its other keys kept
            table, name = path
            if table == "imu" and scenario.sensors.imu is None:
                raise UserError(f"{key}: the scenario has no [sensors.imu] to vary")
            tables = sections.setdefault("sensors", {})
            if table not in tables:
                tables[table] = getattr(scenario.sensors, table).model_dump(exclude_none=True)
            tables[table][name] = value
            continue
        sections.setdefault(section, {})[path[0]] = value
    return scenario.with_overrides(**sections)

Bound = float | Annotated[list[float], Field(min_length=3, max_length=3)]


class Distribution(BaseModel):
    """How one parameter varies: ``uniform`` (low, high), ``normal`` (mean, std), or a ``grid``.

    A grid takes ``values`` (a list) or ``low``, ``high`` and ``count`` (evenly spaced, ends included). For a
    vector parameter a bound may be one number (every component) or three.
    """

    model_config = ConfigDict(strict=True, extra="forbid", frozen=True, allow_inf_nan=False)
    distribution: Literal["uniform", "normal", "grid"]
    low: Bound | None = None
    high: Bound | None = None
    mean: Bound | None = None
    std: Bound | None = None
    count: Annotated[int, Field(ge=1, le=10000)] | None = None
    values: Annotated[list[Bound], Field(min_length=1)] | None = None

    @model_validator(mode="after")
    def _complete(self) -> Distribution:
        need = {"uniform": ("low", "high"), "normal": ("mean", "std"),
                "grid": ("values",) if self.values is not None else ("low", "high", "count")}[self.distribution]
        missing = [k for k in need if getattr(self, k) is None]
        if missing:
            raise ValueError(f"a {self.distribution} distribution needs {' and '.join(missing)}")
        if self.std is not None and min(np.atleast_1d(self.std)) < 0.0:
            raise ValueError(f"std: a standard deviation is >= 0, got {self.std}")
        if self.low is not None and self.high is not None and np.any(np.asarray(self.low) > np.asarray(self.high)):
            raise ValueError(f"low {self.low} is above high {self.high}")
        return self

    def sizes(self) -> int:
        """How many values a grid has (1 for a random distribution: it is drawn per sample)."""
        if self.distribution != "grid":
            return 1
        return len(self.values) if self.values is not None else int(self.count or 0)

    def extremes(self, size: int) -> list[tuple[str, np.ndarray]]:
        """(key, value) of the values the distribution reaches furthest (its bounds, its mean, a grid's smallest
        and largest per component), to check against what a scenario allows before anything runs."""
        if self.distribution == "normal":
            return [("mean", vector(self.mean, size))]
        if self.values is not None:
            values = np.array([vector(v, size) for v in self.values])
            return [("values", values.min(axis=0)), ("values", values.max(axis=0))]
        return [("low", vector(self.low, size)), ("high", vector(self.high, size))]


class SweepSpec(BaseModel):
    """A whole sweep file."""

    model_config = ConfigDict(strict=True, extra="forbid", frozen=True, allow_inf_nan=False)
    name: Annotated[str, Field(min_length=1, max_length=MAX_NAME_LENGTH, pattern=r"^[^\x00-\x1f\x7f]*$")] | None = None
    """the sweep's name in tables and its default folder (one line, at most 100 characters)"""
    scenario: str
    """a shipped scenario's name, or a path relative to the sweep file"""
    controllers: Annotated[list[str], Field(min_length=1)]
    plant: PlantKind | None = None
    samples: Annotated[int, Field(ge=1, le=100000)] = 1
    """random draws (per grid point, when there is a grid)"""
    seed: Annotated[int, Field(ge=0)] = 0
    vary: dict[str, Distribution]

    @model_validator(mode="after")
    def _known_parameters(self) -> SweepSpec:
        for key in self.vary:
            if key not in VARIABLE and not FAULT_KEY.match(key):
                hint = did_you_mean(key, VARIABLE)
                raise ValueError(f"vary: cannot vary {key!r}" + (hint if hint else
                                                                 f"; it can vary {', '.join(VARIABLE)}, "
                                                                 "faults.N.effectiveness"))
        return self


@dataclass(frozen=True)
class Sweep:
    """A loaded sweep: its spec, its base scenario, the source file."""

    spec: SweepSpec
    scenario: Scenario
    source: Path

    @property
    def title(self) -> str:
        return self.spec.name or self.source.stem

    @property
    def fingerprint(self) -> str:
        """A digest of everything that determines the rows, to check that a resumed sweep is the same sweep."""
        data = {"spec": self.spec.model_dump(), "scenario": self.scenario.model_dump()}
        return hashlib.sha256(json.dumps(data, sort_keys=True, default=str).encode()).hexdigest()[:16]


def available_sweeps() -> dict[str, Path]:
    """Shipped sweeps by name (``scenarios/sweeps/*.toml``)."""
    return {p.stem: p for p in sorted((scenarios_dir() / "sweeps").glob("*.toml"))}


def load_sweep(name_or_path: str | Path) -> Sweep:
    """Read and validate a sweep (a file, or a shipped sweep's name) and its scenario; problems are ``UserError``s
    naming the file and key."""
    path = resolve_named_file(str(name_or_path), "sweep", available_sweeps(), "quadsim scenarios")
    return sweep_of(read_toml(path), path)


def sweep_of(data: dict[str, Any], path: Path) -> Sweep:
    """A sweep from the contents of its file at ``path`` (validated, its scenario loaded and its distributions'
    reach checked; problems are ``UserError``s naming the file and key)."""
    try:
        spec = SweepSpec.model_validate(data)
    except ValidationError as exc:
        raise UserError(describe_error(exc, SweepSpec, str(path))) from None
    scenario = load_scenario(_sweep_scenario(path, spec.scenario))
    _check_reach(spec, scenario, path)
    from quadsim.controllers import registry

    for name in spec.controllers:
        try:
            registry.lookup(name)
        except UserError as exc:
            raise UserError(f"{path}: controllers: {exc}") from None
    return Sweep(spec=spec, scenario=scenario, source=path)


def _check_reach(spec: SweepSpec, scenario: Scenario, path: Path) -> None:
    """Refuse a distribution whose bounds (or mean, or grid ends) the base scenario does not accept for its key:
    before anything is flown or written, naming the sweep file and the key."""
    for key, dist in sorted(spec.vary.items()):
        for which, value in dist.extremes(size_of(key)):
            number = float(value[0]) if size_of(key) == 1 else [float(v) for v in value]
            try:
                with_values(scenario, {key: number})
            except UserError as exc:
                reason = str(exc).splitlines()[0].split(": ", 1)[-1]
                raise UserError(f"{path}: vary.\"{key}\".{which}: the scenario does not accept {key} = {number} "
                                f"({reason})") from None


def _sweep_scenario(path: Path, name: str) -> Path:
    """A sweep's ``scenario``: a path relative to the sweep file, else a shipped scenario's name; refused naming the
    sweep file and its key."""
    try:
        return resolve_scenario(str(path.parent / name) if name.endswith(".toml") or "/" in name else name)
    except UserError as exc:
        raise UserError(f"{path}: scenario: {exc}") from None


def vector(value: Bound | None, size: int) -> np.ndarray:
    """A bound as ``size`` numbers (one number stands for every component); the bound exists (``_complete``)."""
    assert value is not None, "a distribution's bounds are checked when the file is read"
    v = np.asarray(value, dtype=float)
    return np.full(size, float(v)) if v.ndim == 0 else v
