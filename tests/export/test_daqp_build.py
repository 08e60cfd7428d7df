"""DAQP's objects for an exported MPC, built once per source and kept (in the export's .build, or
``$QUADSIM_BUILD_CACHE``): what a user sees when a DAQP source does not compile, and that the build is made inside
the cache it lands in, whatever filesystem the system's temporary folder is on. The independent source is the
system's C compiler and its own error line."""

from __future__ import annotations

import os
import shutil
import tempfile
from pathlib import Path

import pytest
from export_cases import MARKS

import quadsim
from quadsim.errors import UserError
from quadsim.export.toolchain import host_library

pytestmark = MARKS


def _copy(exports, tmp_path) -> Path:
    folder = tmp_path / "mpc"
    shutil.copytree(exports("mpc", "figure8_fast"), folder, ignore=shutil.ignore_patterns(".build"))
    return folder


def test_a_daqp_source_that_does_not_compile_is_refused_with_the_compilers_first_error(tmp_path, monkeypatch,
                                                                                       exports):
    folder = _copy(exports, tmp_path)
    monkeypatch.setenv("QUADSIM_BUILD_CACHE", str(tmp_path / "cache"))
    source = folder / "daqp" / "src" / "daqp.c"
    source.write_text(source.read_text() + "\nint broken(void) { return 1 }\n")  # no semicolon
    with pytest.raises(UserError) as refused:
        quadsim.fly("hover", str(folder))
    message = str(refused.value)
    assert "\n" not in message and f"-c {source} -o " in message
    assert message.split(" failed: ", 1)[1].startswith(f"{source}:")
    assert "error: expected" in message.split(" failed: ", 1)[1]
    assert not list((tmp_path / "cache").glob("daqp-*"))  # no half-built objects kept


@pytest.mark.skipif(not os.path.isdir("/dev/shm") or os.stat("/dev/shm").st_dev == os.stat(tempfile.gettempdir()).st_dev,
                    reason="needs a temporary folder on another filesystem than the tests' (a tmpfs /dev/shm)")
def test_daqps_objects_are_built_inside_the_cache_they_land_in(tmp_path, monkeypatch, exports):
    """With the system's temporary folder on a tmpfs (as on many Linux machines) and the cache on disk, the objects
    are still kept: they are built in a folder inside the cache and moved whole, within one filesystem."""
    folder = _copy(exports, tmp_path)
    monkeypatch.setenv("QUADSIM_BUILD_CACHE", str(tmp_path / "cache"))
    elsewhere = Path(tempfile.mkdtemp(dir="/dev/shm"))
    try:
        monkeypatch.setattr(tempfile, "tempdir", str(elsewhere))
        library = host_library(folder, float32=False, with_daqp=True)
        assert library.is_file() and list(elsewhere.iterdir()) == []
    finally:
        shutil.rmtree(elsewhere)
    (kept,) = (tmp_path / "cache").glob("daqp-*")
    assert len(list(kept.glob("*.o"))) == len(list((folder / "daqp" / "src").glob("*.c")))
