"""The public API as a type checker sees it (mypy, the independent source): the lazy attributes of ``quadsim`` carry
their real signatures for users' code and IDEs (the ``TYPE_CHECKING`` imports beside them and ``py.typed``)."""

from __future__ import annotations

import subprocess
import sys
import textwrap

import pytest

import quadsim

USER_CODE = """
    import quadsim

    reveal_type(quadsim.fly)
    reveal_type(quadsim.compare)
    reveal_type(quadsim.Simulator)
    reveal_type(quadsim.Controller)
    reveal_type(quadsim.state.Z)
    quadsim.fly("hover", plant=3)
    """


@pytest.mark.slow
def test_the_public_api_is_seen_by_a_type_checker_with_its_real_signatures(tmp_path):
    (tmp_path / "user.py").write_text(textwrap.dedent(USER_CODE))
    proc = subprocess.run([sys.executable, "-m", "mypy", "--follow-imports=silent", "--ignore-missing-imports",
                           "--no-incremental", "user.py"], capture_output=True, text=True, cwd=tmp_path, timeout=300)
    revealed = [line.split('Revealed type is "', 1)[1].rstrip('"') for line in proc.stdout.splitlines()
                if "Revealed type is" in line]
    assert len(revealed) == 5, proc.stdout + proc.stderr
    fly, compare, simulator, controller, z = revealed
    assert fly.startswith("def (scenario: str | pathlib.Path | quadsim.scenario.Scenario, controller: ")
    assert fly.endswith("-> quadsim.sim.run.Run")
    assert "workers: int =" in compare and compare.endswith("-> quadsim.api.Comparison")
    assert simulator.endswith("-> quadsim.sim.simulator.Simulator")
    assert controller.endswith("-> quadsim.controllers.base.Controller")
    assert z == "int"
    assert 'Argument "plant" to "fly" has incompatible type "int"' in proc.stdout  # a user's mistake, caught


def test_all_lists_exactly_what_the_package_hands_out():
    lazy = set(quadsim._EXPORTS) | set(quadsim._MODULES)
    assert set(quadsim.__all__) == lazy | {"__version__"}
    assert all(getattr(quadsim, name) is not None for name in quadsim.__all__)
