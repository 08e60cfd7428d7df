"""The exported MPC's arena, the part of ``qs_state`` where DAQP's workspace lives (nothing on the heap): sized at
export by measuring DAQP's setup on a host build, with a 25 % margin for a target that pads more, in whole 64-byte
blocks. The independent reading is the flown export's own count of the bytes its setup took (``qs_counter`` 2)."""

from __future__ import annotations

from export_cases import MARKS

from quadsim.export.flown import ExportedController
from quadsim.export.folder import export
from quadsim.scenario import load_scenario
from quadsim.sim.flight import prepare_flight

pytestmark = MARKS


def test_the_arena_holds_daqps_setup_with_a_quarter_more_in_whole_blocks(tmp_path, exports):
    daqp = exports("mpc", "figure8_fast") / "daqp"
    for float32 in (False, True):
        done = export("figure8_fast", "mpc", tmp_path / f"e{float32}", float32=float32, daqp_source=daqp)
        arena = done.manifest["arena_bytes"]
        flown = ExportedController(done.folder, done.manifest)
        flight = prepare_flight(load_scenario("figure8_fast"), str(done.folder))
        flown.reset(flight.x0, flight.reference_samples())
        used = int(flown._lib.qs_counter(flown._address, 2))
        assert isinstance(arena, int) and arena % 64 == 0
        assert 1.25 * used <= arena < 1.25 * used + 64, (used, arena)
        assert f"({arena} bytes of arena)" in " ".join((done.folder / "README.md").read_text().split())
