"""The C99 header and source of an exported design: its matrices as constant data, the algorithm of c/controller.c.

The source needs only the C standard library (``<math.h>``, ``<string.h>``), and DAQP's C library for the MPC.
Nothing is allocated on the heap: the controller's whole state is a ``qs_state`` the caller owns (for the MPC,
DAQP's workspace too, in an arena inside it, sized at export by measuring DAQP's setup).
"""

from __future__ import annotations

from dataclasses import dataclass
from importlib import resources

import numpy as np

from quadsim.controllers.mpc_qp import INF
from quadsim.export.law import FRAMES, ExportedLaw
from quadsim.vehicle import state as S

HEADER = "quadsim_controller.h"
SOURCE = "quadsim_controller.c"


@dataclass(frozen=True)
class CSources:
    """The text of an export's header and source, and the bytes of its constant data."""

    header: str
    source: str
    constant_bytes: int


def render(law: ExportedLaw, float32: bool, arena_bytes: int = 0, banner: str = "") -> CSources:
    """The header and source of ``law`` in double (or, with ``float32``, single) precision.

    ``arena_bytes`` sizes the MPC's DAQP workspace (``quadsim.export.folder`` measures it); ``banner`` heads both
    files (what was exported, from which scenario).
    """
    data = _Data(float32)
    defines: list[tuple[str, object]] = [("QS_FRAME", f"QS_FRAME_{law.frame.upper()}"), ("QS_JX", _real(law.Jx)),
                                         ("QS_JY", _real(law.Jy)), ("QS_NFREE", len(law.free))]
    data.ints("qs_free", law.free)
    if law.law is not None:
        p = law.law
        defines += [("QS_ROWS_X", p.rows_x), ("QS_ROWS_U", p.rows_u)]
        data.reals("QS_K", p.K)
        data.sparse("QS_GX", p.GX)
        data.sparse("QS_GU", p.GU)
        data.reals("QS_C0", p.c0)
    ne = S.NX
    if law.filter is not None:
        kf = law.filter
        ne, nm = kf.A.shape[0], len(kf.measured)
        rows = {int(s): r for r, s in enumerate(kf.measured)}
        measured_pairs = [(rows[a], rows[b]) for a, b in kf.world_pairs if a in rows and b in rows]
        psi = rows.get(S.PSI, -1)
        defines += [("QS_NM", nm), ("QS_NPAIRS", len(kf.world_pairs)), ("QS_NPAIRS_MEASURED", len(measured_pairs)),
                    ("QS_PSI_ROW", psi)]
        data.sparse("QS_FA", kf.A)
        data.sparse("QS_FB", kf.B)
        data.reals("QS_FC", kf.c)
        data.sparse("QS_FL", kf.L)
        data.ints("qs_measured", kf.measured)
        data.ints("qs_pairs", np.array(kf.world_pairs, dtype=int).reshape(-1))
        data.ints("qs_measured_pairs", np.array(measured_pairs, dtype=int).reshape(-1))
    mpc_dims: list[tuple[str, object]] = []
    if law.mpc is not None:
        m = law.mpc
        k = len(m.limits)
        mpc_dims = [("QS_N", m.horizon), ("QS_NQ", 4 * m.horizon), ("QS_KS", k),
                    ("QS_M", 4 * m.horizon + 1 + 2 * k), ("QS_ARENA_BYTES", max(int(arena_bytes), 16))]
        defines += [("QS_NV", m.W.shape[1]), ("QS_TMIN", _real(m.thrust_min)), ("QS_TMAX", _real(m.thrust_max)),
                    ("QS_INF", _real(INF)), ("QS_SLACK_LINEAR", _real(m.slack_linear)),
                    ("QS_EXPLICIT", int(m.explicit))]
        data.sparse("QS_W", m.W)
        data.sparse("QS_GAMMA", m.gamma)
        for name, value in (("QS_Z", m.Z), ("QS_H", m.H), ("QS_A", m.A), ("QS_LIMITS", m.limits),
                            ("QS_MIX", m.mixer), ("QS_KLQR", m.K_lqr), ("QS_SHIFT", m.shift)):
            data.reals(name, value)
    flags = [("QS_FLOAT32", int(float32)), ("QS_NX", S.NX), ("QS_NU", S.NU), ("QS_PREVIEW", law.preview),
             ("QS_RATE_HZ", repr(float(law.rate_hz))), ("QS_NE", ne), ("QS_HAS_LAW", int(law.law is not None)),
             ("QS_HAS_FILTER", int(law.filter is not None)), ("QS_HAS_MPC", int(law.mpc is not None))]
    header = _header(law, banner, flags + mpc_dims, float32)
    body = resources.files("quadsim.export").joinpath("c/controller.c").read_text()
    source = "\n".join([
        _comment(banner), f'#include "{HEADER}"', "#include <math.h>", "#include <string.h>", "",
        *(f"#define {name} {value}" for name, value in defines), "", *data.lines, "", body,
    ])
    return CSources(header=header, source=source, constant_bytes=data.bytes)


