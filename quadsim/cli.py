"""The ``quadsim`` command line.

Every subcommand reports bad input as one line on stderr with exit code 2 (``UserError``), never a traceback.
Exit codes (``EXIT``): 0 done, 1 replay without a display, 2 bad input, 3 a flight crashed, diverged or was lost, 4 an
output file could not be written, 130 interrupted by Ctrl-C (SIGINT), 143 stopped by SIGTERM, 129 by SIGHUP.
SIGTERM (what schedulers, ``timeout`` and systemd send) and SIGHUP (a closing terminal) end a command exactly as
Ctrl-C does (``quadsim.interrupts``): flights end as interrupted, what was flown is written, a sweep keeps its
rows and says how to resume.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import signal
import sys
from collections.abc import Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Any

from quadsim.errors import OutputError, UserError, describe_os_error
from quadsim.interrupts import StopSignals, exit_code

if TYPE_CHECKING:  # numpy and the rest are imported by the commands that use them, after the stop signals are
    import numpy as np  # handled (main): a Ctrl-C during start-up is then quadsim's to report, not a traceback

EXIT = {"done": 0, "no display": 1, "bad input": 2, "flight failed": 3, "output not written": 4,
        "interrupted": exit_code(signal.SIGINT), "terminated": exit_code(signal.SIGTERM),
        "hung up": exit_code(signal.SIGHUP)}
"""The command line's exit codes."""


def _positive_float(text: str) -> float:
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a number, got {text!r}") from None
    if not value > 0.0 or not math.isfinite(value):
        raise argparse.ArgumentTypeError(f"expected a finite number > 0, got {text!r}")
    return value


def _port(text: str) -> int:
    value = _positive_int(text)
    if value > 65535:
        raise argparse.ArgumentTypeError(f"expected a port, 1 to 65535, got {text!r}")
    return value


def _positive_int(text: str) -> int:
    value = _non_negative_int(text)
    if value < 1:
        raise argparse.ArgumentTypeError(f"expected a whole number >= 1, got {text!r}")
    return value


def _non_negative_int(text: str) -> int:
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a whole number, got {text!r}") from None
    if value < 0:
        raise argparse.ArgumentTypeError(f"expected a whole number >= 0, got {text!r}")
    return value


def _matrix_text(name: str, M: np.ndarray, rows: Sequence[str], cols: Sequence[str]) -> str:
    width = max(11, *(len(c) + 2 for c in cols))
    head = " " * 10 + "".join(f"{c:>{width}}" for c in cols)
    lines = [f"{name} ({M.shape[0]}x{M.shape[1]}):", head]
    for r, row in zip(rows, M):
        lines.append(f"{r:>10}" + "".join(f"{v:>{width}.4g}" if v != 0 else f"{'0':>{width}}" for v in row))
    return "\n".join(lines)


def cmd_linearize(args: argparse.Namespace) -> int:
    import numpy as np

    from quadsim.sim.world import build_world, resolve_model
    from quadsim.vehicle import state as S
    from quadsim.vehicle.fdlinear import mujoco_hover_model
    from quadsim.vehicle.linear import discretize, hover_model
    from quadsim.vehicle.params import VehicleParams

    try:
        path = resolve_model(args.vehicle)
    except FileNotFoundError as exc:
        raise UserError(f"--vehicle: {exc}") from None
    world = build_world(path)
    params = VehicleParams.from_model(world)
    model = hover_model(params)
    A_mj, B_mj = mujoco_hover_model(world)
    diff_A, diff_B = float(np.abs(A_mj - model.A).max()), float(np.abs(B_mj - model.B).max())
    discrete = discretize(model, args.dt) if args.dt else None

    if args.json:
        out = {
            "vehicle": str(path),
            "state": list(S.STATE_NAMES),
            "input": list(S.INPUT_NAMES),
            "operating_point": {"x": model.x_op.tolist(), "u": model.u_op.tolist()},
            "A": model.A.tolist(),
            "B": model.B.tolist(),
            "mujoco": {"A": A_mj.tolist(), "B": B_mj.tolist(), "max_abs_diff_A": diff_A, "max_abs_diff_B": diff_B},
        }
        if discrete is not None:
            out.update(dt=args.dt, Ad=discrete.A.tolist(), Bd=discrete.B.tolist())
        print(json.dumps(out))
        return 0

    print(f"Hover linearization of {path.name}: dx/dt = A x + B (u - u_op), u_op = [m g, 0, 0, 0] = "
          f"[{params.hover_thrust:.4g} N, 0, 0, 0]")
    print(_matrix_text("A", model.A, S.STATE_NAMES, S.STATE_NAMES))
    print(_matrix_text("B", model.B, S.STATE_NAMES, S.INPUT_NAMES))
    if discrete is not None:
        print(f"\nZero-order hold at dt = {args.dt:g} s:")
        print(_matrix_text("Ad", discrete.A, S.STATE_NAMES, S.STATE_NAMES))
        print(_matrix_text("Bd", discrete.B, S.STATE_NAMES, S.INPUT_NAMES))
    print("\nMuJoCo (mjd_transitionFD at hover, converted to thesis coordinates):")
    print(_matrix_text("A_mujoco", A_mj, S.STATE_NAMES, S.STATE_NAMES))
    print(_matrix_text("B_mujoco", B_mj, S.STATE_NAMES, S.INPUT_NAMES))
    print(f"\nlargest difference analytic vs MuJoCo: A {diff_A:.3g}, B {diff_B:.3g}")
    return 0


