"""Scenario files: TOML parsed once into frozen, validated values.

The schema is declared with pydantic (types, ranges, unknown keys refused, non-finite numbers refused); a
validation failure becomes one ``UserError`` line naming the file, the key and what was expected, with a
"did you mean" for misspelt keys and choices. See the README's "Scenario files" for every key.
"""

from __future__ import annotations

import math
import re
from pathlib import Path
from typing import TYPE_CHECKING, Annotated, Any, Literal

from pydantic import BaseModel, ConfigDict, Field, ValidationError, model_validator

from quadsim.errors import UserError
from quadsim.resources import scenarios_dir
from quadsim.validation import MAX_NAME_LENGTH, describe_error, read_toml, resolve_named_file

if TYPE_CHECKING:
    from quadsim.vehicle.aero import AeroCoefficients
    from quadsim.vehicle.imu import ImuFigures

_STRICT = ConfigDict(strict=True, extra="forbid", frozen=True, allow_inf_nan=False, use_attribute_docstrings=True)

# Bounds that no real flight approaches but that keep a run within memory and time (a flight's arrays are
# allocated before take-off: 10 hours at 100 Hz is about 2 GB).
MAX_DURATION = 36000.0
"""s (10 hours)"""
MAX_COORDINATE = 1.0e4
"""m or rad, for waypoint targets and offsets"""

Positive = Annotated[float, Field(gt=0.0)]
Scale = Annotated[float, Field(gt=0.0, le=100.0)]
Coordinate = Annotated[float, Field(ge=-MAX_COORDINATE, le=MAX_COORDINATE)]
Time = Annotated[float, Field(ge=0.0, le=MAX_DURATION)]
Force = Annotated[float, Field(ge=-1.0e6, le=1.0e6)]
Vector3 = Annotated[list[Coordinate], Field(min_length=3, max_length=3)]
ForceVector = Annotated[list[Force], Field(min_length=3, max_length=3)]
NoiseStd = Annotated[float, Field(ge=0.0, le=1.0e3)]


PlantKind = Literal["mujoco", "nonlinear", "linear"]
"""The plants a flight can fly on (``quadsim.sim.plant``): MuJoCo's rigid body, the thesis's nonlinear ODE, the
linear hover model. The one list of them: ``quadsim.sim.plant.PLANT_KINDS`` is read from it."""


class VehicleSpec(BaseModel):
    """``[vehicle]``: which MJCF to fly."""

    model_config = _STRICT
    model: str = "hummingbird"
    """A shipped model's name (``models/<name>.xml``) or a path relative to the scenario file."""


class PlantSpec(BaseModel):
    """``[plant]``: the simulated vehicle and how it differs from the design model."""

    model_config = _STRICT
    kind: PlantKind = "mujoco"
    mass_scale: Scale = 1.0
    inertia_scale: Scale = 1.0
    thrust_scale: Scale = 1.0
    motor_tau: Annotated[float, Field(ge=0.0, le=10.0)] = 0.0
    """s, time constant of a first-order lag from commanded to delivered rotor thrust."""
    motor_tau_up: Annotated[float, Field(ge=0.0, le=10.0)] | None = None
    """s, the lag's time constant while a rotor spins up (default: motor_tau)"""
    motor_tau_down: Annotated[float, Field(ge=0.0, le=10.0)] | None = None
    """s, the lag's time constant while a rotor spins down (default: motor_tau)"""

    @property
    def motor_taus(self) -> tuple[float, float]:
        """(up, down) time constants of the rotors' lag, s."""
        up = self.motor_tau if self.motor_tau_up is None else self.motor_tau_up
        down = self.motor_tau if self.motor_tau_down is None else self.motor_tau_down
        return up, down
    physics_dt: Annotated[float, Field(ge=1.0e-5, le=0.05)] = 0.002
    """s, physics step."""
    integrator: Literal["euler", "implicitfast", "rk4"] = "euler"
    """MuJoCo's integrator (the mujoco plant only)."""
    motor_model: Literal["thrust", "speed"] = "thrust"
    """what ``motor_tau`` lags: the rotor thrust itself, or the rotor speed w, with thrust k_eta w^2 and yaw torque
    Cd k_eta w^2 (k_eta: the vehicle model's ``motor_constant``)."""


