"""``quadsim export``: a design written as a self-contained C99 controller in a folder of the user's choosing.

The folder holds ``quadsim_controller.h`` and ``quadsim_controller.c`` (and, for the MPC, DAQP's C library in
``daqp/``), a README saying how to call and build them, and ``export.json``, the manifest that lets quadsim fly
the folder as a controller (``quadsim.export.flown``). Nothing outside the folder is written; a folder that holds
anything but a previous export is refused, so nothing the user had is overwritten.
"""

from __future__ import annotations

import ctypes
import json
import shutil
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from quadsim.errors import UserError
from quadsim.export.csource import HEADER, SOURCE, CSources, render
from quadsim.export.law import ExportedLaw, exported_law
from quadsim.export.manifest import FORMAT, MANIFEST, is_export
from quadsim.vehicle import state as S

ARENA_PROBE_BYTES = 1 << 22
"""The arena the MPC's DAQP setup is measured in (4 MiB), before the export is sized to what it used."""


@dataclass(frozen=True)
class Export:
    """What ``export`` wrote: the folder, the law, its sources and the manifest's content."""

    folder: Path
    law: ExportedLaw
    sources: CSources
    manifest: dict[str, Any]


def export(scenario, controller: str, out: str | Path, rate_hz: float | None = None,
           options: Mapping[str, Any] | None = None, float32: bool = False, daqp_source: str | Path | None = None,
           sources=None) -> Export:
    """Design ``controller`` for ``scenario`` (at ``rate_hz``, with ``options``, as ``quadsim run`` would) and write
    its C into the folder ``out``."""
    from quadsim.scenario import Scenario, load_scenario
    from quadsim.sim.flight import prepare_flight
    from quadsim.sim.plan import Sources

    if not isinstance(scenario, Scenario):
        scenario = load_scenario(scenario)
    flight = prepare_flight(scenario, controller, rate_hz=rate_hz, options=options, sources=sources or Sources())
    folder = Path(out)
    _check_folder(folder)
    assert flight.controller is not None  # prepare_flight designs one (an open loop is plan_open_loop's alone)
    if flight.estimator_name != "measured":
        raise UserError(f"controller {flight.controller_name}: the estimator {flight.estimator_name} (a stage of the "
                        "flight, before the law) has no C form yet; export with the default, measured")
    law = exported_law(flight.controller, flight.controller_name, flight.rate_hz)
    made = [f for f in (folder, *folder.parents) if not f.exists()]  # the folders this export creates
    folder.mkdir(parents=True, exist_ok=True)
    try:
        stale = [folder / ".build"] + ([folder / "daqp"] if law.mpc is None else [])  # an MPC's is replaced once copied
        for path in stale:
            if path.exists():
                shutil.rmtree(path)
        banner = (f"quadsim export: {law.design} at {law.rate_hz:g} Hz for scenario {flight.scenario.title!r}, "
                  f"{'single' if float32 else 'double'} precision.\nGenerated: edit the design in quadsim and export "
                  "again, not this file.")
        daqp = None
        arena = 0
        if law.mpc is not None:
            from quadsim.export.daqp_source import daqp_version, install_daqp

            install_daqp(folder, None if daqp_source is None else Path(daqp_source))
            daqp = daqp_version()
            arena = _measured_arena(folder, law, float32, banner)
        csrc = render(law, float32, arena, banner)
        (folder / HEADER).write_text(csrc.header)
        (folder / SOURCE).write_text(csrc.source)
        manifest = {
            "format": FORMAT, "design": law.design, "scenario": flight.scenario.title, "rate_hz": law.rate_hz,
            "preview": law.preview, "free": [int(i) for i in law.free], "float32": bool(float32),
            "measures": list(flight.contract.measures if flight.contract is not None else S.ALL_CHANNELS),
            "filter": law.filter is not None, "mpc": law.mpc is not None, "daqp": daqp,
            "constant_bytes": csrc.constant_bytes, "arena_bytes": arena,
            "hover_thrust": float(flight.params.hover_thrust),
        }
        (folder / MANIFEST).write_text(json.dumps(manifest, indent=2) + "\n")
        (folder / "README.md").write_text(readme(law, manifest))
        return Export(folder, law, csrc, manifest)
    except BaseException:
        if made:  # a failed export leaves no folder of its own behind
            shutil.rmtree(made[-1], ignore_errors=True)
        raise


def _check_folder(folder: Path) -> None:
    if folder.exists() and not folder.is_dir():
        raise UserError(f"--out: {folder} is a file, not a folder")
    if folder.is_dir() and any(folder.iterdir()) and not is_export(folder):
        raise UserError(f"--out: {folder} holds files that are not a quadsim export; choose an empty or new folder")


