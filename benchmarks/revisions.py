"""Run one benchmark on two revisions of quadsim side by side, in one run, to compare them on a noisy machine.

    python benchmarks/revisions.py BEFORE [AFTER] -- SCRIPT [ARGS...]
    python benchmarks/revisions.py 03a2ba6 -- benchmarks/loop_speed.py --quick

Each revision is checked out into a temporary git worktree (AFTER defaults to the working tree itself, uncommitted
changes included), and SCRIPT, as the working tree has it (the same measurement for both), is run alternately on
each, ``--rounds`` times (default 3), with that revision's code first on the path (a script that imports modules
which moved between the revisions tries both homes). The outputs are printed in the order they ran, each headed by its
revision, so that a slow moment of the machine shows on both. Prints numbers; asserts nothing.
"""

from __future__ import annotations

import argparse
import os
import subprocess
import sys
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def worktree(rev: str, into: Path) -> Path:
    """A checkout of ``rev`` (a commit, tag or branch) in ``into``."""
    subprocess.run(["git", "-C", str(ROOT), "worktree", "add", "--detach", str(into), rev], check=True,
                   capture_output=True)
    return into


def main() -> int:
    argv = sys.argv[1:]
    if "--" not in argv:
        print(__doc__, file=sys.stderr)
        return 2
    split = argv.index("--")
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("before")
    parser.add_argument("after", nargs="?")
    parser.add_argument("--rounds", type=int, default=3)
    args = parser.parse_args(argv[:split])
    script, script_args = argv[split + 1], argv[split + 2:]
    with tempfile.TemporaryDirectory(prefix="quadsim-revisions-") as tmp:
        trees = {args.before: worktree(args.before, Path(tmp) / "before")}
        trees[args.after or "working tree"] = worktree(args.after, Path(tmp) / "after") if args.after else ROOT
        try:
            for round_ in range(1, args.rounds + 1):
                for label, tree in trees.items():
                    env = {**os.environ, "PYTHONPATH": str(tree)}
                    proc = subprocess.run([sys.executable, str(ROOT / script), *script_args], cwd=tree, env=env,
                                          capture_output=True, text=True)
                    print(f"===== round {round_}: {label} ({tree})", flush=True)
                    print(proc.stdout.rstrip() or proc.stderr.rstrip(), flush=True)
        finally:
            for tree in trees.values():
                if tree != ROOT:
                    subprocess.run(["git", "-C", str(ROOT), "worktree", "remove", "--force", str(tree)],
                                   capture_output=True)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
