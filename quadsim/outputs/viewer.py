"""Live and replay viewing: only where a display exists.

MuJoCo's passive viewer kills the process on a machine without a display (it cannot be caught), so it is never
started without one; the rerun viewer would fail obscurely, so ``quadsim replay`` says what works instead.
"""

from __future__ import annotations

import os
import sys
import time


def has_display() -> bool:
    """Whether a graphical display is reachable (X11 or Wayland on Linux; assumed on macOS and Windows)."""
    if sys.platform == "darwin" or sys.platform == "win32":
        return True
    return bool(os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY"))


class LiveViewer:
    """MuJoCo's passive viewer on a MuJoCo plant, paced to real time; call ``sample`` after every sample."""

    def __init__(self, model, data, sample_dt: float):
        import mujoco.viewer

        self._viewer = mujoco.viewer.launch_passive(model, data)
        self._dt = sample_dt
        self._start = time.perf_counter()

    def sample(self, k: int) -> None:
        if not self._viewer.is_running():
            raise KeyboardInterrupt  # closing the window stops the flight like Ctrl-C
        self._viewer.sync()
        ahead = (k + 1) * self._dt - (time.perf_counter() - self._start)
        if ahead > 0:
            time.sleep(ahead)

    def close(self) -> None:
        self._viewer.close()
