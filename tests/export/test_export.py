"""quadsim export: every built-in design as C99, compiled by the system's C compiler and flown in the loop.

The independent sources: the compiler (gcc/cc, which builds the exported text as C99 with -Wall) and the Python
designs, themselves checked against python-control (tests/test_controllers.py). The exported C, flown through
ctypes, must give the command its Python design gives at every update of the same flight, on every plant.
"""

from __future__ import annotations

import json
import os
import re
import shutil
import subprocess
import sys

import numpy as np
import pytest
from export_cases import DESIGNS, MARKS, PLANTS, SCENARIOS, TOLERANCE, agreement, prepared, short_flight

import quadsim
from quadsim.cli import main
from quadsim.errors import UserError
from quadsim.export.folder import export
from quadsim.export.law import exported_law
from quadsim.export.manifest import MANIFEST
from quadsim.vehicle import state as S

pytestmark = MARKS


@pytest.mark.parametrize("scenario", SCENARIOS)
@pytest.mark.parametrize("design", DESIGNS)
def test_exported_design_flies_its_python_flight_on_every_plant(exports, design, scenario):
    folder = exports(design, scenario)
    for plant in PLANTS:
        python = quadsim.fly(short_flight(scenario), design, plant=plant)
        exported = quadsim.fly(short_flight(scenario), str(folder), plant=plant)
        assert exported.status == python.status == "completed", plant
        assert agreement(python, exported) <= TOLERANCE.get(design, 1e-12), plant
        if python.estimate is not None:  # the filter's posterior, read from the C state
            assert np.allclose(exported.estimate, python.estimate, rtol=0, atol=1e-9), plant
        assert np.array_equal(exported.fallbacks, python.fallbacks), plant  # the MPC's, update by update; else 0
    if design == "mpc":
        assert exported.controller_stats == python.controller_stats


@pytest.mark.parametrize("scenario", SCENARIOS)
@pytest.mark.parametrize("design", DESIGNS)
def test_single_precision_tracks_as_the_double(exports, design, scenario):
    double = quadsim.fly(short_flight(scenario), str(exports(design, scenario)))
    single = quadsim.fly(short_flight(scenario), str(exports(design, scenario, float32=True)))
    rmse_d, rmse_s = double.metrics["rmse"]["position"], single.metrics["rmse"]["position"]
    assert abs(rmse_s - rmse_d) <= 0.01 * rmse_d
    assert 0 < agreement(double, single) < 1e-3  # it is single precision: close, and not the same
    if double.estimate is not None:  # the posterior, read from the C state in its own precision
        assert np.abs(np.asarray(single.estimate) - np.asarray(double.estimate)).max() < 1e-3


def test_a_constraint_binding_is_solved_by_daqp_in_the_c(exports):
    """figure8_fast's MPC meets its tilt limit: the C then calls DAQP, and its commands still agree."""
    folder = exports("mpc", "figure8_fast")
    python = quadsim.fly(short_flight("figure8_fast"), "mpc", options={"tilt_limit": 0.2})
    with pytest.raises(UserError, match="takes no options"):
        quadsim.fly("figure8_fast", str(folder), options={"tilt_limit": 0.2})
    tight = folder.parent / "mpc-tight"
    export("figure8_fast", "mpc", tight, options={"tilt_limit": 0.2}, daqp_source=folder / "daqp")
    exported = quadsim.fly(short_flight("figure8_fast"), str(tight))
    tilt = np.abs(np.asarray(python.x)[:, [S.PHI, S.THETA]]).max()
    assert tilt > 0.19  # the limit is met, so the QP's constraints were active
    assert agreement(python, exported) <= 1e-6


