"""Scenario files: every shipped one flies; bad ones are refused with one line that names the file and key."""

from __future__ import annotations

import subprocess
import sys
import textwrap

import pytest

from quadsim.errors import UserError
from quadsim.scenario import available_scenarios, load_scenario
from quadsim.sim.flight import prepare_flight

GOOD = """
duration = 5.0
[reference]
waypoints = [ { t = 0.0, x = 0.0, z = 1.0 } ]
"""


def write(tmp_path, text, name="case.toml"):
    path = tmp_path / name
    path.write_text(textwrap.dedent(text))
    return path


def test_shipped_scenarios_load_and_prepare():
    shipped = available_scenarios()
    assert {"thesis", "hover", "step", "figure8", "gust", "payload", "noisy"} <= set(shipped)
    for name in shipped:
        flight = prepare_flight(load_scenario(name))
        assert flight.n_samples > 0


def test_a_minimal_file_gets_documented_defaults(tmp_path):
    sc = load_scenario(write(tmp_path, GOOD))
    assert sc.title == "case" and sc.seed == 0 and sc.plant.kind == "mujoco" and sc.plant.physics_dt == 0.002
    assert sc.controller.name == "model3" and sc.controller.rate is None and sc.vehicle.model == "hummingbird"


BAD = [
    ("duration = -1.0\n[reference]\nwaypoints = [{ t = 0.0 }]\n", "duration: must be greater than 0"),
    ("duration = 5.0\n[plant]\nmas_scale = 1.2\n[reference]\nwaypoints = [{ t = 0.0 }]\n",
     "plant.mas_scale: unknown key (did you mean 'mass_scale'?)"),
    ("duration = 5.0\n[plant]\nkind = 'mujoko'\n[reference]\nwaypoints = [{ t = 0.0 }]\n",
     "plant.kind: expected 'mujoco', 'nonlinear' or 'linear', got 'mujoko' (did you mean 'mujoco'?)"),
    ("duration = '5'\n[reference]\nwaypoints = [{ t = 0.0 }]\n", "duration: must be a valid number, got '5'"),
    ("duration = 5.0\n[reference]\nwaypoints = [{ t = 1.0 }, { t = 0.5, x = 1.0 }]\n", "t strictly increasing"),
    ("duration = 5.0\n[reference]\nwaypoints = [{ t = 0.0, x = nan }]\n", "reference.waypoints[0].x: must be a finite number"),
    ("duration = 5.0\n[reference]\nwaypoints = [{ t = 0.0, zz = 1.0 }]\n", "reference.waypoints[0].zz: unknown key (did you mean 'z'?)"),
    ("duration = 5.0\n", "reference: required key is missing"),
    ("duration = 5.0\n[wind]\nforce = [1.0, 0.0]\n[reference]\nwaypoints = [{ t = 0.0 }]\n", "wind.force: must have 3 items"),
    ("duration = 5.0\n[noise]\nposition = -0.1\n[reference]\nwaypoints = [{ t = 0.0 }]\n",
     "noise.position: must be greater than or equal to 0"),
    ("duration = 5.0\n[reference\nwaypoints = []\n", "invalid TOML"),
]


@pytest.mark.parametrize("text, message", BAD)
def test_bad_files_are_refused_with_the_key_named(tmp_path, text, message):
    path = write(tmp_path, text)
    with pytest.raises(UserError) as err:
        load_scenario(path)
    assert str(err.value).startswith(f"{path}: ") and message in str(err.value)
    assert "\n" not in str(err.value)


BAD_AT_PREPARE = [
    ("[controller]\nname = 'modle3'\n", "unknown controller 'modle3' (did you mean 'model3'?)"),
    ("[vehicle]\nmodel = 'blimp'\n", "vehicle.model: unknown vehicle model 'blimp'"),
    ("[controller]\nrate = 300.0\n", "controller rate 300 Hz is not a whole number of physics steps"),
    ("[controller.modle3]\nmax_position = 0.1\n", "controller.modle3: not a controller's option table (did you mean 'model3'?)"),
    ("[controller.model3]\nmax_positon = 0.1\n", "controller.model3.max_positon: unknown key (did you mean 'max_position'?)"),
    ("[controller.model3]\nmax_position = -0.1\n", "controller.model3.max_position: must be greater than 0"),
    ("[controller]\nhorizon = 3\n", "unknown key 'horizon' = 3"),
]


@pytest.mark.parametrize("extra, message", BAD_AT_PREPARE)
def test_bad_names_and_options_are_refused_before_flight(tmp_path, extra, message):
    with pytest.raises(UserError) as err:
        prepare_flight(load_scenario(write(tmp_path, GOOD + extra)))
    assert message in str(err.value) and str(tmp_path) in str(err.value)


@pytest.mark.slow
def test_cli_refuses_with_exit_2_and_one_line(tmp_path):
    path = write(tmp_path, GOOD.replace("duration = 5.0", "duration = 5.0\nseeed = 3"))
    proc = subprocess.run([sys.executable, "-m", "quadsim", "run", str(path), "--out", str(tmp_path / "out")],
                          capture_output=True, text=True, timeout=120)
    assert proc.returncode == 2
    assert proc.stderr.strip() == f"quadsim: error: {path}: seeed: unknown key (did you mean 'seed'?)"
    assert not (tmp_path / "out").exists()  # nothing written for a refused run
