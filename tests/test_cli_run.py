"""``quadsim run``, ``compare``, ``scenarios`` and ``controllers`` end to end: through ``quadsim.cli.main`` in this
process (``helpers.cli``), and the first as a command of its own, from another folder."""

from __future__ import annotations

import json

import pytest
from helpers import cli, quadsim


@pytest.mark.slow
def test_run_a_shipped_scenario_from_any_folder(tmp_path):
    proc = quadsim("run", "hover", "--plant", "linear", "--out", tmp_path / "out", cwd=tmp_path)
    assert proc.returncode == 0, proc.stderr
    m = json.loads((tmp_path / "out" / "metrics.json").read_text())
    assert m["status"] == "completed" and m["plant"] == "linear" and m["controller"] == "model3"
    assert m["rmse"]["z"] < 1e-3
    assert "hover: model3 on linear" in proc.stdout and "RMSE" in proc.stdout


def test_run_with_overrides_and_options(tmp_path):
    proc = cli("run", "hover", "--plant", "nonlinear", "--rate", "50", "--seed", "4", "--option", "max_position=0.05",
                   "--out", tmp_path)
    assert proc.returncode == 0, proc.stderr
    m = json.loads((tmp_path / "metrics.json").read_text())
    assert m["control_rate"] == 50 and m["seed"] == 4 and m["plant"] == "nonlinear"


def test_run_refuses_a_bad_option_and_rate(tmp_path):
    proc = cli("run", "hover", "--option", "max_positon=0.05", "--out", tmp_path / "x")
    assert proc.returncode == 2 and "--option: max_positon: unknown key for model3 (did you mean 'max_position'?)" in proc.stderr
    proc = cli("run", "hover", "--rate", "-3")
    assert proc.returncode == 2 and "--rate" in proc.stderr
    proc = cli("run", "hovr")
    assert proc.returncode == 2 and "unknown scenario 'hovr' (did you mean 'hover'?)" in proc.stderr
    assert not (tmp_path / "x").exists()


def test_compare_prints_a_table_and_writes_json(tmp_path):
    proc = cli("compare", "hover", "--controllers", "model3", "--plants", "linear,mujoco", "--workers", "1",
                "--out", tmp_path)
    assert proc.returncode == 0, proc.stderr
    assert "controller" in proc.stdout and "z RMSE [m]" in proc.stdout and "mujoco" in proc.stdout
    doc = json.loads((tmp_path / "compare.json").read_text())
    assert [(r["controller"], r["plant"]) for r in doc["runs"]] == [("model3", "linear"), ("model3", "mujoco")]
    proc = cli("compare", "hover", "--controllers", "model3", "--plants", "linear", "--workers", "1", "--json",
                "--out", tmp_path)
    assert json.loads(proc.stdout)["runs"][0]["status"] == "completed"


def test_compare_refuses_unknown_names(tmp_path):
    proc = cli("compare", "hover", "--plants", "linear,warp", "--out", tmp_path)
    assert proc.returncode == 2 and "unknown plant 'warp'" in proc.stderr


def test_listings():
    proc = cli("scenarios")
    assert proc.returncode == 0 and "thesis" in proc.stdout and "figure8" in proc.stdout
    proc = cli("controllers")
    assert proc.returncode == 0 and "model3" in proc.stdout
