"""An export's host build, kept in its folder's .build: what a user sees when the kept library cannot be loaded
(a folder copied with its .build from a machine of another kind, or a file damaged on disk).

The independent source is the system's dynamic loader (through ctypes), whose own reason is passed on.
"""

from __future__ import annotations

import re
import shutil

import pytest
from export_cases import MARKS

import quadsim
from quadsim.errors import UserError
from quadsim.export.toolchain import host_library

pytestmark = MARKS


def test_a_kept_library_that_cannot_be_loaded_is_refused_in_one_line_with_the_loaders_reason(tmp_path, exports):
    folder = tmp_path / "m3"
    shutil.copytree(exports("model3", "figure8_fast"), folder, ignore=shutil.ignore_patterns(".build"))
    library = host_library(folder, float32=False, with_daqp=False)  # built and kept, not loaded
    assert library.parent == folder / ".build"
    library.unlink()  # a new file, as a copy brings (never the one a process has loaded, which it maps)
    library.write_bytes(b"not a shared library\n" * 4)
    with pytest.raises(UserError) as refused:
        quadsim.fly("hover", str(folder))
    message = str(refused.value)
    assert "\n" not in message
    assert re.fullmatch(rf".*hover.toml: controller {re.escape(str(folder))}: {re.escape(str(library))}: cannot load "
                        r"it \(.*(invalid ELF header|too short)\)", message), message
