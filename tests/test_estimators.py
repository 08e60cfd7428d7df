"""The estimator stage (quadsim.estimators): what reaches it, when, and what the controller is handed.

Independent sources: the recorded true states (the plant's own, MuJoCo's on the mujoco plant) for what a reading
must be, and the flight's noise draws as the pre-estimator loop used them (state plus that update's noise) for
the default estimator; benchmarks/flight_hashes.py checks every shipped flight to the bit against the code before
the stage.
"""

from __future__ import annotations

import dataclasses
from importlib.metadata import EntryPoint

import numpy as np
import pydantic
import pytest

import quadsim
from quadsim.errors import EstimatorError, UserError
from quadsim.estimators import registry
from quadsim.estimators.base import Estimator
from quadsim.estimators.measured import Measured
from quadsim.scenario import load_scenario
from quadsim.sim.flight import prepare_flight
from quadsim.sim.loop import fly
from quadsim.sim.status import Status
from quadsim.vehicle import state as S
from tests.helpers import cli


class Recorder(Measured):
    """The default estimator, keeping a log of every call it gets."""

    def __init__(self, ctx):
        super().__init__(ctx)
        self.ctx, self.calls = ctx, []

    def reset(self, x0):
        self.calls.append(("reset", 0.0, None, x0.copy()))
        super().reset(x0)

    def fix(self, t, channel, value):
        self.calls.append(("fix", t, channel, np.array(value)))
        super().fix(t, channel, value)

    def estimate(self, j, t, pending):
        self.calls.append(("estimate", t, j, [(ti, th.copy()) for ti, th in pending]))
        return super().estimate(j, t, pending)


def test_the_default_hands_the_controller_the_state_plus_that_updates_noise():
    """What the loop did before the stage: y = x + the update's own noise row (NaN where no channel)."""
    scenario = load_scenario("noisy").with_overrides(duration=2.0,
                                                     sensors={"channels": ["position", "attitude", "rate"]})
    flight = prepare_flight(scenario, "mpc", "nonlinear")
    assert flight.estimator_name == "measured" and type(flight.estimator) is Measured
    run = fly(flight)
    rows = run.update_rows
    expected = run.x[rows] + flight.noise[: len(rows)]
    np.testing.assert_array_equal(run.y[rows], expected)
    assert np.isnan(run.y[rows][:, S.VELOCITY]).all() and np.isfinite(run.y[rows][:, S.POSITION]).all()


def test_the_calls_come_in_the_contracts_order_and_a_late_fix_says_when_it_was_taken():
    """reset, then every channel's first reading at t = 0, then at each update its readings before its estimate;
    a position fix read at 50 Hz and 10 ms late is the true position at the time it names (noiseless), and it
    arrives 10 ms after that time."""
    scenario = load_scenario("hover").with_overrides(
        duration=0.2, sensors={"position": {"rate": 50.0, "latency": 0.01}},
        initial={"velocity": [0.3, -0.2, 0.1]})
    flight = prepare_flight(scenario, "model3", "nonlinear", estimator="tests.test_estimators:Recorder")
    calls = flight.estimator.calls
    run = fly(flight)
    assert run.status is Status.COMPLETED
    assert calls[0][0] == "reset" and np.array_equal(calls[0][3], flight.x0)
    assert [c[:3] for c in calls[1:5]] == [("fix", 0.0, ch) for ch in S.ALL_CHANNELS]
    assert calls[5][0] == "estimate" and calls[5][2] == 0
    positions = [c for c in calls if c[0] == "fix" and c[2] == "position"]
    taken = [c[1] for c in positions]
    np.testing.assert_allclose(taken, np.arange(len(taken)) * 0.02, atol=1e-12)  # every 20 ms, from 0
    for _, t, _, value in positions:
        k = round(t / run.sample_dt)
        np.testing.assert_array_equal(value, run.x[k, S.POSITION])  # the truth at the time it names
    # delivered 10 ms late: between the estimates of the updates before and at t + 10 ms
    order = [c[:3] if c[0] == "fix" else c[:2] for c in calls[1:]]
    for t in taken[1:]:
        at = order.index(("fix", t, "position"))
        before = [c[1] for c in order[:at] if c[0] == "estimate"]
        after = [c[1] for c in order[at:] if c[0] == "estimate"]
        assert before[-1] < t + 0.01 - 1e-9 and after[0] == pytest.approx(t + 0.01, abs=1e-12)


