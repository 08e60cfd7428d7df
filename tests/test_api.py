"""The public API: the README's example, the controller contract, objects and factories, the Simulator, the env.

Independent source for the environment: gymnasium's own ``check_env``.
"""

from __future__ import annotations

import importlib
import json
import re
import subprocess
import sys
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pytest
from helpers import quadsim

import quadsim as api
from quadsim.errors import ControllerError, UserError
from quadsim.sim.status import Status

ROOT = Path(__file__).resolve().parents[1]


def python_block(path: Path) -> str:
    """The one Python block of a file's "## Your controller" section."""
    text = path.read_text()
    section = text[text.index("## Your controller"):]
    end = section.find("\n## ", 5)
    (code,) = re.findall(r"```python\n(.*?)```", section[:end if end > 0 else None], re.S)
    return code


def test_the_readme_example_runs_and_says_what_is_true(tmp_path, monkeypatch, capsys):
    """Run as a script it flies and prints; imported as a plugin (module:Altitude) it only defines the class."""
    monkeypatch.chdir(tmp_path)
    code = compile(python_block(ROOT / "README.md"), "README.md", "exec")
    exec(code, {"__name__": "__main__"})
    status, rmse_z = capsys.readouterr().out.split()
    assert status == "completed" and 0.01 < float(rmse_z) < 0.1  # "completed, a few centimetres"
    imported: dict = {"__name__": "alt"}
    exec(code, imported)
    assert capsys.readouterr().out == "" and issubclass(imported["Altitude"], api.Controller)


@pytest.mark.slow
def test_the_controllers_page_example_runs_as_a_script(tmp_path, monkeypatch):
    """Saved as a file and run with python from an empty folder, as a newcomer would (compare starts worker processes
    that import the file: without its __main__ guard they flew it again and the pool broke)."""
    monkeypatch.chdir(tmp_path)
    script = tmp_path / "your_controller.py"
    script.write_text(python_block(ROOT / "docs" / "controllers.md"))
    proc = subprocess.run([sys.executable, str(script)], cwd=tmp_path, capture_output=True, text=True, timeout=300)
    assert proc.returncode == 0, proc.stderr[-2000:]
    assert proc.stdout.count("position RMSE") == 1  # compare's workers did not fly the script again
    assert {p.name for p in (tmp_path / "out" / "figure8-model3").iterdir()} == {"metrics.json", "tracking.png",
                                                                                 "recording.rrd"}


def test_import_quadsim_loads_nothing_heavy():
    code = "import quadsim, sys; print(sorted(m for m in ('mujoco', 'rerun', 'matplotlib', 'distributed', 'scipy') " \
           "if m in sys.modules))"
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=60)
    assert proc.returncode == 0 and proc.stdout.strip() == "[]", proc.stderr


class Hover(api.Controller):
    """hover thrust, nothing else"""

    def __init__(self, ctx):
        self.m_g = ctx.params.hover_thrust

    def update(self, j, t, y):
        return np.array([self.m_g, 0.0, 0.0, 0.0])


def test_a_factory_a_built_object_and_a_name_fly_the_same(params):
    by_class = api.fly("hover", Hover, plant="linear")
    built = Hover(type("Ctx", (), {"params": params})())
    by_object = api.fly("hover", built, plant="linear")
    assert by_class.controller == "Hover" and by_object.controller == "Hover"
    assert np.array_equal(by_class.x, by_object.x)
    assert by_class.metrics["rmse"]["z"] > 0.5  # the vehicle does not take off: z sits at 0 while the reference rises
    with pytest.raises(UserError, match="already built"):
        api.fly("hover", built, options={"kp": 1.0})


@pytest.mark.parametrize("command, message", [
    ([1.0, 2.0, 3.0], "shape (3,)"),
    ([float("nan"), 0.0, 0.0, 0.0], "non-finite first command"),
    ("up", "returned 'up'"),
])
def test_a_broken_first_command_names_the_controller(command, message):
    class Broken(api.Controller):
        def __init__(self, ctx):
            pass

        def update(self, j, t, y):
            return command

    with pytest.raises(ControllerError, match=re.escape(message)) as err:
        api.fly("hover", Broken, plant="linear")
    assert "controller Broken" in str(err.value)


