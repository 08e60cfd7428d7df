"""Of DAQP's source distribution an export unpacks its C and its licence alone.

The rest of the distribution (its Python interface, its tests, its build files) is never written to disk, so a
member there that unpacking would refuse (a link to an absolute path, a path climbing out of the folder, both
refused by tarfile's ``data`` filter, Python's documentation of ``tarfile.extractall``) does not stop the export.
The independent source is DAQP's distribution as pip downloads it, read and re-packed here with tarfile.
"""

from __future__ import annotations

import io
import tarfile
import tempfile

from export_cases import MARKS, files_of

from quadsim.export.daqp_source import install_daqp

pytestmark = MARKS


def test_members_outside_daqps_c_are_not_unpacked(tmp_path, monkeypatch, daqp_source):
    repacked = tmp_path / daqp_source.name
    with tarfile.open(daqp_source) as original, tarfile.open(repacked, "w:gz") as archive:
        root = original.getmembers()[0].name.split("/")[0]
        for member in original.getmembers():
            archive.addfile(member, original.extractfile(member) if member.isfile() else None)
        (tmp_path / "passwd").symlink_to("/etc/passwd")
        archive.add(tmp_path / "passwd", arcname=f"{root}/interfaces/passwd")  # the link itself, not its target
        data = b"outside\n"
        climbing = tarfile.TarInfo(f"{root}/../../outside.txt")  # out of the folder unpacked into
        climbing.size = len(data)
        archive.addfile(climbing, io.BytesIO(data))
    install_daqp(tmp_path / "given", daqp_source)
    unpacked_in = tmp_path / "system-temp" / "inner"  # where the archive is unpacked: a member two folders up lands
    unpacked_in.mkdir(parents=True)  # in system-temp/inner itself
    monkeypatch.setattr(tempfile, "tempdir", str(unpacked_in))
    assert install_daqp(tmp_path / "repacked", repacked) == str(repacked)
    copied = files_of(tmp_path / "repacked")
    assert copied == files_of(tmp_path / "given") and "daqp/include/api.h" in copied
    assert not list(tmp_path.rglob("outside.txt")) and list(unpacked_in.iterdir()) == []