def test_the_readme_builds_as_it_says_from_an_empty_folder(tmp_path, exports):
    """Model 5's README and the MPC's (DAQP built from its own sources too): the example program and the build
    command, run as written in a new folder, give the Python design's command at that input."""
    for design in ("model5", "mpc"):
        folder = tmp_path / design
        folder.mkdir()
        source = exports(design, "figure8_fast")
        export("figure8_fast", design, folder, daqp_source=source / "daqp" if design == "mpc" else None)
        text = (folder / "README.md").read_text()
        (folder / "example.c").write_text(re.search(r"```c\n(.*?)```", text, re.S).group(1))
        commands = re.search(r"```sh\n(.*?)```", text, re.S).group(1)
        printed = subprocess.run(commands, shell=True, cwd=folder, capture_output=True, text=True, check=True).stdout
        u_c = np.array(printed.split(), dtype=float)
        flight = prepared("figure8_fast", design)
        N = flight.controller.preview
        hover = float(re.search(r"u_ref\[k\]\[0\] = ([0-9.e+-]+);", text).group(1))
        x = np.zeros(S.NX)
        x[S.Z] = 1.0
        from quadsim.controllers.base import ReferenceSamples

        U = np.zeros((N + 1, S.NU))
        U[:, 0] = hover
        ctrl = flight.controller
        ctrl.reset(x, ReferenceSamples(np.tile(x, (N + 1, 1)), U))
        u_py = ctrl.update(0, 0.0, x)
        assert u_c == pytest.approx(u_py, rel=1e-12, abs=1e-12)
        assert u_c[0] == pytest.approx(hover, rel=1e-9)


