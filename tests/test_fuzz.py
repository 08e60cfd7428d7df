"""Fuzzing the scenario loader: random and mutated documents are either valid or refused in one clean line."""

from __future__ import annotations

import copy
import tomllib

import pytest
from helpers import assert_clean_refusal
from hypothesis import HealthCheck, given, settings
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
    st.sampled_from(["mujoco", "linear", "model3", "mpc", "daqp", "smooth", "quadrotor_plus", "step"]),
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


@st.composite
def mutated(draw):
    doc = copy.deepcopy(SHIPPED[draw(st.sampled_from(sorted(SHIPPED)))])
    for _ in range(draw(st.integers(1, 3))):
        containers = [(p, c) for p, c in paths(doc) if isinstance(c, (dict, list))]
        _, target = draw(st.sampled_from(containers))
        if isinstance(target, dict):
            key = draw(st.one_of(st.sampled_from(sorted(target) or ["x"]), st.sampled_from(KEYS)))
            if draw(st.booleans()) and key in target:
                del target[key]
            else:
                target[key] = draw(values)
        elif target:
            target[draw(st.integers(0, len(target) - 1))] = draw(values)
    return doc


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


@settings(max_examples=150, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(mutated())
def test_mutated_documents_are_valid_or_refused_cleanly(doc):
    outcome(doc)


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
