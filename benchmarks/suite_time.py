"""The test suite's own time, as CI measures it, on two revisions side by side; and the suite beside a second copy.

    python benchmarks/suite_time.py BEFORE [AFTER] [--rounds 2]    # the pytest step of .ci/run, alternately
    python benchmarks/suite_time.py --beside [REV] [--runs 5]      # REV's suite with another copy running beside it

Each revision is cloned fresh from this repository into a folder of its own (``--work``, default a temporary
folder) and installed as ``.ci/run`` installs it (a new virtual environment, ``pip install -e ".[test]"``); then the
README's test command, ``pytest``, is run in it, as CI runs it, its output kept in ``--work`` (``round1-after.log``,
``run1-copy2.log``, ...). AFTER defaults to HEAD.

The first form alternates the revisions for ``--rounds`` rounds (this host's speed drifts by half within minutes:
a single before/after pair can mislead) and prints each run's wall time, its outcome line, the best of each
revision and their ratio. The second runs REV's suite ``--runs`` times, each time in two clones at once (so every
run has another copy of the suite beside it), and prints each run's outcome, wall time and the processes the two
left running (none expected: the suite's own check, tests/leftovers.py, fails a run that leaves one). Prints
numbers; asserts nothing.
"""

from __future__ import annotations

import argparse
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def checkout(rev: str, into: Path) -> Path:
    """A fresh clone of this repository at ``rev``, installed into its own ``.ci/venv`` as ``.ci/run`` does (one
    that a previous run of this script left in ``into``, at the same commit, is used as it is)."""
    if (into / ".ci" / "venv").is_dir() and _commit(into) == _commit(ROOT, rev):
        return into
    subprocess.run(["git", "clone", "-q", str(ROOT), str(into)], check=True)
    subprocess.run(["git", "-C", str(into), "checkout", "-q", rev], check=True)
    venv = into / ".ci" / "venv"
    subprocess.run([sys.executable, "-m", "venv", str(venv)], check=True)
    pip = [str(venv / "bin" / "python"), "-m", "pip", "install", "-q"]
    subprocess.run([*pip, "--upgrade", "pip"], check=True, capture_output=True)
    subprocess.run([*pip, "-e", ".[test]"], cwd=into, check=True, capture_output=True)
    return into


def _commit(tree: Path, rev: str = "HEAD") -> str:
    return subprocess.run(["git", "-C", str(tree), "rev-parse", rev], capture_output=True, text=True).stdout.strip()


def start_suite(tree: Path, log: Path) -> tuple[subprocess.Popen, float, Path]:
    """``pytest`` in ``tree`` with its own environment (as CI runs it), started now, its output into ``log``;
    (process, start time, log)."""
    env = {k: v for k, v in os.environ.items() if k not in ("VIRTUAL_ENV", "PYTHONPATH")}
    env["PATH"] = f"{tree / '.ci' / 'venv' / 'bin'}{os.pathsep}{env.get('PATH', '')}"
    with log.open("w") as out:
        proc = subprocess.Popen(["pytest", "-q", "-p", "no:cacheprovider"], cwd=tree, env=env, stdout=out,
                                stderr=subprocess.STDOUT, text=True)
    return proc, time.perf_counter(), log


def finish_suite(proc: subprocess.Popen, started: float, log: Path) -> tuple[float, str, int]:
    """(wall time in s, pytest's closing line and the tests that failed, exit status) of a suite started by
    ``start_suite``."""
    proc.wait()
    wall = time.perf_counter() - started
    lines = [line for line in log.read_text().splitlines() if line.strip()]
    failed = "".join(f"\n    {line}" for line in lines if line.startswith(("FAILED", "ERROR")))
    return wall, (lines[-1] if lines else "(no output)") + failed, proc.returncode


def left_running(tree: Path) -> list[str]:
    """Command lines of live processes started from ``tree``'s virtual environment."""
    found = []
    for entry in Path("/proc").iterdir():
        if entry.name.isdigit():
            try:
                command = (entry / "cmdline").read_bytes().replace(b"\0", b" ").decode(errors="replace")
            except OSError:
                continue
            if str(tree / ".ci" / "venv") in command:
                found.append(f"{entry.name}: {command[:120]}")
    return found


def side_by_side(before: str, after: str, rounds: int, work: Path) -> None:
    trees = {before: checkout(before, work / "before"), after: checkout(after, work / "after")}
    best: dict[str, float] = {}
    for round_ in range(1, rounds + 1):
        for rev, tree in trees.items():
            wall, outcome, code = finish_suite(*start_suite(tree, work / f"round{round_}-{tree.name}.log"))
            best[rev] = min(best.get(rev, wall), wall)
            print(f"round {round_}  {rev:>12}  {wall:7.1f} s  exit {code}  {outcome}", flush=True)
    print(f"best: {before} {best[before]:.1f} s, {after} {best[after]:.1f} s; "
          f"after / before = {best[after] / best[before]:.2f}")


def beside(rev: str, runs: int, work: Path) -> None:
    trees = [checkout(rev, work / "one"), checkout(rev, work / "two")]
    green = 0
    for run in range(1, runs + 1):
        started = [start_suite(tree, work / f"run{run}-copy{copy}.log") for copy, tree in enumerate(trees, 1)]
        results = [finish_suite(*s) for s in started]
        left = [p for tree in trees for p in left_running(tree)]
        for copy, (wall, outcome, code) in enumerate(results, 1):
            green += code == 0 and not left
            print(f"run {run} copy {copy}  {wall:7.1f} s  exit {code}  {outcome}", flush=True)
        print(f"run {run}: {len(left)} process(es) left running" + "".join(f"\n  {p}" for p in left), flush=True)
    print(f"{green} of {2 * runs} runs green with another copy of the suite beside them, none leaving a process")


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("revs", nargs="*", help="BEFORE [AFTER] (default AFTER: HEAD); with --beside: REV")
    parser.add_argument("--rounds", type=int, default=2, help="alternating rounds of the two revisions")
    parser.add_argument("--beside", action="store_true", help="run REV's suite with a second copy beside it")
    parser.add_argument("--runs", type=int, default=5, help="with --beside: how many times")
    parser.add_argument("--work", type=Path, help="where the clones go (default: a temporary folder, removed)")
    args = parser.parse_args()
    if args.beside and len(args.revs) > 1 or not args.beside and not 1 <= len(args.revs) <= 2:
        parser.error("give BEFORE [AFTER], or --beside [REV]")
    with tempfile.TemporaryDirectory(prefix="quadsim-suite-") as tmp:
        work = args.work or Path(tmp)
        if args.beside:
            beside(args.revs[0] if args.revs else "HEAD", args.runs, work)
        else:
            side_by_side(args.revs[0], args.revs[1] if len(args.revs) > 1 else "HEAD", args.rounds, work)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
