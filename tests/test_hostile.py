"""Hostile and clumsy input, full disks and SIGTERM, end to end through the command line: one line, a documented
exit code, nothing lost, nothing written outside the folder the user chose.

Refusals run the command line in this process (``helpers.cli``); what needs a process of its own (a full disk in a
namespace, peak memory, a stuck writer, stop signals, SIGKILL) runs ``quadsim`` as a command."""

from __future__ import annotations

import json
import os
import shutil
import signal
import subprocess
import sys
import textwrap
from pathlib import Path

import pytest
from helpers import assert_clean_refusal, busy_workers, cli, processes, scenario_file, wait_for
from rrd import read_recording, series

HOVER = """
    duration = 1.0
    [reference]
    waypoints = [ { t = 0.0, x = 0.0, y = 0.0, z = 1.0, psi = 0.0 } ]
    """
LONG = """
    duration = 3000.0
    [reference]
    waypoints = [ { t = 0.0, x = 0.0, y = 0.0, z = 1.0, psi = 0.0 } ]
    """


def _refused(proc, source: str) -> str:
    assert proc.returncode == 2, proc.stderr
    line = proc.stderr.strip()
    assert "\n" not in line, line
    assert_clean_refusal(line, f"quadsim: error: {source}")
    return line


# ------------------------------------------------------------------------------------------- names and folders
def test_a_scenario_name_never_chooses_where_files_land(tmp_path):
    work = tmp_path / "work"
    work.mkdir()
    scenario_file(work, 'name = "../../../escaped-here"\n' + textwrap.dedent(HOVER))
    proc = cli("run", "case.toml", "--plant", "linear", "--no-recording", cwd=work)
    assert proc.returncode == 0, proc.stderr
    assert (work / "runs" / "escaped-here-model3-linear" / "metrics.json").is_file()
    assert sorted(p.name for p in tmp_path.iterdir()) == ["work"]  # nothing above the folder it ran in


@pytest.mark.parametrize("name, message", [
    ("two\\nlines", "name: must be one line, without control characters"),
    ("x" * 101, "name: must be at most 100 characters, got 101"),
])
def test_a_name_is_one_bounded_line(tmp_path, name, message):
    path = scenario_file(tmp_path, f'name = "{name}"\n' + textwrap.dedent(HOVER))
    assert message in _refused(cli("run", path, "--out", tmp_path / "out"), str(path))
    assert not (tmp_path / "out").exists()


def test_a_huge_file_is_refused_before_it_is_parsed(tmp_path):
    path = tmp_path / "huge.toml"
    with open(path, "w") as f:
        f.write('name = "')
        f.write("x" * (17 * 2**20))
        f.write('"\n')
    assert "larger than a scenario or sweep file may be (16 MiB)" in _refused(cli("run", path), str(path))


# ------------------------------------------------------------------------------------------- tracebacks before
@pytest.mark.parametrize("text, where", [
    ("duration = 1.0\n[controller]\nmodel3 = " + "{ a = " * 3000 + "1" + " }" * 3000 + "\n", "nested deeper"),
    ("duration = 1.0\n[wind]\nforce = " + "[" * 3000 + "1" + "]" * 3000 + "\n", "nested deeper"),
    ("duration = 1.0\n[wind]\nforce = " + "[" * 40 + "1" + "]" * 40 + "\n", "wind.force: tables or arrays nested 41 deep"),
])
def test_deep_nesting_is_refused_in_one_line(tmp_path, text, where):
    path = tmp_path / "deep.toml"
    path.write_text(text)
    assert where in _refused(cli("run", path), str(path))


@pytest.mark.parametrize("key, value", [("max_position", "1e-300"), ("max_position", "1e300"),
                                        ("max_tilt", "1e-300")])
def test_extreme_option_values_are_refused_naming_them(key, value):
    """Finite but extreme option values: a design that cannot be computed with them says which, in one line."""
    line = _refused(cli("run", "hover", "--option", f"{key}={value}"), "")
    assert f"design failed with {key} = {float(value)!r}" in line or f"--option: {key}" in line, line


SWEEP = """
    scenario = "base.toml"
    controllers = ["model3"]
    samples = 2
    """