def test_pending_holds_the_commands_in_flight_as_the_mixer_clipped_them():
    """With a 30 ms command delay, the estimate at t is given the commands issued at t - 30 ms and later (as
    recorded: the thrusts that took effect 30 ms after each), oldest first."""
    scenario = load_scenario("hover").with_overrides(duration=0.3, controller={"delay": 0.03},
                                                     initial={"velocity": [0.3, 0.0, 0.0]})
    flight = prepare_flight(scenario, "model3", "nonlinear", estimator="tests.test_estimators:Recorder")
    run = fly(flight)
    estimates = [c for c in flight.estimator.calls if c[0] == "estimate"]
    ahead = round(0.03 / run.sample_dt)
    for _, t, _, pending in estimates[5:]:
        issued = [ti for ti, _ in pending]
        assert issued == sorted(issued) and issued[-1] == pytest.approx(t - 0.01)  # every earlier update's
        assert issued[0] <= t - 0.03 + 1e-9  # back to the one in effect now
        for ti, thrusts in pending:
            k = round(ti / run.sample_dt) + ahead
            if k < run.samples:
                np.testing.assert_array_equal(thrusts, run.thrust[k])  # what took effect, as recorded


class Stale(Estimator):
    """Hands on the first reading of each channel, forever."""

    def __init__(self, ctx):
        self.y = np.full(S.NX, np.nan)

    def fix(self, t, channel, value):
        if t == 0.0:
            self.y[S.CHANNELS[channel]] = value

    def estimate(self, j, t, pending):
        return self.y


def test_what_the_estimator_hands_on_is_what_the_controller_flies_on():
    """An estimator stuck on t = 0 makes model 3 fly blind: it sees 0.3 m/s forward and a level vehicle forever, so
    it pitches back without end and tips over; on the default it flies back to the hover point."""
    scenario = load_scenario("hover").with_overrides(duration=3.0, initial={"velocity": [0.3, 0.0, 0.0]})
    blind = fly(prepare_flight(scenario, "model3", "linear", estimator="tests.test_estimators:Stale"))
    seeing = fly(prepare_flight(scenario, "model3", "linear"))
    np.testing.assert_array_equal(blind.y[blind.update_rows], np.broadcast_to(blind.x[0], (len(blind.update_rows),
                                                                                           S.NX)))
    assert blind.status is Status.CRASHED and "tilted past 90 degrees" in blind.reason and blind.x[-1, S.THETA] < 0
    assert seeing.status is Status.COMPLETED and abs(seeing.x[-1, S.X]) < 0.01


def test_the_predicted_estimator_flies_by_name_from_the_scenario():
    scenario = load_scenario("hover").with_overrides(duration=1.0, sensors={"latency": 0.02},
                                                     estimator={"kind": "predicted"})
    flight = prepare_flight(scenario, "model3", "linear")
    assert flight.estimator_name == "predicted" and flight.estimator_source == "built-in"
    assert fly(flight).status is Status.COMPLETED


class Broken(Measured):
    def estimate(self, j, t, pending):
        if j == 3:
            raise RuntimeError("covariance lost its symmetry")
        return super().estimate(j, t, pending)


class Short(Measured):
    def estimate(self, j, t, pending):
        return np.zeros(6)


def test_an_estimator_that_breaks_its_contract_is_named_with_the_call_and_the_time():
    scenario = load_scenario("hover").with_overrides(duration=1.0)
    with pytest.raises(EstimatorError, match=r"^estimator tests.test_estimators:Broken raised RuntimeError in "
                                             r"estimate at update 3 \(t = 0.030 s\): covariance lost its symmetry$"):
        fly(prepare_flight(scenario, "model3", "linear", estimator="tests.test_estimators:Broken"))
    with pytest.raises(EstimatorError, match=r"^estimator tests.test_estimators:Short returned an array of shape "
                                             r"\(6,\) at update 0 \(t = 0.000 s\); expected the 12-state"):
        fly(prepare_flight(scenario, "model3", "linear", estimator="tests.test_estimators:Short"))


def test_bad_estimators_are_refused_in_one_line_naming_the_flag_or_the_key(tmp_path):
    hover = load_scenario("hover")
    with pytest.raises(UserError, match=r"^estimator: unknown estimator 'predictd' \(did you mean 'predicted'\?\); "
                                        r"available: measured, predicted, ekf"):
        prepare_flight(hover, "model3", "linear", estimator="predictd")
    with pytest.raises(UserError, match=r"hover.toml: estimator.kind: unknown estimator 'kalman'"):
        prepare_flight(hover.with_overrides(estimator={"kind": "kalman"}), "model3", "linear")
    with pytest.raises(UserError, match=r"hover.toml: estimator.gain: unknown key \(measured takes no options\)$"):
        prepare_flight(hover.with_overrides(estimator={"gain": 2.0}), "model3", "linear")
    with pytest.raises(UserError, match=r"^estimator: estimator predicted: predicts the whole state: it needs all "
                                        r"four sensor channels$"):
        prepare_flight(hover.with_overrides(sensors={"channels": ["position", "attitude", "rate"]}), "mpc", "linear",
                       estimator="predicted")
    done = cli("run", "hover", "--estimator", "nope", "--out", tmp_path / "o")
    assert done.returncode == 2 and done.stderr.strip().splitlines() == [
        "quadsim: error: --estimator: unknown estimator 'nope'; available: measured, predicted, ekf; or an import path "
        "module:factory"]
    assert not (tmp_path / "o").exists()


