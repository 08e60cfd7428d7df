"""What a user sees when input is wrong: through the command line, each refusal exits 2 with a first line that
names where the value came from (the flag, or the file and its key), and lists every problem of a document.

The command line runs in this process (``helpers.cli``, through ``quadsim.cli.main``); one test runs it as a command
of its own, for the exit status a shell sees."""

from __future__ import annotations

import json

import pytest
from helpers import assert_clean_refusal, cli, quadsim, scenario_file

from quadsim.outputs.report import run_summary

SHORT = """
duration = 1.0
[reference]
waypoints = [ { t = 0.0, x = 0.0, y = 0.0, z = 1.0, psi = 0.0 } ]
"""


def refusal(proc, source: str) -> str:
    """The refusal's text (stderr without the ``quadsim: error:`` prefix), checked to be one."""
    assert proc.returncode == 2, (proc.returncode, proc.stderr)
    assert proc.stderr.startswith("quadsim: error: "), proc.stderr
    text = proc.stderr.removeprefix("quadsim: error: ").rstrip("\n")
    assert_clean_refusal(text, source)
    return text


def test_every_problem_of_a_file_is_listed_unknown_keys_first(tmp_path):
    path = scenario_file(tmp_path, """
        duraton = 2.0
        [reference]
        waypoints = [ { t = 0.0, z = 1.0 } ]
        [plant]
        kind = "linaer"
    """)
    text = refusal(cli("run", path, "--out", tmp_path / "out"), f"{path}: 3 problems")
    lines = text.split("\n")[1:]
    assert lines[0] == "  duraton: unknown key (did you mean 'duration'?)"  # the suggestion is a required key
    assert "  duration: required key is missing" in lines
    assert any("plant.kind" in ln and "(did you mean 'linear'?)" in ln for ln in lines)
    assert not (tmp_path / "out").exists()


@pytest.mark.slow
def test_one_problem_is_one_line_and_exit_2_from_the_command(tmp_path):
    path = scenario_file(tmp_path, SHORT.replace("duration = 1.0", "duration = 1.0\nseeed = 3"))
    text = refusal(quadsim("run", path), f"{path}: ")  # a process of its own: the status a shell sees
    assert text == f"{path}: seeed: unknown key (did you mean 'seed'?)"


@pytest.mark.parametrize("args, source, detail", [
    (["--rate", "7"], "--rate: ", "controller rate 7 Hz is not a whole number of physics steps"),
    (["--controller", "modle4"], "--controller: ", "(did you mean 'model4'?)"),
    (["--option", "max_positon=1"], "--option: ", "max_positon: unknown key for model3 (did you mean 'max_position'?)"),
    (["--option", "model9.max_position=1"], "--option: ", "unknown controller 'model9'"),
    (["--plant", "linear", "--viewer"], "--viewer ", "shows MuJoCo's own viewer: it needs --plant mujoco"),
])
def test_run_flags_are_named_as_the_source(tmp_path, args, source, detail):
    path = scenario_file(tmp_path, SHORT)
    text = refusal(cli("run", path, *args, "--out", tmp_path / "out"), source)
    assert detail in text and str(path) not in text  # the flag is to blame, not the scenario file
    assert not (tmp_path / "out").exists()


def test_a_rate_from_the_scenario_file_names_the_file_and_key(tmp_path):
    path = scenario_file(tmp_path, SHORT + "[controller]\nrate = 7.0\n")
    refusal(cli("run", path), f"{path}: controller.rate: controller rate 7 Hz")


def test_a_bad_choice_of_plant_is_one_line_with_the_choices():
    text = refusal(cli("run", "hover", "--plant", "mujocoo"), "--plant: unknown plant 'mujocoo'")
    assert "(expected mujoco, nonlinear, linear) (did you mean 'mujoco'?)" in text and "usage:" not in text


def test_compare_names_its_own_flags(tmp_path):
    text = refusal(cli("compare", "hover", "--controllers", "model3,modle2", "--out", tmp_path / "o"),
                   "--controllers: ")
    assert "unknown controller 'modle2' (did you mean 'model2'?)" in text
    refusal(cli("compare", "hover", "--plants", "linear,lineer", "--out", tmp_path / "o"), "--plants: ")
    refusal(cli("compare", "hover", "--rate", "7", "--out", tmp_path / "o"), "--rate: ")
    assert not (tmp_path / "o").exists()


