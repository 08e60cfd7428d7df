"""The MPC's options that have no C form, refused at export in one line that names the option and what to use:
the export solves the condensed QP with DAQP (the defaults); another solver on either formulation is refused (DAQP
on the sparse one is refused by the design itself), and so is a time budget (the C has no clock)."""

from __future__ import annotations

import pytest
from export_cases import MARKS

from quadsim.errors import UserError
from quadsim.export.folder import export

pytestmark = MARKS


@pytest.mark.parametrize("solver, formulation", [("osqp", None), ("osqp", "condensed")])
def test_an_mpc_on_another_solver_or_formulation_is_refused_naming_both(tmp_path, solver, formulation):
    options = {"solver": solver} | ({"formulation": formulation} if formulation else {})
    natural = formulation or ("sparse" if solver == "osqp" else "condensed")
    with pytest.raises(UserError) as refused:
        export("hover", "mpc", tmp_path / "e", options=options)
    assert str(refused.value) == (
        f"controller mpc: the export solves the MPC's condensed QP with DAQP; solver = {solver!r} with formulation = "
        f"{natural!r} has no C form here (use solver = 'daqp' and formulation = 'condensed', the defaults)")
    assert not (tmp_path / "e").exists()


def test_an_mpc_with_a_time_budget_is_refused_naming_the_option(tmp_path):
    with pytest.raises(UserError) as refused:
        export("hover", "mpc", tmp_path / "e", options={"time_budget": 0.005})
    assert str(refused.value) == ("controller mpc: time_budget has no C form (the exported MPC has no clock); export "
                                  "it without that option")
