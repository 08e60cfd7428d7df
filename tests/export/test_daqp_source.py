"""DAQP's C library in an MPC export: taken from DAQP's own source distribution, its C and its licence only.

The independent source is the distribution itself, as pip downloads it from PyPI, read here with tarfile.
"""

from __future__ import annotations

import tarfile

from export_cases import MARKS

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


def _copied(folder) -> dict[str, bytes]:
    return {p.relative_to(folder).as_posix(): p.read_bytes() for p in folder.rglob("*") if p.is_file()}


def test_daqp_is_copied_from_its_distribution_or_its_unpacked_folder_with_its_licence(tmp_path, daqp_source):
    """The licence travels with the code (its terms require it; the export's README points to daqp/LICENSE), and
    nothing else of the distribution does (its Python, its tests, its build files)."""
    wanted = _distributed(daqp_source)
    assert b"Permission is hereby granted" in wanted["LICENSE"] and len(wanted) > 20
    assert install_daqp(tmp_path / "a", daqp_source) == str(daqp_source)
    assert _copied(tmp_path / "a" / "daqp") == wanted
    with tarfile.open(daqp_source) as archive:
        archive.extractall(tmp_path / "unpacked", filter="data")
    unpacked = next((tmp_path / "unpacked").iterdir())
    install_daqp(tmp_path / "b", unpacked)
    assert _copied(tmp_path / "b" / "daqp") == wanted
    install_daqp(tmp_path / "b", tmp_path / "a" / "daqp")  # an export's own daqp/, over a previous copy
    assert _copied(tmp_path / "b" / "daqp") == wanted
