"""The ``quadsim`` command line.

Every subcommand reports bad input as one line on stderr with exit code 2 (``UserError``), never a traceback.
"""

from __future__ import annotations

import argparse
import json
import os
import sys
from collections.abc import Sequence

import numpy as np

from quadsim.errors import UserError


def _positive_float(text: str) -> float:
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a number, got {text!r}") from None
    if not value > 0.0 or not np.isfinite(value):
        raise argparse.ArgumentTypeError(f"expected a finite number > 0, got {text!r}")
    return value


def _matrix_text(name: str, M: np.ndarray, rows: Sequence[str], cols: Sequence[str]) -> str:
    width = max(11, *(len(c) + 2 for c in cols))
    head = " " * 10 + "".join(f"{c:>{width}}" for c in cols)
    lines = [f"{name} ({M.shape[0]}x{M.shape[1]}):", head]
    for r, row in zip(rows, M):
        lines.append(f"{r:>10}" + "".join(f"{v:>{width}.4g}" if v != 0 else f"{'0':>{width}}" for v in row))
    return "\n".join(lines)


def cmd_linearize(args: argparse.Namespace) -> int:
    from quadsim import state as S
    from quadsim.fdlinear import mujoco_hover_model
    from quadsim.linear import discretize, hover_model
    from quadsim.params import VehicleParams
    from quadsim.world import build_world, resolve_model

    try:
        path = resolve_model(args.vehicle)
    except FileNotFoundError as exc:
        raise UserError(f"--vehicle: {exc}") from None
    world = build_world(path)
    params = VehicleParams.from_model(world)
    model = hover_model(params)
    A_mj, B_mj = mujoco_hover_model(world)
    diff_A, diff_B = float(np.abs(A_mj - model.A).max()), float(np.abs(B_mj - model.B).max())
    discrete = discretize(model, args.dt) if args.dt else None

    if args.json:
        out = {
            "vehicle": str(path),
            "state": list(S.STATE_NAMES),
            "input": list(S.INPUT_NAMES),
            "operating_point": {"x": model.x_op.tolist(), "u": model.u_op.tolist()},
            "A": model.A.tolist(),
            "B": model.B.tolist(),
            "mujoco": {"A": A_mj.tolist(), "B": B_mj.tolist(), "max_abs_diff_A": diff_A, "max_abs_diff_B": diff_B},
        }
        if discrete is not None:
            out.update(dt=args.dt, Ad=discrete.A.tolist(), Bd=discrete.B.tolist())
        print(json.dumps(out))
        return 0

    print(f"Hover linearization of {path.name}: dx/dt = A x + B (u - u_op), u_op = [m g, 0, 0, 0] = "
          f"[{params.hover_thrust:.4g} N, 0, 0, 0]")
    print(_matrix_text("A", model.A, S.STATE_NAMES, S.STATE_NAMES))
    print(_matrix_text("B", model.B, S.STATE_NAMES, S.INPUT_NAMES))
    if discrete is not None:
        print(f"\nZero-order hold at dt = {args.dt:g} s:")
        print(_matrix_text("Ad", discrete.A, S.STATE_NAMES, S.STATE_NAMES))
        print(_matrix_text("Bd", discrete.B, S.STATE_NAMES, S.INPUT_NAMES))
    print("\nMuJoCo (mjd_transitionFD at hover, converted to thesis coordinates):")
    print(_matrix_text("A_mujoco", A_mj, S.STATE_NAMES, S.STATE_NAMES))
    print(_matrix_text("B_mujoco", B_mj, S.STATE_NAMES, S.INPUT_NAMES))
    print(f"\nlargest difference analytic vs MuJoCo: A {diff_A:.3g}, B {diff_B:.3g}")
    return 0


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="quadsim",
        description="Fly linear quadrotor controllers on the hover model, its nonlinear ODE and MuJoCo physics.",
    )
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", required=True)

    lin = sub.add_parser("linearize", help="print the hover model's A and B, analytic and from MuJoCo")
    lin.add_argument("--json", action="store_true", help="print one JSON object instead of tables")
    lin.add_argument("--dt", type=_positive_float, help="also print the ZOH discretization at this period (s)")
    lin.add_argument("--vehicle", default="quadrotor_plus", help="shipped model name or MJCF path")
    lin.set_defaults(func=cmd_linearize)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        return args.func(args)
    except UserError as exc:
        print(f"quadsim: error: {exc}", file=sys.stderr)
        return 2
    except BrokenPipeError:  # output piped into a command that stopped reading (e.g. head)
        sys.stdout = open(os.devnull, "w")
        return 0