def test_a_controller_that_raises_is_named_with_the_update():
    class Faulty(api.Controller):
        def __init__(self, ctx):
            pass

        def update(self, j, t, y):
            if j == 7:
                raise ZeroDivisionError("gain / 0")
            return np.array([6.67, 0.0, 0.0, 0.0])

    with pytest.raises(ControllerError, match=r"controller Faulty raised ZeroDivisionError at update 7 "
                                              r"\(t = 0.070 s\): gain / 0") as err:
        api.fly("hover", Faulty, plant="linear")
    assert isinstance(err.value.__cause__, ZeroDivisionError)  # the traceback is there for whoever debugs it


def test_a_later_non_finite_command_is_a_divergence():
    class Dies(Hover):
        def update(self, j, t, y):
            return np.full(4, np.nan) if j == 50 else super().update(j, t, y)

    run = api.fly("hover", Dies, plant="linear")
    assert run.status is Status.DIVERGED and "non-finite command at t = 0.500 s" in run.reason


def test_a_controller_may_command_rotor_thrusts(params):
    class Thrusts(api.Controller):
        command = "thrusts"

        def __init__(self, ctx):
            self.f = ctx.params.hover_rotor_thrust

        def update(self, j, t, y):
            return np.array([self.f, self.f, self.f + 100.0, self.f])  # rotor 3 asks for more than it has

    run = api.fly("hover", Thrusts, plant="nonlinear")  # pitches over: rotor 3 pushes its side up
    assert run.status is Status.CRASHED and run.x[-1, 8] < 0  # theta < 0: nose up, as tau_y = d (T1 - T3) says
    assert run.saturated[:-1].all() and run.thrust[:, 2].max() == pytest.approx(params.thrust_max)
    assert run.u[0] == pytest.approx([4 * params.hover_rotor_thrust + 100.0, 0.0, -100.0 * params.arm,
                                      -100.0 * params.yaw_coeff])  # the wrench asked for, before the limits


@dataclass
class GainOptions:
    gain: float = 1.0


class WithOptions(Hover):
    options = GainOptions
    default_rate_hz = 50.0

    def __init__(self, ctx):
        super().__init__(ctx)
        self.gain = ctx.options.gain


def test_a_factorys_options_and_rate_are_validated_and_used():
    run = api.fly("hover", WithOptions, plant="linear", options={"gain": 2.0})
    assert run.control_rate_hz == 50.0
    with pytest.raises(UserError, match=r"options: gian: unknown key for WithOptions \(did you mean 'gain'\?\)"):
        api.fly("hover", WithOptions, options={"gian": 2.0})
    with pytest.raises(UserError, match=r"gain: must be a valid number"):
        api.fly("hover", WithOptions, options={"gain": "high"})


def test_names_and_aliases_match_without_regard_to_case():
    assert api.fly("hover", "LQR", plant="linear").controller == "model3"
    with pytest.raises(UserError, match=r"unknown controller 'modle3' \(did you mean 'model3'\?\).*model3 \(lqr"):
        api.fly("hover", "modle3")


def test_an_import_path_flies_and_a_bad_one_is_refused(tmp_path, monkeypatch):
    (tmp_path / "my_ctrl.py").write_text(
        "import numpy as np\nimport quadsim\n\n"
        "class Up(quadsim.Controller):\n"
        "    def __init__(self, ctx):\n        self.t = 1.1 * ctx.params.hover_thrust\n"
        "    def update(self, j, t, y):\n        return np.array([self.t, 0.0, 0.0, 0.0])\n")
    monkeypatch.syspath_prepend(str(tmp_path))
    run = api.fly("hover", "my_ctrl:Up", plant="nonlinear")
    assert run.controller == "my_ctrl:Up" and run.x[-1, 5] > 1.0  # climbing
    with pytest.raises(UserError, match="cannot import 'no_such_module'"):
        api.fly("hover", "no_such_module:X")
    with pytest.raises(UserError, match="my_ctrl has no attribute 'Down'"):
        api.fly("hover", "my_ctrl:Down")


