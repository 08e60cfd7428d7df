"""A controller from outside quadsim: examples/pd_controller installed as a plugin, flown through the command line
(run, compare on two workers, sweep on a pool and on a Dask cluster) from a folder outside the repository, its
options validated, and its own tests run through quadsim's pytest plugin.

The package is installed offline into a folder of its own (``pip install --target``), which the subprocesses put on
PYTHONPATH: entry points are found there exactly as in site-packages, and the test environment is left as it was.
"""

from __future__ import annotations

import csv
import json
import os
import shutil
import subprocess
import sys
import textwrap
from pathlib import Path

import pytest

pytestmark = pytest.mark.xdist_group("pools")  # pools and a cluster of its own; the example installed once

ROOT = Path(__file__).resolve().parents[1]
EXAMPLE = ROOT / "examples" / "pd_controller"


@pytest.fixture(scope="module")
def plugin(tmp_path_factory) -> dict[str, str]:
    """The environment of a process that has the example installed; the folder it runs in."""
    target = tmp_path_factory.mktemp("site")
    proc = subprocess.run([sys.executable, "-m", "pip", "install", "--no-deps", "--no-build-isolation", "-q",
                           "--target", str(target), str(EXAMPLE)], capture_output=True, text=True, timeout=300)
    assert proc.returncode == 0, proc.stderr
    assert any(p.name.startswith("pd_controller-") for p in target.iterdir())  # its dist-info, with the entry point
    return {**os.environ, "PYTHONPATH": str(target)}


def cli(env, cwd, *args, timeout=300):
    return subprocess.run([sys.executable, "-m", "quadsim", *map(str, args)], capture_output=True, text=True,
                          env=env, cwd=cwd, timeout=timeout)


def test_the_plugin_is_listed_and_flies_a_run(plugin, tmp_path):
    proc = cli(plugin, tmp_path, "controllers")
    assert proc.returncode == 0
    (line,) = [t for t in proc.stdout.splitlines() if t.startswith("pd ")]
    assert "cascaded PD" in line and "[plugin pd-controller]" in line
    proc = cli(plugin, tmp_path, "run", "figure8", "--controller", "PD", "--plant", "mujoco", "--no-recording",
               "--out", "run")
    assert proc.returncode == 0, proc.stderr
    m = json.loads((tmp_path / "run" / "metrics.json").read_text())
    assert m["controller"] == "pd" and m["status"] == "completed" and m["rmse"]["position"] < 0.05


def test_the_plugins_options_are_validated_like_the_built_ins(plugin, tmp_path):
    proc = cli(plugin, tmp_path, "run", "hover", "--controller", "pd", "--option", "pd.kpp=5.0", "--out", "x")
    assert proc.returncode == 2 and proc.stderr.count("\n") == 1
    assert "--option: kpp: unknown key for pd (did you mean 'kp'?)" in proc.stderr and not (tmp_path / "x").exists()
    proc = cli(plugin, tmp_path, "run", "hover", "--controller", "pd", "--option", "pd.kp='fast'", "--out", "x")
    assert proc.returncode == 2 and "kp: must be a valid number" in proc.stderr
    proc = cli(plugin, tmp_path, "run", "hover", "--controller", "pd", "--option", "pd.kp=6.0", "--plant", "linear",
               "--no-recording", "--out", "ok")
    assert proc.returncode == 0, proc.stderr


def test_the_plugin_flies_on_pool_workers_and_by_import_path(plugin, tmp_path):
    proc = cli(plugin, tmp_path, "compare", "hover", "--controllers", "pd,model3", "--plants", "linear,mujoco",
               "--workers", "2", "--no-recording", "--out", "cmp")
    assert proc.returncode == 0, proc.stderr
    runs = json.loads((tmp_path / "cmp" / "compare.json").read_text())["runs"]
    assert [(r["controller"], r["plant"], r["status"]) for r in runs] == [
        ("pd", "linear", "completed"), ("pd", "mujoco", "completed"),
        ("model3", "linear", "completed"), ("model3", "mujoco", "completed")]
    proc = cli(plugin, tmp_path, "run", "hover", "--controller", "pd_controller:PDController", "--plant", "linear",
               "--no-recording", "--out", "path")
    assert proc.returncode == 0, proc.stderr


SWEEP = """
    scenario = "hover"
    controllers = ["pd", "model3"]
    plant = "nonlinear"
    samples = 2
    [vary."plant.mass_scale"]
    distribution = "uniform"
    low = 0.9
    high = 1.1
    """


def sweep_rows(folder: Path) -> list[tuple[str, str]]:
    with (folder / "rows.csv").open() as f:
        return sorted((r["controller"], r["status"]) for r in csv.DictReader(f))


def test_the_plugin_flies_in_a_sweep_on_a_pool_and_on_a_dask_cluster(plugin, tmp_path, monkeypatch):
    (tmp_path / "s.toml").write_text(textwrap.dedent(SWEEP))
    proc = cli(plugin, tmp_path, "sweep", "s.toml", "--workers", "2", "--out", "pool")
    assert proc.returncode == 0, proc.stderr
    expected = [("model3", "completed")] * 2 + [("pd", "completed")] * 2
    assert sweep_rows(tmp_path / "pool") == expected
    distributed = pytest.importorskip("distributed")
    monkeypatch.syspath_prepend(plugin["PYTHONPATH"])  # the cluster's worker processes start with this sys.path
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None) as c:
        proc = cli(plugin, tmp_path, "sweep", "s.toml", "--cluster", c.scheduler_address, "--out", "dask")
    assert proc.returncode == 0, proc.stderr
    assert sweep_rows(tmp_path / "dask") == expected


def test_the_examples_own_tests_pass_through_the_pytest_plugin_and_fail_clearly(plugin, tmp_path):
    tests = tmp_path / "tests"
    shutil.copytree(EXAMPLE / "tests", tests)
    pytest_cmd = [sys.executable, "-m", "pytest", "-q", "-p", "no:cacheprovider", "--basetemp", str(tmp_path / "bt")]
    proc = subprocess.run(pytest_cmd + [str(tests)], capture_output=True, text=True, env=plugin, cwd=tmp_path,
                          timeout=300)
    assert proc.returncode == 0, proc.stdout + proc.stderr
    assert "2 passed" in proc.stdout
    test = tests / "test_pd.py"
    test.write_text(test.read_text().replace("POSITION_RMSE_LIMIT = 0.05", "POSITION_RMSE_LIMIT = 1e-6"))
    proc = subprocess.run(pytest_cmd + [str(tests)], capture_output=True, text=True, env=plugin, cwd=tmp_path,
                          timeout=300)
    assert proc.returncode == 1 and "1 failed, 1 passed" in proc.stdout
    (message,) = [t for t in proc.stdout.splitlines() if t.startswith("E ") and "rmse.position" in t]
    assert "not below its limit 1e-06" in message and "(figure8: pd on mujoco, completed)" in message
    plot = message.split("plot: ")[1].split(",")[0]
    assert plot.endswith("tracking.png") and Path(plot).is_file()
    assert Path(message.split("recording: ")[1].strip()).is_file()