@pytest.mark.parametrize("vary, message", [
    ('[vary."plant.mass_scale"]\ndistribution = "normal"\nmean = 1.0\nstd = -1.0',
     'vary.plant.mass_scale: std: a standard deviation is >= 0, got -1.0'),
    ('[vary."plant.mass_scale"]\ndistribution = "uniform"\nlow = 1e308\nhigh = 1.7e308',
     'vary."plant.mass_scale".low: the scenario does not accept plant.mass_scale = 1e+308'),
    ('[vary."plant.mass_scale"]\ndistribution = "grid"\nvalues = [0.5, 250.0]',
     'vary."plant.mass_scale".values: the scenario does not accept plant.mass_scale = 250.0'),
    ('[vary."wind.velocity"]\ndistribution = "uniform"\nlow = 0.0\nhigh = 3.0',
     'vary."wind.velocity".high: the scenario does not accept wind.velocity'),
    ('[vary."plant.mass_scale"]\ndistribution = "uniform"\nlow = 1.2\nhigh = 0.8', "low 1.2 is above high 0.8"),
])
def test_bad_sweep_distributions_are_refused_before_anything_runs(tmp_path, vary, message):
    scenario_file(tmp_path, HOVER, "base.toml")
    path = scenario_file(tmp_path, SWEEP + vary + "\n", "sweep.toml")
    assert message in _refused(cli("sweep", path, "--out", tmp_path / "out"), str(path))
    assert not (tmp_path / "out").exists()


def test_a_binary_sweep_file_is_refused(tmp_path):
    path = tmp_path / "sweep.toml"
    path.write_bytes(bytes(range(256)) * 10)
    assert "not a UTF-8 text file" in _refused(cli("sweep", path), str(path))


def _grid_sweep(tmp_path: Path, count: int) -> Path:
    return scenario_file(tmp_path, SWEEP + textwrap.dedent(f"""
        [vary."plant.mass_scale"]
        distribution = "grid"
        low = 0.5
        high = 1.5
        count = {count}
        [vary."plant.inertia_scale"]
        distribution = "grid"
        low = 0.5
        high = 1.5
        count = {count}
        """), f"sweep{count}.toml")


def _refused_with_peak_memory(path: Path, *flags: str) -> tuple[subprocess.CompletedProcess, str, int]:
    """``quadsim sweep PATH FLAGS`` in a process that reports its peak resident memory (kB) after the command."""
    script = ("import resource, sys\nfrom quadsim.cli import main\ncode = main(sys.argv[1:])\n"
              "print(resource.getrusage(resource.RUSAGE_SELF).ru_maxrss, file=sys.stderr)\nsys.exit(code)")
    proc = subprocess.run([sys.executable, "-c", script, "sweep", str(path), *flags], capture_output=True, text=True,
                          timeout=120)
    error, peak_kb = proc.stderr.strip().splitlines()
    return proc, error, int(peak_kb)


def test_a_huge_sweep_is_counted_not_listed_and_refused_unless_asked(tmp_path):
    """10,000 x 10,000 grid points (it allocated 11.7 GB): refused at once with the flag that would run it, in no
    more memory than refusing a 2 x 2 grid takes (measured side by side)."""
    scenario_file(tmp_path, HOVER, "base.toml")
    proc, error, huge_kb = _refused_with_peak_memory(_grid_sweep(tmp_path, 10_000), "--out", str(tmp_path / "o"))
    assert proc.returncode == 2
    assert "100,000,000 samples x 1 controller = 100,000,000 flights, more than the 100,000" in error
    assert "--max-flights 100000000" in error
    small, small_error, small_kb = _refused_with_peak_memory(_grid_sweep(tmp_path, 2), "--max-flights", "3")
    assert small.returncode == 2 and "4 samples x 1 controller = 4 flights, more than the 3" in small_error
    assert huge_kb < small_kb + 50_000
    assert not (tmp_path / "o").exists()


def test_a_sweep_says_its_size_before_it_starts(tmp_path):
    """Its time left comes from its flights once enough have landed (tests/test_sweep.py); two flights say none."""
    scenario_file(tmp_path, HOVER, "base.toml")
    path = scenario_file(tmp_path, SWEEP + '[vary."plant.mass_scale"]\ndistribution = "uniform"\nlow = 0.9\n'
                         'high = 1.1\n', "sweep.toml")
    proc = cli("sweep", path, "--workers", "1", "--out", tmp_path / "out")
    assert proc.returncode == 0, proc.stderr
    said = [line for line in proc.stderr.splitlines() if line.startswith("quadsim: sweep")]
    assert said == ["quadsim: sweep sweep: 2 samples x 1 controller = 2 flights on 1 worker in batches of up to 64"]


