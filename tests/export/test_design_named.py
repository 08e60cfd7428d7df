"""An export says which design it is, whichever kind of controller that design is (a state feedback, the DLQR +
Kalman of model 5, the receding horizon of model 6), and a design without a C form is refused with what can be
exported.

Independent sources: the design the user asked for (its name in the manifest and in the banner heading both
files) and the command line's one-line refusal as the user reads it.
"""

from __future__ import annotations

import json
import sys

import pytest
from export_cases import MARKS

from quadsim.cli import main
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


def test_a_controller_with_no_c_form_is_refused_naming_what_can_be_exported(tmp_path, capsys):
    (tmp_path / "mine.py").write_text("import quadsim\n\nclass PD(quadsim.Controller):\n"
                                      "    def __init__(self, ctx):\n        self.ctx = ctx\n\n"
                                      "    def update(self, j, t, y):\n        return [0.0] * 4\n")
    sys.path.insert(0, str(tmp_path))
    try:
        assert main(["export", "mine:PD", "--scenario", "hover", "--out", str(tmp_path / "pd")]) == 2
    finally:
        sys.path.remove(str(tmp_path))
    assert capsys.readouterr().err.strip() == ("quadsim: error: controller mine:PD: has no C form (quadsim exports "
                                               "its built-in designs, models 1-6 and the MPC)")