class ControllerSpec(BaseModel):
    """``[controller]``: the default controller, the update rate, and per-controller option tables.

    ``[controller.model3]``, ``[controller.mpc]``, ...: options of that controller, checked by the controller
    itself when it is built; they apply whenever that controller flies (also in ``compare``).
    """

    model_config = ConfigDict(strict=True, extra="allow", frozen=True, allow_inf_nan=False)
    name: str = "model3"
    rate: Annotated[float, Field(ge=0.1, le=10000.0)] | None = None
    """Hz; None means each controller's own default (the thesis's 10 Hz for the discrete models)."""
    delay: Annotated[float, Field(ge=0.0, le=10.0)] = 0.0
    """s: a command takes effect this long after the measurement it was computed from (the computation and the
    link to the motors); a whole number of physics steps"""

    @model_validator(mode="after")
    def _extras_are_tables(self) -> ControllerSpec:
        for key, value in (self.model_extra or {}).items():
            if not isinstance(value, dict):
                raise ValueError(
                    f"unknown key {key!r} = {value!r}; [controller] takes name, rate and option tables named "
                    f"after controllers, such as [controller.model3]"
                )
        return self

    @property
    def option_tables(self) -> dict[str, dict[str, Any]]:
        """Option tables by controller name, as written in the file."""
        return dict(self.model_extra or {})


class Waypoint(BaseModel):
    """One keyframe: a time and targets for some axes (m, rad)."""

    model_config = _STRICT
    t: Time
    x: Coordinate | None = None
    y: Coordinate | None = None
    z: Coordinate | None = None
    phi: Coordinate | None = None
    theta: Coordinate | None = None
    psi: Coordinate | None = None


class FigureEightSpec(BaseModel):
    """``[reference.figure_eight]``: a horizontal figure-eight added to x and y."""

    model_config = _STRICT
    start: Time = 0.0
    """s, when the vehicle starts moving."""
    period: Annotated[float, Field(ge=0.1, le=MAX_DURATION)] = 12.0
    """s per loop."""
    cycles: Annotated[float, Field(gt=0.0, le=1.0e5)] = 1.0
    size: Annotated[list[Annotated[float, Field(ge=0.0, le=MAX_COORDINATE)]],
                    Field(min_length=2, max_length=2)] = [1.5, 0.75]
    """(Lx, Ly), full extents in m."""
    ramp: Annotated[float, Field(gt=0.0, le=MAX_DURATION)] | None = None
    """s to speed up and to slow down; default half a period."""
    rotation: Annotated[float, Field(ge=-MAX_COORDINATE, le=MAX_COORDINATE)] = 0.0
    """rad, the figure turned about the vertical axis (counter-clockwise seen from above)."""


class ReferenceSpec(BaseModel):
    """``[reference]``: keyframes, their interpolation, and an optional figure-eight."""

    model_config = _STRICT
    waypoints: Annotated[list[Waypoint], Field(min_length=1)]
    interpolation: Literal["linear", "smooth", "step", "spline"] = "linear"
    figure_eight: FigureEightSpec | None = None

    @model_validator(mode="after")
    def _times_increase(self) -> ReferenceSpec:
        for i in range(1, len(self.waypoints)):
            if not self.waypoints[i].t > self.waypoints[i - 1].t:
                raise ValueError(
                    f"waypoints[{i}].t = {self.waypoints[i].t:g} must be greater than waypoints[{i - 1}].t = "
                    f"{self.waypoints[i - 1].t:g} (t strictly increasing)"
                )
        return self


