"""Building an export: for this machine (a shared library ctypes loads, cached by content) or for a Cortex-M4F.

A missing compiler and a failing build are each one line, naming the command and its first error.
"""

from __future__ import annotations

import hashlib
import os
import shutil
import subprocess
import tempfile
from pathlib import Path

from quadsim.errors import UserError
from quadsim.export.csource import SOURCE

STANDARD = ["-std=c99", "-O2", "-Wall", "-Werror=implicit-function-declaration"]
DAQP_RENAMES = ["-Dmalloc=qs_daqp_malloc", "-Dcalloc=qs_daqp_calloc", "-Dfree=qs_daqp_free"]
"""DAQP's setup allocates its workspace: built with these, it allocates from the arena in ``qs_state``."""
CORTEX_M4F = ["-mcpu=cortex-m4", "-mthumb", "-mfpu=fpv4-sp-d16", "-mfloat-abi=hard", "-O2"]
"""The flags of an STM32F4's core with its single-precision FPU (a Crazyflie 2.1's STM32F405)."""
CACHE = ".build"
"""The folder, inside an export's own folder, where its host builds are kept."""


def compiler() -> str:
    """The C compiler: ``$CC``, else ``cc``, else ``gcc``; a UserError when there is none."""
    for name in (os.environ.get("CC"), "cc", "gcc"):
        if name and shutil.which(name):
            return name
    raise UserError("no C compiler found (looked for $CC, cc and gcc): install one (e.g. apt-get install gcc) to "
                    "build or fly an export")


def build_flags(float32: bool, with_daqp: bool) -> list[str]:
    """The preprocessor flags an export's sources are built with (the export's README prints the same)."""
    flags = ["-I."]
    if with_daqp:
        flags += ["-Idaqp/include", *DAQP_RENAMES]
        if float32:
            flags.append("-DDAQP_SINGLE_PRECISION")
    return flags


def sources(folder: Path, with_daqp: bool) -> list[Path]:
    """The C files of an export folder, its own first, then DAQP's."""
    files = [folder / SOURCE]
    if with_daqp:
        files += sorted((folder / "daqp" / "src").glob("*.c"))
    return files


def host_library(folder: Path, float32: bool, with_daqp: bool) -> Path:
    """The export built as a shared library for this machine, once: cached in the folder's ``.build`` by a hash
    of its sources, flags and compiler (a temporary folder when the export's own cannot be written). DAQP's
    objects are cached on their own, by their sources' hash, in ``$QUADSIM_BUILD_CACHE`` when it is set (one
    build of DAQP for many exports) and else in the same ``.build``."""
    folder = folder.resolve()  # the build runs in the folder: every path it is given is absolute
    cc = compiler()
    flags = build_flags(float32, with_daqp)
    own = [folder / SOURCE, *sorted(folder.glob("*.h"))]
    cache = _cache(folder / CACHE)
    objects: list[Path] = []
    if with_daqp:
        daqp = folder / "daqp"
        daqp_files = sorted((daqp / "src").glob("*.c")) + sorted((daqp / "include").glob("*.h"))
        shared = os.environ.get("QUADSIM_BUILD_CACHE")
        objects = _daqp_objects(cc, flags, daqp, _digest([cc, *flags, *STANDARD], daqp_files),
                                _cache(Path(shared).resolve()) if shared else cache)
        own += daqp_files
    library = cache / f"controller-{_digest([cc, *flags, *STANDARD], own)}.so"
    if library.exists():
        return library
    fd, partial = tempfile.mkstemp(suffix=".so", dir=cache)
    os.close(fd)
    command = [cc, *STANDARD, "-fPIC", "-shared", "-o", partial, *flags, SOURCE, *map(str, objects), "-lm"]
    try:
        run(command, folder)
        os.replace(partial, library)  # whole or not at all: workers building the same export at once both succeed
    finally:
        if os.path.exists(partial):
            os.unlink(partial)
    return library


def _digest(parts: list[str], files: list[Path]) -> str:
    digest = hashlib.sha256()
    for part in parts:
        digest.update(part.encode() + b"\0")
    for path in files:
        digest.update(path.name.encode() + b"\0" + path.read_bytes())
    return digest.hexdigest()[:20]


def _cache(folder: Path) -> Path:
    try:
        folder.mkdir(parents=True, exist_ok=True)
        return folder
    except OSError:
        fallback = Path(tempfile.gettempdir()) / f"quadsim-export-{os.getuid() if hasattr(os, 'getuid') else 0}"
        fallback.mkdir(exist_ok=True)
        return fallback


def _daqp_objects(cc: str, flags: list[str], daqp: Path, key: str, cache: Path) -> list[Path]:
    """DAQP's sources compiled to position-independent objects (both cores at once), kept in ``cache/daqp-KEY``."""
    done = cache / f"daqp-{key}"
    if not done.is_dir():
        partial = Path(tempfile.mkdtemp(prefix="daqp-", dir=cache))
        try:
            jobs = []
            for source in sorted((daqp / "src").glob("*.c")):
                command = [cc, *STANDARD, "-fPIC", *flags, "-I", str(daqp / "include"), "-c", str(source), "-o",
                           str(partial / (source.stem + ".o"))]
                jobs.append((command, subprocess.Popen(command, stdout=subprocess.PIPE, stderr=subprocess.STDOUT,
                                                       text=True)))
            for command, job in jobs:
                output = job.communicate()[0]
                if job.returncode != 0:
                    raise UserError(f"{' '.join(command)} failed: {_first_error(output)}")
            try:
                os.replace(partial, done)
            except OSError:  # another process built them first
                pass
        finally:
            if partial.exists():
                shutil.rmtree(partial)
    return sorted(done.glob("*.o"))


def cross_objects(folder: Path, out: Path, with_daqp: bool, cc: str = "arm-none-eabi-gcc") -> list[Path]:
    """The single-precision export compiled for a Cortex-M4F (``CORTEX_M4F``) into objects in ``out``."""
    objects = []
    for source in sources(folder, with_daqp):
        obj = out / (source.stem + ".o")
        run([cc, *CORTEX_M4F, "-std=c99", "-ffunction-sections", "-fdata-sections", *build_flags(True, with_daqp),
             "-c", str(source.relative_to(folder)), "-o", str(obj)], folder)
        objects.append(obj)
    return objects


def run(command: list[str], cwd: Path) -> str:
    """Run a build command in ``cwd``; UserError naming it and its first error line when it fails."""
    try:
        done = subprocess.run(command, cwd=cwd, capture_output=True, text=True)
    except OSError as exc:
        raise UserError(f"{command[0]}: cannot run it ({exc.strerror})") from None
    if done.returncode != 0:
        raise UserError(f"{' '.join(command)} failed: {_first_error(done.stderr + done.stdout)}")
    return done.stdout


def _first_error(output: str) -> str:
    lines = output.splitlines()
    return next((line for line in lines if "error" in line.lower()), lines[0] if lines else "no output").strip()
