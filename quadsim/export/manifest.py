"""An export folder's manifest, ``export.json``: what says a folder is one ``quadsim export`` wrote, and what it
holds (the design, its rate, its reference's free entries, the channels it measures), read back.
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

from quadsim.errors import UserError

MANIFEST = "export.json"
FORMAT = 1
"""The manifest's format version."""


def is_export(path: str | Path) -> bool:
    """Whether ``path`` is a folder ``quadsim export`` wrote."""
    p = Path(path)
    return p.is_dir() and (p / MANIFEST).is_file()


def read_manifest(folder: Path) -> dict[str, Any]:
    """The manifest of an export folder; UserError naming the file when it is not one quadsim can read."""
    path = folder / MANIFEST
    try:
        manifest = json.loads(path.read_text())
    except (OSError, ValueError) as exc:
        raise UserError(f"{path}: not a quadsim export manifest ({exc})") from None
    if not isinstance(manifest, dict) or manifest.get("format") != FORMAT:
        raise UserError(f"{path}: format: expected {FORMAT} (written by another quadsim version; export again)")
    return manifest