class Gust(BaseModel):
    """A wind gust: an extra world-frame force (N) from ``t`` for ``duration`` seconds."""

    model_config = _STRICT
    t: Time
    duration: Annotated[float, Field(gt=0.0, le=MAX_DURATION)]
    force: ForceVector


MAX_AIRSPEED = 100.0
"""m/s, for wind velocities and turbulence intensities."""
AirSpeed = Annotated[float, Field(ge=-MAX_AIRSPEED, le=MAX_AIRSPEED)]


class TurbulenceSpec(BaseModel):
    """``[wind.turbulence]``: Dryden turbulence carried past the vehicle by the mean wind (MIL-F-8785C)."""

    model_config = _STRICT
    intensity: Annotated[float, Field(ge=0.0, le=MAX_AIRSPEED)]
    """m/s, standard deviation of each component"""
    length_scale: Annotated[float, Field(gt=0.0, le=1.0e4)] = 10.0
    """m, the turbulence's scale length L (the same for the three components)"""


class WindSpec(BaseModel):
    """``[wind]``: a world-frame force on the body (N) and gusts, and the velocity of the air (m/s), which acts
    through the aerodynamics (``[aero]``)."""

    model_config = _STRICT
    force: ForceVector = [0.0, 0.0, 0.0]
    gusts: list[Gust] = []
    sized_for: Literal["hummingbird", "crazyflie"] | None = None
    """the shipped vehicle the forces are sized for: another vehicle feels them times its mass over that one's (the
    same accelerations); none: the forces as given, on any vehicle"""
    velocity: Annotated[list[AirSpeed], Field(min_length=3, max_length=3)] = [0.0, 0.0, 0.0]
    """m/s, world frame: the mean wind (the air's velocity, not where it blows from)"""
    turbulence: TurbulenceSpec | None = None

    @model_validator(mode="after")
    def _carried(self) -> WindSpec:
        if self.turbulence is not None and self.turbulence.intensity > 0.0:
            speed = math.sqrt(sum(v * v for v in self.velocity))
            if speed < MIN_TURBULENCE_WIND:
                raise ValueError(f"turbulence: Dryden turbulence is carried past the vehicle by the mean wind "
                                 f"(Taylor's hypothesis) and needs wind.velocity of at least "
                                 f"{MIN_TURBULENCE_WIND:g} m/s, got {speed:.3g} m/s")
        return self


MIN_TURBULENCE_WIND = 0.5
"""m/s: the least mean wind that turbulence may ride on."""


