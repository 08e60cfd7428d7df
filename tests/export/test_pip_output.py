"""What the refusal says when pip gives no DAQP source distribution, or one that is not DAQP's.

pip's first line naming an error is quoted (tests/export/test_daqp_source.py, pip offline); when no line names one
(pip killed part way, a mirror it could read but that held no sources), the last line it printed, which is where pip
says how it ended; when it printed nothing, that it printed nothing. pip's output is given here as pip prints it
(one message a line, on stderr or stdout), by a stand-in for ``python -m pip``, so that each case is exact. A
download that is not DAQP's is refused as pip's, not as ``--daqp-source``'s.
"""

from __future__ import annotations

import subprocess

import pytest
from export_cases import MARKS

from quadsim.errors import UserError
from quadsim.export import daqp_source
from quadsim.export.daqp_source import daqp_version, install_daqp

pytestmark = MARKS


@pytest.mark.parametrize(("returncode", "stdout", "stderr", "quoted"), [
    (-9, "", "Looking in links: /mirror\nProcessing /mirror/daqp-src\nKilled\n", "Killed"),
    (1, "Looking in links: /mirror\n  \nCollecting daqp\n", "", "Collecting daqp"),
    (0, "", "", "no output"),
])
def test_the_refusal_quotes_pips_last_line_when_none_names_an_error(tmp_path, monkeypatch, returncode, stdout,
                                                                     stderr, quoted):
    def pip(command, **_):
        assert command[1:3] == ["-m", "pip"] and command[3] == "download"
        return subprocess.CompletedProcess(command, returncode, stdout, stderr)

    monkeypatch.setattr(daqp_source.subprocess, "run", pip)
    wanted = f"daqp=={daqp_version()}"
    with pytest.raises(UserError) as refused:
        install_daqp(tmp_path / "out")
    assert str(refused.value) == (f"exporting the MPC needs DAQP's C sources: pip download --no-deps --no-binary "
                                  f":all: {wanted} failed ({quoted}); give a DAQP source distribution with "
                                  "--daqp-source")
    assert not (tmp_path / "out").exists()


def test_a_download_that_is_not_daqps_is_refused_as_pips_not_as_the_users(tmp_path, monkeypatch):
    """pip succeeds but what it downloaded is no DAQP distribution (a mirror's broken file, another package under
    DAQP's name): the refusal names pip's download, not ``--daqp-source``, which the user did not give."""
    import io
    import tarfile
    from pathlib import Path

    wanted = f"daqp=={daqp_version()}"
    other = io.BytesIO()
    with tarfile.open(fileobj=other, mode="w:gz") as archive:
        readme = tarfile.TarInfo(f"daqp-{daqp_version()}/README")
        readme.size = 5
        archive.addfile(readme, io.BytesIO(b"other"))
    for content, why in [(b"not gzip", "cannot be unpacked (not a gzip file)"),
                         (other.getvalue(), "has no DAQP C sources (csrc/src and csrc/include with api.h)")]:
        def pip(command, content=content, **_):
            (Path(command[command.index("-d") + 1]) / f"daqp-{daqp_version()}.tar.gz").write_bytes(content)
            return subprocess.CompletedProcess(command, 0, "", "")

        monkeypatch.setattr(daqp_source.subprocess, "run", pip)
        with pytest.raises(UserError) as refused:
            install_daqp(tmp_path / "out")
        assert str(refused.value) == f"pip's {wanted} download: {why}"
        assert not (tmp_path / "out").exists()