def test_the_simulator_is_the_loop_of_fly():
    """Model 3 stepped by hand through the Simulator flies exactly as quadsim.fly flies it."""
    from quadsim.scenario import load_scenario
    from quadsim.sim.flight import prepare_flight

    sc = load_scenario("noisy").with_overrides(duration=6.0)
    reference = api.fly(sc, "model3", plant="mujoco")
    controller = prepare_flight(sc, controller="model3", plant="mujoco").controller
    sim = api.Simulator(sc, plant="mujoco")
    y = sim.reset()
    controller.reset(sim.flight.x0.copy(), sim.reference)
    steps = 0
    while not sim.done:
        y, done = sim.step(wrench=controller.update(sim.j, sim.t, y))
        steps += 1
    run = sim.result()
    assert steps == 600 and run.status is Status.COMPLETED
    assert np.array_equal(run.x, reference.x) and np.array_equal(run.y, reference.y)
    timing = ("solve_time_ms", "wall_time_s", "realtime_factor", "controller")
    assert {k: v for k, v in run.metrics.items() if k not in timing} == \
        {k: v for k, v in reference.metrics.items() if k not in timing}
    with pytest.raises(RuntimeError, match="the flight is over"):
        sim.step(wrench=[0.0] * 4)


def test_the_simulator_reseeds_stops_and_refuses_misuse():
    sim = api.Simulator("noisy", plant="linear")
    with pytest.raises(RuntimeError, match="reset"):
        sim.step(thrusts=[1.0] * 4)
    first = sim.reset()
    assert np.array_equal(sim.reset(), first)  # the same seed, the same noise
    assert not np.array_equal(sim.reset(seed=3), first)
    with pytest.raises(TypeError, match="either thrusts or wrench"):
        sim.step()
    sim.step(thrusts=np.full(4, sim.params.hover_rotor_thrust))
    run = sim.stop("enough")
    assert run.status is Status.INTERRUPTED and run.reason.startswith("enough at t = ") and run.samples == 1


@pytest.mark.slow
def test_the_gym_environment_passes_gymnasiums_checker_and_flies_model3_as_quadsim_run(tmp_path):
    gymnasium = pytest.importorskip("gymnasium")
    from gymnasium.utils.env_checker import check_env

    importlib.import_module("quadsim.gym")  # registers the environments
    from quadsim.scenario import load_scenario
    from quadsim.sim.flight import prepare_flight

    check_env(gymnasium.make("quadsim/FigureEight-v0", plant="linear").unwrapped, skip_render_check=True)
    env = gymnasium.make("quadsim/Hover-v0", plant="mujoco", action="wrench").unwrapped
    controller = prepare_flight(load_scenario("hover"), controller="model3", plant="mujoco").controller
    obs, info = env.reset()
    controller.reset(env.sim.flight.x0.copy(), env.sim.reference)
    total, j = 0.0, 0
    while True:
        action = env.command_to_action(controller.update(j, j * env.sim.dt, obs[:12]))  # model 3 as a policy
        obs, reward, terminated, truncated, info = env.step(action)
        total += reward
        j += 1
        if terminated or truncated:
            break
    assert truncated and not terminated and info["status"] == "completed" and -1.0 < total < 0.0
    assert quadsim("run", "hover", "--plant", "mujoco", "--no-recording", "--out", tmp_path).returncode == 0
    cli = json.loads((tmp_path / "metrics.json").read_text())
    flown = info["run"].metrics
    assert flown["status"] == cli["status"] == "completed" and flown["duration_s"] == cli["duration_s"]
    for key in ("rmse", "max_abs_error", "final_position_error_m", "max_tilt_deg", "energy_J"):
        assert flown[key] == pytest.approx(cli[key], rel=1e-9, abs=1e-15), key


def test_the_gym_environment_draws_fresh_noise_for_each_unseeded_episode():
    """Gymnasium's convention (``Env.reset``: randomness from ``np_random``): unseeded resets give new sensor noise
    each episode, a seeded reset its own noise again, and the unseeded episodes after it the same sequence."""
    pytest.importorskip("gymnasium")
    from quadsim.gym import QuadsimEnv

    env = QuadsimEnv("noisy", plant="linear")
    seeded = env.reset(seed=7)[0]
    after = [env.reset()[0] for _ in range(2)]
    assert not np.array_equal(after[0], after[1]) and not np.array_equal(seeded, after[0])
    assert np.array_equal(env.reset(seed=7)[0], seeded)
    assert all(np.array_equal(env.reset()[0], a) for a in after)


class CountsOnItsClass(Hover):
    """Declares its fallback count on the class, and counts on the instance from its second update on."""

    fallbacks = 0

    def update(self, j, t, y):
        if j >= 1:
            self.fallbacks = j
        return super().update(j, t, y)


