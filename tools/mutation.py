"""Mutation testing of quadsim's modules, group by group (``GROUPS``), with mutmut: which small changes to the code
(a flipped sign, a changed constant, a dropped term) the tests let through.

    python tools/mutation.py                     # every group below, then the survivors
    python tools/mutation.py physics control     # some groups
    python tools/mutation.py --list              # the groups, their modules and their tests

Not part of CI: it runs a group's tests once per mutant (mutmut 3 runs only the tests that reach the mutated
function), from minutes for a small module to hours for the whole list on two cores. Each group is run in a copy
of the checkout under ``--work`` (default ``/tmp/quadsim-mutation``) with mutmut configured for the group's modules and
the tests that are meant to pin them (``[tool.mutmut]`` written into the copy's pyproject.toml), so the checkout is
never touched. Slow tests are left out, except the ``extended`` ones (in-process, out of the fast subset for their
time alone): ``-m "not slow or extended"`` (a group whose tests are all slow for their time alone takes them all).
A run of hours may be stopped and taken up again, and a run followed by new tests brought up to date, without
starting over (``--resume``: mutmut's incremental run on the last copy, the checkout's files copied over it).

For each group it prints the counts (killed, survived, no tests, timeout) and every surviving mutant (``--diffs``:
as a diff), except those listed in ``tools/mutation_equivalent.toml``: mutants that cannot change behaviour a user
could see, each with the reason. Needs the dev extra (``pip install -e ".[dev]"``: the test extra and mutmut).
"""

from __future__ import annotations

import argparse
import json
import shutil
import subprocess
import sys
import tomllib
from collections import Counter
from dataclasses import dataclass
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


@dataclass(frozen=True)
class Group:
    """Modules mutated together and the tests meant to pin them."""

    name: str
    modules: tuple[str, ...]
    tests: tuple[str, ...]
    leave_out: str = ""
    """A pytest ``-k`` expression of tests left out of the group's runs (each named with why in ``GROUPS``)."""
    marks: str = "not slow or extended"
    """The ``-m`` expression of the group's tests: the fast subset and the ``extended`` ones, unless a group's tests
    are all slow for their time alone (said why in ``GROUPS``; "" for every test)."""
    timeout_constant: float = 1.0
    """CPU seconds added to a mutant's tests' recorded time before mutmut's multiplier makes it a time limit
    (mutmut's default, 1): more for a group whose tests share work the recording charged to one test only."""


