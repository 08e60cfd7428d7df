"""Controllers designed on quadsim's derived models (never on MuJoCo internals).

This folder is the package ``quadsim.controllers``: in a checkout ``quadsim/controllers`` is a link to it (so that
Python, type checkers and IDEs all see one package), and the wheel copies it there. Imported by the folder's own
name from a checkout's root (``import controllers.base``), it would be a second copy of every module, with a second
``Controller`` class that quadsim does not know: that import is refused.
"""

if __name__ != "quadsim.controllers":
    raise ImportError(f"this folder is the package quadsim.controllers: import quadsim.controllers, not {__name__}")
