"""``quadsim linearize`` end to end through a subprocess."""

from __future__ import annotations

import json
import subprocess
import sys

import numpy as np

from quadsim.vehicle import state as S
from quadsim.vehicle.linear import discretize, hover_model


def run_cli(*args):
    return subprocess.run([sys.executable, "-m", "quadsim", *args], capture_output=True, text=True, timeout=120)


def test_linearize_json_has_the_analytic_and_mujoco_models(params):
    proc = run_cli("linearize", "--json", "--dt", "0.1")
    assert proc.returncode == 0, proc.stderr
    out = json.loads(proc.stdout)
    assert out["state"] == list(S.STATE_NAMES) and out["input"] == list(S.INPUT_NAMES)
    model = hover_model(params)
    assert np.array_equal(np.array(out["A"]), model.A)
    assert np.allclose(np.array(out["B"]), model.B)
    assert np.allclose(np.array(out["Ad"]), discretize(model, 0.1).A)
    # docs/vehicle.md: MuJoCo's finite-difference linearization agrees with the analytic one to about 1e-8
    assert np.abs(np.array(out["mujoco"]["A"]) - model.A).max() < 5e-8
    assert out["mujoco"]["max_abs_diff_A"] < 5e-8 and out["mujoco"]["max_abs_diff_B"] < 5e-8


def test_linearize_refuses_a_bad_dt_and_an_unknown_vehicle():
    proc = run_cli("linearize", "--dt", "0")
    assert proc.returncode == 2 and "--dt" in proc.stderr
    proc = run_cli("linearize", "--vehicle", "blimp")
    assert proc.returncode == 2
    assert proc.stderr.strip().count("\n") == 0 and "unknown vehicle model 'blimp'" in proc.stderr