def parse_option_value(text: str) -> Any:
    """A command-line option value as TOML (``0.05``, ``[1, 2]``, ``"daqp"``), else the bare string."""
    import tomllib

    try:
        return tomllib.loads(f"v = {text}")["v"]
    except tomllib.TOMLDecodeError:
        return text


def _options(pairs: Sequence[str]) -> dict:
    out = {}
    for pair in pairs or ():
        key, sep, value = pair.partition("=")
        if not sep or not key:
            raise UserError(f"--option {pair!r}: expected KEY=VALUE (e.g. max_position=0.05 or "
                            "model3.max_position=0.05)")
        out[key.strip()] = parse_option_value(value.strip())
    return out


def _out_dir(args: argparse.Namespace, default: str) -> Path:
    """``--out``, else ``runs/<default>`` with ``default`` made a safe folder name (a scenario's name, which may
    come from someone else's file, never chooses where files land)."""
    from quadsim.validation import safe_folder_name

    return Path(args.out) if args.out else Path("runs") / safe_folder_name(default)


def _progress_bar(total: int, desc: str):
    from tqdm import tqdm

    return tqdm(total=total, desc=desc, unit="sample", leave=False, disable=None, file=sys.stderr)


def _with_vehicle(scenario, vehicle: str | None):
    """The scenario flown on ``--vehicle`` (a shipped vehicle's name or an MJCF file, relative to the current folder),
    checked here so that a bad one is refused naming the flag."""
    if vehicle is None:
        return scenario
    from quadsim.errors import VehicleModelError
    from quadsim.sim.vehicle_file import load_vehicle
    from quadsim.sim.world import resolve_model

    try:
        path = resolve_model(vehicle, Path.cwd())
        load_vehicle(path)
    except FileNotFoundError as exc:
        raise UserError(f"--vehicle: {exc}") from None
    except VehicleModelError as exc:
        raise UserError(f"--vehicle: {path}: {exc}") from None
    shipped = Path(vehicle).suffix != ".xml" and Path(vehicle).parent == Path(".")
    return scenario.with_overrides(vehicle={"model": vehicle if shipped else str(path.resolve())})


def _vehicle_suffix(vehicle: str | None) -> str:
    """``-crazyflie`` for a run on ``--vehicle crazyflie`` (its default folder is not the scenario's own vehicle's)."""
    return f"-{Path(vehicle).stem}" if vehicle else ""


RUN_FLAGS = dict(controller="--controller", rate="--rate", options="--option", plant="--plant", seed="--seed",
                 viewer="--viewer", estimator="--estimator")
"""What a flight's errors call each override when ``quadsim run`` gave it (``quadsim.sim.plan.Sources``)."""
COMPARE_FLAGS = dict(controller="--controllers", rate="--rate", options="--option", plant="--plants", seed="--seed",
                     estimator="--estimator")
"""... when ``quadsim compare`` gave it."""
EXPORT_FLAGS = dict(controller="the controller argument", rate="--rate", options="--option")
"""... when ``quadsim export`` gave it."""


