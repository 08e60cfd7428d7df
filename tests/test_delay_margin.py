"""The delay margin (quadsim.batch.delay_margin): each design's small-signal law is the controller's own to first
order; the closed loop over one update is the loop stepped by hand; at whole updates of latency its spectral radius
is python-control's (an implementation we did not write) for the same plant, delay and law; and on the linear plant
the margin flown through quadsim's own loop and delay line is the computed one, to the step.
"""

from __future__ import annotations

import numpy as np
import pytest
from helpers import assert_law_is_first_order

from quadsim.batch import delay_margin as D
from quadsim.controllers import registry
from quadsim.sim.flight import prepare_flight
from quadsim.sim.loop import fly
from quadsim.sim.status import Status
from quadsim.vehicle import state as S


@pytest.fixture
def trial():
    """Made for each test (it costs a scenario's validation): a change to it fails every test that flies it."""
    return D.hover_trial()


@pytest.fixture(scope="module")
def flights():
    return {c: prepare_flight(D.hover_trial(), c, "linear") for c in registry.names()}


@pytest.fixture(scope="module")
def loops(flights):
    return {c: D.HoverLoop.of(f) for c, f in flights.items()}


@pytest.mark.parametrize("controller", registry.names())
def test_the_linear_law_is_the_controllers_own_to_first_order(trial, controller):
    """The controller's own update (not its matrices) fed small deviations from hover: what the law says differs by
    second-order terms only (a hundredth of the input, a ten-thousandth of the difference)."""
    flight = prepare_flight(trial, controller, "linear")
    law = flight.controller.linear_law()
    hover = flight.reference_samples().x[0]
    assert hover[S.Z] == 1.0 and not hover[[S.X, S.Y, S.PSI]].any()
    assert_law_is_first_order(flight, law)


