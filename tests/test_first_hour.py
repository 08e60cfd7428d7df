"""What a newcomer trips on first (issue 27): a mistyped scenario file, an angle written in degrees, a controller
in the current folder."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest
from helpers import scenario_file

from quadsim.errors import UserError
from quadsim.scenario import available_scenarios, load_scenario
from quadsim.sim.flight import prepare_flight
from quadsim.sim.preflight import degree_like_angles

ROW = "{ t = 0.0, x = 0.0, y = 0.0, z = 1.0, psi = 0.0 }"


def test_a_mistyped_file_name_beside_the_file_is_suggested(tmp_path, monkeypatch):
    scenario_file(tmp_path, f"duration = 1.0\n[reference]\nwaypoints = [{ROW}]\n", "eight12.toml")
    monkeypatch.chdir(tmp_path)
    with pytest.raises(UserError, match=r"^eight12.tom: no such scenario file \(did you mean 'eight12.toml'\?\)$"):
        load_scenario("eight12.tom")
    with pytest.raises(UserError, match=r"^unknown scenario 'nothing.tom'; shipped: "):
        load_scenario("nothing.tom")


@pytest.mark.parametrize(("text", "key"), [
    (f"waypoints = [{ROW}, {{ t = 2.0, psi = 90 }}]", "reference.waypoints[1].psi = 90 reads like degrees"),
    (f"waypoints = [{ROW}, {{ t = 2.0, phi = 10 }}]", "reference.waypoints[1].phi = 10 reads like degrees"),
    (f"waypoints = [{ROW}]\n[reference.figure_eight]\nrotation = 45", "reference.figure_eight.rotation = 45 reads like degrees"),
])
def test_an_angle_that_reads_like_degrees_is_warned_about_naming_the_key(tmp_path, text, key):
    path = scenario_file(tmp_path, f"duration = 3.0\n[reference]\n{text}\n")
    warnings = prepare_flight(load_scenario(path), controller="model3", plant="linear").warnings
    assert any(w.startswith(f"{path}: {key}; angles are in radians") for w in warnings), warnings


def test_radians_and_the_shipped_scenarios_are_not_warned_about(tmp_path):
    path = scenario_file(tmp_path, f"duration = 3.0\n[reference]\nwaypoints = [{ROW}, {{ t = 2.0, psi = 1.5708 }}, "
                                   f"{{ t = 2.5, psi = 12.566 }}]\n")  # a quarter turn; two turns, not whole
    assert degree_like_angles(load_scenario(path)) == []
    for name in available_scenarios():
        assert degree_like_angles(load_scenario(name)) == [], name


def test_the_compare_table_leads_with_the_position_rmse():
    import numpy as np

    import quadsim

    result = quadsim.compare("figure8_fast", ["model3"], ["linear"], workers=1)
    header, _, row = result.table().splitlines()[:3]
    assert header.split()[2:5] == ["pos", "RMSE", "[m]"]
    run = result.runs[0]
    error = run.x[:, [0, 2, 4]] - run.x_ref[:, [0, 2, 4]]
    assert float(row.split()[2]) == pytest.approx(np.sqrt(np.mean(np.sum(error**2, axis=1))), rel=2e-3)


ALTITUDE = '''import quadsim
from quadsim import state as S


class Altitude(quadsim.Controller):
    def __init__(self, ctx):
        self.m, self.g = ctx.params.mass, ctx.params.gravity

    def update(self, j, t, y):
        r = self.reference.x[j]
        return [self.m * (self.g + 4.0 * (r[S.Z] - y[S.Z]) + 3.0 * (r[S.ZDOT] - y[S.ZDOT])), 0.0, 0.0, 0.0]
'''


@pytest.mark.xdist_group("pools")  # starts a pool or a cluster of its own (pyproject.toml's addopts)
@pytest.mark.slow
def test_a_plugin_flies_from_its_own_folder_by_module_and_by_file(tmp_path):
    """The installed ``quadsim`` command (not ``python -m``, which puts the folder on sys.path itself), run in the
    folder that holds alt.py: ``alt:Altitude`` and ``alt.py:Altitude`` fly, in a compare's two workers too."""
    (tmp_path / "alt.py").write_text(ALTITUDE)
    command = str(Path(sys.executable).with_name("quadsim"))
    done = subprocess.run([command, "compare", "hover", "--controllers", "alt:Altitude,./alt.py:Altitude",
                           "--plants", "mujoco", "--workers", "2", "--json", "--out", "out"], cwd=tmp_path,
                          capture_output=True, text=True, timeout=300)
    assert done.returncode == 0, done.stderr
    runs = json.loads(done.stdout)["runs"]
    assert [r["controller"] for r in runs] == ["alt:Altitude", "./alt.py:Altitude"]
    assert all(r["status"] == "completed" for r in runs)
    assert runs[0]["rmse"]["z"] == runs[1]["rmse"]["z"] > 0  # the same controller, found both ways
    missing = subprocess.run([command, "run", "hover", "--controller", "nothere:X"], cwd=tmp_path,
                             capture_output=True, text=True, timeout=300)
    assert missing.returncode == 2
    assert missing.stderr.strip().endswith(f"in the current folder {tmp_path}); a file flies as "
                                           "path/to/nothere.py:factory")


@pytest.mark.xdist_group("pools")  # starts a pool or a cluster of its own (pyproject.toml's addopts)
@pytest.mark.slow
def test_compare_says_the_plant_warnings_run_says_once_each(tmp_path):
    """Its flights fly on workers; what each would have said before take-off is said in the caller, once."""
    import warnings

    import quadsim
    from quadsim.errors import FlightWarning

    path = scenario_file(tmp_path, f"duration = 0.5\n[reference]\nwaypoints = [{ROW}]\n[aero]\npreset = "
                                   "\"hummingbird\"\n")
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        result = quadsim.compare(path, ["model3", "model4"], ["linear", "mujoco"], workers=2)
    said = [str(w.message) for w in caught if issubclass(w.category, FlightWarning)]
    assert said == [f"{path}: aero: the linear plant has no aerodynamics (and the air's velocity does not act on it); "
                    "fly the mujoco or nonlinear plant to feel them"]
    assert all(r.warnings == (said[0],) for r in result.runs if r.plant == "linear")
    assert all(r.warnings == () for r in result.runs if r.plant == "mujoco")