def test_a_plugins_estimator_is_found_by_its_entry_point(monkeypatch):
    point = EntryPoint(name="mine", value="quadsim.estimators.measured:Measured", group=registry.ENTRY_POINT_GROUP)
    monkeypatch.setattr(registry, "_plugin_points", lambda: (point,))
    entry = registry.lookup("Mine")
    assert entry.factory is Measured and entry.source.startswith("plugin")
    assert registry.names() == ["measured", "predicted", "ekf", "mine"]
    broken = EntryPoint(name="gone", value="quadsim.no_such_module:Filter", group=registry.ENTRY_POINT_GROUP)
    monkeypatch.setattr(registry, "_plugin_points", lambda: (broken,))
    with pytest.raises(UserError, match=r"^estimator plugin 'gone' \(quadsim.no_such_module:Filter\) failed to "
                                        r"load: ModuleNotFoundError"):
        registry.lookup("gone")


def test_the_simulator_hands_its_caller_what_the_estimator_hands_on():
    scenario = load_scenario("hover").with_overrides(duration=0.5)
    sim = quadsim.Simulator(scenario, plant="linear", estimator="tests.test_estimators:Stale")
    first = sim.reset()
    y, _ = sim.step(wrench=[sim.params.hover_thrust + 0.5, 0.0, 0.0, 0.0])
    y, _ = sim.step(wrench=[sim.params.hover_thrust + 0.5, 0.0, 0.0, 0.0])
    assert np.array_equal(y, first)  # stuck on t = 0, whatever the vehicle did
    assert sim.stop().x[-1, S.ZDOT] > 0.0


class GainOptions(pydantic.BaseModel):
    model_config = pydantic.ConfigDict(extra="forbid")
    gain: float = 1.0


class Gained(Measured):
    """Each channel's latest reading, its options kept (a first line that is not the summary).

    More text."""

    options = GainOptions
    summary = "readings with a gain"
    provides = ("position", "velocity", "attitude", "rate")

    def __init__(self, ctx):
        super().__init__(ctx)
        self.gain = ctx.options.gain


@dataclasses.dataclass
class WindowOptions:
    window: int = 3


class Documented(Measured):
    """A docstring's first line is the summary when there is no ``summary``."""

    summary = None
    options = WindowOptions


def undocumented(ctx):
    return Measured(ctx)


NOT_A_FACTORY = 3


class OptionsNotAModel(Measured):
    options = {"gain": 1.0}


class ProvidesAString(Measured):
    provides = "position"


class ProvidesAnUnknownChannel(Measured):
    provides = ("position", "gps")


def raises_inside(ctx):
    raise RuntimeError("no calibration file")


def refuses_itself(ctx):
    raise UserError("needs an IMU")


def fails_its_design(ctx):
    raise ValueError("covariance not positive definite")


class Useless:
    def __repr__(self):
        return "<useless>"


def returns_nothing_useful(ctx):
    return Useless()


class OnlyFix:
    def fix(self, t, channel, value):
        pass

    def __repr__(self):
        return "<only fix>"


def returns_half(ctx):
    return OnlyFix()


def test_a_users_estimator_carries_its_options_summary_and_channels():
    """By import path: the factory's options type validates the scenario's keys and reaches it through the context,
    its ``summary`` (else its docstring's first line, else its name) names it, its ``provides`` are the channels its
    estimate fills."""
    entry = registry.lookup("tests.test_estimators:Gained")  # this file imported again, by its import path
    assert (entry.factory.__qualname__, entry.options.__qualname__, entry.summary, entry.source, entry.provides) == (
        "Gained", "GainOptions", "readings with a gain", "import path", ("position", "velocity", "attitude", "rate"))
    assert registry.option_names(entry) == ["gain"]
    assert registry.parse_options(entry, {"gain": 2.5}, "here.toml", "estimator.").gain == 2.5
    hover = load_scenario("hover").with_overrides(duration=0.2)
    flight = prepare_flight(hover.with_overrides(estimator={"kind": "tests.test_estimators:Gained", "gain": 2.5}),
                            "model3", "linear")
    assert type(flight.estimator).__qualname__ == "Gained" and flight.estimator.gain == 2.5
    documented = registry.lookup("tests.test_estimators:Documented")
    assert documented.summary == "A docstring's first line is the summary when there is no ``summary``."
    assert documented.options.__qualname__ == "WindowOptions" and documented.provides is None
    assert registry.lookup("tests.test_estimators:undocumented").summary == "tests.test_estimators:undocumented"