@pytest.mark.parametrize("d", [0, 3, 5, 7, 12, 23])
def test_the_update_map_is_the_loop_stepped_by_hand(loops, d):
    """model 5 (a law with a state of its own) at 100 Hz (N = 5 physics steps): the map z_j -> z_j+1 against the
    plant stepped one physics step at a time with a list of past states as its delay line."""
    flight_loop = loops["model3"]
    law5 = loops["model5"].law
    loop = D.HoverLoop(law5, flight_loop.every, flight_loop.Ad, flight_loop.Gd)
    N, n, ns = loop.every, loop.Ad.shape[0], law5.A.shape[0]
    p = -(-d // N)
    rng = np.random.default_rng(d)
    history = [rng.normal(0.0, 0.05, n)]
    s = rng.normal(0.0, 0.01, ns)
    wrenches, states = [], []
    for j in range(p + 6):
        states.append(s.copy())
        reading = history[max(j * N - d, 0)][:S.NX]
        w = law5.C @ s + law5.D @ reading
        s = law5.A @ s + law5.B @ reading
        wrenches.append(w)
        for _ in range(N):
            history.append(loop.Ad @ history[-1] + loop.Gd @ w)

    def z(j: int) -> np.ndarray:
        parts = [history[(j - i) * N] for i in range(p + 1)] + [wrenches[j - 1 - i] for i in range(p)]
        return np.concatenate(parts + [states[j]])

    T = loop.update_map(d)
    for j in range(p + 1, p + 5):  # every part of z defined by the flight itself
        assert np.allclose(T @ z(j), z(j + 1), rtol=0.0, atol=1e-12)


@pytest.mark.parametrize("controller, updates", [("model3", 0), ("model3", 2), ("model5", 0), ("model5", 1),
                                                 ("mpc", 3)])
def test_at_whole_updates_the_radius_is_python_controls(flights, loops, controller, updates):
    """At a latency of whole control periods the loop is an ordinary discrete one: python-control samples the
    plant (its own ZOH), puts a delay of that many periods on its output and closes the loop with the law."""
    import control

    flight, loop = flights[controller], loops[controller]
    law = loop.law
    A, B = flight.plant.matrices()  # continuous; the wrench through the nominal mixer
    Bw = B @ np.linalg.inv(flight.mixer.matrix)
    period = 1.0 / flight.rate_hz
    plant = control.c2d(control.ss(A, Bw, np.eye(A.shape[0])[:S.NX], np.zeros((S.NX, 4))), period, method="zoh")
    k = updates
    if k:
        shift = np.zeros((S.NX * k, S.NX * k))
        shift[S.NX:, :-S.NX] = np.eye(S.NX * (k - 1))
        into = np.zeros((S.NX * k, S.NX))
        into[:S.NX] = np.eye(S.NX)
        out = np.zeros((S.NX, S.NX * k))
        out[:, -S.NX:] = np.eye(S.NX)
        delay = control.ss(shift, into, out, np.zeros((S.NX, S.NX)), period)
        plant = control.series(plant, delay)
    if law.A.shape[0]:
        gain = control.ss(law.A, law.B, law.C, law.D, period)
    else:
        gain = control.ss([], [], [], law.D, period)
    closed = control.feedback(plant, gain, sign=1)
    expected = np.abs(control.poles(closed)).max()
    assert loop.radius(updates * loop.every) == pytest.approx(expected, rel=1e-7)


@pytest.mark.parametrize("threshold", [0, 1, 2, 7, 8, 9, 40, 99, 100])
@pytest.mark.parametrize("guess", [0, 8, 41, 300])
def test_the_search_finds_the_last_passing_step(threshold, guess):
    asked = []

    def test(d: int) -> bool:
        asked.append(d)
        return d <= threshold

    assert D.last_true(test, 100, guess) == threshold
    assert len(asked) == len(set(asked))  # nothing flown twice
    if guess == threshold < 100:
        assert sorted(asked) == [threshold, threshold + 1]  # a right guess: two flights
    assert D.last_true(lambda d: False, 100, guess) is None
    assert D.last_true(lambda d: True, 100, guess) == 100


def test_the_trial_starts_off_and_holds_its_hover(trial):
    run = fly(prepare_flight(trial, "model3", "linear"))
    assert run.status is Status.COMPLETED and run.t[-1] == pytest.approx(D.TRIAL_S - run.sample_dt)
    assert run.x[0, S.POSITION] == pytest.approx([0.1, 0.1, 1.1]) and run.x[0, S.PSI] == pytest.approx(0.1)
    assert np.allclose(run.x_ref[:, S.POSITION], [0.0, 0.0, 1.0])
    assert D.hover_flies(run)
    late = D.late(trial, 7)
    assert late.sensors.latency == pytest.approx(0.014) and late.duration == trial.duration


@pytest.mark.extended
@pytest.mark.parametrize("controller", registry.names())
def test_on_the_linear_plant_the_flown_margin_is_the_computed_one(trial, loops, controller):
    """The computed margin (eigenvalues) against quadsim's loop and delay line: the last latency that flies is the
    computed one, and one step beyond the loop grows. The MPC's constraints hold that growth to a bounded
    oscillation the criterion counts as flying: beyond its margin it never settles."""
    loop = loops[controller]
    computed = D.computed_margin(loop)
    assert computed is not None and 5 <= computed <= 30  # 10 to 60 ms: a few of the fast designs' periods
    assert loop.radius(computed) < 1.0 < loop.radius(computed + 1)
    flown = D.flown_margin(trial, controller, "linear", guess=computed)
    if controller != "mpc":
        assert flown == computed
        return
    assert flown >= computed
    beyond = fly(prepare_flight(D.late(trial, computed + 1), controller, "linear"))
    error = np.linalg.norm(beyond.x[:, S.POSITION] - beyond.x_ref[:, S.POSITION], axis=1)
    assert beyond.status is Status.COMPLETED and error[beyond.t > D.TRIAL_S - D.WINDOW_S].max() > 1e-3
    within = fly(prepare_flight(D.late(trial, computed), controller, "linear"))
    error = np.linalg.norm(within.x[:, S.POSITION] - within.x_ref[:, S.POSITION], axis=1)
    assert error[within.t > D.TRIAL_S - D.WINDOW_S].max() < 1e-6


@pytest.mark.extended
def test_the_figure_eights_margin_is_the_last_latency_within_twice_the_error(monkeypatch):
    """figure8_fast's margin (model 1 on the nonlinear plant, its first 6 s, where the error criterion binds before
    the loop's stability does): at it the flight completes within twice its RMSE without latency, one physics step
    beyond it completes outside; every flight of the search is of the design and plant asked for, three from the
    right guess (the one without latency among them). On the linear plant, which tracks to a hundredth of a
    millimetre, one step of latency already doubles the error: the margin is 0."""
    from quadsim.outputs import metrics as M
    from quadsim.scenario import load_scenario

    eight = load_scenario("figure8_fast").with_overrides(duration=6.0)
    flown = []
    real = D.fly

    def spy(flight):
        flown.append((flight.controller_name, flight.plant.kind))
        return real(flight)

    monkeypatch.setattr(D, "fly", spy)
    margin = D.figure_eight_margin(eight, "model1", "nonlinear", guess=10)
    assert margin == 10 and flown == [("model1", "nonlinear")] * 3
    monkeypatch.undo()
    on_time = M.rmse(fly(prepare_flight(eight, "model1", "nonlinear")))["position"]
    at = fly(prepare_flight(D.late(eight, margin), "model1", "nonlinear"))
    beyond = fly(prepare_flight(D.late(eight, margin + 1), "model1", "nonlinear"))
    assert at.status is Status.COMPLETED and M.rmse(at)["position"] <= 2.0 * on_time
    assert beyond.status is Status.COMPLETED and M.rmse(beyond)["position"] > 2.0 * on_time
    assert D.figure_eight_margin(eight, "model3", "linear") == 0


def test_the_hover_criterion_compares_the_first_and_the_last_twenty_seconds():
    """decision 2 on made-up flights (0.1 s samples from 0 to 119.9 s, the reference at 1 m): the windows are
    [0, 20) and the last sample's 20 s, the error is the distance to the reference, and a tie does not fly."""
    from types import SimpleNamespace

    t = np.arange(1200) * 0.1
    x_ref = np.zeros((1200, S.NX))
    x_ref[:, S.Z] = 1.0

    def flies(first: float, last: float, spikes=()) -> bool:
        x = x_ref.copy()
        x[t < 60.0, S.Z] -= first  # below the reference early
        x[t >= 60.0, S.Z] += last  # above it late
        for at, size in spikes:
            x[np.isclose(t, at), S.Z] = 1.0 + size
        return D.hover_flies(SimpleNamespace(status=Status.COMPLETED, t=t, x=x, x_ref=x_ref))

    assert flies(0.1, 0.05) and not flies(0.05, 0.1)
    assert not flies(0.125, 0.125)  # a tie (exact in binary): not below
    assert not flies(0.05, 0.08, spikes=[(20.0, 1.0)])  # 20 s is not in the first window
    assert flies(0.05, 0.01, spikes=[(19.9, 1.0)])  # 19.9 s is
    assert not flies(0.1, 0.05, spikes=[(t[-1] - 20.0, 0.5)])  # the last window starts 20 s before the last sample
    assert flies(0.1, 0.05, spikes=[(t[-1] - 20.1, 0.5)])  # ... and not a sample earlier
    assert not D.hover_flies(SimpleNamespace(status=Status.LOST, t=t, x=x_ref, x_ref=x_ref))


def test_the_trial_keeps_what_its_base_says_of_the_vehicle_and_the_plant():
    from quadsim.scenario import load_scenario

    base = load_scenario("hover").with_overrides(plant={"physics_dt": 0.001}, vehicle={"model": "crazyflie"})
    trial = D.hover_trial(base)
    assert trial.plant.physics_dt == 0.001 and trial.vehicle.model == "crazyflie"
    assert trial.duration == D.TRIAL_S and trial.initial.velocity == [0.0, 0.0, 0.0]
    assert trial.initial.attitude_offset == [0.0, 0.0, D.OFFSET_YAW]


def test_a_law_that_is_not_known_has_no_computed_margin(trial):
    """An open loop, a plain object with ``update`` and a Controller that does not say its law: no loop to compute
    (the margin is then only flown); a flight on another plant than the linear one is refused, naming it."""
    from quadsim.controllers.base import Controller
    from quadsim.sim.flight import build_flight
    from quadsim.sim.plan import FlightRequest, plan_open_loop

    class Hover(Controller):
        def __init__(self, ctx):
            pass

        def update(self, j, t, y):
            return np.array([self.reference.u[j][0], 0.0, 0.0, 0.0])

    class Plain:
        def update(self, j, t, y):
            return np.zeros(4)

    assert D.HoverLoop.of(build_flight(plan_open_loop(FlightRequest(trial, plant="linear")))) is None
    assert D.HoverLoop.of(prepare_flight(trial, Hover, "linear")) is None
    assert D.HoverLoop.of(prepare_flight(trial, Plain(), "linear")) is None
    with pytest.raises(ValueError, match="^the computed delay margin is of the linear plant, not nonlinear$"):
        D.HoverLoop.of(prepare_flight(trial, "model3", "nonlinear"))


def test_the_flown_margin_flies_the_plant_and_latencies_it_is_asked_for(trial, loops, monkeypatch):
    """Every flight of the search is on the plant asked for, at the latency it reports; from the right guess it
    takes two flights, from a low one it climbs past the guess to the same answer."""
    flown = []
    real = D.fly

    def spy(flight):
        run = real(flight)
        flown.append((flight.plant.kind, round(flight.scenario.sensors.latency / flight.scenario.plant.physics_dt)))
        return run

    monkeypatch.setattr(D, "fly", spy)
    heard = []
    margin = D.computed_margin(loops["model4"])
    assert D.flown_margin(trial, "model4", "linear", guess=margin, on_flight=lambda d, f: heard.append((d, f))) \
        == margin
    assert flown == [("linear", margin), ("linear", margin + 1)]
    assert heard == [(margin, True), (margin + 1, False)]
    flown.clear()
    assert D.flown_margin(trial, "model4", "nonlinear", guess=margin - 3) == margin
    assert {kind for kind, _ in flown} == {"nonlinear"} and flown[0] == ("nonlinear", margin - 3)


def test_a_passing_step_already_known_is_not_tested_again():
    asked = []
    assert D.last_true(lambda d: asked.append(d) or d <= 5, 100, guess=0, known_true=0) == 5
    assert 0 not in asked
    asked.clear()
    assert D.last_true(lambda d: asked.append(d) or d <= 5, 100, guess=3, known_true=3) == 5
    assert 3 not in asked