def test_cli_export_writes_the_folder_and_refuses_to_overwrite(tmp_path, capsys):
    out = tmp_path / "m3"
    assert main(["export", "model3", "--scenario", "hover", "--out", str(out), "--float32"]) == 0
    assert "exported model3 at 100 Hz (single precision" in capsys.readouterr().out
    assert sorted(p.name for p in out.iterdir()) == ["README.md", MANIFEST, "quadsim_controller.c",
                                                     "quadsim_controller.h"]
    assert "typedef float qs_real;" in (out / "quadsim_controller.h").read_text()
    assert main(["export", "model3", "--scenario", "hover", "--out", str(out)]) == 0  # a previous export: replaced
    mine = tmp_path / "mine"
    mine.mkdir()
    (mine / "notes.txt").write_text("mine")
    assert main(["export", "model3", "--scenario", "hover", "--out", str(mine)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "holds files that are not a quadsim export" in err[0]
    assert (mine / "notes.txt").read_text() == "mine"


def test_what_has_no_c_form_is_refused_in_one_line(tmp_path, capsys):
    (tmp_path / "mine.py").write_text("import quadsim\n\nclass PD(quadsim.Controller):\n"
                                      "    def __init__(self, ctx):\n        self.ctx = ctx\n\n"
                                      "    def update(self, j, t, y):\n        return [0.0] * 4\n")
    sys.path.insert(0, str(tmp_path))
    try:
        assert main(["export", "mine:PD", "--scenario", "hover", "--out", str(tmp_path / "pd")]) == 2
    finally:
        sys.path.remove(str(tmp_path))
    assert main(["export", "mpc", "--scenario", "hover", "--out", str(tmp_path / "b"),
                 "--option", "time_budget=0.01"]) == 2
    lines = capsys.readouterr().err.strip().splitlines()
    assert lines[0] == ("quadsim: error: controller mine:PD: has no C form (quadsim exports its built-in designs, "
                        "models 1-6 and the MPC)")
    assert "time_budget has no C form" in lines[1]
    assert not (tmp_path / "pd").exists() and not (tmp_path / "b").exists()


def test_an_export_flown_at_another_rate_or_reference_is_refused(exports):
    folder = exports("model3", "figure8_fast")
    with pytest.raises(UserError, match="exported for 100 Hz, the flight updates at 50 Hz"):
        quadsim.fly("figure8_fast", str(folder), rate_hz=50)
    with pytest.raises(UserError, match="free entries are none; this scenario's are y, psi"):
        quadsim.fly("thesis", str(folder))  # the thesis's reference leaves y and psi free


def test_a_missing_compiler_and_a_failing_build_are_one_line(tmp_path, monkeypatch, exports):
    folder = tmp_path / "m4"
    shutil.copytree(exports("model4", "figure8_fast"), folder, ignore=shutil.ignore_patterns(".build"))
    monkeypatch.setenv("CC", "no-such-compiler")
    monkeypatch.setenv("PATH", str(tmp_path / "empty"))
    with pytest.raises(UserError, match=r"m4: no C compiler found \(looked for \$CC, cc and gcc\)"):
        quadsim.fly("figure8_fast", str(folder))
    monkeypatch.undo()
    source = folder / "quadsim_controller.c"
    source.write_text(source.read_text().replace("qs_real r = QS_FMOD", "qs_real r = = QS_FMOD", 1))
    with pytest.raises(UserError) as err:
        quadsim.fly("figure8_fast", str(folder))
    message = str(err.value)
    assert "\n" not in message and "quadsim_controller.c" in message and "failed:" in message
    assert "error" in message.split("failed:", 1)[1]


def test_the_law_reads_off_every_design_and_refuses_the_rest():
    for design in DESIGNS:
        flight = prepared("figure8_fast", design)
        law = exported_law(flight.controller, design, flight.rate_hz)
        assert (law.mpc is not None) == (design == "mpc")
        assert (law.filter is not None) == (design in ("model5", "mpc"))
        assert law.frame == "measured" and law.preview == flight.controller.preview
    world = prepared("figure8_fast", "model3", options={"heading_frame": False})
    assert exported_law(world.controller, "model3", 100.0).frame == "world"
    with pytest.raises(UserError, match="has no C form"):
        exported_law(object(), "thing", 100.0)  # type: ignore[arg-type]


@pytest.mark.parametrize("options", [{"heading_frame": False}, {"heading": "reference"}])
@pytest.mark.parametrize("design", ["model5", "model6", "mpc"])
def test_every_frame_exports(tmp_path, exports, design, options):
    """The world-frame law and the reference's heading: the C turns the same vectors as the Python."""
    daqp = exports("mpc", "figure8_fast") / "daqp" if design == "mpc" else None
    export("figure8_fast", design, tmp_path / "e", options=options, daqp_source=daqp)
    python = quadsim.fly(short_flight("figure8_fast"), design, options=options)
    exported = quadsim.fly(short_flight("figure8_fast"), str(tmp_path / "e"))
    assert agreement(python, exported) <= TOLERANCE.get(design, 1e-12)


def test_the_build_is_cached_by_content(exports):
    folder = exports("model3", "noisy")
    quadsim.fly("noisy", str(folder))
    built = sorted((folder / ".build").glob("*.so"))
    assert len(built) == 1
    stamp = os.stat(built[0]).st_mtime_ns
    quadsim.fly("noisy", str(folder))
    assert sorted((folder / ".build").glob("*.so")) == built and os.stat(built[0]).st_mtime_ns == stamp


def test_an_mpc_exported_to_and_flown_from_a_relative_folder(tmp_path, monkeypatch, exports):
    """``quadsim export mpc --out mpc`` in the user's folder, then ``--controller mpc``: DAQP's objects (kept in the
    export's own .build without QUADSIM_BUILD_CACHE) are linked from the folder the build runs in. The C must fly
    the Python design's commands, as the same export to an absolute folder does."""
    daqp = exports("mpc", "figure8_fast") / "daqp"
    monkeypatch.chdir(tmp_path)
    monkeypatch.delenv("QUADSIM_BUILD_CACHE", raising=False)
    export("figure8_fast", "mpc", "mpc", daqp_source=daqp)
    exported = quadsim.fly(short_flight("figure8_fast"), "mpc/")
    python = quadsim.fly(short_flight("figure8_fast"), "mpc")
    assert agreement(python, exported) <= TOLERANCE["mpc"]
    assert sorted(p.name for p in (tmp_path / "mpc" / ".build").iterdir())[0].startswith("controller-")


COUNTING_MAIN = r"""
#include <math.h>
#include <stdio.h>
#include "quadsim_controller.h"

void __gcov_reset(void);  /* libgcov's: zero the counters, write them now */
void __gcov_dump(void);
static long trig;
double qs_counted_sin(double a) { ++trig; return sin(a); }
double qs_counted_cos(double a) { ++trig; return cos(a); }

int main(void)  /* one update at hover (z = 1 m), counted on its own */
{
    static qs_state st;
    static qs_real y[QS_NX], x_ref[QS_PREVIEW + 1][QS_NX], u_ref[QS_PREVIEW + 1][QS_NU];
    qs_real u[QS_NU];
    for (int k = 0; k <= QS_PREVIEW; ++k) {
        x_ref[k][4] = y[4] = 1.0;
        u_ref[k][0] = HOVER;
    }
    if (qs_init(&st, y) != 0) return 1;
    __gcov_reset();
    trig = 0;
    qs_update(&st, y, x_ref, u_ref, u);
    printf("%ld\n", trig);
    __gcov_dump();
    return 0;
}
"""


def _counted_update(folder) -> tuple[int, int]:
    """(multiply-adds, sines and cosines) of one update of an export's C, counted as it runs: the source is built
    with GCC's coverage counters (gcov reads how often each line ran) and its sin and cos renamed to counting
    wrappers. Its multiply-adds are the two inner-loop statements of qs_gemv and qs_spmv, each put on a line of its
    own here; the update's other arithmetic (rotations, clips) is not counted, as multiply_adds documents."""
    source = (folder / "quadsim_controller.c").read_text()
    for old, new in ((") acc += ", ")\n            acc += "), ("#define QS_SIN sin\n", "#define QS_SIN qs_counted_sin\n"),
                     ("#define QS_COS cos\n", "#define QS_COS qs_counted_cos\n"),
                     ("#include <math.h>\n", "#include <math.h>\ndouble qs_counted_sin(double);\n"
                                             "double qs_counted_cos(double);\n")):
        assert old in source, old
        source = source.replace(old, new)
    (folder / "counted.c").write_text(source)
    manifest = json.loads((folder / MANIFEST).read_text())
    (folder / "counting_main.c").write_text(COUNTING_MAIN.replace("HOVER", repr(manifest["hover_thrust"])))
    from quadsim.export.toolchain import build_flags

    flags = " ".join(build_flags(False, manifest["mpc"]))
    daqp = " daqp/src/*.c" if manifest["mpc"] else ""
    subprocess.run(f"cc -std=c99 -O0 {flags} --coverage -c counted.c && cc -std=c99 -O0 {flags} --coverage -o counted "
                   f"counted.o counting_main.c{daqp} -lm", shell=True, cwd=folder, check=True, capture_output=True)
    trig = int(subprocess.run(["./counted"], cwd=folder, check=True, capture_output=True, text=True).stdout)
    lines = subprocess.run(["gcov", "-t", "counted.c"], cwd=folder, check=True, capture_output=True,
                           text=True).stdout.splitlines()
    counts = [int(line.split(":")[0]) for line in lines if line.split(":")[-1].strip().startswith("acc += ")]
    assert len(counts) == 2, lines  # qs_gemv's and qs_spmv's
    return sum(counts), trig


@pytest.mark.skipif(shutil.which("gcov") is None, reason="no gcov")
@pytest.mark.parametrize("design, options", [
    ("model3", {}), ("model4", {"heading_frame": False}), ("model5", {}), ("model5", {"heading_frame": False}),
    ("model6", {"heading": "reference"}), ("mpc", {}), ("mpc", {"heading_frame": False}),
    ("mpc", {"heading": "reference"})])
def test_multiply_adds_counts_what_the_exported_update_runs(tmp_path, exports, design, options):
    """The independent source: the C's own execution counts (gcov, and counted sin/cos), against
    ``multiply_adds``, which benchmarks/export_footprint.py turns into a Cortex-M4 update time. Every frame of the
    law (world, the measured heading, the reference's), a filter, a preview of many rows, and the MPC with and
    without its closed form (the reference's heading has none: every update solves the QP, whose iterations are
    DAQP's own and not counted)."""
    from quadsim.export.law import multiply_adds

    daqp = exports("mpc", "figure8_fast") / "daqp" if design == "mpc" else None
    done = export("figure8_fast", design, tmp_path / "e", options=options, daqp_source=daqp)
    assert multiply_adds(done.law) == _counted_update(tmp_path / "e")


def test_the_cortex_m4_build_compiles_every_source_as_the_readme_says(tmp_path, monkeypatch, exports):
    """``cross_objects`` (benchmarks/export_footprint.py's flash and RAM) runs, for the export and each of DAQP's
    sources, the Cortex-M4F command the export's README gives, with the build's own flags, into ``out``. The
    compiler is a stand-in that records its command and writes the object (arm-none-eabi-gcc is not on the machines
    the suite runs on); the README's command is the independent text."""
    from quadsim.export.toolchain import build_flags, cross_objects

    (tmp_path / "bin").mkdir()
    recorder = tmp_path / "bin" / "arm-none-eabi-gcc"
    log = tmp_path / "commands"
    recorder.write_text(f'#!/bin/sh\necho "$(basename "$0") $PWD $*" >> {log}\nwhile [ "$1" != -o ]; do shift; done\n'
                        ': > "$2"\n')
    recorder.chmod(0o755)
    monkeypatch.setenv("PATH", f"{tmp_path / 'bin'}{os.pathsep}{os.environ['PATH']}")
    for design in ("model3", "mpc"):
        folder = exports(design, "figure8_fast")
        readme_flags = re.search(r"`arm-none-eabi-gcc (.*?) -c`", (folder / "README.md").read_text()).group(1)
        out = tmp_path / f"{design}-objects"
        out.mkdir()
        log.write_text("")
        objects = cross_objects(folder, out, with_daqp=design == "mpc")  # the compiler the README names
        sources = ["quadsim_controller.c"]
        if design == "mpc":
            sources += sorted(f"daqp/src/{p.name}" for p in (folder / "daqp" / "src").glob("*.c"))
            assert len(sources) > 5
        assert objects == [out / (name.rsplit("/", 1)[-1][:-2] + ".o") for name in sources]
        assert all(obj.is_file() for obj in objects)
        flags = " ".join(build_flags(True, design == "mpc"))
        assert log.read_text().splitlines() == [
            f"arm-none-eabi-gcc {folder} {readme_flags} -std=c99 -ffunction-sections -fdata-sections {flags} -c {name} -o {obj}"
            for name, obj in zip(sources, objects)]


def test_the_mpc_export_fetches_daqp_with_pip_or_says_how_to_give_it(tmp_path, monkeypatch, daqp_source):
    """Without --daqp-source the export asks pip for DAQP's source distribution of the version installed: here pip
    is pointed at a folder holding it (no index, as on a machine with a local mirror), and the export's daqp/ is the
    one made from the distribution directly. Pointed at an empty folder (offline), the refusal is one line naming
    pip's command, its error and the flag that gives the sources instead, and nothing of DAQP is left behind."""
    from quadsim.export.daqp_source import daqp_version

    monkeypatch.setenv("PIP_NO_INDEX", "1")
    monkeypatch.setenv("PIP_FIND_LINKS", str(daqp_source.parent))
    export("hover", "mpc", tmp_path / "by-pip")
    export("hover", "mpc", tmp_path / "given", daqp_source=daqp_source)
    by_pip, given = tmp_path / "by-pip" / "daqp", tmp_path / "given" / "daqp"
    files = sorted(p.relative_to(by_pip) for p in by_pip.rglob("*") if p.is_file())
    assert files == sorted(p.relative_to(given) for p in given.rglob("*") if p.is_file()) and len(files) > 20
    assert all((by_pip / f).read_bytes() == (given / f).read_bytes() for f in files)
    empty = tmp_path / "no-wheels"
    empty.mkdir()
    monkeypatch.setenv("PIP_FIND_LINKS", str(empty))
    with pytest.raises(UserError) as refused:
        export("hover", "mpc", tmp_path / "offline")
    message = str(refused.value)
    assert "\n" not in message
    assert message.startswith("exporting the MPC needs DAQP's C sources: pip download")
    assert f"daqp=={daqp_version()} failed (ERROR: " in message and message.endswith("with --daqp-source")
    assert not (tmp_path / "offline" / "daqp").exists()


def test_a_failing_build_command_is_one_line_with_its_first_error(tmp_path):
    """What ``quadsim run --controller DIR`` and ``quadsim export`` print when a build step fails: the command and
    the first line of its output that says error, else its first line, else that it printed nothing."""
    from quadsim.export.toolchain import run

    def refusal(script: str) -> str:
        with pytest.raises(UserError) as refused:
            run(["sh", "-c", script], tmp_path)
        return str(refused.value)

    assert refusal("echo compiling; echo 'x.c:3: Error: no'; echo 'x.c:4: error: two'; exit 1") == \
        "sh -c echo compiling; echo 'x.c:3: Error: no'; echo 'x.c:4: error: two'; exit 1 failed: x.c:3: Error: no"
    assert refusal("echo '  ld: cannot find -lq  '; echo second; exit 1").endswith("failed: ld: cannot find -lq")
    assert refusal("exit 3") == "sh -c exit 3 failed: no output"
    assert run(["sh", "-c", "echo built"], tmp_path) == "built\n"
    with pytest.raises(UserError, match=r"^no-such-cc: cannot run it \(No such file or directory\)$"):
        run(["no-such-cc", "-c", "x.c"], tmp_path)


def test_an_export_folder_whose_manifest_quadsim_cannot_read_is_refused_in_one_line(tmp_path, exports):
    """A folder with an export.json is taken for an export: one that is not JSON, not an object, or of another
    format is refused naming the file, before anything is built; a good one is listed by what it holds."""
    from quadsim.controllers.registry import lookup

    folder = tmp_path / "m3"
    shutil.copytree(exports("model3", "figure8_fast"), folder, ignore=shutil.ignore_patterns(".build"))
    entry = lookup(str(folder))
    assert (entry.summary, entry.default_rate_hz) == ("the exported C of model3 (double precision)", 100.0)
    assert lookup(str(exports("model3", "figure8_fast", float32=True))).summary.endswith("(single precision)")
    manifest = folder / MANIFEST
    good = json.loads(manifest.read_text())
    for text, why in (("{not json", r"not a quadsim export manifest \(Expecting property name"),
                      ("[1]", r"format: expected 1 \(written by another quadsim version; export again\)"),
                      (json.dumps({**good, "format": 2}), "format: expected 1"),
                      (json.dumps({k: v for k, v in good.items() if k != "format"}), "format: expected 1")):
        manifest.write_text(text)
        with pytest.raises(UserError, match=f"^controller: {re.escape(str(manifest))}: {why}") as refused:
            quadsim.fly("figure8_fast", str(folder))
        assert "\n" not in str(refused.value)
    assert not (folder / ".build").exists()


def test_an_edited_export_whose_qp_daqp_cannot_set_up_is_refused_at_take_off(tmp_path, exports):
    """The export's C is the user's to edit ("Generated: edit the design in quadsim and export again"): with the
    MPC's Hessian negated (not convex), DAQP's setup fails in qs_init, and the flight is refused in one line naming
    the folder and DAQP's flag, before any update."""
    folder = tmp_path / "edited"
    shutil.copytree(exports("mpc", "figure8_fast"), folder, ignore=shutil.ignore_patterns(".build"))
    source = folder / "quadsim_controller.c"
    text = source.read_text()
    start = text.index("static const qs_real QS_H[")
    start, end = text.index("{", start), text.index("};", start)
    negated = re.sub(r"(?<![\w.])(-?)(\d+\.\d*(?:e[-+]?\d+)?)", lambda m: ("" if m.group(1) else "-") + m.group(2),
                     text[start:end])
    source.write_text(text[:start] + negated + text[end:])
    with pytest.raises(UserError, match=r"^controller .*edited: qs_init returned -\d+ \(DAQP's setup failed\)$"):
        quadsim.fly("hover", str(folder))


def test_the_exported_controller_keeps_its_reference_and_counts_no_fallback_of_its_own(exports):
    """The Controller contract (quadsim.controllers.base): ``reset`` keeps the reference as ``reference``; a design
    with no fallbacks (model 3) reports none at any update, however many flights the controller flies."""
    from quadsim.export.flown import ExportedController
    from quadsim.sim.flight import prepare_flight

    flight = prepare_flight(short_flight("figure8_fast"), str(exports("model3", "figure8_fast")))
    assert isinstance(flight.controller, ExportedController)
    reference = flight.reference_samples()
    for _ in range(2):
        flight.controller.reset(flight.x0, reference)
        assert flight.controller.reference is reference and flight.controller.fallbacks == 0
        flight.controller.update(0, 0.0, flight.x0)
        assert flight.controller.fallbacks == 0


def test_what_the_export_cannot_take_is_refused_in_one_line_naming_the_flag(tmp_path, capsys, daqp_source):
    """The CLI's refusals: a flight whose estimator has no C form (mocap_ekf flies an EKF), --out naming a file,
    --daqp-source naming neither a DAQP distribution nor its folder, or a folder without DAQP's C sources. Each is
    one line on stderr, exit 2; nothing the user had is changed, and no export (no manifest) is left."""
    (tmp_path / "a-file").write_text("mine")
    (tmp_path / "notes.txt").write_text("not DAQP")
    (tmp_path / "empty").mkdir()
    cases = [
        (["model3", "--scenario", "mocap_ekf", "--out", str(tmp_path / "ekf")],
         "quadsim: error: controller model3: the estimator ekf (a stage of the flight, before the law) has no C form "
         "yet; export with the default, measured"),
        (["model3", "--scenario", "hover", "--out", str(tmp_path / "a-file")],
         f"quadsim: error: --out: {tmp_path / 'a-file'} is a file, not a folder"),
        (["mpc", "--scenario", "hover", "--out", str(tmp_path / "m1"), "--daqp-source", str(tmp_path / "notes.txt")],
         f"quadsim: error: --daqp-source: {tmp_path / 'notes.txt'}: not a DAQP source distribution (.tar.gz) or "
         "its folder"),
        (["mpc", "--scenario", "hover", "--out", str(tmp_path / "m2"), "--daqp-source", str(tmp_path / "empty")],
         f"quadsim: error: --daqp-source: {tmp_path / 'empty'}: has no DAQP C sources (csrc/src and csrc/include "
         "with api.h)"),
    ]
    for argv, line in cases:
        assert main(["export", *argv]) == 2
        assert capsys.readouterr().err.strip().splitlines() == [line]
    assert (tmp_path / "a-file").read_text() == "mine" and (tmp_path / "notes.txt").read_text() == "not DAQP"
    assert not (tmp_path / "ekf").exists() and not list(tmp_path.rglob(MANIFEST))
    assert main(["export", "mpc", "--scenario", "hover", "--out", str(tmp_path / "m3"), "--daqp-source",
                 str(daqp_source)]) == 0  # the distribution itself, as pip gives it
    assert (tmp_path / "m3" / "daqp" / "include" / "api.h").is_file()