class EstimatesFromReset(Hover):
    """No estimate until reset (as the contract allows): then one, the measurement shifted by 1."""

    def reset(self, x0, reference):
        super().reset(x0, reference)
        self.estimate = x0 + 1.0

    def update(self, j, t, y):
        self.estimate = y + 1.0
        return super().update(j, t, y)


def test_the_contracts_optional_parts_are_read_as_documented():
    """controllers/base.py: ``fallbacks`` set on the instance or the class is recorded at every update, and an
    ``estimate`` that is an array once ``reset`` has run is recorded at every sample."""
    counted = api.fly("hover", CountsOnItsClass, plant="linear")
    assert counted.fallbacks[:4].tolist() == [0, 1, 2, 3]
    estimated = api.fly("hover", EstimatesFromReset, plant="linear")
    assert estimated.estimate is not None
    assert np.array_equal(estimated.estimate, estimated.y + 1.0)


class WritesIntoItsMeasurement(Hover):
    def update(self, j, t, y):
        y[0] = 99.0  # the contract: y is read-only
        return super().update(j, t, y)


@pytest.mark.parametrize("scenario", ["hover", "noisy"])
def test_a_controller_cannot_write_into_the_recorded_measurement(scenario):
    """y is read-only, in a noiseless flight (where it is the recorded state itself) and a noisy one: writing into
    it is the controller breaking its contract, reported as such, not a silently changed recording."""
    with pytest.raises(UserError, match="WritesIntoItsMeasurement.*read-only"):
        api.fly(scenario, WritesIntoItsMeasurement, plant="linear")


class UpdateOnly:
    """A controller that is not a quadsim.Controller and has only ``update``: the contract's other parts are
    optional (docs/controllers.md)."""

    def __init__(self, ctx):
        self.m_g = ctx.params.hover_thrust

    def update(self, j, t, y):
        return [self.m_g, 0.0, 0.0, 0.0]


def test_an_object_with_update_alone_flies():
    run = api.fly("hover", UpdateOnly, plant="linear")
    assert run.status is Status.COMPLETED and run.estimate is None
    assert np.allclose(run.u[:, 0], run.vehicle.hover_thrust)


def test_fly_says_doubtful_settings_as_flight_warnings():
    scenario = api.load_scenario("hover").with_overrides(duration=0.5, plant={"thrust_scale": 0.2})
    with pytest.warns(api.FlightWarning, match="the vehicle cannot fly"):
        api.fly(scenario, "model3", plant="linear")


def test_fly_reports_its_progress_and_the_files_it_wrote(tmp_path):
    calls = []
    hover = api.load_scenario("hover").with_overrides(duration=1.0)
    run = api.fly(hover, "model3", plant="linear", out=tmp_path / "a", progress=lambda d, n: calls.append((d, n)))
    assert calls[-1] == (run.samples, run.samples) and len(calls) >= 100  # about every 1%, and the end
    assert [d for d, _ in calls] == sorted(d for d, _ in calls)
    assert [p.name for p in run.files] == ["metrics.json", "tracking.png", "recording.rrd"]
    assert all(p.is_file() and p.parent == tmp_path / "a" for p in run.files)
    assert json.loads(run.files[0].read_text())["rmse"]["z"] == pytest.approx(run.metrics["rmse"]["z"])
    unrecorded = api.fly(hover, "model3", plant="linear", out=tmp_path / "b", record=False)
    assert [p.name for p in unrecorded.files] == ["metrics.json", "tracking.png"]
    assert api.fly(hover, "model3", plant="linear").files == ()


def test_fly_refuses_a_viewer_it_cannot_show_before_writing_anything(tmp_path):
    with pytest.raises(UserError, match="^viewer shows MuJoCo's own viewer: it needs plant mujoco$"):
        api.fly("hover", "model3", plant="linear", viewer=True, out=tmp_path / "out")
    assert not (tmp_path / "out").exists()


def test_compare_calls_back_with_each_run_and_lists_its_files(tmp_path):
    landed = []
    result = api.compare(api.load_scenario("hover").with_overrides(duration=1.0), ["model3", "model4"], ["linear"],
                         out=tmp_path, record=False, on_run=landed.append)
    assert [r.controller for r in landed] == ["model3", "model4"] and list(result.runs) == landed
    assert [p.name for p in result.files] == ["compare.json", "compare.png"]
    assert json.loads((tmp_path / "compare.json").read_text()) == json.loads(json.dumps(result.document()))
