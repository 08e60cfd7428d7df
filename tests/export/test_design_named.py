"""An export says which design it is, whichever kind of controller that design is (a state feedback, the DLQR +
Kalman of model 5, the receding horizon of model 6).

Independent source: the design the user asked for, its name in the manifest and in the banner heading both files.
"""

from __future__ import annotations

import json

import pytest
from export_cases import MARKS

from quadsim.export.folder import export

pytestmark = MARKS


@pytest.mark.parametrize("design", ["model1", "model5", "model6"])
def test_the_manifest_and_the_banner_name_the_design_exported(tmp_path, design):
    folder = tmp_path / design
    export("hover", design, folder)
    manifest = json.loads((folder / "export.json").read_text())
    assert manifest["design"] == design
    for name in ("quadsim_controller.h", "quadsim_controller.c"):
        first = (folder / name).read_text().splitlines()[0]
        said = f"/* quadsim export: {design} at {manifest['rate_hz']:g} Hz for scenario 'hover'"
        assert first.startswith(said), (name, first)

