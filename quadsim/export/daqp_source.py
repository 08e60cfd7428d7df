"""DAQP's C library for an exported MPC, taken from DAQP's own source distribution.

The Python MPC solves with the ``daqp`` package; its source distribution on PyPI carries DAQP's C sources
(``csrc/src``, ``csrc/include``) and its MIT licence. An export of the MPC copies those, of the version installed
here, into ``daqp/`` of the export's folder, so that the folder builds on its own. They come from a DAQP source
distribution the user gives (``--daqp-source``: the ``.tar.gz`` or its unpacked folder), else from pip
(``pip download --no-binary :all: daqp==VERSION``, into a temporary folder that is removed afterwards).
"""

from __future__ import annotations

import shutil
import subprocess
import sys
import tarfile
import tempfile
from importlib.metadata import version
from pathlib import Path, PurePosixPath

from quadsim.errors import UserError


def daqp_version() -> str:
    """The version of the daqp package the Python MPC runs."""
    return version("daqp")


def install_daqp(folder: Path, source: Path | None = None) -> str:
    """Copy DAQP's C sources and licence into ``folder / "daqp"``; returns where they came from."""
    if source is not None:
        _copy_from(Path(source), folder / "daqp", f"--daqp-source: {source}")
        return str(source)
    wanted = f"daqp=={daqp_version()}"
    with tempfile.TemporaryDirectory(prefix="quadsim-daqp-") as tmp:
        download = ["download", "--no-deps", "--no-binary", ":all:", wanted]  # as the refusal shows it
        done = subprocess.run([sys.executable, "-m", "pip", *download, "--quiet", "--no-build-isolation", "-d", tmp],
                              capture_output=True, text=True)
        tarballs = sorted(Path(tmp).glob("daqp-*.tar.gz"))
        if done.returncode != 0 or not tarballs:
            lines = [line for line in (done.stderr + done.stdout).splitlines() if line.strip()]
            first = next((line for line in lines if "error" in line.lower()), lines[-1] if lines else "no output")
            raise UserError(f"exporting the MPC needs DAQP's C sources: pip {' '.join(download)} failed "
                            f"({first.strip()}); give a DAQP source distribution with --daqp-source")
        _copy_from(tarballs[0], folder / "daqp", f"pip's {wanted} download")
    return f"{wanted} source distribution"


def _copy_from(source: Path, dest: Path, where: str) -> None:
    """DAQP's C and licence from ``source`` (a .tar.gz or a folder) into ``dest``; ``where`` begins a refusal."""
    if source.is_file() and source.name.endswith((".tar.gz", ".tgz")):
        with tempfile.TemporaryDirectory(prefix="quadsim-daqp-") as tmp:
            try:
                with tarfile.open(source, "r:gz") as archive:
                    members = [m for m in archive.getmembers() if _wanted(m.name) and m.isfile()]
                    archive.extractall(tmp, members=members, filter="data")  # refuses a path out of tmp
            except (tarfile.TarError, EOFError) as error:  # not an archive, cut short, or a path out of it
                raise UserError(f"{where}: cannot be unpacked ({error})") from None
            roots = sorted(Path(tmp).glob("*"))
            _copy_tree(roots[0] if roots else Path(tmp), dest, where)
        return
    if source.is_dir():
        _copy_tree(source, dest, where)
        return
    raise UserError(f"--daqp-source: {source}: not a DAQP source distribution (.tar.gz) or its folder")


def _wanted(name: str) -> bool:
    parts = PurePosixPath(name).parts
    return len(parts) >= 2 and (parts[1:2] == ("csrc",) or parts[1] == "LICENSE")


def _copy_tree(root: Path, dest: Path, where: str) -> None:
    csrc = root / "csrc" if (root / "csrc").is_dir() else root
    src, include = csrc / "src", csrc / "include"
    if not (src.is_dir() and include.is_dir() and (include / "api.h").exists()):
        raise UserError(f"{where}: has no DAQP C sources (csrc/src and csrc/include with api.h)")
    if dest.exists():
        shutil.rmtree(dest)
    (dest / "src").mkdir(parents=True)
    (dest / "include").mkdir()
    for path in sorted(src.glob("*.c")):
        shutil.copy2(path, dest / "src" / path.name)
    for path in sorted(include.glob("*.h")):
        shutil.copy2(path, dest / "include" / path.name)
    licence = root / "LICENSE"
    if licence.exists():
        shutil.copy2(licence, dest / "LICENSE")