@pytest.mark.parametrize(("path", "message"), [
    ("NOT_A_FACTORY", "estimator 'tests.test_estimators:NOT_A_FACTORY' (import path) is 3, not a factory (a callable "
                      "taking an EstimatorContext, such as an Estimator subclass)"),
    ("OptionsNotAModel", "estimator 'tests.test_estimators:OptionsNotAModel' (import path): its options must be a "
                         "pydantic model or a dataclass, got {'gain': 1.0}"),
    ("ProvidesAString", "estimator 'tests.test_estimators:ProvidesAString' (import path): provides must name "
                        "channels of position, velocity, attitude, rate, got 'position'"),
    ("ProvidesAnUnknownChannel", "estimator 'tests.test_estimators:ProvidesAnUnknownChannel' (import path): provides "
                                 "must name channels of position, velocity, attitude, rate, got ('position', 'gps')"),
    ("", "estimator 'tests.test_estimators:': an import path is module:factory, e.g. mypkg.filters:Filter, or "
         "path/to/file.py:Filter"),
])
def test_a_malformed_estimator_is_refused_naming_what_is_wrong(path, message):
    with pytest.raises(UserError) as caught:
        registry.lookup(f"tests.test_estimators:{path}")
    assert str(caught.value) == message


@pytest.mark.parametrize(("factory", "message"), [
    (raises_inside, "here.toml: estimator.kind: its factory raised RuntimeError: no calibration file"),
    (refuses_itself, "here.toml: estimator.kind: needs an IMU"),
    (fails_its_design, "here.toml: estimator.kind: covariance not positive definite"),
    (returns_nothing_useful, "here.toml: estimator.kind: its factory returned <useless>, which has no fix(...) and "
                             "no estimate(...)"),
    (returns_half, "here.toml: estimator.kind: its factory returned <only fix>, which has no estimate(...)"),
])
def test_an_estimator_that_cannot_be_built_is_refused_in_one_line(factory, message):
    """What the factory says (a refusal, a failed design, another exception), or what its estimator lacks, in one
    line naming where the estimator came from; a built-in's own exception keeps its traceback (a bug of ours)."""
    from quadsim.estimators.base import EstimatorContext

    ctx = EstimatorContext(params=None, rate_hz=100.0, channels=(), delay=0.0, options=None)
    entry = registry.EstimatorEntry("mine", factory, None, "", "import path")
    with pytest.raises(UserError) as caught:
        registry.build(entry, ctx, "here.toml: estimator.kind")
    assert str(caught.value) == message
    if factory is raises_inside:
        with pytest.raises(RuntimeError, match="^no calibration file$"):
            registry.build(registry.EstimatorEntry("mine", factory, None, ""), ctx, "here")


def test_the_default_estimate_is_a_float_12_state_of_nan_until_a_channel_arrives():
    """What a user's subclass of ``Measured`` starts from: a float array (an object array of None would pass the
    loop's copies and break a user's arithmetic)."""
    from collections import deque

    from quadsim.estimators.base import nan_state

    assert nan_state().dtype == np.float64 and np.isnan(nan_state()).all()
    estimator = Measured()
    estimator.reset(np.zeros(S.NX))
    estimator.fix(0.0, "position", np.array([1.0, 2.0, 3.0]))
    y = estimator.estimate(0, 0.0, deque())
    assert y.dtype == np.float64 and y.shape == (S.NX,)
    assert y[S.POSITION].tolist() == [1.0, 2.0, 3.0] and np.isnan(np.delete(y, S.POSITION)).all()


def test_an_estimator_that_leaves_out_fix_or_estimate_says_which_when_called():
    class Lazy(Estimator):
        pass

    with pytest.raises(NotImplementedError, match=r"^Lazy must implement fix\(t, channel, value\)$"):
        Lazy().fix(0.0, "position", np.zeros(3))
    with pytest.raises(NotImplementedError, match=r"^Lazy must implement estimate\(j, t, pending\)$"):
        Lazy().estimate(0, 0.0, ())