class AeroSpec(BaseModel):
    """``[aero]``: rotor and frame aerodynamics (``quadsim.vehicle.aero``; RotorPy's model and names), on the
    mujoco and nonlinear plants. ``preset`` fills every coefficient not given (``aero = "hummingbird"`` is short
    for ``[aero] preset = "hummingbird"``); without a preset, a coefficient not given is 0."""

    model_config = _STRICT
    preset: Literal["hummingbird", "crazyflie", "vehicle"] | None = None
    """a named set of coefficients: "hummingbird" or "crazyflie" (RotorPy's, for each shipped vehicle), or "vehicle":
    the flown vehicle's own (a shipped vehicle's)"""
    c_D: Annotated[list[Annotated[float, Field(ge=0.0, le=100.0)]], Field(min_length=3, max_length=3)] | None = None
    """N/(m/s)^2, parasitic drag of the frame along body x, y, z"""
    k_d: Annotated[float, Field(ge=0.0, le=1.0)] | None = None
    """N/(rad/s * m/s), rotor drag (in-plane airspeed)"""
    k_z: Annotated[float, Field(ge=0.0, le=1.0)] | None = None
    """N/(rad/s * m/s), induced inflow (axial airspeed)"""
    k_h: Annotated[float, Field(ge=0.0, le=10.0)] | None = None
    """N/(m/s)^2, translational lift"""
    k_flap: Annotated[float, Field(ge=0.0, le=1.0)] | None = None
    """N m/(rad/s * m/s), blade flapping moment"""
    ground_effect: bool = False
    """thrust gain near the ground (Cheeseman-Bennett; the mujoco plant only)"""

    @model_validator(mode="before")
    @classmethod
    def _named(cls, value: Any) -> Any:
        return {"preset": value} if isinstance(value, str) else value

    @model_validator(mode="after")
    def _filled(self) -> AeroSpec:
        from quadsim.vehicle.aero import PRESETS

        if self.preset != "vehicle":  # "vehicle" is filled when the vehicle is known (``coefficients``)
            self._fill(PRESETS.get(self.preset or "", {}))
        return self

    def _fill(self, base: dict[str, Any]) -> None:
        """Every coefficient not given, from a preset's table (0 where it has none)."""
        for key in ("c_D", "k_d", "k_z", "k_h", "k_flap"):
            if getattr(self, key) is None:
                value = base.get(key, (0.0, 0.0, 0.0) if key == "c_D" else 0.0)
                object.__setattr__(self, key, [float(v) for v in value] if key == "c_D" else float(value))

    def coefficients(self, vehicle: str) -> AeroCoefficients:
        """The ``quadsim.vehicle.aero.AeroCoefficients`` of this table for the flown vehicle (its name, for the
        ``"vehicle"`` preset; ValueError when that is not a shipped vehicle)."""
        from quadsim.vehicle.aero import PRESETS, AeroCoefficients
        from quadsim.vehicle.catalogue import shipped_vehicle

        spec = self
        if self.preset == "vehicle":
            shipped = shipped_vehicle(vehicle)
            if shipped is None:
                raise ValueError(f'preset "vehicle" takes the coefficients of a shipped vehicle, and {vehicle!r} is '
                                 f"not one: name a preset ({', '.join(sorted(PRESETS))}) or give the coefficients")
            spec = self.model_copy(update={"preset": shipped.aero})
            spec._fill(PRESETS[shipped.aero])
        assert spec.c_D is not None and spec.k_d is not None and spec.k_z is not None and spec.k_h is not None \
            and spec.k_flap is not None, "filled from the preset"
        c_D = (spec.c_D[0], spec.c_D[1], spec.c_D[2])
        return AeroCoefficients(c_D, spec.k_d, spec.k_z, spec.k_h, spec.k_flap, spec.ground_effect)


class NoiseSpec(BaseModel):
    """``[noise]``: standard deviations of zero-mean Gaussian measurement noise on the 12-state."""

    model_config = _STRICT
    position: NoiseStd = 0.0
    """m"""
    velocity: NoiseStd = 0.0
    """m/s"""
    attitude: NoiseStd = 0.0
    """rad"""
    rate: NoiseStd = 0.0
    """rad/s"""


Channel = Literal["position", "velocity", "attitude", "rate"]


class ChannelTiming(BaseModel):
    """``[sensors.position]``, ``[sensors.velocity]``, ``[sensors.attitude]``, ``[sensors.rate]``: when one
    channel is read and how late its reading arrives."""

    model_config = _STRICT
    latency: Annotated[float, Field(ge=0.0, le=10.0)] | None = None
    """s from reading to delivery; default ``sensors.latency``"""
    rate: Annotated[float, Field(gt=0.0, le=100000.0)] | None = None
    """Hz: readings per second (the controller sees the latest one delivered); default one per control update"""
    dropouts: list[Annotated[list[Time], Field(min_length=2, max_length=2)]] = []
    """intervals [t0, t1] (s) in which this channel's readings are lost: those taken at t0 <= t < t1"""
    dropout_probability: Annotated[float, Field(ge=0.0, lt=1.0)] = 0.0
    """each reading lost with this probability, independently (a stream of its own, from the seed)"""

    @model_validator(mode="after")
    def _intervals(self) -> ChannelTiming:
        for t0, t1 in self.dropouts:
            if not t0 < t1:
                raise ValueError(f"dropouts: an interval is [t0, t1] with t0 < t1, got [{t0:g}, {t1:g}]")
        return self

    @property
    def drops(self) -> bool:
        """Whether any of this channel's readings are lost."""
        return bool(self.dropouts) or self.dropout_probability > 0.0


