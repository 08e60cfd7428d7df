"""An export folder flown as a controller: its C built for this machine and called through ctypes.

``quadsim run SCENARIO --controller DIR`` (and compare, sweeps, ``quadsim.fly``) accept a folder ``quadsim export``
wrote: the registry makes its entry of an ``ExportFactory``, which builds the C once (cached by content,
``quadsim.export.toolchain``) and flies it. What flies is the code that will fly on the vehicle, not its design.
"""

from __future__ import annotations

import ctypes
from pathlib import Path

import numpy as np

from quadsim.controllers.base import Controller, DesignContext, ReferenceSamples
from quadsim.errors import DesignError, UserError
from quadsim.export.manifest import read_manifest
from quadsim.export.toolchain import host_library
from quadsim.vehicle import state as S


class ExportedController(Controller):
    """The C of an export folder, flown: each update one ``qs_update`` call on the reference's rows in place.

    Attributes:
        folder: the export; manifest: its export.json; preview, measures: as the exported design's.
    """

    def __init__(self, folder: Path, manifest: dict):
        self.folder, self.manifest = folder, manifest
        self.preview = int(manifest["preview"])
        self.measures = tuple(manifest["measures"])
        self._dtype = np.dtype(np.float32 if manifest["float32"] else np.float64)
        library = host_library(folder, bool(manifest["float32"]), bool(manifest["mpc"]))
        try:
            self._lib = ctypes.CDLL(str(library))
        except OSError as exc:
            raise UserError(f"{library}: cannot load it ({' '.join(str(exc).split())})") from None
        for name in ("qs_init", "qs_update", "qs_state_bytes", "qs_counter"):
            getattr(self._lib, name).restype = ctypes.c_long if name != "qs_init" else ctypes.c_int
        self._lib.qs_init.argtypes = [ctypes.c_void_p, ctypes.c_void_p]
        self._lib.qs_update.argtypes = [ctypes.c_void_p] * 5
        self._lib.qs_counter.argtypes = [ctypes.c_void_p, ctypes.c_int]
        self._update = self._lib.qs_update
        self._state = np.zeros(int(self._lib.qs_state_bytes()), dtype=np.uint8)
        self._address = self._state.ctypes.data
        self._y = np.zeros(S.NX, dtype=self._dtype)
        self._u = np.zeros(S.NU, dtype=self._dtype)
        self._y_at, self._u_at = self._y.ctypes.data, self._u.ctypes.data  # addresses, read once: not per update
        self._x_ref = self._u_ref = np.zeros((0, 0), dtype=self._dtype)
        self._x_at = self._u_ref_at = self._x_row = self._u_row = 0
        self._has_filter, self._mpc = bool(manifest["filter"]), bool(manifest["mpc"])
        self.fallbacks = 0

    def reset(self, x0: np.ndarray, reference: ReferenceSamples) -> None:
        self.reference = reference
        self._x_ref = np.ascontiguousarray(reference.x, dtype=self._dtype)
        self._u_ref = np.ascontiguousarray(reference.u, dtype=self._dtype)
        self._x_at, self._x_row = self._x_ref.ctypes.data, self._x_ref.strides[0]
        self._u_ref_at, self._u_row = self._u_ref.ctypes.data, self._u_ref.strides[0]
        start = np.ascontiguousarray(x0, dtype=self._dtype)
        flag = self._lib.qs_init(self._address, start.ctypes.data)
        if flag != 0:
            raise UserError(f"controller {self.folder}: qs_init returned {flag} (DAQP's setup failed)")
        if self._has_filter:  # the posterior, read in place: the loop records it after every update
            self.estimate = np.frombuffer(self._state, dtype=self._dtype, count=S.NX)
        self.fallbacks = 0

    def update(self, j: int, t: float, y: np.ndarray) -> np.ndarray:
        self._y[:] = y
        self._update(self._address, self._y_at, self._x_at + j * self._x_row, self._u_ref_at + j * self._u_row,
                     self._u_at)
        if self._mpc:
            self.fallbacks = int(self._lib.qs_counter(self._address, 0))
        return self._u.astype(np.float64)

    def stats(self) -> dict[str, float]:
        if not self._mpc:
            return {}
        return {"mpc_fallbacks": float(self._lib.qs_counter(self._address, 0)),
                "mpc_lqr_fallbacks": float(self._lib.qs_counter(self._address, 1))}


class ExportFactory:
    """The factory of an export folder (picklable: a sweep's workers build it again from the folder)."""

    options = None

    def __init__(self, folder: str | Path):
        self.folder = Path(folder).resolve()
        self.manifest = read_manifest(self.folder)
        self.default_rate_hz = float(self.manifest["rate_hz"])
        precision = "single" if self.manifest["float32"] else "double"
        self.summary = f"the exported C of {self.manifest['design']} ({precision} precision)"

    def __call__(self, ctx: DesignContext) -> ExportedController:
        m = self.manifest
        if abs(ctx.rate_hz - m["rate_hz"]) > 1e-9 * m["rate_hz"]:
            raise DesignError(f"exported for {m['rate_hz']:g} Hz, the flight updates at {ctx.rate_hz:g} Hz (fly it "
                              f"at --rate {m['rate_hz']:g}, or export again at this rate)")
        free = sorted(int(i) for i in ctx.free)
        if free != sorted(m["free"]):
            names = ", ".join(S.STATE_NAMES[i] for i in free) or "none"
            exported = ", ".join(S.STATE_NAMES[i] for i in m["free"]) or "none"
            raise DesignError(f"exported for a reference whose free entries are {exported}; this scenario's are "
                              f"{names} (export again for it)")
        return ExportedController(self.folder, m)