def _header(law: ExportedLaw, banner: str, flags, float32: bool) -> str:
    real = "float" if float32 else "double"
    frames = [f"#define QS_FRAME_{name.upper()} {i}" for i, name in enumerate(FRAMES)]
    mpc = law.mpc is not None
    lines = [
        _comment(banner), "#ifndef QUADSIM_CONTROLLER_H", "#define QUADSIM_CONTROLLER_H", "",
        *(f"#define {name} {value}" for name, value in flags), *frames, "",
        f"typedef {real} qs_real;",
    ]
    if mpc:
        lines += ['#include "api.h"    /* DAQP (daqp/include) */', '#include "utils.h"  /* daqp_update_ldp */', "",
                  "/* DAQP must be built in this precision: -DDAQP_SINGLE_PRECISION with --float32 */",
                  "typedef char qs_daqp_precision_matches[sizeof(c_float) == sizeof(qs_real) ? 1 : -1];"]
    lines += [
        "", "/* The controller's whole state: the caller owns it (static, on the stack, anywhere); no heap. */",
        "typedef struct {",
        "    qs_real estimate[QS_NE];  /* the posterior (a filter's) or the last measurement */",
        "    qs_real prior[QS_NE];     /* the filter's prior for the next update */",
    ]
    if mpc:
        lines += [
            "    qs_real plan[QS_NQ];      /* the last plan's thrusts, normalised to the rotors' range */",
            "    int has_plan, plan_age;",
            "    long fallbacks, lqr_fallbacks, arena_used;",
            "    qs_real f[QS_NQ + 1], bu[QS_M], bl[QS_M], z[QS_NQ + 1], lam[QS_M];",
            "    int sense[QS_M];",
            "    DAQPProblem problem;",
            "    DAQPWorkspace work;",
            "    union { unsigned char bytes[QS_ARENA_BYTES]; double align; } arena;  /* DAQP's workspace */",
        ]
    lines += [
        "} qs_state;", "",
        "/* Start of a flight at the believed state x0 (12, thesis order). 0, or DAQP's negative setup flag. */",
        "int qs_init(qs_state *st, const qs_real x0[QS_NX]);", "",
        "/* One update at QS_RATE_HZ: y the measured state (12), x_ref and u_ref the reference's rows of this update",
        " * and the QS_PREVIEW after it (states (12) and wrenches [T, tau_x, tau_y, tau_z] in N, N m), u the wrench",
        " * to hold until the next update. Returns 0. */",
        "int qs_update(qs_state *st, const qs_real y[QS_NX], const qs_real x_ref[][QS_NX],",
        "              const qs_real u_ref[][QS_NU], qs_real u[QS_NU]);", "",
        "/* For bindings: sizeof(qs_state); the MPC's counters (0 fallbacks, 1 DLQR fallbacks, 2 arena bytes used). */",
        "long qs_state_bytes(void);", "long qs_counter(const qs_state *st, int which);", "",
        "#endif",
    ]
    return "\n".join(lines) + "\n"


def _comment(text: str) -> str:
    return "/* " + "\n * ".join(text.splitlines() or ["quadsim export"]) + " */"


def _real(value: float) -> str:
    return repr(float(value))


class _Data:
    """Constant arrays as C, row-major, counted in bytes."""

    def __init__(self, float32: bool):
        self.float32, self.bytes = float32, 0
        self.lines: list[str] = []

    def reals(self, name: str, values) -> None:
        flat = np.asarray(values, dtype=float).reshape(-1)
        if self.float32:
            text = [repr(float(np.float32(v))) + "f" for v in flat]
        else:
            text = [repr(float(v)) for v in flat]
        self._array("static const qs_real", name, text)
        self.bytes += flat.size * (4 if self.float32 else 8)

    def sparse(self, name: str, matrix) -> None:
        """A matrix by rows, its nonzero entries only: ``NAME_V`` values, ``NAME_C`` columns, ``NAME_R`` row starts
        (most of the MPC's maps are structurally zero: the prediction is causal and the wrench cost per step)."""
        M = np.asarray(matrix, dtype=float)
        if M.shape[1] > 65535:
            raise ValueError(f"{name}: {M.shape[1]} columns do not fit the 16-bit column index")
        rows, cols = np.nonzero(M)
        self.reals(f"{name}_V", M[rows, cols])
        self._array("static const unsigned short", f"{name}_C", [str(int(c)) for c in cols])
        self.bytes += 2 * len(cols)
        self.ints(f"{name}_R", np.searchsorted(rows, np.arange(M.shape[0] + 1)))

    def ints(self, name: str, values) -> None:
        flat = [str(int(v)) for v in np.asarray(values).reshape(-1)]
        self._array("static const int", name, flat)
        self.bytes += 4 * len(flat)

    def _array(self, kind: str, name: str, items: list[str]) -> None:
        size = max(len(items), 1)
        items = items or ["0"]  # C has no empty arrays: one unused entry
        rows = [", ".join(items[i:i + 8]) for i in range(0, len(items), 8)]
        self.lines.append(f"{kind} {name}[{size}] = {{\n    " + ",\n    ".join(rows) + "\n};")