PerAxis = Annotated[float, Field(ge=0.0, le=1.0e3)] | Annotated[list[Annotated[float, Field(ge=0.0, le=1.0e3)]],
                                                                  Field(min_length=3, max_length=3)]
"""A figure of an IMU, the same on every axis or one per body axis (x, y, z)."""


class ImuSpec(BaseModel):
    """``[sensors.imu]``: a gyroscope and an accelerometer at the vehicle's ``imu`` site, read at ``rate``
    (``quadsim.vehicle.imu``: white noise, a wandering bias, a turn-on bias). A figure not given is the preset's,
    or 0 without a preset (a correlation time: unbounded)."""

    model_config = _STRICT
    preset: Literal["adis16448", "px4-sitl"] | None = None
    """the figures of RotorS's ADIS16448 defaults, or of PX4's Gazebo iris model (``quadsim.vehicle.imu``)"""
    rate: Annotated[float, Field(gt=0.0, le=100000.0)] = 500.0
    """Hz: readings per second (a whole number of physics steps apart)"""
    latency: Annotated[float, Field(ge=0.0, le=10.0)] = 0.0
    """s from a reading being taken to its delivery"""
    gyro_noise_density: PerAxis | None = None
    """rad/s/sqrt(Hz)"""
    gyro_random_walk: PerAxis | None = None
    """rad/s^2/sqrt(Hz): the bias's random walk"""
    gyro_bias_correlation_time: Annotated[float, Field(gt=0.0, le=1.0e7)] | None = None
    """s: the bias's correlation time (unbounded if neither given nor preset)"""
    gyro_turn_on_bias: PerAxis | None = None
    """rad/s: standard deviation of the bias drawn at take-off"""
    accel_noise_density: PerAxis | None = None
    """m/s^2/sqrt(Hz)"""
    accel_random_walk: PerAxis | None = None
    """m/s^3/sqrt(Hz)"""
    accel_bias_correlation_time: Annotated[float, Field(gt=0.0, le=1.0e7)] | None = None
    """s"""
    accel_turn_on_bias: PerAxis | None = None
    """m/s^2"""

    def figures(self) -> ImuFigures:
        """The figures, the preset's where a key is not given."""
        from quadsim.vehicle.imu import PRESETS, ImuFigures, SensorFigures

        base = PRESETS[self.preset] if self.preset else ImuFigures()

        def axes(value: float | list[float] | None, default: tuple[float, float, float]) -> tuple[float, float, float]:
            if value is None:
                return default
            x, y, z = (float(v) for v in value) if isinstance(value, list) else (float(value),) * 3
            return x, y, z

        def tau(value: float | None, default: tuple[float, float, float] | None) -> tuple[float, float, float] | None:
            return default if value is None else (value, value, value)

        g, a = base.gyro, base.accel
        gyro = SensorFigures(axes(self.gyro_noise_density, g.noise_density), axes(self.gyro_random_walk, g.random_walk),
                             tau(self.gyro_bias_correlation_time, g.correlation_time),
                             axes(self.gyro_turn_on_bias, g.turn_on_bias))
        accel = SensorFigures(axes(self.accel_noise_density, a.noise_density),
                              axes(self.accel_random_walk, a.random_walk),
                              tau(self.accel_bias_correlation_time, a.correlation_time),
                              axes(self.accel_turn_on_bias, a.turn_on_bias))
        return ImuFigures(gyro, accel)


