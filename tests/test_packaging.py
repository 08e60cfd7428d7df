"""A built wheel carries the models and scenarios, and finds them without a checkout."""

from __future__ import annotations

import subprocess
import sys
import zipfile
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]


@pytest.fixture(scope="module")
def wheel(tmp_path_factory):
    out = tmp_path_factory.mktemp("wheel")
    proc = subprocess.run(
        [sys.executable, "-m", "pip", "wheel", "--no-deps", "--no-build-isolation", "-q", "-w", str(out), str(ROOT)],
        capture_output=True, text=True, timeout=300,
    )
    assert proc.returncode == 0, proc.stderr
    (path,) = out.glob("quadsim-*.whl")
    return path


def test_wheel_contains_models_scenarios_and_the_controllers_inside_the_package(wheel):
    names = set(zipfile.ZipFile(wheel).namelist())
    assert "quadsim/models/quadrotor_plus.xml" in names and "quadsim/models/scene.xml" in names
    assert any(n.startswith("quadsim/scenarios/") for n in names)
    assert "quadsim/controllers/__init__.py" in names and "quadsim/cli.py" in names
    assert "quadsim/controllers.py" not in names  # the checkout's stand-in
    top_level = {n.split("/")[0] for n in names if not n.split("/")[0].endswith((".dist-info", ".data"))}
    assert top_level == {"quadsim"}  # no generic name such as 'controllers' in site-packages


def test_installed_wheel_finds_its_data_inside_the_package(wheel, tmp_path):
    site = tmp_path / "site"
    zipfile.ZipFile(wheel).extractall(site)
    code = ("import quadsim, quadsim.resources as r, quadsim.controllers.registry as c; print(quadsim.__file__); "
            "print(r.models_dir()); print(r.scenarios_dir()); print(c.__file__)")
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, cwd=tmp_path,
                          env={"PYTHONPATH": str(site), "PATH": "/usr/bin:/bin"}, timeout=60)
    assert proc.returncode == 0, proc.stderr
    package, models, scenarios, controllers = proc.stdout.split()
    assert Path(package).is_relative_to(site) and Path(controllers) == site / "quadsim" / "controllers" / "registry.py"
    assert Path(models) == site / "quadsim" / "models" and Path(scenarios) == site / "quadsim" / "scenarios"
