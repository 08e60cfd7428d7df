"""The suite leaves nothing running: a check at the end of a test session (``tests/conftest.py`` calls these hooks).

At the start, the session puts a mark of its own in its environment (``MARK``); every process the suite starts
inherits it, however deep and whether or not it is later orphaned and adopted by init (a pool worker whose owner
died, a command started in a session of its own). At the end, any live process still carrying the mark is named,
killed, and fails the session. Left alone: this process's own multiprocessing fork server and resource tracker,
which end when it does.

Under pytest-xdist (``-n``), the controller's mark is the one: its workers inherit it and keep it (a worker's
``start`` leaves it as it is), so every process any worker's tests start carries it; the check runs in the
controller once its workers have ended (``tests/conftest.py`` calls ``finish`` after every other
``pytest_sessionfinish``, xdist's own shutdown of its workers included), and does nothing in a worker.
"""

from __future__ import annotations

import os
import signal
import time
from pathlib import Path

import pytest

MARK = "QUADSIM_TEST_SESSION"
"""The environment variable that marks the processes started by this session (its value: the session's pid)."""

GRACE_S = float(os.environ.get("QUADSIM_LEFTOVERS_GRACE_S", "15"))
"""How long the check waits for processes that are already on their way out (a command's last cleanup), s."""

OWN_HELPERS = ("multiprocessing.forkserver", "multiprocessing.resource_tracker")


def _is_xdist_worker(config) -> bool:
    return hasattr(config, "workerinput")


def start(config) -> None:
    if not _is_xdist_worker(config):  # a worker keeps its controller's mark, inherited
        os.environ[MARK] = str(os.getpid())


def marked_processes() -> dict[int, str]:
    """pid -> command line of every live process (not a zombie) started by this session, but its own helpers."""
    mark = f"{MARK}={os.environ.get(MARK, '')}".encode()
    me = os.getpid()
    found = {}
    for entry in Path("/proc").iterdir():
        if not entry.name.isdigit() or int(entry.name) == me:
            continue
        try:
            if mark not in (entry / "environ").read_bytes().split(b"\0"):
                continue
            state, parent = (entry / "stat").read_text().rsplit(")", 1)[1].split()[:2]
            command = (entry / "cmdline").read_bytes().replace(b"\0", b" ").decode(errors="replace").strip()
        except OSError:  # gone meanwhile, or not ours to read
            continue
        if state == "Z" or (int(parent) == me and any(h in command for h in OWN_HELPERS)):
            continue
        found[int(entry.name)] = command
    return found


def finish(session) -> None:
    """Fail the session, naming them, if processes it started are still running (after ``GRACE_S``)."""
    if _is_xdist_worker(session.config) or not os.environ.get(MARK) or not Path("/proc").is_dir():
        return
    deadline = time.monotonic() + GRACE_S
    left = marked_processes()
    while left and time.monotonic() < deadline:
        time.sleep(0.1)  # polling a condition with a deadline, not a wait standing in for one
        left = marked_processes()
    if not left:
        return
    reporter = session.config.pluginmanager.get_plugin("terminalreporter")
    lines = [f"{len(left)} process(es) started by the test suite still running at its end (killed now):"]
    lines += [f"  pid {pid}: {command[:200]}" for pid, command in sorted(left.items())]
    for pid in left:
        try:
            os.kill(pid, signal.SIGKILL)
        except ProcessLookupError:
            pass
    if reporter is not None:
        reporter.write_line("")
        for line in lines:
            reporter.write_line(line, red=True)
    session.exitstatus = pytest.ExitCode.TESTS_FAILED
