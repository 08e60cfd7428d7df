"""The constant data an export states (its manifest's ``constant_bytes``, its README, the footprint table's column)
is what the compiler lays out for the design's arrays.

The independent source is the compiled object itself: the sizes ``nm`` gives its read-only symbols (built at -O0,
so that no array is dropped or folded into the code). Two of those are the algorithm's, not the design's (the
scalars ``QS_PI_`` and ``QS_TWO_PI_``), and an array with no entries (``qs_free`` of a scenario that frees none)
holds the one unused entry C needs; the manifest counts neither.
"""

from __future__ import annotations

import re
import shutil
import subprocess

import pytest
from export_cases import MARKS

from quadsim.export.folder import export
from quadsim.export.toolchain import build_flags, compiler

pytestmark = [*MARKS, pytest.mark.skipif(shutil.which("nm") is None, reason="no nm (binutils)")]


@pytest.mark.parametrize("float32", [False, True], ids=["double", "single"])
def test_the_stated_constant_bytes_are_the_arrays_the_compiler_lays_out(tmp_path, float32):
    folder = tmp_path / "model5"
    done = export("figure8_fast", "model5", folder, float32=float32)
    source = (folder / "quadsim_controller.c").read_text()
    assert re.search(r"^#define QS_NFREE 0$", source, re.M) and "static const int qs_free[1] = {\n    0\n};" in source
    subprocess.run([compiler(), "-std=c99", "-O0", *build_flags(float32, False), "-c", "quadsim_controller.c", "-o",
                    "controller.o"], cwd=folder, check=True)
    listing = subprocess.run(["nm", "-S", "--defined-only", "controller.o"], cwd=folder, capture_output=True,
                             text=True, check=True).stdout
    sizes = {fields[3]: int(fields[1], 16) for fields in map(str.split, listing.splitlines())
             if len(fields) == 4 and fields[2] in "rR"}
    real = 4 if float32 else 8
    assert sizes["QS_PI_"] == sizes["QS_TWO_PI_"] == real and sizes["QS_K"] == 48 * real
    design = sum(sizes.values()) - sizes["QS_PI_"] - sizes["QS_TWO_PI_"] - 4  # less qs_free's unused entry
    assert done.manifest["constant_bytes"] == design
    assert (folder / "export.json").read_text().count(f'"constant_bytes": {design},') == 1
