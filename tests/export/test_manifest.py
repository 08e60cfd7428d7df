"""An MPC export's manifest and the names it carries, from an export made here (the exports other tests share are
made once, and a mutation run credits them to the first test asking): export.json names the design, and so do
the README's title, the sources' banner and the listing of the folder as a controller."""

from __future__ import annotations

import json

from export_cases import MARKS

from quadsim.controllers.registry import lookup
from quadsim.export.folder import export
from quadsim.export.manifest import MANIFEST

pytestmark = MARKS


def test_an_mpc_export_names_its_design_everywhere_it_says_what_it_is(tmp_path, exports):
    done = export("hover", "mpc", tmp_path / "e", daqp_source=exports("mpc", "figure8_fast") / "daqp")
    manifest = json.loads((tmp_path / "e" / MANIFEST).read_text())
    assert manifest["design"] == "mpc" and manifest["mpc"] is True and manifest["filter"] is True
    assert (tmp_path / "e" / "README.md").read_text().startswith("# mpc, exported by quadsim\n")
    banner = f"/* quadsim export: mpc at {manifest['rate_hz']:g} Hz for scenario 'hover', double precision."
    assert (tmp_path / "e" / "quadsim_controller.h").read_text().startswith(banner)
    assert done.sources.source.startswith(banner)
    assert lookup(str(tmp_path / "e")).summary == "the exported C of mpc (double precision)"
