"""Fuzzing the scenario loader: random and mutated documents are either valid or refused in one clean line."""

from __future__ import annotations

import copy
import tomllib

import pytest
from helpers import assert_clean_refusal
from hypothesis import HealthCheck, event, example, given, settings
from hypothesis import strategies as st

from quadsim.errors import UserError
from quadsim.scenario import _validate, available_scenarios, load_scenario
from quadsim.sim.flight import prepare_flight

SHIPPED = {name: tomllib.loads(path.read_text()) for name, path in available_scenarios().items()}

scalars = st.one_of(
    st.integers(min_value=-10**20, max_value=10**20),
    st.floats(allow_nan=True, allow_infinity=True),
    st.sampled_from([0, 1, -1, 0.0, 1e-12, 1e12, 1e300, -0.0, 0.5, 100.0]),
    st.text(max_size=12),
    st.booleans(),
    st.sampled_from(["mujoco", "linear", "model3", "mpc", "daqp", "smooth", "hummingbird", "step"]),
)
values = st.recursive(scalars, lambda inner: st.one_of(st.lists(inner, max_size=4),
                                                       st.dictionaries(st.text(max_size=8), inner, max_size=3)),
                      max_leaves=8)
KEYS = ["name", "duration", "seed", "vehicle", "plant", "controller", "reference", "wind", "noise", "initial",
        "model", "kind", "mass_scale", "thrust_scale", "motor_tau", "physics_dt", "integrator", "rate", "waypoints",
        "interpolation", "figure_eight", "period", "size", "cycles", "ramp", "start", "force", "gusts", "t", "x", "z",
        "phi", "position", "velocity", "attitude_offset", "model3", "mpc", "horizon", "solver", "max_position"]


def paths(doc, prefix=()):
    """Every (path, container) in a nested document."""
    yield prefix, doc
    if isinstance(doc, dict):
        for k, v in doc.items():
            yield from paths(v, prefix + (k,))
    elif isinstance(doc, list):
        for i, v in enumerate(doc):
            yield from paths(v, prefix + (i,))


def mutate(draw, doc, keys, new_values):
    """One to three random edits of a document: a key deleted, or a key or item set to a drawn value."""
    for _ in range(draw(st.integers(1, 3))):
        containers = [(p, c) for p, c in paths(doc) if isinstance(c, (dict, list))]
        _, target = draw(st.sampled_from(containers))
        if isinstance(target, dict):
            key = draw(st.one_of(st.sampled_from(sorted(target) or ["x"]), st.sampled_from(keys)))
            if draw(st.booleans()) and key in target:
                del target[key]
            else:
                target[key] = draw(new_values)
        elif target:
            target[draw(st.integers(0, len(target) - 1))] = draw(new_values)
    return doc


@st.composite
def mutated(draw):
    return mutate(draw, copy.deepcopy(SHIPPED[draw(st.sampled_from(sorted(SHIPPED)))]), KEYS, values)


def outcome(doc):
    """'valid' or the one-line error; anything else (a traceback) fails the test."""
    try:
        scenario = _validate(doc, None)
        prepare_flight(scenario)
        return "valid"
    except UserError as exc:
        text = str(exc)
        assert_clean_refusal(text, "<scenario>: ")
        return text


