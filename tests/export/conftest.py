"""The export tests' fixtures: DAQP's source distribution, and each design's export folder, made once."""

from __future__ import annotations

import os
import subprocess
import sys
import tempfile
from pathlib import Path

import pytest

from quadsim.export.folder import export


@pytest.fixture(scope="session")
def daqp_source(request, tmp_path_factory):
    """DAQP's source distribution, downloaded by pip (as ``quadsim export mpc`` does without --daqp-source) once
    for every run of the suite in this checkout (kept in pytest's cache; a mutation run starts hundreds), and
    DAQP's objects built once for every export of the session (``QUADSIM_BUILD_CACHE``)."""
    from quadsim.export.daqp_source import daqp_version

    before = os.environ.get("QUADSIM_BUILD_CACHE")
    os.environ["QUADSIM_BUILD_CACHE"] = str(tmp_path_factory.mktemp("build-cache"))
    cache = getattr(request.config, "cache", None)  # None under -p no:cacheprovider: downloaded for this run
    kept = cache.mkdir("daqp-sdist") if cache is not None else tmp_path_factory.mktemp("daqp-sdist")
    name = f"daqp-{daqp_version()}.tar.gz"
    if not (kept / name).is_file():
        with tempfile.TemporaryDirectory(dir=kept) as download:
            subprocess.run([sys.executable, "-m", "pip", "download", "--quiet", "--no-deps", "--no-binary", ":all:",
                            "--no-build-isolation", f"daqp=={daqp_version()}", "-d", download], check=True)
            os.replace(Path(download) / name, kept / name)  # whole: another run may be reading it
    yield kept / name
    if before is None:
        del os.environ["QUADSIM_BUILD_CACHE"]
    else:
        os.environ["QUADSIM_BUILD_CACHE"] = before


@pytest.fixture(scope="session")
def exports(tmp_path_factory, daqp_source):
    """(design, scenario, float32) -> its export folder, made on first use."""
    made = {}

    def get(design, scenario, float32=False):
        key = (design, scenario, float32)
        if key not in made:
            folder = tmp_path_factory.mktemp(f"{design}-{scenario}-{'f32' if float32 else 'f64'}")
            export(scenario, design, folder, float32=float32, daqp_source=daqp_source)
            made[key] = folder
        return made[key]

    return get
