"""What an export's README states about it, against what the export holds: its manifest (export.json), its header
and the installed DAQP. (tests/export/test_export.py builds and runs the README's example as written.)"""

from __future__ import annotations

import json
import re

from export_cases import MARKS

from quadsim.export.daqp_source import daqp_version
from quadsim.export.folder import export
from quadsim.export.manifest import MANIFEST

pytestmark = MARKS


def _read(folder):
    return (folder / "README.md").read_text(), json.loads((folder / MANIFEST).read_text())


def _define(folder, name: str) -> str:
    return re.search(rf"#define {name} (\S+)", (folder / "quadsim_controller.h").read_text()).group(1)


def test_the_readme_states_the_design_rate_precision_and_sizes_it_was_exported_with(tmp_path, exports):
    text, m = _read(exports("mpc", "figure8_fast"))
    assert (f"Design `mpc` at {m['rate_hz']:g} Hz for scenario `figure8_fast`, in double precision; its matrices are "
            f"constant data ({m['constant_bytes']} bytes).") in " ".join(text.split())
    assert f"every 1/{m['rate_hz']:g} s" in text
    assert f"the reference's rows of this update and the {m['preview']} after it" in text
    assert int(_define(exports("mpc", "figure8_fast"), "QS_PREVIEW")) == m["preview"]
    assert (f"The MPC's QP is solved by DAQP {daqp_version()} (`daqp/`, its MIT licence in `daqp/LICENSE`)"
            in " ".join(text.split()))
    assert f"lives in `qs_state` ({m['arena_bytes']} bytes of arena)" in " ".join(text.split())
    assert int(_define(exports("mpc", "figure8_fast"), "QS_ARENA_BYTES")) == m["arena_bytes"] > 0
    assert "`quadsim_controller.h` and `quadsim_controller.c` and DAQP in `daqp/`" in text
    assert "the filter's posterior estimate is `st.estimate` (12 entries, then the disturbance's 6 for the MPC)" in \
        " ".join(text.split())
    assert "sit on their reference: none." in text  # figure8_fast references every entry

    single, m3 = _read(exports("model3", "figure8_fast", float32=True))
    assert "in float precision" in single and "`qs_real` (= `float`)" in single and m3["float32"] is True
    assert "DAQP" not in single and "daqp/" not in single
    assert "Between updates it keeps no state." in " ".join(single.split())

    export("thesis", "model3", tmp_path / "thesis")
    thesis, _ = _read(tmp_path / "thesis")
    assert "sit on their reference: y, psi." in thesis  # the thesis's reference frees y and psi