@pytest.mark.extended
@settings(max_examples=150, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(mutated())
def test_mutated_documents_are_valid_or_refused_cleanly(doc):
    outcome(doc)


@pytest.mark.extended
@settings(max_examples=150, deadline=None)
@given(st.text(max_size=200))
def test_random_text_is_refused_cleanly(tmp_path_factory, text):
    path = tmp_path_factory.mktemp("fuzz") / "random.toml"
    path.write_text(text, encoding="utf-8")
    try:
        load_scenario(path)
    except UserError as exc:
        assert_clean_refusal(str(exc), f"{path}: ")


@pytest.mark.parametrize("doc, message", [
    ({"duration": 1e9, "reference": {"waypoints": [{"t": 0}]}}, "duration: must be less than or equal to 36000"),
    ({"duration": 5, "plant": {"physics_dt": 1e-9}, "reference": {"waypoints": [{"t": 0}]}}, "plant.physics_dt"),
    ({"duration": 5, "controller": {"rate": 1e-300}, "reference": {"waypoints": [{"t": 0}]}}, "controller.rate"),
    ({"duration": 5, "reference": {"waypoints": [{"t": 0, "x": 1e300}]}}, "reference.waypoints[0].x"),
])
def test_values_beyond_what_a_flight_can_hold_are_refused(doc, message):
    assert message in outcome(doc)


# ------------------------------------------------------------------------------------------- sweep files
from quadsim.batch.sweep.plan import check_size, tasks  # noqa: E402
from quadsim.batch.sweep.spec import VARIABLE, available_sweeps, sweep_of  # noqa: E402

SWEEPS = {name: tomllib.loads(path.read_text()) for name, path in available_sweeps().items()}
SWEEP_KEYS = ["name", "scenario", "controllers", "plant", "samples", "seed", "vary", "distribution", "low", "high",
              "mean", "std", "count", "values", *VARIABLE]
magnitudes = st.one_of(st.floats(min_value=-1e300, max_value=1e300, allow_nan=False),
                       st.sampled_from([1e-300, -1e-300, 1e300, 1e308, 1.7e308, 0.0, -1.0, 2.0, 10000, 10**9]))


@st.composite
def mutated_sweep(draw):
    doc = copy.deepcopy(SWEEPS[draw(st.sampled_from(sorted(SWEEPS)))])
    return mutate(draw, doc, SWEEP_KEYS, st.one_of(values, magnitudes, st.lists(magnitudes, min_size=1, max_size=4)))


@pytest.mark.extended
@settings(max_examples=150, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(mutated_sweep())
def test_mutated_sweep_files_are_valid_or_refused_cleanly(tmp_path_factory, doc):
    """A sweep file is refused in one clean line, or loads, is sized without being listed, and (when small enough
    to list) has every sample either a scenario or a refusal of its own."""
    path = tmp_path_factory.mktemp("sweep") / "sweep.toml"
    try:
        sweep = sweep_of(doc, path)
        flights = check_size(sweep)
    except UserError as exc:
        assert_clean_refusal(str(exc))
        return
    if flights <= 2000:
        for task in tasks(sweep):
            assert task.scenario is not None or task.error


# ------------------------------------------------------------------------------------------- controller options
from quadsim.controllers import registry  # noqa: E402

moderate = st.builds(lambda e, m: m * 10.0**e, st.integers(-6, 6), st.floats(0.1, 10.0))
option_values = st.one_of(moderate, moderate, moderate, magnitudes, st.integers(min_value=1, max_value=1000),
                          st.integers(min_value=-10**12, max_value=10**12), st.booleans(),
                          st.sampled_from(["daqp", "osqp", "position", "velocity", "", "x"]),
                          st.lists(st.sampled_from(["position", "velocity", "attitude", "rate", "x"]), max_size=4))


@st.composite
def controller_options(draw):
    entry = draw(st.sampled_from(registry.BUILT_IN))
    names = registry.option_names(entry) or ["none"]
    keys = draw(st.lists(st.sampled_from(names), min_size=1, max_size=3, unique=True))
    if draw(st.integers(0, 9)) == 0:
        keys.append(draw(st.text(max_size=6)))  # now and then, a key that is not an option
    return entry.name, {k: draw(option_values) for k in keys}


@pytest.mark.extended
@settings(max_examples=120, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(controller_options())
@example(("model1", {"max_position": 1.0, "\n": 1.0}))  # an unknown key of a newline: one line, the key escaped
def test_random_controller_options_fly_or_are_refused_cleanly(case):
    """Random values across many orders of magnitude for every built-in controller's options: the only outcomes
    are a flight (which may crash: that is a result), or a one-line refusal naming the option or the design."""
    name, options = case
    scenario = load_scenario("hover").with_overrides(duration=0.3, plant={"kind": "linear"})
    try:
        flight = prepare_flight(scenario, name, options=options)
    except UserError as exc:
        assert_clean_refusal(str(exc))
        event("refused")
        return
    from quadsim.sim.loop import fly

    run = fly(flight)
    event(f"flown: {run.status.value}")
    assert run.status.value in ("completed", "crashed", "diverged")


def test_a_key_with_a_newline_is_named_on_one_line():
    """Found by the fuzzer: a key of a newline broke the one-line refusal."""
    text = outcome({"duration": 5.0, "reference": {"waypoints": [{"\n": 0, "t": 0.0}]}})
    assert "reference.waypoints[0].'\\n': unknown key" in text and "\n" not in text.splitlines()[0] + "x"
