"""An exported filter wraps its yaw innovation as the Python one does, where the measured yaw wraps.

A hover at heading pi on the MuJoCo plant: the yaw MuJoCo's attitude gives (from its quaternion, in (-pi, pi])
flips between about +pi and -pi as the vehicle holds its heading, so a measurement and the filter's prior can be
2 pi apart for the same heading. The Python filter (``controllers.kalman``) wraps that innovation into [-pi, pi);
the exported C must do the same at the same row, update by update. The independent sources are MuJoCo's state and
the Python design flown on it.
"""

from __future__ import annotations

import math

import numpy as np
from export_cases import MARKS, agreement

import quadsim
from quadsim.export.folder import export
from quadsim.scenario import load_scenario
from quadsim.vehicle import state as S

pytestmark = MARKS

SCENARIO = f"""# Hover at heading pi with attitude noise: the measured yaw wraps between +pi and -pi.
duration = 2.0
seed = 1

[reference]
waypoints = [ {{ t = 0.0, x = 0.0, y = 0.0, z = 1.0, psi = {math.pi!r} }} ]

[noise]
attitude = 0.02
"""


def test_the_exported_filter_wraps_the_yaw_innovation_where_mujocos_yaw_wraps(tmp_path):
    (tmp_path / "heading_pi.toml").write_text(SCENARIO)
    scenario = load_scenario(tmp_path / "heading_pi.toml")
    export(scenario, "model5", tmp_path / "model5")
    python = quadsim.fly(scenario, "model5", plant="mujoco")
    exported = quadsim.fly(scenario, str(tmp_path / "model5"), plant="mujoco")
    psi = np.asarray(python.x)[:, S.PSI]
    assert psi.max() > 3.1 and psi.min() < -3.1  # the premise: the flown yaw took both signs, about pi
    assert exported.status == python.status == "completed"
    assert agreement(python, exported) <= 1e-12
    assert np.allclose(exported.estimate, python.estimate, rtol=0, atol=1e-9)
