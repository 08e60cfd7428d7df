"""What the export tests share: the designs, scenarios and plants they fly, and the flights they compare.

The fixtures (``daqp_source``, ``exports``) are in this folder's conftest.py. Each test module here starts with
``pytestmark = MARKS``.
"""

from __future__ import annotations

import shutil
from pathlib import Path

import numpy as np
import pytest

MARKS = [pytest.mark.skipif(shutil.which("cc") is None and shutil.which("gcc") is None, reason="no C compiler"),
         pytest.mark.xdist_group("export")]
"""Every export test: skipped without a C compiler, and on one worker (the exports and DAQP's build made once)."""

DESIGNS = ["model1", "model2", "model3", "model4", "model5", "model6", "mpc"]
SCENARIOS = ["figure8_fast", "noisy"]
PLANTS = ["linear", "nonlinear", "mujoco"]
FLOWN_S = {"figure8_fast": 7.0, "noisy": 10.0}
"""How long the agreement tests fly each scenario, s: figure8_fast past its ramp, at full speed and tilt (it starts
at 1 s and ramps for 2 s); noisy through its climb and into its first move (4 s and 8 s). The agreement is checked
at every update, so a longer flight repeats what these already check."""
TOLERANCE = {"mpc": 1e-6}
"""Relative agreement of the commands (the thrust's to its largest magnitude in the flight, the torques' to the
largest torque's): 1e-12 but the MPC's."""


def files_of(folder) -> dict[str, bytes]:
    """Every file under ``folder`` by its path there (posix) and its bytes, the host builds' ``.build`` left out."""
    return {p.relative_to(folder).as_posix(): p.read_bytes() for p in Path(folder).rglob("*")
            if p.is_file() and ".build" not in p.relative_to(folder).parts}


def short_flight(name: str):
    """The shipped scenario ``name``, flown for ``FLOWN_S[name]``."""
    from quadsim.scenario import load_scenario

    return load_scenario(name).with_overrides(duration=FLOWN_S[name])


def prepared(scenario, design, **kw):
    """The shipped scenario ``scenario``'s flight with ``design``, prepared (designed, not flown)."""
    from quadsim.scenario import load_scenario
    from quadsim.sim.flight import prepare_flight

    return prepare_flight(load_scenario(scenario), design, **kw)


def agreement(python, exported) -> float:
    """The largest relative difference of two Runs' commands, each column to its scale in the Python flight."""
    up, uc = np.asarray(python.u), np.asarray(exported.u)
    assert up.shape == uc.shape
    thrust, torque = np.abs(up[:, 0]).max(), np.abs(up[:, 1:]).max()
    scale = np.array([thrust, torque, torque, torque])  # a yaw torque that stays near zero: rounding is all it has
    return float((np.abs(uc - up).max(axis=0) / scale).max())