def cmd_run(args: argparse.Namespace) -> int:
    """``quadsim run``: the flight planned once (its names make the default folder; bad input is refused there, in
    the flags' names), then ``quadsim.api.fly_plan`` with a progress bar, and a summary."""
    import warnings

    from quadsim.api import fly_plan
    from quadsim.errors import FlightWarning
    from quadsim.outputs.report import run_summary
    from quadsim.scenario import load_scenario
    from quadsim.sim.plan import FlightRequest, Sources, plan_flight

    scenario = _with_vehicle(load_scenario(args.scenario), args.vehicle)
    flags = Sources(**RUN_FLAGS)
    plan = plan_flight(FlightRequest(scenario, args.controller, args.plant, args.rate, args.seed, _options(args.option),
                                     args.estimator, flags))
    out = _out_dir(args, f"{scenario.title}-{plan.controller_name}-{plan.scenario.plant.kind}"
                         f"{_vehicle_suffix(args.vehicle)}")
    n, sample_dt = plan.timing.n_samples, plan.timing.sample_dt
    label = f"{plan.controller_name} on {plan.scenario.plant.kind}"
    bar = _progress_bar(n, label)
    last, tenth = [0], [0]
    logged = bar.disable and n >= LOGGED_PROGRESS_SAMPLES

    def progress(done: int, total: int) -> None:
        bar.update(done - last[0])
        last[0] = done
        if logged and done * 10 // total > tenth[0]:  # no terminal (a log, a scheduler): a line per tenth
            tenth[0] = done * 10 // total
            print(f"quadsim: {label}: {done * sample_dt:.0f} of {plan.scenario.duration:g} s flown",
                  file=sys.stderr, flush=True)

    try:
        with warnings.catch_warnings():
            warnings.simplefilter("always", FlightWarning)
            warnings.showwarning = _say_warning
            run = fly_plan(plan, out=out, record=not args.no_recording, progress=progress, viewer=args.viewer,
                           sources=flags)
    except OutputError as exc:
        if exc.document is not None:
            print(run_summary(exc.document))
        if exc.written:
            print(f"  wrote {', '.join(str(p) for p in exc.written)}")
        raise
    finally:
        bar.close()
    print(run_summary(run.metrics))
    print(f"  wrote {', '.join(str(p) for p in run.files)}")
    return _exit_code([run])


def _say_warning(message: Warning | str, *where: Any, **how: Any) -> None:
    """A warning as the command line says it: ``quadsim: warning: ...`` on stderr (``warnings.showwarning``'s
    other arguments, where in the code it was raised, are not for the user)."""
    print(f"quadsim: warning: {message}", file=sys.stderr)


LOGGED_PROGRESS_SAMPLES = 10_000
"""Without a terminal, a run of at least this many samples (100 s at 10 ms) says its progress in lines."""


def _exit_code(runs) -> int:
    from quadsim.sim.status import Status

    statuses = {r.status for r in runs}
    if Status.INTERRUPTED in statuses:
        return EXIT["interrupted"]
    if any(s.failed for s in statuses):
        return 3
    return 0


def _names(text: str | None, what: str) -> list[str] | None:
    if text is None:
        return None
    names = [n.strip() for n in text.split(",") if n.strip()]
    if not names:
        raise UserError(f"--{what}: expected a comma-separated list of names")
    return names


