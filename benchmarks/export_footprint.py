"""What each exported design costs on a flight controller: its data, its state, its arithmetic and its time.

For every built-in design exported for ``figure8_fast`` (its rate, at the default options):

* the bytes of constant data (double precision) and of ``qs_state`` on this machine;
* the multiply-adds and sines/cosines of one update (``quadsim.export.law.multiply_adds``; for the MPC an update
  where no constraint binds);
* the update time of the C build (through ctypes, which adds about a microsecond) beside the Python design's, both
  fed the same measurements (a Python flight's), interleaved in one run, medians of every update;
* on a Cortex-M4F at 168 MHz (an STM32F405, a Crazyflie 2.1's): flash and RAM of the single-precision export
  compiled with ``arm-none-eabi-gcc`` (read by ``arm-none-eabi-size``: flash = text + data, RAM = data + bss plus a
  ``qs_state``), and an estimate of its update time: 6 cycles per multiply-add (a VLDR of each operand, 2 cycles
  each, and a VMLA.F32, 3 cycles, less the pipelining of consecutive loads: Cortex-M4 Technical Reference Manual,
  r0p1, section 7.2.3, "FPU instruction set", cycle counts) and 100 cycles per single-precision sine or cosine
  (an assumption for newlib's sinf/cosf, not measured here). Flash wait states (the ART accelerator hides most
  at 168 MHz) are not counted.

Prints a table; asserts nothing.   python benchmarks/export_footprint.py [--daqp-source PATH]
"""

from __future__ import annotations

import argparse
import shutil
import statistics
import subprocess
import tempfile
import time
from pathlib import Path

import numpy as np

DESIGNS = ["model1", "model2", "model3", "model4", "model5", "model6", "mpc"]
SCENARIO = "figure8_fast"
M4_HZ = 168e6
CYCLES_PER_MAC = 6
CYCLES_PER_TRIG = 100


def footprint(daqp_source: str | None = None, rounds: int = 3) -> list[dict]:
    """One row per design (module docstring); the Cortex-M4 columns are None without arm-none-eabi-gcc."""
    from quadsim.export.flown import ExportedController
    from quadsim.export.folder import export
    from quadsim.export.law import multiply_adds
    from quadsim.scenario import load_scenario
    from quadsim.sim.flight import prepare_flight
    from quadsim.sim.loop import fly

    scenario = load_scenario(SCENARIO)
    cross = shutil.which("arm-none-eabi-gcc") is not None and shutil.which("arm-none-eabi-size") is not None
    rows = []
    with tempfile.TemporaryDirectory(prefix="quadsim-footprint-") as tmp:
        for design in DESIGNS:
            source = Path(tmp) / "daqp" if design == "mpc" and (Path(tmp) / "daqp").exists() else daqp_source
            done = export(scenario, design, Path(tmp) / design, daqp_source=source)
            if design == "mpc" and not (Path(tmp) / "daqp").exists():
                shutil.copytree(done.folder / "daqp", Path(tmp) / "daqp")
            flight = prepare_flight(scenario, design)
            run = fly(flight)
            y = np.asarray(run.y)[np.asarray(run.update_rows)]
            python, reference = flight.controller, flight.reference_samples()
            exported = ExportedController(done.folder, done.manifest)
            times: dict[str, list[int]] = {"python": [], "c": []}
            for _ in range(rounds):
                for name, ctrl in (("python", python), ("c", exported)):
                    ctrl.reset(flight.x0, reference)
                    clock = time.perf_counter_ns
                    for j in range(len(y)):
                        start = clock()
                        ctrl.update(j, j / flight.rate_hz, y[j])
                        times[name].append(clock() - start)
            macs, trig = multiply_adds(done.law)
            row = {"design": design, "rate_hz": flight.rate_hz, "constant_bytes": done.manifest["constant_bytes"],
                   "state_bytes": int(exported._lib.qs_state_bytes()), "macs": macs, "trig": trig,
                   "python_us": statistics.median(times["python"]) / 1e3, "c_us": statistics.median(times["c"]) / 1e3,
                   "flash": None, "ram": None,
                   "m4_us": (CYCLES_PER_MAC * macs + CYCLES_PER_TRIG * trig) / M4_HZ * 1e6}
            if cross:
                row["flash"], row["ram"] = _cortex_m4(scenario, design, Path(tmp), source or daqp_source)
            rows.append(row)
    return rows


def _cortex_m4(scenario, design: str, tmp: Path, daqp_source) -> tuple[int, int]:
    """(flash, RAM) bytes of the single-precision export built for a Cortex-M4F."""
    from quadsim.export.folder import export
    from quadsim.export.toolchain import CORTEX_M4F, build_flags, cross_objects

    folder = tmp / f"{design}-m4"
    done = export(scenario, design, folder, float32=True, daqp_source=tmp / "daqp" if design == "mpc" else None)
    out = tmp / f"{design}-m4-objects"
    out.mkdir()
    objects = cross_objects(folder, out, done.law.mpc is not None)
    probe = out / "probe.c"
    probe.write_text('#include "quadsim_controller.h"\nqs_state qs_probe_state;\n')
    subprocess.run(["arm-none-eabi-gcc", *CORTEX_M4F, "-std=c99", *build_flags(True, done.law.mpc is not None),
                    "-c", str(probe), "-o", str(out / "probe.o")], cwd=folder, check=True)
    text = subprocess.run(["arm-none-eabi-size", *map(str, objects)], capture_output=True, text=True,
                          check=True).stdout.splitlines()[1:]
    flash = ram = 0
    for line in text:
        t, d, b = (int(v) for v in line.split()[:3])
        flash += t + d
        ram += d + b
    state = subprocess.run(["arm-none-eabi-size", str(out / "probe.o")], capture_output=True, text=True,
                           check=True).stdout.splitlines()[1].split()
    return flash, ram + int(state[2])


def table(rows: list[dict]) -> str:
    head = ["design", "rate [Hz]", "constant data [B]", "state [B]", "multiply-adds / update", "sin+cos / update",
            "Python update [us]", "C update [us]", "Cortex-M4F flash [B]", "Cortex-M4F RAM [B]",
            "Cortex-M4F update, estimated [us]"]
    lines = ["| " + " | ".join(head) + " |", "| --- |" + " ---: |" * (len(head) - 1)]
    for r in rows:
        cells = [r["design"], f"{r['rate_hz']:g}", str(r["constant_bytes"]), str(r["state_bytes"]), str(r["macs"]),
                 str(r["trig"]), f"{r['python_us']:.1f}", f"{r['c_us']:.1f}",
                 "-" if r["flash"] is None else str(r["flash"]), "-" if r["ram"] is None else str(r["ram"]),
                 f"{r['m4_us']:.0f}"]
        lines.append("| " + " | ".join(cells) + " |")
    return "\n".join(lines)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--daqp-source", help="a DAQP source distribution (default: pip downloads it)")
    args = parser.parse_args()
    print(table(footprint(args.daqp_source)))


if __name__ == "__main__":
    main()