GROUPS = [
    Group("physics", ("quadsim/vehicle/mixer.py", "quadsim/vehicle/dynamics.py", "quadsim/vehicle/linear.py",
                      "quadsim/sim/plant.py", "quadsim/sim/wind.py"),
          ("tests/test_mixer.py", "tests/test_model.py", "tests/test_linear.py", "tests/test_plants.py",
           "tests/test_pinned.py", "tests/test_aero.py")),
    Group("control", ("controllers/cascade.py", "controllers/lqr.py", "controllers/design.py"),
          ("tests/test_controllers.py", "tests/test_thesis_models.py", "tests/test_pinned.py",
           "tests/test_design_refusals.py")),
    Group("metrics", ("quadsim/outputs/metrics.py",), ("tests/test_sim.py", "tests/test_metrics.py",
                                                       "tests/test_pinned.py", "tests/test_battery.py",
                                                       "tests/test_dropouts.py")),
    Group("mpc", ("controllers/mpc.py",),
          ("tests/test_mpc.py", "tests/test_mpc_constraints.py", "tests/test_pinned.py", "tests/test_heading.py",
           "tests/test_delay_margin.py", "tests/test_mpc_linear_law.py",
           "tests/test_mpc_estimate.py")),
    Group("interrupts", ("quadsim/interrupts.py",), ("tests/test_interrupts.py",)),
    Group("endings", ("quadsim/sim/endings.py",), ("tests/test_endings.py", "tests/test_sim.py", "tests/test_api.py",
                                                   "tests/test_battery.py")),
    Group("sensing", ("quadsim/sim/sensing.py",), ("tests/test_timing.py", "tests/test_estimators.py",
                                                   "tests/test_dropouts.py", "tests/test_imu.py",
                                                   "tests/test_sensing_edges.py")),
    Group("imu", ("quadsim/vehicle/imu.py",), ("tests/test_imu.py",)),
    Group("estimators", ("quadsim/estimators/base.py", "quadsim/estimators/measured.py",
                         "quadsim/estimators/predicted.py", "quadsim/estimators/registry.py"),
          ("tests/test_estimators.py", "tests/test_latency.py")),
    Group("ekf", ("quadsim/estimators/ekf.py",), ("tests/test_ekf.py", "tests/test_ekf_steps.py")),
    Group("delay_margin", ("quadsim/batch/delay_margin.py",), ("tests/test_delay_margin.py",)),
    Group("contract", ("controllers/contract.py",), ("tests/test_contract.py", "tests/test_plugins.py")),
    Group("lockstep", ("quadsim/batch/lockstep/loop.py", "quadsim/batch/lockstep/plants.py",
                       "quadsim/batch/lockstep/groups.py", "quadsim/batch/sweep/run.py"),
          ("tests/test_lockstep.py", "tests/test_sweep.py"),
          # every flight of both shipped sweeps, flown both ways (two CPU minutes), for each of some 800 mutants
          # would take a day; the first flights of a shipped sweep and the single cases reach the same code
          leave_out="not every_flight_of_every_shipped_sweep"),
    Group("rotors", ("quadsim/sim/faults.py", "quadsim/sim/supply.py", "quadsim/vehicle/battery.py",
                     "quadsim/vehicle/motors.py"),
          ("tests/test_faults.py", "tests/test_battery.py", "tests/test_aero.py")),
    Group("vehicles", ("quadsim/vehicle/params.py", "quadsim/sim/vehicle_file.py", "quadsim/vehicle/catalogue.py"),
          ("tests/test_model.py", "tests/test_mixer.py", "tests/test_vehicle_check.py", "tests/test_vehicles.py",
           "tests/test_crazyflie_rotorpy.py", "tests/test_vehicle_params.py")),
    # the export package in three groups, each measured within a sitting (the whole of it, 1890 mutants, takes
    # some four hours on two cores): every export test builds C, so the tests are slow for their time alone; all
    # of them, in-process, and each mutant's run makes its exports and fetches DAQP's sources again, work the
    # recording charged to the first test asking (a session fixture, a module's cache): without the larger
    # constant a few CPU seconds cut the tests of a mutant that would have failed them
    *(Group(name, modules, ("tests/export",), marks="", timeout_constant=20.0) for name, modules in (
        ("export_c", ("quadsim/export/law.py", "quadsim/export/csource.py", "quadsim/export/manifest.py")),
        ("export_build", ("quadsim/export/toolchain.py", "quadsim/export/daqp_source.py")),
        ("export_folder", ("quadsim/export/folder.py", "quadsim/export/flown.py")))),
    Group("import_path", ("quadsim/import_path.py",), ("tests/test_import_path.py", "tests/test_api.py",
                                                       "tests/test_messages.py")),
    Group("build_cache", ("quadsim/sim/build_cache.py",), ("tests/test_build_cache.py",)),
    Group("assembly", ("quadsim/sim/plan.py", "quadsim/sim/preflight.py"),
          ("tests/test_plan.py", "tests/test_timing.py", "tests/test_api.py", "tests/test_messages.py",
           "tests/test_sensors.py", "tests/test_pinned.py", "tests/test_aero.py", "tests/test_preflight.py")),
]
"""What is mutated, and by which tests."""

OUTCOMES = {1: "killed", 0: "survived", 33: "no tests", 36: "timeout", -24: "timeout", 24: "timeout",
            -11: "killed", None: "not run"}
"""mutmut's exit codes per mutant (its ``.meta`` files), as words; -11 is the tests' process crashing under the
mutant (a slice that sends MuJoCo out of its arrays): the tests did not pass, so it is killed."""


def equivalent() -> dict[str, str]:
    """Mutants marked equivalent: name -> why it cannot change what a user sees."""
    path = ROOT / "tools" / "mutation_equivalent.toml"
    return tomllib.loads(path.read_text())["equivalent"] if path.exists() else {}


def prepare(work: Path, group: Group, resume: bool = False) -> Path:
    """A copy of the checkout's tracked files in ``work/group``, with mutmut configured for the group. With
    ``resume``, the checkout's files are copied over the group's last copy, its mutants and verdicts kept: mutmut
    then tests only the mutants its last run did not reach, those of functions that changed, and those a changed or
    new test may decide (its incremental run: a test edited resets every verdict of the functions it covered, a new
    one the survivors of the functions it reaches). A function added since the last run is credited only to the
    new or edited tests that reach it (mutmut collects the others' coverage on a full run alone): its mutants
    survive every test that is not among them, so a function added under existing tests needs a run without
    ``resume``. A group whose tests changed in ``GROUPS`` (a file added to its list) is run again whole: mutmut
    reads the new selection as a change of its configuration and forgets every verdict."""
    target = work / group.name
    files = subprocess.run(["git", "ls-files", "-co", "--exclude-standard"], cwd=ROOT, capture_output=True,
                           text=True, check=True).stdout.split()
    if resume and (target / "mutants").is_dir():
        print(f"{group.name}: going on from the run in {target}", flush=True)
    else:
        shutil.rmtree(target, ignore_errors=True)
        target.mkdir(parents=True)
    for name in files:
        source = ROOT / name
        if source.is_file() and not source.is_symlink():  # quadsim/controllers, a link to controllers/, is laid out:
            # the controllers as the wheel lays them out, inside the package: mutmut names a mutant by its file's
            # path, which must be the module's import path (quadsim.controllers.cascade, not controllers.cascade)
            copied = target / ("quadsim/" + name if name.startswith("controllers/") else name)
            copied.parent.mkdir(parents=True, exist_ok=True)
            shutil.copy2(source, copied)
    modules = ["quadsim/" + m if m.startswith("controllers/") else m for m in group.modules]
    selection = [*group.tests, *(["-m", group.marks] if group.marks else []),
                 *(["-k", group.leave_out] if group.leave_out else [])]
    config = "\n".join([
        "", "[tool.mutmut]",
        'source_paths = ["quadsim"]',
        f"only_mutate = {json.dumps(modules)}",
        f"pytest_add_cli_args_test_selection = {json.dumps(selection)}",
        'pytest_add_cli_args = ["-n", "0"]',  # mutmut runs its tests in its own process: no xdist workers
        # a mutant that loops for ever is cut at 6x its tests' CPU time (mutmut's default, 30x, spends a quarter of
        # an hour on one whose tests fly for thirty seconds); the flights are deterministic. mutmut (3.10) also
        # cuts a run at half that limit in wall time, 3x: on a machine running more than the two children on two
        # cores (two groups at once, say), a survivor whose tests take long is cut as a timeout that is no kill, so
        # run one group at a time and run a loaded run's timeouts again (mutmut run NAME ... in the group's copy)
        "timeout_multiplier = 3.0",
        f"timeout_constant = {group.timeout_constant!r}",
        'also_copy = ["models", "scenarios", "examples", "docs", "README.md", "benchmarks"]', "",
    ])
    with open(target / "pyproject.toml", "a") as f:
        f.write(config)
    return target


