"""The exported MPC's fallback counters, read from its C state: the updates whose QP DAQP did not solve, and of
those the ones flown on the DLQR law once the last plan ran out (``qs_counter`` 0 and 1).

The Python design's flights never fall back on the shipped scenarios, so an export is edited here as a user
tuning it for a flight controller's time might: DAQP's iteration limit set to one, so that every update where a
constraint binds gives up. The independent record is the C's own counter, read by the loop after every update
(``Run.fallbacks``).
"""

from __future__ import annotations

import shutil

import numpy as np
from export_cases import MARKS, short_flight

import quadsim
from quadsim.export.folder import export

pytestmark = MARKS


def test_an_mpc_whose_solver_gives_up_counts_its_fallbacks_and_its_dlqr_ones(tmp_path, exports):
    folder = tmp_path / "edited"
    daqp = exports("mpc", "figure8_fast") / "daqp"
    export("figure8_fast", "mpc", folder, options={"tilt_limit": 0.2}, daqp_source=daqp)
    source = folder / "quadsim_controller.c"
    setting = "    st->work.settings->eps_prox = 0;"
    assert setting in source.read_text()
    source.write_text(source.read_text().replace(setting, setting + "\n    st->work.settings->iter_limit = 1;"))
    shutil.rmtree(folder / ".build", ignore_errors=True)
    run = quadsim.fly(short_flight("figure8_fast"), str(folder))
    fallbacks = np.asarray(run.fallbacks)
    assert np.all(np.diff(fallbacks) >= 0) and np.all(np.diff(fallbacks) <= 1)  # a count of updates
    stats = run.controller_stats
    assert stats["mpc_fallbacks"] == fallbacks[-1] > 0
    assert 0 < stats["mpc_lqr_fallbacks"] < stats["mpc_fallbacks"]  # the shifted plan first, then the DLQR law
