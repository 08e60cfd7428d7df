"""DAQP's C library in an MPC export: taken from DAQP's own source distribution, its C and its licence only.

The independent source is the distribution itself, as pip downloads it from PyPI, read here with tarfile.
"""

from __future__ import annotations

import re
import tarfile

import pytest
from export_cases import MARKS, files_of

from quadsim.export.daqp_source import install_daqp

pytestmark = MARKS


def _distributed(sdist) -> dict[str, bytes]:
    """What an export takes of DAQP's distribution: its C sources, its headers and its MIT licence, by their paths
    in an export's daqp/."""
    with tarfile.open(sdist) as archive:
        files = {m.name.split("/", 1)[1]: m for m in archive.getmembers() if m.isfile() and "/" in m.name}
        return {name.removeprefix("csrc/"): archive.extractfile(m).read() for name, m in files.items()
                if name == "LICENSE" or (name.startswith(("csrc/src/", "csrc/include/"))
                                         and name.endswith((".c", ".h")) and name.count("/") == 2)}


def test_daqp_is_copied_from_its_distribution_or_its_unpacked_folder_with_its_licence(tmp_path, daqp_source):
    """The licence travels with the code (its terms require it; the export's README points to daqp/LICENSE), and
    nothing else of the distribution does (its Python, its tests, its build files)."""
    wanted = _distributed(daqp_source)
    assert b"Permission is hereby granted" in wanted["LICENSE"] and len(wanted) > 20
    assert install_daqp(tmp_path / "a", daqp_source) == str(daqp_source)
    assert files_of(tmp_path / "a" / "daqp") == wanted
    with tarfile.open(daqp_source) as archive:
        archive.extractall(tmp_path / "unpacked", filter="data")
    unpacked = next((tmp_path / "unpacked").iterdir())
    install_daqp(tmp_path / "b", unpacked)
    assert files_of(tmp_path / "b" / "daqp") == wanted
    install_daqp(tmp_path / "b", tmp_path / "a" / "daqp")  # an export's own daqp/, over a previous copy
    assert files_of(tmp_path / "b" / "daqp") == wanted


def test_pip_is_asked_for_the_source_distribution_even_beside_a_wheel(tmp_path, monkeypatch, daqp_source):
    """A wheel holds DAQP compiled, not its C: the export asks pip for the source distribution of the installed
    version, so that a mirror offering both (as PyPI does) gives the sources. The wheel here is a minimal one of the
    same name and version (its metadata as the wheel format, PEP 427, and core metadata 2.1 require), which pip would
    take first were binaries allowed."""
    import shutil
    import zipfile

    from quadsim.export.daqp_source import daqp_version

    mirror = tmp_path / "mirror"
    mirror.mkdir()
    shutil.copy2(daqp_source, mirror / daqp_source.name)
    info = f"daqp-{daqp_version()}.dist-info"
    with zipfile.ZipFile(mirror / f"daqp-{daqp_version()}-py3-none-any.whl", "w") as wheel:
        wheel.writestr(f"{info}/METADATA", f"Metadata-Version: 2.1\nName: daqp\nVersion: {daqp_version()}\n")
        wheel.writestr(f"{info}/WHEEL", "Wheel-Version: 1.0\nGenerator: quadsim-tests\nRoot-Is-Purelib: true\n"
                                        "Tag: py3-none-any\n")
        wheel.writestr(f"{info}/RECORD", "")
    monkeypatch.setenv("PIP_NO_INDEX", "1")
    monkeypatch.setenv("PIP_FIND_LINKS", str(mirror))
    assert install_daqp(tmp_path / "e") == f"daqp=={daqp_version()} source distribution"
    assert files_of(tmp_path / "e" / "daqp") == _distributed(daqp_source)


def test_when_pip_gives_no_source_distribution_the_refusal_quotes_its_first_error(tmp_path, monkeypatch,
                                                                                   daqp_source):
    """Offline (a mirror with nothing), pip's own first error line is quoted (pip prints two; the first says what
    it could not find). A mirror with the sources only as a .zip (the old sdist format): pip succeeds, there is
    no .tar.gz to take, and the refusal is the same one line, never a traceback."""
    import shutil
    import tarfile

    from quadsim.errors import UserError
    from quadsim.export.daqp_source import daqp_version

    monkeypatch.setenv("PIP_NO_INDEX", "1")
    empty = tmp_path / "empty"
    empty.mkdir()
    monkeypatch.setenv("PIP_FIND_LINKS", str(empty))
    wanted = f"daqp=={daqp_version()}"
    with pytest.raises(UserError) as refused:
        install_daqp(tmp_path / "offline")
    assert str(refused.value) == (
        f"exporting the MPC needs DAQP's C sources: pip download --no-deps --no-binary :all: {wanted} failed (ERROR: "
        f"Could not find a version that satisfies the requirement {wanted} (from versions: none)); give a DAQP source "
        "distribution with --daqp-source")
    zipped = tmp_path / "zipped"
    with tarfile.open(daqp_source) as archive:
        archive.extractall(tmp_path / "unpacked", filter="data")
    shutil.make_archive(str(zipped / f"daqp-{daqp_version()}"), "zip", tmp_path / "unpacked")
    monkeypatch.setenv("PIP_FIND_LINKS", str(zipped))
    with pytest.raises(UserError, match=rf"^exporting the MPC needs DAQP's C sources: .* {re.escape(wanted)} failed "
                                        r"\(.+\); give a DAQP source distribution with --daqp-source$"):
        install_daqp(tmp_path / "zip")
    assert not (tmp_path / "zip" / "daqp").exists()