# ------------------------------------------------------------------------------------------- a full disk
def _in_a_small_filesystem(tmp_path: Path, size: str, *args: str) -> tuple[subprocess.CompletedProcess, list[str]]:
    """``quadsim ARGS`` (``{disk}`` in them is the mount point) run on a tmpfs of ``size`` of its own, in a user and
    mount namespace (``unshare``): a real full disk. Returns the process and the files left on the disk."""
    if shutil.which("unshare") is None:
        pytest.skip("needs unshare(1) to mount a small file system")
    disk = tmp_path / "disk"
    disk.mkdir()
    command = " ".join(f"'{a}'" for a in [sys.executable, "-m", "quadsim", *(a.replace("{disk}", str(disk))
                                                                            for a in args)])
    script = (f"mount -t tmpfs -o size={size} tmpfs '{disk}' || exit 99\n{command}\ncode=$?\n"
              f"echo '--- files'\nfind '{disk}' -type f -printf '%P\\n'\nexit $code\n")
    proc = subprocess.Popen(["unshare", "-rm", "sh", "-c", script], stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                            text=True, cwd=tmp_path, start_new_session=True)
    stdout, stderr = proc.communicate(timeout=300)
    if proc.returncode == 99 or "unshare: " in stderr:
        pytest.skip(f"cannot mount a tmpfs here: {stderr.strip()}")
    _assert_nothing_left(proc)  # a recording's writer that failed on the full disk once kept a run asleep for good
    output, _, files = stdout.partition("--- files\n")
    return subprocess.CompletedProcess(proc.args, proc.returncode, output, stderr), sorted(files.split())


@pytest.mark.parametrize("size, kept", [("100k", ["run/metrics.json"]),
                                        ("300k", ["run/metrics.json"])])
def test_a_full_disk_is_one_line_exit_4_and_keeps_what_fits(tmp_path, size, kept):
    """A disk too small for the recording (100k) or for the plot too (300k): one line naming the first file that
    failed and the OS error, exit 4, the summary still printed, and what fitted kept (no temporary file left)."""
    proc, files = _in_a_small_filesystem(tmp_path, size, "run", "hover", "--out", "{disk}/run")
    assert proc.returncode == 4, proc.stderr
    line = proc.stderr.strip()
    assert "\n" not in line and line.startswith("quadsim: error: could not write ")
    assert "[Errno 28] No space left on device" in line
    assert "completed" in proc.stdout and "wrote" in proc.stdout
    assert files == kept


def test_a_disk_with_room_writes_everything(tmp_path):
    proc, files = _in_a_small_filesystem(tmp_path, "4m", "run", "hover", "--out", "{disk}/run")
    assert proc.returncode == 0, proc.stderr
    assert files == ["run/metrics.json", "run/recording.rrd", "run/tracking.png"]


STUCK_WRITER = """
import os, sys
import quadsim.outputs.files as files
import quadsim.outputs.record as record
from quadsim.cli import main

record.WRITER_TIMEOUT_S = 2.0
plain = files.temporary_beside


def a_pipe_for_the_recording(path):
    tmp = plain(path)
    if path.suffix == ".rrd":  # a pipe that nobody reads: rerun's writer blocks in write() once it is full
        os.unlink(tmp)
        os.mkfifo(tmp)
    return tmp


files.temporary_beside = a_pipe_for_the_recording
sys.exit(main(sys.argv[1:]))
"""


def test_a_recording_writer_that_never_finishes_is_a_file_not_written(tmp_path):
    """rerun's file writer blocked for good (here its file is a pipe nobody reads; a dying writer on a full disk
    left a run asleep in rerun's flush forever, and rerun's disconnect and exit handler wait for a failed writer
    forever too): the wait is bounded, the recording is reported as a file not written (exit 4, one line), the
    other files are written, and the process ends."""
    out = tmp_path / "out"
    proc = subprocess.Popen([sys.executable, "-c", STUCK_WRITER, "run", "hover", "--out", str(out)],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, start_new_session=True)
    stdout, stderr = proc.communicate(timeout=120)
    assert proc.returncode == 4, stderr
    assert stderr.strip() == (f"quadsim: error: could not write {out / 'recording.rrd'}: rerun's file writer did "
                              "not finish within 2 s")
    assert "completed" in stdout
    assert sorted(p.name for p in out.iterdir()) == ["metrics.json", "tracking.png"]  # nor the pipe
    _assert_nothing_left(proc)


