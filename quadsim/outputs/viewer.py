"""Live and replay viewing: only where a display exists.

MuJoCo's passive viewer kills the process on a machine without a display (it cannot be caught), so it is never
started without one; the rerun viewer would fail obscurely, so ``quadsim replay`` says what works instead.
"""

from __future__ import annotations

import os
import socket
import sys
import time
from urllib.parse import quote

from quadsim.errors import UserError


def has_display() -> bool:
    """Whether a graphical display is reachable (X11 or Wayland on Linux; assumed on macOS and Windows)."""
    if sys.platform == "darwin" or sys.platform == "win32":
        return True
    return bool(os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY"))


def free_port(host: str, port: int, flag: str) -> int:
    """``port`` on ``host`` if nothing listens there (0: any free one), checked by binding it; UserError naming
    ``flag`` when it is taken or the address is not this machine's."""
    try:
        family = socket.getaddrinfo(host, port, type=socket.SOCK_STREAM)[0][0]
        with socket.socket(family, socket.SOCK_STREAM) as probe:
            probe.bind((host, port))
            return int(probe.getsockname()[1])
    except OSError as exc:
        where = f"{host}:{port}" if port else host
        reason = "in use; choose another" if getattr(exc, "errno", None) in (98, 48, 10048) else exc.strerror
        raise UserError(f"{flag}: {where}: {reason or exc}") from None


def web_viewer_url(host: str, port: int, grpc_port: int) -> str:
    """The URL a browser opens for rerun's web viewer on ``host:port`` fed by its gRPC server on ``grpc_port``."""
    shown = "localhost" if host in ("127.0.0.1", "::1", "localhost", "0.0.0.0", "::") else host
    return f"http://{shown}:{port}/?url=" + quote(f"rerun+http://{shown}:{grpc_port}/proxy", safe="")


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