def test_names_and_aliases_match_without_regard_to_case_and_the_listing_shows_aliases(tmp_path):
    path = scenario_file(tmp_path, SHORT)
    proc = cli("run", path, "--controller", "LQR", "--plant", "linear", "--no-recording", "--out", tmp_path / "o")
    assert proc.returncode == 0, proc.stderr
    assert json.loads((tmp_path / "o" / "metrics.json").read_text())["controller"] == "model3"
    text = refusal(cli("run", path, "--controller", "lqq"), "--controller: ")
    assert "model3 (lqr, full-lqr)" in text and "model5 (lqg, dlqr-kalman)" in text


def test_a_sweeps_scenario_typo_names_the_sweep_file_and_key(tmp_path):
    sweep = scenario_file(tmp_path, """
        scenario = "hovr"
        controllers = ["model4"]
        samples = 2
        [vary."plant.mass_scale"]
        distribution = "uniform"
        low = 0.9
        high = 1.1
    """, "s.toml")
    text = refusal(cli("sweep", sweep, "--out", tmp_path / "o"), f"{sweep}: scenario: ")
    assert "unknown scenario 'hovr' (did you mean 'hover'?)" in text
    sweep.write_text(sweep.read_text().replace('"hovr"', '"missing.toml"'))
    refusal(cli("sweep", sweep, "--out", tmp_path / "o"), f"{sweep}: scenario: {tmp_path / 'missing.toml'}: ")
    assert not (tmp_path / "o").exists()


def test_shipped_sweeps_resolve_by_name_and_are_listed():
    from quadsim.batch.sweep.spec import load_sweep

    assert load_sweep("mass").source.name == "mass.toml"
    text = refusal(cli("sweep", "mas"), "unknown sweep 'mas' (did you mean 'mass'?)")
    assert "shipped: mass, wind" in text
    listing = cli("scenarios").stdout
    assert "sweeps (quadsim sweep NAME):" in listing and "\n  mass " in listing and "\n  thesis " in listing


def test_a_scenario_path_that_does_not_exist_hints_at_the_shipped_name(tmp_path):
    text = refusal(cli("run", "scenarios/thesis.tom"), "scenarios/thesis.tom: no such scenario file")
    assert "the shipped scenario 'thesis' is named without a path" in text
    text = refusal(cli("run", tmp_path / "hoover.toml"), f"{tmp_path / 'hoover.toml'}: no such scenario file")
    assert "(did you mean 'hover'?)" in text
    refusal(cli("run", tmp_path), f"{tmp_path}: not a scenario file (it is a folder)")


def test_version_and_help_say_what_is_true():
    from quadsim import __version__

    proc = cli("--version")
    assert proc.returncode == 0 and proc.stdout.strip() == f"quadsim {__version__}"

    def words(*args: str) -> str:
        return " ".join(cli(*args).stdout.split())

    assert "runs/<scenario>-<controller>-<plant>[-<vehicle>]/" in words("run", "--help")
    assert "runs/compare-<scenario>[-<vehicle>]/" in words("compare", "--help")
    main = words("--help")
    assert "exit 1 if there is no display" in main and "1 replay found no display" in main
    assert "2 bad input" in main and "130 interrupted" in main


def test_an_integrator_the_plant_does_not_use_is_warned_about(tmp_path):
    path = scenario_file(tmp_path, SHORT + "[plant]\nintegrator = \"rk4\"\n")
    proc = cli("run", path, "--plant", "nonlinear", "--no-recording", "--out", tmp_path / "o")
    assert proc.returncode == 0, proc.stderr
    assert f"quadsim: warning: {path}: plant.integrator = 'rk4' is MuJoCo's integrator" in proc.stderr
    proc = cli("run", path, "--plant", "mujoco", "--no-recording", "--out", tmp_path / "m")
    assert proc.returncode == 0 and "plant.integrator" not in proc.stderr


def test_the_run_summary_says_nothing_that_is_not_so(tmp_path):
    path = scenario_file(tmp_path, SHORT)
    proc = cli("run", path, "--controller", "model5", "--plant", "linear", "--no-recording", "--out", tmp_path)
    assert proc.returncode == 0, proc.stderr
    assert "(the sensors are exact)" in proc.stdout and "measured 0 m" not in proc.stdout
    document = json.loads((tmp_path / "metrics.json").read_text())
    document.update(status="interrupted", reason="stopped at t = 0.400 s", rotor_thrust_min_N=0.0)
    assert "-> interrupted (stopped at t = 0.400 s)" in run_summary(document)