def cmd_compare(args: argparse.Namespace) -> int:
    """``quadsim compare``: ``quadsim.compare`` with the flags' names in its errors, a bar, and the table."""
    import warnings

    from quadsim.batch.parallel import default_workers, start_early
    from quadsim.errors import FlightWarning

    workers = args.workers or default_workers()
    start_early(workers)  # the workers' imports run while this process does its own
    from quadsim.api import compare
    from quadsim.controllers import registry
    from quadsim.outputs.report import compare_table
    from quadsim.scenario import load_scenario
    from quadsim.sim.plan import Sources
    from quadsim.sim.plant import COMPARED_PLANTS
    from quadsim.sim.status import Status

    scenario = _with_vehicle(load_scenario(args.scenario), args.vehicle)
    controllers = _names(args.controllers, "controllers") or registry.names()
    plants = _names(args.plants, "plants") or list(COMPARED_PLANTS)
    total = len(controllers) * len(plants)
    from tqdm import tqdm

    # drawn after a second: the flights' input is checked first, and a refusal leaves no bar behind on a terminal
    bar = tqdm(total=total, desc=f"compare {scenario.title}", unit="run", leave=False, disable=None,
               file=sys.stderr, delay=1.0)
    done = [0]

    def on_run(run) -> None:
        done[0] += 1
        bar.set_postfix_str(f"{run.controller} on {run.plant}: {run.status}")
        bar.update(1)
        if bar.disable:  # no terminal to draw a bar on (a log, a pipe): one line per flight instead
            print(f"quadsim: {run.controller} on {run.plant}: {run.status} ({done[0]}/{bar.total})", file=sys.stderr,
                  flush=True)

    try:
        with warnings.catch_warnings():
            warnings.simplefilter("always", FlightWarning)
            warnings.showwarning = _say_warning
            result = compare(scenario, controllers, plants, rate_hz=args.rate, seed=args.seed,
                             options=_options(args.option), workers=workers,
                             out=_out_dir(args, f"compare-{scenario.title}{_vehicle_suffix(args.vehicle)}"),
                             record=not args.no_recording,
                             on_run=on_run, sources=Sources(**COMPARE_FLAGS), estimator=args.estimator)
    except OutputError as exc:
        if exc.document is not None:
            rows = exc.document["runs"]
            print(compare_table(rows, _axes(rows)))
        if exc.written:
            print(f"\nwrote {', '.join(str(p) for p in exc.written)}")
        raise
    finally:
        bar.close()
    runs = result.runs
    if args.json:
        import json

        from quadsim.outputs.artifacts import json_safe

        print(json.dumps(json_safe(result.document())))
    else:
        print(result.table())
        print(f"\nwrote {', '.join(str(p) for p in result.files)}")
    code = EXIT["interrupted"] if len(runs) < total else _exit_code(runs)  # only a stop leaves flights unflown
    if code == EXIT["interrupted"]:
        complete = sum(1 for r in runs if r.status is not Status.INTERRUPTED)
        print(f"quadsim: interrupted: {complete} of {total} flights complete, {len(runs) - complete} cut short "
              f"(in compare.json as interrupted)", file=sys.stderr)
    return code


def _axes(rows: list[dict[str, Any]]) -> list[str]:
    """The referenced axes of a comparison's metrics documents: the first one's RMSE keys, in the scenario's order
    (``position`` aside, the 3-D error over them)."""
    return [a for a in rows[0]["rmse"] if a != "position"] if rows else []


def cmd_replay(args: argparse.Namespace) -> int:
    import subprocess

    from quadsim.outputs.viewer import has_display

    path = Path(args.file)
    if not path.is_file():
        raise UserError(f"{path}: no such recording")
    if path.suffix != ".rrd":
        raise UserError(f"{path}: not a rerun recording (expected a .rrd file)")
    rerun = [sys.executable, "-m", "rerun"]
    if not args.web and (args.bind is not None or args.port is not None):
        raise UserError(f"{'--bind' if args.bind is not None else '--port'}: only with --web")
    if args.web:
        from quadsim.outputs.viewer import free_port, web_viewer_url

        host, port = args.bind or "127.0.0.1", args.port or 9090
        free_port(host, port, "--port" if args.port else "--port (default 9090)")
        grpc = free_port(host, 0, "--bind")
        print(f"serving {path} at {web_viewer_url(host, port, grpc)} (Ctrl-C stops it)", flush=True)
        env = {**os.environ, "RUST_LOG": os.environ.get("RUST_LOG", "warn")}  # the URL above, not rerun's INFO log
        return subprocess.call(rerun + ["--web-viewer", "--bind", host, "--web-viewer-port", str(port), "--port",
                                        str(grpc), str(path)], env=env)
    if not has_display():
        print(f"quadsim: no display on this machine; serve it to a browser with 'quadsim replay --web {path}' "
              f"(or 'rerun --web-viewer {path}'), or list its contents with 'rerun rrd print {path}'",
              file=sys.stderr)
        return 1
    return subprocess.call(rerun + [str(path)])