def run(target: Path, children: int) -> None:
    subprocess.run([sys.executable, "-m", "mutmut", "run", "--max-children", str(children)], cwd=target, check=True,
                   stdout=subprocess.DEVNULL)


def outcomes(target: Path) -> dict[str, str]:
    """Every mutant of the last run in ``target``: name -> outcome."""
    out = {}
    for meta in (target / "mutants").rglob("*.py.meta"):
        codes = json.loads(meta.read_text())["exit_code_by_key"]
        out.update({name: OUTCOMES.get(code, f"exit {code}") for name, code in codes.items()})
    return out


def report(group: Group, target: Path, marked: dict[str, str], diffs: bool = False) -> list[str]:
    """Print a group's counts and its survivors (their names, or with ``diffs`` each as a diff); return the
    survivors not marked equivalent."""
    results = outcomes(target)
    counts = Counter(results.values())
    survivors = sorted(n for n, o in results.items() if o == "survived" and n not in marked)
    equivalent_here = sum(1 for n, o in results.items() if o == "survived" and n in marked)
    print(f"\n== {group.name}: {len(results)} mutants: " + ", ".join(f"{counts[k]} {k}" for k in
          ("killed", "survived", "no tests", "timeout", "not run") if counts[k])
          + (f" ({equivalent_here} of the survivors marked equivalent)" if equivalent_here else ""))
    for name in survivors:
        if diffs:
            diff = subprocess.run([sys.executable, "-m", "mutmut", "show", name], cwd=target, capture_output=True,
                                  text=True).stdout
            print(diff.rstrip())
        else:
            print(f"  {name}")
    if survivors and not diffs:
        print(f"  (see one: cd {target} && mutmut show NAME; or run with --diffs)")
    return survivors


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("groups", nargs="*", help=f"groups to run (default all: {', '.join(g.name for g in GROUPS)})")
    parser.add_argument("--list", action="store_true", help="list the groups, their modules and tests")
    parser.add_argument("--work", type=Path, default=Path("/tmp/quadsim-mutation"), help="where the copies go")
    parser.add_argument("--children", type=int, default=2, help="mutants tested at once (default 2)")
    parser.add_argument("--report-only", action="store_true", help="report the last run in --work, run nothing")
    parser.add_argument("--diffs", action="store_true", help="print each survivor as a diff (slower)")
    parser.add_argument("--resume", action="store_true",
                        help="go on from a group's last run in --work (unfinished, or before the code or the tests "
                             "changed): only what changed is tested again")
    args = parser.parse_args(argv)
    by_name = {g.name: g for g in GROUPS}
    unknown = [g for g in args.groups if g not in by_name]
    if unknown:
        parser.error(f"unknown group(s) {', '.join(unknown)}; groups: {', '.join(by_name)}")
    chosen = [by_name[g] for g in args.groups] or GROUPS
    if args.list:
        for g in chosen:
            print(f"{g.name}: {' '.join(g.modules)}\n  tests: {' '.join(g.tests)}"
                  + (f" (-m {g.marks!r})" if g.marks else " (slow ones too)")
                  + (f" (-k {g.leave_out!r})" if g.leave_out else ""))
        return 0
    marked = equivalent()
    left = 0
    for group in chosen:
        target = args.work / group.name
        if not args.report_only:
            target = prepare(args.work, group, args.resume)
            run(target, args.children)
        left += len(report(group, target, marked, args.diffs))
    print(f"\n{left} surviving mutant{'s' if left != 1 else ''} not marked equivalent")
    return 1 if left else 0


if __name__ == "__main__":
    sys.exit(main())
