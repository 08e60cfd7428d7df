"""The frame a controller's law is evaluated in: heading-aligned (the default) or the world frame (the thesis's).

Every design is made once, on the hover model at psi = 0. By the vehicle's symmetry in yaw
(``quadsim.vehicle.heading``) that model holds at any heading psi_h once horizontal world vectors are rotated by
Rz(-psi_h): a law applies its gains to the state, the reference and a world-frame disturbance estimate in that
frame, and returns body quantities (a wrench) that need no rotation back. ``LawFrame`` says which heading is used
and does those rotations with scalar code, on the controllers' hot paths.

Whose heading: ``"measured"`` (default) is the yaw the controller sees now (measured, or its estimate), which is
the frame its torques actually act in; ``"reference"`` is the reference's yaw at this update. They differ only by
the yaw tracking error; ``benchmarks/heading_source.py`` measures the difference (README, "Any heading").
"""

from __future__ import annotations

import math

import numpy as np

from quadsim.vehicle import state as S
from quadsim.vehicle.heading import TILT_PAIRS, rotate_horizontal


class LawFrame:
    """Rotations into a law's frame.

    Args:
        heading_frame: False for the thesis's world-frame law (nothing is rotated).
        source: ``"measured"`` or ``"reference"``: whose yaw sets the frame.
    """

    def __init__(self, heading_frame: bool = True, source: str = "measured"):
        if source not in ("measured", "reference"):
            raise ValueError(f"heading source must be 'measured' or 'reference', got {source!r}")
        self.enabled = bool(heading_frame)
        self.measured = source == "measured"

    def heading(self, own_psi: float, reference_psi: float) -> float:
        """psi_h (rad): the yaw of the frame, from the vehicle's own (measured or estimated) and the reference's."""
        return own_psi if self.measured else reference_psi

    def vehicle_state(self, x: np.ndarray, own_psi: float, c: float, s: float) -> None:
        """In place: a thesis state of the vehicle (world-frame position and velocity, attitude in its own heading
        frame, yaw ``own_psi``) into heading form at psi_h, given c = cos(psi_h), s = sin(psi_h)."""
        rotate_horizontal(x, (S.X, S.Y), c, s)
        rotate_horizontal(x, (S.XDOT, S.YDOT), c, s)
        if not self.measured:  # its tilt is in its own frame, psi_h - own_psi away from the law's
            c_own, s_own = math.cos(own_psi), math.sin(own_psi)
            cr, sr = c * c_own + s * s_own, s_own * c - c_own * s  # cos and sin of (own_psi - psi_h)
            for a, b in TILT_PAIRS:
                p, q = x.item(a), -x.item(b)
                x[a] = cr * p - sr * q
                x[b] = -(sr * p + cr * q)



def law_frame(options) -> LawFrame:
    """The frame a design's options ask for (``heading_frame``, ``heading``); heading-aligned and measured when
    the options do not say (a plugin's own options need not have these keys)."""
    return LawFrame(getattr(options, "heading_frame", True), getattr(options, "heading", "measured"))
