"""What an export's header says of itself, as a C program using it reads it.

The header can be included twice (its include guard), and its defines state what was exported: ``QS_RATE_HZ`` the
rate and ``QS_FLOAT32`` the precision of the manifest, and, for the MPC, ``QS_M`` the constraint rows the state
holds room for, which are the rows the C hands DAQP (``QS_NQ + 1 + 2 QS_KS``: thrust bounds, the total thrust's
floor, the tilt constraints). The independent source is the system's C compiler, which evaluates the defines in a
program of its own.
"""

from __future__ import annotations

import json
import subprocess

import pytest
from export_cases import MARKS

from quadsim.export.folder import export
from quadsim.export.toolchain import build_flags, compiler

pytestmark = MARKS

PROGRAM = """#include <stdio.h>
#include "quadsim_controller.h"
#include "quadsim_controller.h"  /* twice: the include guard */
int main(void)
{
    printf("%.17g %d", (double)QS_RATE_HZ, QS_FLOAT32);
#ifdef QS_M
    printf(" %d %d", QS_M, QS_NQ + 1 + 2 * QS_KS);
#endif
    printf("\\n");
    return 0;
}
"""


@pytest.mark.parametrize(("design", "float32"), [("model5", False), ("model5", True), ("mpc", False)])
def test_the_header_states_the_rate_the_precision_and_the_mpcs_rows(tmp_path, daqp_source, design, float32):
    folder = tmp_path / design
    export("figure8_fast", design, folder, float32=float32, daqp_source=daqp_source)
    manifest = json.loads((folder / "export.json").read_text())
    (folder / "reads.c").write_text(PROGRAM)
    subprocess.run([compiler(), "-std=c99", "-Wall", "-Werror", *build_flags(float32, design == "mpc"), "reads.c",
                    "-o", "reads"], cwd=folder, check=True)
    said = subprocess.run([str(folder / "reads")], capture_output=True, text=True, check=True).stdout.split()
    assert float(said[0]) == manifest["rate_hz"] and int(said[1]) == int(manifest["float32"])
    if design == "mpc":
        assert int(said[2]) == int(said[3]) > 0
    else:
        assert len(said) == 2


def test_the_mpc_header_names_the_flag_daqp_is_built_with_in_single_precision(tmp_path, daqp_source):
    """The header's note on DAQP's precision names the flag the single-precision build passes (the flags quadsim
    builds with, which the export's README prints), as a user copying it from the header would type it."""
    folder = tmp_path / "mpc"
    export("figure8_fast", "mpc", folder, float32=True, daqp_source=daqp_source)
    (flag,) = [f for f in build_flags(True, True) if "PRECISION" in f]
    note = "/* DAQP must be built in this precision: -DDAQP_SINGLE_PRECISION with --float32 */"
    assert flag == "-DDAQP_SINGLE_PRECISION" and note in (folder / "quadsim_controller.h").read_text().splitlines()


def test_both_files_open_with_what_was_exported_and_that_they_are_generated(tmp_path):
    """The banner heading the header and the source, line by line, as an engineer opening either file reads it."""
    folder = tmp_path / "model3"
    export("hover", "model3", folder, rate_hz=50.0, float32=True)
    banner = ["/* quadsim export: model3 at 50 Hz for scenario 'hover', single precision.",
              " * Generated: edit the design in quadsim and export again, not this file. */"]
    for name in ("quadsim_controller.h", "quadsim_controller.c"):
        assert (folder / name).read_text().splitlines()[:2] == banner, name