def cmd_sweep(args: argparse.Namespace) -> int:
    from tqdm import tqdm

    from quadsim.batch.lockstep.groups import BATCH
    from quadsim.batch.parallel import default_workers
    from quadsim.batch.sweep.output import summary_table
    from quadsim.batch.sweep.plan import MAX_FLIGHTS, check_size, describe_size
    from quadsim.batch.sweep.run import run_sweep
    from quadsim.batch.sweep.spec import load_sweep

    sweep = load_sweep(args.sweep)
    out = _out_dir(args, f"sweep-{sweep.title}")
    batch = args.batch or BATCH
    # a pool of every core, each worker flying batches on one thread, by default: measured (docs/speed.md), it beats
    # one process stepping its batches on every core once a sweep has more than a few hundred flights or flies the
    # ODE plants (whose batches are numpy on one thread), and loses by less than its start-up on a small MuJoCo one
    workers, threads = args.workers or default_workers(), args.threads or 1
    total = check_size(sweep, args.max_flights or MAX_FLIGHTS)
    where = f"on {args.cluster}" if args.cluster else f"on {workers} worker{'s' if workers > 1 else ''}"
    if batch > 1:
        where += f" in batches of up to {batch}" + (f" on {threads} threads" if threads > 1 else "")
    rows = out / "rows.csv"
    flown = max(0, len(rows.read_text().splitlines()) - 1) if args.resume and rows.is_file() else 0
    resuming = f"; {flown} flown before, the rest now" if flown else ""
    print(f"quadsim: sweep {sweep.title}: {describe_size(sweep.spec)} {where}{resuming}", file=sys.stderr, flush=True)
    bar = tqdm(total=total, desc=f"sweep {sweep.title}", unit="flight", disable=None, file=sys.stderr)
    pace = _SweepPace(sweep.title, workers, said=not bar.disable)  # a terminal's bar shows its own time left

    def on_row(row, done, all_flights) -> None:
        bar.n = done
        bar.set_postfix_str(f"sample {row['sample']} {row['controller']}: {row['status']}")
        bar.refresh()
        pace.landed(done, all_flights)

    try:
        result = run_sweep(sweep, out, workers=workers, cluster=args.cluster, resume=args.resume, on_row=on_row,
                           max_flights=args.max_flights or MAX_FLIGHTS, batch=batch, threads=threads)
    finally:
        bar.close()
    print(summary_table(result.summary))
    print(f"\nwrote {', '.join(str(p) for p in result.files)}")
    if not result.complete:
        print(f"quadsim: interrupted after {len(result.rows)} of {total} flights; continue with: quadsim sweep "
              f"{args.sweep} --out {out} --resume", file=sys.stderr)
        return EXIT["interrupted"]
    return 0


