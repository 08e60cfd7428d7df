"""From design to flight controller: a design exported as self-contained C, and that C flown in the loop.

* ``quadsim.export.law``: what a built-in design computes per update, read off the designed Python controller as
  plain matrices (``ExportedLaw``); a design with no C form is refused here.
* ``quadsim.export.csource``: the C99 header and source of an ``ExportedLaw`` (constant data, no heap), from the
  algorithm in ``c/controller.c``.
* ``quadsim.export.daqp_source``: DAQP's C library, from DAQP's own source distribution (the MPC's solver).
* ``quadsim.export.folder``: ``quadsim export``: the folder it writes (sources, README, manifest).
* ``quadsim.export.manifest``: the manifest that marks an export folder, read back.
* ``quadsim.export.toolchain``: compiling an export with the system's C compiler (cached by content) and
  cross-compiling it for a Cortex-M4F.
* ``quadsim.export.flown``: an export folder as a controller, flown through ctypes.
"""
