"""What an export folder checks before it flies: the flight's control rate and its reference's free entries must be
the ones it was exported for (its manifest's), each refusal one line saying what to do."""

from __future__ import annotations

import pytest
from export_cases import MARKS

import quadsim
from quadsim.errors import UserError

pytestmark = MARKS


def test_the_rate_is_the_exported_one_to_a_part_in_a_billion(exports):
    """The C's matrices are the design's at its rate: a rate that differs in its tenth digit (written out, or
    computed from a period) is the same rate; one that differs by two parts in a billion is another."""
    folder = str(exports("model3", "figure8_fast"))  # exported at 100 Hz
    run = quadsim.fly("hover", folder, rate_hz=100.0 * (1 + 5e-10))
    assert run.status == "completed"
    with pytest.raises(UserError, match=r"exported for 100 Hz, the flight updates at 100 Hz \(fly it at --rate 100, "
                                        r"or export again at this rate\)"):
        quadsim.fly("hover", folder, rate_hz=100.0 * (1 + 2e-9))


def test_an_export_for_a_reference_with_free_entries_is_refused_on_one_with_none(tmp_path):
    """The thesis's reference leaves y and psi free (it references x and z only): its export flown on figure8_fast,
    which references every entry, would regulate what the design never did, and is refused naming both."""
    from quadsim.export.folder import export

    export("thesis", "model3", tmp_path / "thesis")
    with pytest.raises(UserError, match=r"exported for a reference whose free entries are y, psi; this scenario's are "
                                        r"none \(export again for it\)"):
        quadsim.fly("figure8_fast", str(tmp_path / "thesis"))
    assert quadsim.fly("thesis", str(tmp_path / "thesis")).status == "completed"