def test_an_unwritable_output_folder_is_one_line():
    proc = cli("run", "hover", "--plant", "linear", "--out", "/proc/quadsim-out")
    assert proc.returncode == 4 and "\n" not in proc.stderr.strip(), proc.stderr
    assert proc.stderr.startswith("quadsim: error: /proc/quadsim-out")


# ------------------------------------------------------------------------------------------- stop signals
def _background(*args, cwd=None) -> subprocess.Popen:
    """``quadsim ARGS`` in a session of its own (so that what it leaves running can be found by its group)."""
    return subprocess.Popen([sys.executable, "-m", "quadsim", *map(str, args)], stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True, cwd=cwd, start_new_session=True)


def _group_members(pgid: int) -> list[int]:
    return [pid for pid, (state, _, group) in processes().items() if group == pgid and state != "Z"]


def _assert_nothing_left(proc: subprocess.Popen) -> None:
    """Every process the command started (its session's process group: the fork server, the pool's workers, the
    resource tracker) is gone soon after it: none is left to fly on with no one to report to."""
    try:
        wait_for(lambda: not _group_members(proc.pid), "every process of the command to exit", 30)
    except AssertionError:
        left = _group_members(proc.pid)
        for pid in left:  # the suite leaves nothing behind, even when this fails
            os.kill(pid, signal.SIGKILL)
        raise AssertionError(f"left running: {left}") from None


def _stop(proc: subprocess.Popen, signum: int, target: str) -> None:
    if target == "group":  # what timeout(1), Slurm, systemd and a closing terminal do
        os.killpg(proc.pid, signum)
    else:
        proc.send_signal(signum)


def test_sigterm_ends_a_run_like_ctrl_c(tmp_path):
    path = scenario_file(tmp_path, LONG.replace("3000.0", "1000.0"))  # its first tenth flown in a few seconds
    out = tmp_path / "out"
    proc = _background("run", path, "--controller", "mpc", "--out", out)
    line = proc.stderr.readline()  # without a terminal, a long run says each tenth flown
    assert line.startswith("quadsim: mpc on mujoco: 100 of 1000 s flown"), line
    proc.send_signal(signal.SIGTERM)
    _, stderr = proc.communicate(timeout=60)
    assert proc.returncode == 143, stderr
    m = json.loads((out / "metrics.json").read_text())
    assert m["status"] == "interrupted" and 0 < m["duration_s"] < 1000
    t, _ = series(read_recording(out / "recording.rrd"), "/state/position")
    assert len(t) == round(m["duration_s"] / 0.01)
    assert sorted(p.name for p in out.iterdir()) == ["metrics.json", "recording.rrd", "tracking.png"]
    _assert_nothing_left(proc)


@pytest.mark.xdist_group("pools")  # starts a pool or a cluster of its own (pyproject.toml's addopts)
@pytest.mark.parametrize("signum, target, code", [
    (signal.SIGTERM, "group", 143), (signal.SIGTERM, "parent", 143), (signal.SIGHUP, "group", 129),
], ids=["sigterm-group", "sigterm-parent", "sighup-group"])
def test_a_stop_signal_ends_a_parallel_compare_keeping_its_flights(tmp_path, signum, target, code):
    """A stop signal to a compare flying on two workers, sent to its process group (as ``timeout``, Slurm and a
    closing terminal send it) or to it alone: the signal's exit code, one line, no traceback, the flights in the
    air written as interrupted in compare.json beside a recording that loads, and no process left. (Sent to the
    group it reached the fork server too, which died with it, and the pool broke: exit 1, two tracebacks, an
    empty folder, three processes left that ignored SIGTERM.)"""
    path = scenario_file(tmp_path, LONG)
    out = tmp_path / "out"
    proc = _background("compare", path, "--controllers", "model3,model4", "--plants", "mujoco,nonlinear",
                       "--workers", "2", "--out", out)
    wait_for(lambda: busy_workers(proc.pid) >= 2, "two flights in the air", 120)
    _stop(proc, signum, target)
    _, stderr = proc.communicate(timeout=120)
    assert proc.returncode == code, stderr
    assert "Traceback" not in stderr and "leaked semaphore" not in stderr
    notes = [line for line in stderr.splitlines() if not line.startswith("quadsim: model")]  # the flights landing
    statuses = [r["status"] for r in json.loads((out / "compare.json").read_text())["runs"]]
    assert statuses.count("interrupted") >= 2 and set(statuses) == {"interrupted"}  # two were in the air
    assert notes == [f"quadsim: interrupted: 0 of 4 flights complete, {len(statuses)} cut short (in compare.json "
                     "as interrupted)"], stderr
    read_recording(out / "compare.rrd")
    assert sorted(p.name for p in out.iterdir()) == ["compare.json", "compare.png", "compare.rrd"]
    _assert_nothing_left(proc)


