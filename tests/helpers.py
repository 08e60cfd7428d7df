"""Small helpers shared by the closed-loop tests."""

from __future__ import annotations

import contextlib
import io
import subprocess
import sys
import textwrap
import time
from pathlib import Path

import pytest

from quadsim.scenario import Scenario, load_scenario
from quadsim.sim.flight import prepare_flight
from quadsim.sim.loop import fly


def scenario_file(tmp_path: Path, text: str, name: str = "case.toml") -> Path:
    path = tmp_path / name
    path.write_text(textwrap.dedent(text))
    return path


def flown(scenario: str | Path | Scenario, **kw):
    """Fly a scenario (name, path or value) with prepare_flight's keyword overrides; return the Run."""
    sc = scenario if isinstance(scenario, Scenario) else load_scenario(scenario)
    return fly(prepare_flight(sc, **kw))


def first_samples(run, rows: int):
    """A Run cut to its first ``rows`` samples, as a flight stopped there records them (every per-sample array
    cut to ``rows``, every per-update one to the updates among them)."""
    import dataclasses

    import numpy as np

    updates = int(np.count_nonzero(run.update_rows < rows))
    per_sample = ("t", "x", "x_ref", "y", "u", "thrust", "wind", "estimate", "air", "airspeed", "rotor_speed",
                  "rotor_aero", "delivered", "battery")
    per_update = ("update_rows", "saturated", "solve_time_s", "fallbacks")
    cut = {name: None if getattr(run, name) is None else getattr(run, name)[:rows] for name in per_sample}
    cut.update({name: getattr(run, name)[:updates] for name in per_update})
    return dataclasses.replace(run, **cut)


def quadsim(*args: str, cwd: Path | None = None, timeout: float = 300) -> subprocess.CompletedProcess:
    """``quadsim ARGS`` as a command of its own (``python -m quadsim``): for what needs a process (its exit status
    as the shell sees it, signals, a fresh interpreter, plugins found from the current folder)."""
    return subprocess.run([sys.executable, "-m", "quadsim", *map(str, args)], capture_output=True, text=True,
                          cwd=cwd, timeout=timeout)


def cli(*args: str, cwd: Path | None = None) -> subprocess.CompletedProcess:
    """``quadsim ARGS`` in this process, through ``quadsim.cli.main`` (what ``python -m quadsim`` calls), its
    standard output and error captured: the same exit code and text as the command, without a new interpreter's
    two seconds of imports, and seen by mutation testing (which sees only in-process tests). An argparse refusal
    or ``--help``/``--version`` (``SystemExit``) gives its exit code as the command would."""
    from quadsim.cli import main

    out, err = io.StringIO(), io.StringIO()
    with contextlib.chdir(cwd or Path.cwd()), contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        try:
            code = main([str(a) for a in args])
        except SystemExit as stop:
            code = stop.code if isinstance(stop.code, int) else (0 if stop.code is None else 1)
    return subprocess.CompletedProcess(["quadsim", *map(str, args)], code, out.getvalue(), err.getvalue())


def wait_for(condition, what: str, timeout: float) -> None:
    """Poll ``condition()`` (a file, a size, a line) every 20 ms until it holds; fail naming ``what`` after timeout s."""
    deadline = time.monotonic() + timeout
    while not condition():
        if time.monotonic() > deadline:
            raise AssertionError(f"timed out after {timeout:g} s waiting for {what}")
        time.sleep(0.02)


def quadsim_background(*args: str) -> subprocess.Popen:
    """``quadsim ARGS`` started and left running (to be signalled), its output captured as text."""
    return subprocess.Popen([sys.executable, "-m", "quadsim", *map(str, args)], stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True)


def assert_clean_refusal(text: str, source: str = "") -> None:
    """A refusal as quadsim words one: a first line naming the source (``source``, if given), then only the
    indented lines of further problems; never a traceback."""
    lines = text.split("\n")
    assert text and "Traceback" not in text
    assert lines[0].startswith(source) and not lines[0].startswith(" ")
    assert all(line.startswith("  ") for line in lines[1:]), text


def processes() -> dict[int, tuple[str, int, int]]:
    """Every process now: pid -> (state letter, parent pid, process group), from /proc (Linux)."""
    out = {}
    for entry in Path("/proc").iterdir():
        if entry.name.isdigit():
            try:
                fields = (entry / "stat").read_text().rsplit(")", 1)[1].split()
            except OSError:
                continue
            out[int(entry.name)] = (fields[0], int(fields[1]), int(fields[2]))
    return out



def busy_workers(pid: int) -> int:
    """How many pool workers of ``pid`` are running on a CPU now (state R): the fork server's children, which are
    grandchildren of ``pid`` (the fork server itself, importing quadsim at start-up, is not counted)."""
    table = processes()
    children = {p for p, (_, parent, _) in table.items() if parent == pid}
    return sum(1 for state, parent, _ in table.values() if parent in children and state == "R")


def fast_cases(values, *fast, ids=None):
    """A parametrized matrix's cases with every one but ``fast`` marked ``extended`` (so ``slow``): the fast subset
    (``pytest -m "not slow"``) flies the representatives, the whole suite and the mutation runs every case."""
    ids = list(ids) if ids is not None else [None] * len(values)
    return [pytest.param(v, id=i, marks=() if (v if i is None else i) in fast else pytest.mark.extended)
            for v, i in zip(values, ids)]


def _law_residual(flight, law, scale: float, updates: int = 80) -> tuple[float, float]:
    """A controller's own updates against its small-signal ``law`` (``controllers.base.LinearLaw``): the flight's
    controller reset at hover and fed ``updates`` deviations of standard deviation ``scale`` (m, m/s, rad, rad/s;
    the same draws for every scale); returns (the largest difference of their wrenches from the law's, the largest
    wrench deviation), N and N m. First order: the difference falls with the square of ``scale``."""
    import numpy as np

    ctrl, reference = flight.controller, flight.reference_samples()
    hover = reference.x[0].copy()
    rng = np.random.default_rng(7)
    ctrl.reset(hover.copy(), reference)
    trim = ctrl.update(0, 0.0, hover.copy())
    ctrl.reset(hover.copy(), reference)
    s = np.zeros(law.A.shape[0])
    worst = largest = 0.0
    for j in range(updates):
        e = rng.normal(0.0, scale, hover.size)
        u = ctrl.update(j, j / flight.rate_hz, hover + e) - trim
        w = law.C @ s + law.D @ e
        s = law.A @ s + law.B @ e
        worst, largest = max(worst, np.abs(u - w).max()), max(largest, np.abs(u).max())
    return worst, largest


def assert_law_is_first_order(flight, law) -> None:
    """The flight's controller and its small-signal ``law`` differ by second-order terms only: fed deviations a
    hundredth as large, the difference is a ten-thousandth (plus rounding), and at 1e-3 it is under a hundredth of
    the response."""
    big, response = _law_residual(flight, law, 1e-3)
    small, _ = _law_residual(flight, law, 1e-5)
    assert response > 1e-4  # the law acts
    assert small < 1e-3 * big + 1e-12  # the difference falls with the square of the input: second order
    assert big < 1e-2 * response