class _SweepPace:
    """The sweep's time left, said once on stderr, measured from its flights as they land: the rate between the first
    one and the tenth of those to fly (at least four per worker), so the workers' start-up is not counted in."""

    def __init__(self, title: str, workers: int, said: bool = False):
        import time

        self.title, self.workers, self.said, self.clock = title, workers, said, time.perf_counter
        self.first: tuple[int, float] | None = None

    def landed(self, done: int, total: int) -> None:
        if self.said:
            return
        now = self.clock()
        if self.first is None:
            self.first = (done, now)
            return
        first_done, first_time = self.first
        to_fly = total - first_done + 1  # this run's flights (those of an earlier run, on resume, excluded)
        if done - first_done < max(4 * self.workers, to_fly // 10) or done >= total:
            return
        rate = (done - first_done) / max(now - first_time, 1e-9)
        resumed = f" ({first_done - 1} flown before, resumed)" if first_done > 1 else ""
        left = _duration((total - done) / rate)
        print(f"quadsim: sweep {self.title}: {done} of {total} flights{resumed}; about {left} more at the pace "
              "measured so far", file=sys.stderr, flush=True)
        self.said = True


def _duration(seconds: float) -> str:
    """A wall time as a person says it: 40 s, 12 min, 3.5 h, 2.1 days."""
    if seconds < 90:
        return f"{seconds:.0f} s"
    if seconds < 5400:
        return f"{seconds / 60:.0f} min"
    if seconds < 172800:
        return f"{seconds / 3600:.1f} h"
    return f"{seconds / 86400:.1f} days"


def cmd_export(args: argparse.Namespace) -> int:
    """``quadsim export``: a design as self-contained C in --out, which ``--controller DIR`` then flies."""
    from quadsim.export.folder import export
    from quadsim.scenario import load_scenario
    from quadsim.sim.plan import Sources

    scenario = _with_vehicle(load_scenario(args.scenario), args.vehicle)
    done = export(scenario, args.controller, args.out, rate_hz=args.rate, options=_options(args.option),
                  float32=args.float32, daqp_source=args.daqp_source, sources=Sources(**EXPORT_FLAGS))
    law, m = done.law, done.manifest
    files = sorted(p.name for p in done.folder.iterdir() if not p.name.startswith("."))
    print(f"exported {law.design} at {law.rate_hz:g} Hz ({'single' if m['float32'] else 'double'} precision, "
          f"{m['constant_bytes']} bytes of constant data) to {done.folder}: {', '.join(files)}")
    print(f"fly it: quadsim run {args.scenario} --controller {done.folder}; build it: see {done.folder}/README.md")
    return 0


def cmd_scenarios(args: argparse.Namespace) -> int:
    from quadsim.batch.sweep.spec import available_sweeps
    from quadsim.scenario import available_scenarios

    scenarios, sweeps = available_scenarios(), available_sweeps()
    width = max(len(n) for n in [*scenarios, *sweeps])
    print("scenarios (quadsim run NAME, quadsim compare NAME):")
    for name, path in scenarios.items():
        print(f"  {name:<{width}}  {_first_comment(path)}")
    print("sweeps (quadsim sweep NAME):")
    for name, path in sweeps.items():
        print(f"  {name:<{width}}  {_first_comment(path)}")
    return 0


def _first_comment(path: Path) -> str:
    """The first sentence of a file's leading comment (its description)."""
    lines = []
    for line in path.read_text(encoding="utf-8").splitlines():
        if not line.startswith("#"):
            break
        lines.append(line.lstrip("# ").strip())
    text = " ".join(lines)
    return text.split(". ")[0].rstrip(".") + "." if text else ""


def cmd_controllers(args: argparse.Namespace) -> int:
    from quadsim.controllers import registry

    listed = list(registry.BUILT_IN) + registry.plugins()
    width = max(len(e.name) for e in listed if isinstance(e, registry.ControllerEntry))
    for e in listed:
        if isinstance(e, UserError):  # a plugin that does not load is listed with the reason
            print(f"quadsim: warning: {e}", file=sys.stderr)
            continue
        aliases = f" (also: {', '.join(e.aliases)})" if e.aliases else ""
        origin = "" if e.source == "built-in" else f" [{e.source}]"
        print(f"{e.name:<{width}}  {e.summary}, {e.default_rate_hz:g} Hz by default{aliases}{origin}")
    return 0


def cmd_vehicles(args: argparse.Namespace) -> int:
    from quadsim.sim.vehicle_file import describe
    from quadsim.sim.world import resolve_model
    from quadsim.vehicle.catalogue import CATALOGUE

    print("shipped vehicles (vehicle.model = NAME in a scenario; quadsim vehicle check FILE for your own):")
    for v in CATALOGUE:
        report = describe(resolve_model(v.name))
        print(f"\n{v.name}: {v.summary}{' (the default)' if v is CATALOGUE[0] else ''}")
        for line in report:
            print(f"  {line}")
        print(f"  to fly it as the real vehicle: plant.motor_model = \"speed\", plant.motor_tau = {v.motor_tau:g}, "
              f"aero = \"{v.aero}\"")
        print(f"  sources: {v.source}")
    return 0


def cmd_vehicle_check(args: argparse.Namespace) -> int:
    from quadsim.errors import VehicleModelError
    from quadsim.sim.vehicle_file import describe

    path = Path(args.file)
    if not path.is_file():
        raise UserError(f"{path}: no such file")
    try:
        report = describe(path)
    except VehicleModelError as exc:
        raise UserError(f"{path}: {exc}") from None
    print(f"{path}: quadsim can fly this vehicle. What it reads from the file:")
    for line in report:
        print(f"  {line}")
    return 0


class _Parser(argparse.ArgumentParser):
    """argparse, but a bad argument is one line (``quadsim: error: ...``, exit 2) instead of the usage block."""

    def error(self, message: str):
        self.exit(2, f"quadsim: error: {message} (see '{self.prog} --help')\n")


def build_parser() -> argparse.ArgumentParser:
    from quadsim import __version__

    parser = _Parser(
        prog="quadsim",
        description="Fly linear quadrotor controllers on the hover model, its nonlinear ODE and MuJoCo physics.",
        epilog="exit codes: 0 done; 2 bad input (one line naming the flag or the file and key); 3 a flight of run or "
               "compare crashed, diverged or was lost (a sweep counts them instead); 4 an output file could not be "
               "written (one line naming it and the OS error; the others are written); 130 interrupted (Ctrl-C; what "
               "was flown is written); 143 stopped by SIGTERM, 129 by SIGHUP (as Ctrl-C); 1 replay found no display "
               "(use --web)",
    )
    parser.add_argument("--version", action="version", version=f"quadsim {__version__}")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", required=True, parser_class=_Parser)

    common = _Parser(add_help=False)
    common.add_argument("--rate", type=_positive_float, help="control rate in Hz (default: scenario, else controller)")
    common.add_argument("--seed", type=_non_negative_int, help="random seed (default: the scenario's)")
    common.add_argument("--no-recording", action="store_true", help="do not write the rerun recording")
    common.add_argument("--vehicle", help="fly this vehicle instead of the scenario's: a shipped name (see 'quadsim "
                        "vehicles') or an MJCF file")
    common.add_argument("--option", action="append", metavar="KEY=VALUE",
                        help="controller option, e.g. max_position=0.05 or model3.max_position=0.05 (repeatable)")
    common.add_argument("--estimator", help="what the controller is handed: measured (the readings as delivered), "
                        "predicted, a plugin's name or an import path module:factory (default: the scenario's "
                        "[estimator])")

    run = sub.add_parser("run", parents=[common], help="fly one scenario with one controller")
    run.add_argument("--out", help="output folder (default: runs/<scenario>-<controller>-<plant>[-<vehicle>]/)")
    run.add_argument("scenario", help="scenario file or shipped scenario name (see 'quadsim scenarios')")
    run.add_argument("--controller", help="controller name, alias or import path module:factory (default: the "
                     "scenario's; see 'quadsim controllers')")
    run.add_argument("--plant", help="mujoco, nonlinear or linear (default: the scenario's)")
    run.add_argument("--viewer", action="store_true", help="watch live in MuJoCo's viewer (needs a display)")
    run.set_defaults(func=cmd_run)

    cmp = sub.add_parser("compare", parents=[common], help="fly every controller on every plant, print a table")
    cmp.add_argument("--out", help="output folder (default: runs/compare-<scenario>[-<vehicle>]/)")
    cmp.add_argument("scenario", help="scenario file or shipped scenario name")
    cmp.add_argument("--controllers", help="comma-separated controller names (default: all)")
    cmp.add_argument("--plants", help="comma-separated plants (default: linear,nonlinear,mujoco)")
    cmp.add_argument("--json", action="store_true", help="print compare.json to stdout instead of the table")
    cmp.add_argument("--workers", type=_positive_int, help="processes flying at once (default: every core)")
    cmp.set_defaults(func=cmd_compare)

    sw = sub.add_parser("sweep", help="Monte Carlo over model mismatch: controllers x samples, with a summary")
    sw.add_argument("sweep", help="a sweep file or shipped sweep name (see 'quadsim scenarios')")
    sw.add_argument("--workers", type=_positive_int, help="local processes (default: every core)")
    sw.add_argument("--cluster", metavar="ADDRESS", help="a Dask scheduler, e.g. tcp://scheduler:8786")
    sw.add_argument("--out", help="output folder (default: runs/sweep-<name>)")
    sw.add_argument("--resume", action="store_true", help="continue an interrupted sweep in --out")
    sw.add_argument("--max-flights", type=_positive_int, default=None, metavar="N",
                    help="run a sweep of up to N flights (default: refuse more than 100,000)")
    sw.add_argument("--batch", type=_positive_int, default=None, metavar="N",
                    help="flights each worker flies in lockstep at once (default: 64; 1: one at a time)")
    sw.add_argument("--threads", type=_positive_int, default=None, metavar="K",
                    help="native threads stepping each worker's batches of MuJoCo flights (default: 1)")
    sw.set_defaults(func=cmd_sweep)

    rp = sub.add_parser("replay", help="open a recording in the rerun viewer (exit 1 if there is no display and no "
                        "--web)")
    rp.add_argument("file", help="a .rrd recording (e.g. runs/<name>/recording.rrd)")
    rp.add_argument("--web", action="store_true", help="serve rerun's web viewer instead (works without a display); "
                    "prints its URL")
    rp.add_argument("--bind", metavar="ADDRESS", help="with --web: the address to listen on (default 127.0.0.1, this "
                    "machine only; 0.0.0.0 for every interface)")
    rp.add_argument("--port", type=_port, help="with --web: the viewer page's port (default 9090)")
    rp.set_defaults(func=cmd_replay)

    ex = sub.add_parser("export", help="write a design as self-contained C99 (a header and a source), which "
                        "--controller DIR flies")
    ex.add_argument("controller", help="a built-in design: model1-model6 or mpc (see 'quadsim controllers')")
    ex.add_argument("--scenario", required=True, help="the scenario it is designed for (its rate, sensors, free "
                    "entries and vehicle), a file or a shipped name")
    ex.add_argument("--out", required=True, help="the folder to write (new, empty, or a previous export)")
    ex.add_argument("--rate", type=_positive_float, help="control rate in Hz (default: scenario, else controller)")
    ex.add_argument("--option", action="append", metavar="KEY=VALUE", help="design option, as for run")
    ex.add_argument("--vehicle", help="design for this vehicle instead of the scenario's")
    ex.add_argument("--float32", action="store_true", help="single precision, as a microcontroller's FPU runs it")
    ex.add_argument("--daqp-source", metavar="PATH", help="the MPC: a DAQP source distribution (.tar.gz) or its "
                    "folder (default: pip downloads the installed version's)")
    ex.set_defaults(func=cmd_export)

    sc = sub.add_parser("scenarios", help="list the shipped scenarios and sweeps")
    sc.set_defaults(func=cmd_scenarios)
    ct = sub.add_parser("controllers", help="list the controllers")
    ct.set_defaults(func=cmd_controllers)

    vs = sub.add_parser("vehicles", help="list the shipped vehicles with the parameters quadsim reads from them")
    vs.set_defaults(func=cmd_vehicles)
    vh = sub.add_parser("vehicle", help="vehicle files: 'quadsim vehicle check FILE'")
    vh_sub = vh.add_subparsers(dest="action", metavar="ACTION", required=True, parser_class=_Parser)
    check = vh_sub.add_parser("check", help="print what quadsim reads from an MJCF vehicle file, or the one "
                              "reason it refuses it (exit 2)")
    check.add_argument("file", help="an MJCF vehicle file (docs/vehicle.md says what it must contain)")
    check.set_defaults(func=cmd_vehicle_check)

    lin = sub.add_parser("linearize", help="print the hover model's A and B, analytic and from MuJoCo")
    lin.add_argument("--json", action="store_true", help="print one JSON object instead of tables")
    lin.add_argument("--dt", type=_positive_float, help="also print the ZOH discretization at this period (s)")
    lin.add_argument("--vehicle", default="hummingbird", help="shipped model name or MJCF path")
    lin.set_defaults(func=cmd_linearize)
    return parser


def _end_now(code: int) -> None:
    """End this process at once with ``code``, its output flushed, without the interpreter's exit handlers."""
    for stream in (sys.stdout, sys.stderr):
        try:
            stream.flush()
        except (OSError, ValueError):
            pass
    os._exit(code)


def _say_stopped(code: int) -> int:
    """Say that the command was stopped (by Ctrl-C, or by the signal its exit ``code`` names); return ``code``."""
    print("quadsim: interrupted" if code == EXIT["interrupted"] else
          f"quadsim: stopped by {signal.Signals(code - 128).name}", file=sys.stderr)
    return code


def main(argv: Sequence[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    with StopSignals() as stops:  # SIGTERM and SIGHUP end a command as Ctrl-C does, with their own exit codes

        def stopped(code: int) -> int:
            """An interrupted command's exit code says which signal stopped it."""
            return exit_code(stops.received[0]) if code == EXIT["interrupted"] and stops.received else code

        try:
            return stopped(args.func(args))
        except UserError as exc:
            print(f"quadsim: error: {exc}", file=sys.stderr)
            return EXIT["bad input"]
        except OutputError as exc:
            print(f"quadsim: error: {exc}", file=sys.stderr)
            if exc.unreleased_writer:  # rerun's exit handler would wait for the failed writer forever
                _end_now(EXIT["output not written"])
            return EXIT["output not written"]
        except KeyboardInterrupt:  # before or after a flight (a flight itself ends as "interrupted" and is written)
            return _say_stopped(stopped(EXIT["interrupted"]))
        except BrokenPipeError:  # output piped into a command that stopped reading (e.g. head)
            sys.stdout = open(os.devnull, "w")
            return 0
        except OSError as exc:  # a file or folder that could not be written (a full disk, no permission)
            where = f"{exc.filename}: " if exc.filename else ""
            print(f"quadsim: error: {where}{describe_os_error(exc)}", file=sys.stderr)
            return EXIT["output not written"]
        except Exception:
            if stops.received:  # the stop, turned into another error by a library it landed in (an import's
                return _say_stopped(stopped(EXIT["interrupted"]))  # ImportError, in MuJoCo's initialisation)
            raise
