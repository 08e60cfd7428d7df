"""The suite's own check that it leaves no process running (tests/leftovers.py), run on a suite made to leave one."""

from __future__ import annotations

import os
import subprocess
import sys
import textwrap
from pathlib import Path

import pytest
from helpers import processes

HERE = Path(__file__).parent


@pytest.mark.slow
@pytest.mark.parametrize("distribution", [[], ["-n", "2"]], ids=["serial", "xdist"])
def test_a_session_that_leaves_a_process_running_fails_naming_it(tmp_path, distribution):
    """An inner pytest session whose one (passing) test starts a process in a session of its own and leaves it:
    the session fails, the process is named, and it is not left running; also when the test ran on one of
    pytest-xdist's workers (the check is the controller's, after its workers have ended)."""
    (tmp_path / "conftest.py").write_text(textwrap.dedent(f"""
        import sys
        sys.path.insert(0, {str(HERE)!r})
        import leftovers

        def pytest_configure(config):
            leftovers.start(config)

        import pytest

        @pytest.hookimpl(wrapper=True)
        def pytest_sessionfinish(session, exitstatus):
            result = yield
            leftovers.finish(session)
            return result
        """))
    (tmp_path / "test_leaves.py").write_text(textwrap.dedent("""
        import subprocess, sys

        def test_passes_but_leaves_a_process():
            proc = subprocess.Popen([sys.executable, "-c", "import time; time.sleep(600)  # left-behind"],
                                    start_new_session=True, stdin=subprocess.DEVNULL,
                                    stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
            open("pid", "w").write(str(proc.pid))
        """))
    env = {k: v for k, v in os.environ.items() if k != "PYTEST_ADDOPTS"}
    env["QUADSIM_LEFTOVERS_GRACE_S"] = "0"
    proc = subprocess.run([sys.executable, "-m", "pytest", "-q", "-p", "no:cacheprovider", *distribution, str(tmp_path)],
                          capture_output=True, text=True, cwd=tmp_path, timeout=120, env=env)
    pid = int((tmp_path / "pid").read_text())
    assert proc.returncode == 1, proc.stdout + proc.stderr
    assert "1 passed" in proc.stdout
    assert "1 process(es) started by the test suite still running at its end" in proc.stdout
    assert f"pid {pid}: " in proc.stdout and "left-behind" in proc.stdout
    assert processes().get(pid, ("Z",))[0] == "Z"  # killed (a zombie until its adopter reaps it) or gone