def _measured_arena(folder: Path, law: ExportedLaw, float32: bool, banner: str) -> int:
    """Bytes DAQP's setup takes, measured on a host build with a large arena (the same allocations on any target
    with the same sizes of int, pointer and real; the result has a 25 % margin for a target that pads more)."""
    from quadsim.export.toolchain import host_library

    probe = render(law, float32, ARENA_PROBE_BYTES, banner)
    (folder / HEADER).write_text(probe.header)
    (folder / SOURCE).write_text(probe.source)
    lib = ctypes.CDLL(str(host_library(folder, float32, with_daqp=True)))
    lib.qs_state_bytes.restype = lib.qs_counter.restype = ctypes.c_long
    lib.qs_init.argtypes = [ctypes.c_void_p, ctypes.c_void_p]
    lib.qs_counter.argtypes = [ctypes.c_void_p, ctypes.c_int]
    state = ctypes.create_string_buffer(int(lib.qs_state_bytes()))
    x0 = np.zeros(S.NX, dtype=np.float32 if float32 else np.float64)
    if lib.qs_init(state, x0.ctypes.data_as(ctypes.c_void_p)) < 0:
        raise UserError(f"controller {law.design}: DAQP's setup failed on the exported QP")
    used = int(lib.qs_counter(state, 2))
    return (used + used // 4 + 63) // 64 * 64


def readme(law: ExportedLaw, manifest: Mapping[str, Any]) -> str:
    """The export's README: what it is, how to call it, how to build it (a test builds it as written)."""
    real = "float" if manifest["float32"] else "double"
    mpc = law.mpc is not None
    daqp_files = " daqp/src/*.c" if mpc else ""
    from quadsim.export.toolchain import build_flags

    flags = " ".join(build_flags(bool(manifest["float32"]), mpc))
    estimate = ("the filter's posterior estimate is `st.estimate` (12 entries, then the disturbance's 6 for the "
                "MPC)" if law.filter is not None else "it keeps no state")
    free = ", ".join(S.STATE_NAMES[i] for i in law.free) or "none"
    daqp_note = (f"\nThe MPC's QP is solved by DAQP {manifest['daqp']} (`daqp/`, its MIT licence in "
                 "`daqp/LICENSE`), built with `malloc`, `calloc` and `free` renamed so that its workspace lives in "
                 f"`qs_state` ({manifest['arena_bytes']} bytes of arena): nothing is allocated on the heap.\n"
                 if mpc else "")
    return f"""# {law.design}, exported by quadsim

A self-contained C99 controller: `{HEADER}` and `{SOURCE}`{" and DAQP in `daqp/`" if mpc else ""}, no dependency
beyond the C standard library, no heap. Design `{law.design}` at {law.rate_hz:g} Hz for scenario
`{manifest['scenario']}`, in {real} precision; its matrices are constant data ({manifest['constant_bytes']} bytes).
This folder is generated: change the design in quadsim and export again. quadsim flies this folder as a
controller (`quadsim run SCENARIO --controller {{this folder}}`).
{daqp_note}
## Calling it

    qs_state st;                               /* the whole state: yours to place */
    qs_init(&st, x0);                          /* once, before the first update */
    qs_update(&st, y, x_ref, u_ref, u);        /* every 1/{law.rate_hz:g} s */

- `y`: the measured state, 12 `qs_real` (= `{real}`) in quadsim's order
  `[x, xdot, y, ydot, z, zdot, phi, phidot, theta, thetadot, psi, psidot]` (m, m/s, rad, rad/s; world frame z up,
  ZYX Euler angles).
- `x_ref`, `u_ref`: the reference's rows of this update and the {law.preview} after it (`QS_PREVIEW + 1` rows;
  states in the same order, wrenches `[T, tau_x, tau_y, tau_z]` in N and N m with the hover trim and feed-forward
  in), as quadsim's `ReferenceSamples` has them.
- `u`: the body wrench `[T, tau_x, tau_y, tau_z]` (N, N m) to hold until the next update; a mixer turns it into
  rotor thrusts.
- The state entries the design leaves free sit on their reference: {free}. Between updates {estimate}.

## Building it

A program that flies one update at hover (`example.c`):

```c
#include <stdio.h>
#include "{HEADER}"

int main(void)
{{
    static qs_state st;
    qs_real y[QS_NX] = {{0}}, x_ref[QS_PREVIEW + 1][QS_NX] = {{{{0}}}}, u_ref[QS_PREVIEW + 1][QS_NU] = {{{{0}}}};
    qs_real u[QS_NU];
    for (int k = 0; k <= QS_PREVIEW; ++k) {{
        x_ref[k][4] = y[4] = 1.0;    /* z = 1 m */
        u_ref[k][0] = {manifest['hover_thrust']!r};  /* hover thrust, N */
    }}
    if (qs_init(&st, y) != 0) return 1;
    qs_update(&st, y, x_ref, u_ref, u);
    printf("%.17g %.17g %.17g %.17g\\n", (double)u[0], (double)u[1], (double)u[2], (double)u[3]);
    return 0;
}}
```

built and run here with:

```sh
cc -std=c99 -O2 {flags} -o example example.c {SOURCE}{daqp_files} -lm
./example
```

For a Cortex-M4F (an STM32F4, as on a Crazyflie 2.1), export with `--float32` and compile the same files with
`arm-none-eabi-gcc -mcpu=cortex-m4 -mthumb -mfpu=fpv4-sp-d16 -mfloat-abi=hard -O2 -c`.
"""
