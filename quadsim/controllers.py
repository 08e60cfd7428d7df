"""``quadsim.controllers`` in a checkout: the repository's top-level ``controllers/`` folder.

An installed wheel carries that folder inside the package as ``quadsim/controllers/`` (hatchling's
``force-include``), so that no generic top-level name such as ``controllers`` is put into site-packages; this
module is left out of the wheel. In a checkout or an editable install there is no such folder, and this module
stands in for it: a module with a ``__path__`` is a package, whose submodules (``quadsim.controllers.base``, ...)
are then found in ``controllers/``.
"""

from pathlib import Path

__path__ = [str(Path(__file__).resolve().parent.parent / "controllers")]
