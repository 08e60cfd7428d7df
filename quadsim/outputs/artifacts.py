"""Writing output files safely: every artifact is written to a temporary name in its folder and renamed.

A reader never sees a half-written file, and a failed or interrupted write leaves the previous file intact. A
temporary file is made, locked and given its removal in one section that no stop signal cuts
(``quadsim.interrupts.held``), so that a stop at any moment (SIGTERM during start-up included) leaves either the
final file or nothing: never a temporary one.
"""

from __future__ import annotations

import fcntl
import json
import math
import os
import tempfile
from collections.abc import Callable
from pathlib import Path
from typing import Any

from quadsim.interrupts import held


def temporary_beside(path: Path) -> Path:
    """A new, hidden, empty file in ``path``'s folder, with the permissions a plain new file would get."""
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp_name = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=path.parent)
    os.close(fd)
    os.chmod(tmp_name, 0o666 & ~_umask())  # mkstemp creates 0600
    return Path(tmp_name)


def lock(path: Path) -> int:
    """An open descriptor of ``path`` holding an exclusive advisory lock (``flock``): a temporary file is locked by
    the process writing it for as long as it writes, so that ``remove_leftovers`` can tell a live one from one whose
    writer was killed (the kernel drops the lock with the process). Close the descriptor to release it."""
    fd = os.open(path, os.O_RDONLY | os.O_NONBLOCK)  # no effect on a plain file; never waits for a writer
    fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
    return fd


def remove_leftovers(folder: Path, names) -> list[Path]:
    """Remove the temporary files (``.NAME.*.tmp``, from ``temporary_beside``) that a killed predecessor left for
    the given file names in ``folder``; returns what was removed. Only quadsim's own temporary names are touched,
    and only those no live process holds locked (``lock``)."""
    removed: list[Path] = []
    if not folder.is_dir():
        return removed
    for name in names:
        for leftover in folder.glob(f".{name}.*.tmp"):
            if not leftover.is_file() or leftover.is_symlink():
                continue
            try:
                fd = lock(leftover)
            except BlockingIOError:  # another process is writing it
                continue
            except OSError:
                continue
            try:
                leftover.unlink(missing_ok=True)
                removed.append(leftover)
            finally:
                os.close(fd)
    return removed


def _umask() -> int:
    mask = os.umask(0o022)
    os.umask(mask)
    return mask


def atomic_write(path: Path, write: Callable[[Path], object]) -> Path:
    """Call ``write(tmp)`` to produce the file at a temporary path beside ``path``, then rename it into place."""
    path = Path(path)
    tmp: Path | None = None
    fd: int | None = None
    try:
        with held():  # the temporary file and its lock are both made (and so removed below), or neither
            tmp = temporary_beside(path)
            fd = lock(tmp)
        write(tmp)
        os.replace(tmp, path)
    except BaseException:
        if tmp is not None:
            tmp.unlink(missing_ok=True)
        raise
    finally:
        if fd is not None:
            os.close(fd)
    return path


def json_safe(value: Any) -> Any:
    """A structure with non-finite floats replaced by None (JSON has no NaN or infinity)."""
    if isinstance(value, float):
        return value if math.isfinite(value) else None
    if isinstance(value, dict):
        return {k: json_safe(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [json_safe(v) for v in value]
    return value


def write_json(path: Path, document: Any) -> Path:
    """Write a JSON document atomically (indented, non-finite numbers as null)."""
    text = json.dumps(json_safe(document), indent=2) + "\n"
    return atomic_write(path, lambda tmp: tmp.write_text(text, encoding="utf-8"))