class SensorsSpec(BaseModel):
    """``[sensors]``: which parts of the state the sensors measure (their noise is ``[noise]``), and when.

    A controller sees the channels listed; the entries of the others are NaN in its measurement. Every built-in
    design uses the channels provided (model 5 and the MPC estimate the rest); a full-state law is refused before
    the flight when a channel is missing. A reading delivered at time t is of the vehicle at t - latency (before
    the first reading is delivered, the controller sees the one taken at t = 0: the initial state).
    """

    model_config = _STRICT
    channels: Annotated[list[Channel], Field(min_length=1)] = ["position", "velocity", "attitude", "rate"]
    latency: Annotated[float, Field(ge=0.0, le=10.0)] = 0.0
    """s: how late every channel's reading reaches the controller (a channel's own table may say otherwise)"""
    position: ChannelTiming = ChannelTiming()
    velocity: ChannelTiming = ChannelTiming()
    attitude: ChannelTiming = ChannelTiming()
    rate: ChannelTiming = ChannelTiming()
    imu: ImuSpec | None = None
    """a gyroscope and an accelerometer; none by default"""

    def timing(self, channel: str) -> tuple[float, float | None]:
        """(latency in s, rate in Hz or None for one reading per control update) of a channel."""
        own: ChannelTiming = getattr(self, channel)
        return (own.latency if own.latency is not None else self.latency), own.rate

    @property
    def timed(self) -> bool:
        """Whether any channel is read late or at a rate of its own (else: the truth at every update)."""
        return any(self.timing(c) != (0.0, None) for c in self.channels)

    @model_validator(mode="after")
    def _unique(self) -> SensorsSpec:
        if len(set(self.channels)) != len(self.channels):
            raise ValueError(f"channels: each channel once, got {self.channels}")
        return self


class EstimatorSpec(BaseModel):
    """``[estimator]``: what stands between the sensors and the controller (``quadsim.estimators``): ``kind``, a
    built-in estimator's name, a plugin's, or an import path (``mine.py:Filter``), and its options beside it."""

    model_config = ConfigDict(strict=True, extra="allow", frozen=True, allow_inf_nan=False)
    kind: Annotated[str, Field(min_length=1)] = "measured"
    """the estimator: ``measured`` (each channel's latest reading, the default), ``predicted``, a plugin's or an
    import path"""

    @property
    def options(self) -> dict[str, Any]:
        """The estimator's options, as written beside ``kind``."""
        return dict(self.model_extra or {})


class LimitsSpec(BaseModel):
    """``[limits]``: the flight envelope. A flight that leaves it ends ``lost`` (a failure, like a crash), checked
    every ``quadsim.sim.endings.RUNAWAY_CHECK_EVERY`` samples: a vehicle hundreds of metres from its reference is
    not a completed flight."""

    model_config = _STRICT
    max_position_error: Annotated[float, Field(gt=0.0, le=1.0e4)] = 5.0
    """m: the largest distance from the reference, over its referenced position axes (x, y, z)"""
    max_speed: Annotated[float, Field(gt=0.0, le=1.0e3)] = 20.0
    """m/s: the largest speed (the norm of the velocity, world frame)"""


class InitialSpec(BaseModel):
    """``[initial]``: where the vehicle starts relative to the reference at t = 0."""

    model_config = _STRICT
    position_offset: Vector3 = [0.0, 0.0, 0.0]
    """m"""
    velocity: Vector3 = [0.0, 0.0, 0.0]
    """m/s, world frame"""
    attitude_offset: Vector3 = [0.0, 0.0, 0.0]
    """(phi, theta, psi) in rad"""


class BatterySpec(BaseModel):
    """``[battery]``: a lithium-polymer pack the rotors draw from (``quadsim.vehicle.battery``); none by default."""

    model_config = _STRICT
    cells: Annotated[int, Field(ge=1, le=14)]
    """cells in series"""
    capacity: Annotated[float, Field(gt=0.0, le=1000.0)]
    """A h"""
    resistance: Annotated[float, Field(ge=0.0, le=10.0)]
    """ohm, the pack's internal resistance"""
    initial_soc: Annotated[float, Field(gt=0.0, le=1.0)] = 1.0
    """state of charge at take-off, 0..1"""
    efficiency: Annotated[float, Field(gt=0.0, le=1.0)] = 0.5
    """ideal rotor power (momentum theory) over the electrical power drawn: the rotors' figure of merit times the
    motors' and ESCs' efficiency (0.5: about 0.6 x 0.8, typical of small rotors; set your vehicle's)"""