@pytest.mark.xdist_group("pools")  # starts a pool or a cluster of its own (pyproject.toml's addopts)
def test_a_killed_compare_leaves_no_worker_flying(tmp_path):
    """SIGKILL of a compare's process (the OOM killer, a scheduler's hard limit) while two flights are in the air:
    its workers end at once (they watch their owner) and the fork server and resource tracker after them; no
    final file appears (only a temporary one, which the next run into the folder removes). The workers used to
    fly the rest of the 3000 s flights with no one to report to."""
    path = scenario_file(tmp_path, LONG)
    out = tmp_path / "out"
    proc = _background("compare", path, "--controllers", "model3,model4", "--plants", "mujoco,nonlinear",
                       "--workers", "2", "--out", out)
    wait_for(lambda: busy_workers(proc.pid) >= 2, "two flights in the air", 120)
    proc.kill()
    proc.communicate(timeout=60)
    assert proc.returncode == -signal.SIGKILL
    _assert_nothing_left(proc)
    assert not any(p.name in ("compare.json", "compare.png", "compare.rrd") for p in out.iterdir())


@pytest.mark.xdist_group("pools")  # starts a pool or a cluster of its own (pyproject.toml's addopts)
def test_a_sigterm_to_a_parallel_sweep_keeps_its_rows_and_says_how_to_resume(tmp_path):
    scenario_file(tmp_path, LONG.replace("3000.0", "300.0"), "base.toml")
    path = scenario_file(tmp_path, SWEEP.replace("samples = 2", "samples = 8")
                         + '[vary."plant.mass_scale"]\ndistribution = "uniform"\nlow = 0.9\nhigh = 1.1\n', "sweep.toml")
    out = tmp_path / "out"
    proc = _background("sweep", path, "--workers", "2", "--batch", "2", "--out", out)  # rows land two at a time
    rows = out / "rows.csv"
    wait_for(lambda: rows.exists() and len(rows.read_text().splitlines()) >= 2, "the first row", 120)
    os.killpg(proc.pid, signal.SIGTERM)
    _, stderr = proc.communicate(timeout=120)
    assert proc.returncode == 143, stderr
    assert "Traceback" not in stderr and "interrupted after" in stderr and "--resume" in stderr
    assert 1 <= len(rows.read_text().splitlines()) - 1 < 8
    _assert_nothing_left(proc)


def test_a_new_run_removes_a_killed_runs_temporary_files_and_only_those(tmp_path):
    out = tmp_path / "out"
    out.mkdir()
    leftover = out / ".recording.rrd.abc123.tmp"
    leftover.write_bytes(b"partial")
    others = [out / ".metrics.json.zz.tmp", out / "notes.txt", out / ".other.tmp"]
    for p in others:
        p.write_text("mine")
    live = out / ".tracking.png.live.tmp"
    live.write_text("being written")
    holder = subprocess.Popen([sys.executable, "-c", textwrap.dedent(f"""
        import fcntl, os, sys
        fd = os.open({str(live)!r}, os.O_RDONLY)
        fcntl.flock(fd, fcntl.LOCK_EX)
        print("locked", flush=True)
        sys.stdin.read()
        """)], stdin=subprocess.PIPE, stdout=subprocess.PIPE, text=True)
    assert holder.stdout.readline().strip() == "locked"
    try:
        proc = cli("run", "hover", "--plant", "linear", "--out", out)
    finally:
        holder.communicate("", timeout=30)
    assert proc.returncode == 0, proc.stderr
    assert not leftover.exists() and not others[0].exists()  # quadsim's own, left by a killed run
    assert others[1].exists() and others[2].exists() and live.exists()  # not quadsim's, or still being written
    os.unlink(live)
