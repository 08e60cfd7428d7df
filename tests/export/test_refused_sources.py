"""What an export does with DAQP sources it cannot use, and what a failed export leaves.

A ``--daqp-source`` that is no archive, an archive cut short, one whose paths lead out of the folder it is unpacked
into, or a folder without DAQP's sources or headers: each refused in one line naming it, never a traceback, and
nothing written outside the export's folder. The independent source is tarfile's own reading of the archives made
here (and its ``data`` filter's refusal of a path out of the destination, Python's documentation of
``tarfile.extractall``) and DAQP's distribution as pip downloads it.
"""

from __future__ import annotations

import io
import shutil
import tarfile
import tempfile

import pytest
from export_cases import MARKS, files_of

from quadsim.cli import main
from quadsim.errors import UserError
from quadsim.export.daqp_source import install_daqp
from quadsim.export.folder import export
from quadsim.export.manifest import MANIFEST

pytestmark = MARKS


def _archive(path, members: dict[str, bytes]):
    with tarfile.open(path, "w:gz") as archive:
        for name, data in members.items():
            info = tarfile.TarInfo(name)
            info.size = len(data)
            archive.addfile(info, io.BytesIO(data))
    return path


def test_an_archive_that_cannot_be_unpacked_is_refused_naming_it_and_writes_nothing_outside(tmp_path, monkeypatch,
                                                                                          daqp_source):
    """Not a gzip file, a distribution cut in half, and a member whose path climbs out of the folder it is unpacked
    into (``daqp-0/csrc/../../../escaped.c``, which the ``data`` filter refuses): one line each, naming the flag,
    the file and why; the escaped file is nowhere."""
    unpacked_in = tmp_path / "system-temp" / "inner"  # the archive is unpacked in a temporary folder made here:
    unpacked_in.mkdir(parents=True)  # the escaping member would land in system-temp/inner itself
    monkeypatch.setattr(tempfile, "tempdir", str(unpacked_in))
    (tmp_path / "text.tar.gz").write_text("not DAQP")
    data = daqp_source.read_bytes()
    (tmp_path / "half.tar.gz").write_bytes(data[: len(data) // 2])
    escaping = _archive(tmp_path / "escaping.tar.gz", {"daqp-0/csrc/../../../escaped.c": b"int escaped;\n"})
    cases = {
        tmp_path / "text.tar.gz": "not a gzip file",
        tmp_path / "half.tar.gz": "Compressed file ended before the end-of-stream marker was reached",
        escaping: "'daqp-0/csrc/../../../escaped.c' would be extracted to ",
    }
    for source, why in cases.items():
        with pytest.raises(UserError) as refused:
            install_daqp(tmp_path / "out", source)
        message = str(refused.value)
        assert message.startswith(f"--daqp-source: {source}: cannot be unpacked ({why}") and "\n" not in message
        assert message.endswith(")")
    assert not (tmp_path / "out").exists()
    assert not list(tmp_path.rglob("escaped.c")) and list(unpacked_in.iterdir()) == []


def test_a_tgz_is_taken_as_the_tar_gz_it_is(tmp_path, daqp_source):
    """``.tgz`` is the same gzipped tar under its short name (both are accepted, as the refusal for anything else
    says): the same files are copied."""
    short = tmp_path / daqp_source.name.replace(".tar.gz", ".tgz")
    shutil.copy2(daqp_source, short)
    install_daqp(tmp_path / "long", daqp_source)
    assert install_daqp(tmp_path / "short", short) == str(short)
    assert files_of(tmp_path / "short") == files_of(tmp_path / "long") and files_of(tmp_path / "short")


def test_sources_without_daqps_c_are_refused_naming_where_they_came_from(tmp_path):
    """An archive holding nothing of DAQP's (no csrc at all), and folders with DAQP's headers but no sources or its
    sources but no headers: refused naming what was given, before anything is copied."""
    empty = _archive(tmp_path / "other.tar.gz", {"other-1.0/README": b"another package\n"})
    headers = tmp_path / "headers" / "csrc" / "include"
    headers.mkdir(parents=True)
    (headers / "api.h").write_text("/* api */\n")
    sources = tmp_path / "sources" / "csrc" / "src"
    sources.mkdir(parents=True)
    (sources / "daqp.c").write_text("int daqp;\n")
    for given in (empty, tmp_path / "headers", tmp_path / "sources"):
        with pytest.raises(UserError) as refused:
            install_daqp(tmp_path / "out", given)
        assert str(refused.value) == (f"--daqp-source: {given}: has no DAQP C sources (csrc/src and csrc/include "
                                      "with api.h)")
        assert not (tmp_path / "out").exists()


def test_a_failed_export_leaves_no_folder_of_its_own_behind(tmp_path, capsys):
    """``--out`` naming folders that do not exist yet: when the export then fails (a DAQP source that is not one),
    the folders it made are gone again and the user's are as they were."""
    (tmp_path / "text.tar.gz").write_text("not DAQP")
    out = tmp_path / "new" / "nested"
    assert main(["export", "mpc", "--scenario", "hover", "--out", str(out), "--daqp-source",
                 str(tmp_path / "text.tar.gz")]) == 2
    assert capsys.readouterr().err.strip().splitlines() == [
        f"quadsim: error: --daqp-source: {tmp_path / 'text.tar.gz'}: cannot be unpacked (not a gzip file)"]
    assert sorted(p.name for p in tmp_path.iterdir()) == ["text.tar.gz"]
    (tmp_path / "mine").mkdir()
    assert main(["export", "mpc", "--scenario", "hover", "--out", str(tmp_path / "mine"), "--daqp-source",
                 str(tmp_path / "text.tar.gz")]) == 2
    assert (tmp_path / "mine").is_dir()  # the user's own (empty) folder stays


def test_a_re_export_that_cannot_get_daqp_keeps_the_previous_export(tmp_path, monkeypatch, daqp_source):
    """An MPC exported again over its previous export, offline: pip finds nothing and the export is refused; every
    file of the previous export (DAQP's sources, the C, the manifest) is as it was, so it still builds. An LQR
    exported over an MPC's export then takes DAQP's folder away (the LQR does not use it)."""
    folder = tmp_path / "mpc"
    export("hover", "mpc", folder, daqp_source=daqp_source)
    before = files_of(folder)
    assert "daqp/include/api.h" in before and MANIFEST in before
    empty = tmp_path / "empty"
    empty.mkdir()
    monkeypatch.setenv("PIP_NO_INDEX", "1")
    monkeypatch.setenv("PIP_FIND_LINKS", str(empty))
    with pytest.raises(UserError, match="^exporting the MPC needs DAQP's C sources: pip download "):
        export("hover", "mpc", folder)
    assert files_of(folder) == before
    export("hover", "model3", folder)
    assert not (folder / "daqp").exists() and (folder / MANIFEST).is_file()