class FaultSpec(BaseModel):
    """``[[faults]]``: from time ``t`` on, one rotor delivers a fraction of what it is commanded, or holds the
    thrust it had (``quadsim.sim.faults``)."""

    model_config = _STRICT
    t: Time
    """s, when the fault starts (from the first sample at or after it)"""
    rotor: Annotated[int, Field(ge=1, le=4)]
    """which rotor, 1-4 (the vehicle file's rotor1..rotor4)"""
    effectiveness: Annotated[float, Field(ge=0.0, le=1.0)] | None = None
    """the fraction of its commanded thrust (and of its yaw torque) the rotor still delivers: 0 is a lost rotor"""
    stuck: bool = False
    """true: the rotor holds the thrust it was commanded at t, whatever it is asked for after"""

    @model_validator(mode="after")
    def _one_kind(self) -> FaultSpec:
        if (self.effectiveness is None) == (not self.stuck):
            raise ValueError("a fault is either effectiveness = a fraction in [0, 1] or stuck = true (one of them)")
        return self


class Scenario(BaseModel):
    """A whole scenario file."""

    model_config = _STRICT
    name: Annotated[str, Field(min_length=1, max_length=MAX_NAME_LENGTH, pattern=r"^[^\x00-\x1f\x7f]*$")] | None = None
    """the scenario's name in tables, plots and default folder names (one line, at most 100 characters)"""
    duration: Annotated[float, Field(gt=0.0, le=MAX_DURATION)]
    """s of simulated flight."""
    seed: Annotated[int, Field(ge=0)] = 0
    vehicle: VehicleSpec = VehicleSpec()
    plant: PlantSpec = PlantSpec()
    controller: ControllerSpec = ControllerSpec()
    reference: ReferenceSpec
    wind: WindSpec = WindSpec()
    noise: NoiseSpec = NoiseSpec()
    sensors: SensorsSpec = SensorsSpec()
    estimator: EstimatorSpec = EstimatorSpec()
    initial: InitialSpec = InitialSpec()
    limits: LimitsSpec = LimitsSpec()
    aero: AeroSpec | None = None
    """rotor and frame aerodynamics; none by default"""
    faults: list[FaultSpec] = []
    """rotor faults, each from its time on; none by default"""
    battery: BatterySpec | None = None
    """the pack the rotors draw from; none by default (the rotors' thrust limit holds for the whole flight)"""
    source: Annotated[Path | None, Field(exclude=True)] = None
    """The file it was read from (not a TOML key)."""

    @model_validator(mode="after")
    def _air_needs_aerodynamics(self) -> Scenario:
        moving = any(v != 0.0 for v in self.wind.velocity) or self.wind.turbulence is not None
        if moving and self.aero is None:
            raise ValueError("wind.velocity and wind.turbulence move the air, which acts on the vehicle through its "
                             "aerodynamics: add them (aero = \"hummingbird\", or an [aero] table), or give the "
                             "wind as wind.force")
        return self

    @model_validator(mode="after")
    def _faults_in_the_flight(self) -> Scenario:
        seen: dict[tuple[int, float], int] = {}
        for i, fault in enumerate(self.faults):
            if fault.t >= self.duration:
                raise ValueError(f"faults[{i}].t: {fault.t:g} s is not before the end of the flight "
                                 f"(duration = {self.duration:g} s)")
            first = seen.setdefault((fault.rotor, fault.t), i)
            if first != i:
                raise ValueError(f"faults[{i}]: rotor {fault.rotor} already has a fault at t = {fault.t:g} s "
                                 f"(faults[{first}]); give one per rotor and time")
        return self

    @property
    def title(self) -> str:
        """The scenario's name: its ``name`` key, else its file's stem (control characters of a file name shown as
        ``?``)."""
        return self.name or (re.sub(r"[\x00-\x1f\x7f]", "?", self.source.stem) if self.source else "scenario")

    @property
    def where(self) -> str:
        """Where the scenario came from, as errors and warnings name it: its file, or ``<scenario>``."""
        return str(self.source or "<scenario>")

    @property
    def base_dir(self) -> Path:
        return self.source.parent if self.source else Path.cwd()

    def with_overrides(self, **sections: Any) -> Scenario:
        """A copy with keys of some sections replaced (a table's keys, ``plant={"kind": "linear"}``) or top-level
        keys set (``duration=5.0``, ``seed=3``), validated like the file."""
        data = self.model_dump()
        for section, values in sections.items():
            if isinstance(data.get(section), dict) and isinstance(values, dict):
                data[section].update(values)
            else:
                data[section] = values
        return _validate(data, self.source)

    def rotated(self, angle: float) -> Scenario:
        """The same scenario turned by ``angle`` (rad) about the world's vertical axis through the origin.

        Waypoint positions, the figure-eight, the wind and the initial offsets are rotated and every yaw target is
        offset by ``angle``; roll and pitch targets are the vehicle's own and stay. The vehicle's dynamics do not
        depend on its heading, so a controller that respects that symmetry flies the rotated scenario exactly as
        the original (the tests hold every controller to it).

        Raises ValueError when the rotation cannot be written as a scenario: a waypoint names x without y (or y
        without x), so that the two axes are interpolated through different times, or no waypoint names psi, so
        that there is no heading to offset.
        """
        c, s = math.cos(angle), math.sin(angle)

        def turn(v: list[float]) -> list[float]:
            return [c * v[0] - s * v[1], s * v[0] + c * v[1], v[2]]

        data = self.model_dump()
        waypoints = data["reference"]["waypoints"]
        if not any(w["psi"] is not None for w in waypoints):
            raise ValueError("no waypoint names psi: the scenario has no heading to turn")
        for i, w in enumerate(waypoints):
            if (w["x"] is None) != (w["y"] is None):
                raise ValueError(f"reference.waypoints[{i}] names only one of x and y; a rotation mixes them")
            if w["x"] is not None:
                w["x"], w["y"], _ = turn([w["x"], w["y"], 0.0])
            if w["psi"] is not None:
                w["psi"] += angle
        if data["reference"]["figure_eight"] is not None:
            data["reference"]["figure_eight"]["rotation"] += angle
        wind = data["wind"]
        wind["force"] = turn(wind["force"])
        wind["velocity"] = turn(wind["velocity"])
        for gust in wind["gusts"]:
            gust["force"] = turn(gust["force"])
        initial = data["initial"]
        initial["position_offset"], initial["velocity"] = turn(initial["position_offset"]), turn(initial["velocity"])
        return _validate(data, self.source)


def available_scenarios() -> dict[str, Path]:
    """Shipped scenarios by name."""
    return {p.stem: p for p in sorted(scenarios_dir().glob("*.toml"))}


def resolve_scenario(name_or_path: str) -> Path:
    """A scenario file from a path, or a shipped scenario's name (``thesis``)."""
    return resolve_named_file(name_or_path, "scenario", available_scenarios(), "quadsim scenarios")


def load_scenario(name_or_path: str | Path) -> Scenario:
    """Read and validate a scenario; any problem is a one-line ``UserError`` naming the file and key."""
    path = resolve_scenario(str(name_or_path))
    return _validate(read_toml(path), path)


def _validate(data: dict[str, Any], path: Path | None) -> Scenario:
    try:
        return Scenario.model_validate({**data, "source": path})
    except ValidationError as exc:
        raise UserError(describe_error(exc, Scenario, str(path or "<scenario>"))) from None
