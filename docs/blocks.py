"""The generated blocks of the README and docs/: each function flies, measures or reads what its block shows and
returns the block's Markdown (``docs/generate.py`` writes it between the block's markers).

Measured tables come from flights and benchmarks run here; reference tables (controllers, options, scenarios,
sweep parameters, recording entities) are read from the code they describe, so that neither can go stale.
"""

from __future__ import annotations

import functools
import math
import re
import subprocess
import sys
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
IMAGES = ROOT / "docs" / "images"


def markdown_table(head: list[str], rows: list[list[str]], align: str = "") -> str:
    """A Markdown table; ``align`` has one letter per column, l or r (default: first left, the rest right)."""
    align = align or "l" + "r" * (len(head) - 1)
    rule = ["---:" if a == "r" else "---" for a in align]
    lines = ["| " + " | ".join(head) + " |", "| " + " | ".join(rule) + " |"]
    lines += ["| " + " | ".join(r) + " |" for r in rows]
    return "\n".join(lines)


def num(v: float | None, digits: int = 3) -> str:
    return "-" if v is None or v != v else f"{v:.{digits}g}"


def mm(metres: float) -> str:
    """A length in millimetres to two significant digits, without an exponent."""
    v = metres * 1e3
    return "-" if v != v else f"{v:.0f}" if v >= 10 else f"{v:.1f}" if v >= 1 else f"{v:.2f}"


def fenced(text: str) -> str:
    return f"```\n{text.rstrip()}\n```"


def benchmark(script: str, *args: str, markdown: bool = False) -> str:
    """A benchmark's printed output, run in a fresh process as a user would run it: fenced, or as it is when it
    prints markdown (a table)."""
    proc = subprocess.run([sys.executable, str(ROOT / "benchmarks" / script), *args], capture_output=True, text=True,
                          check=True, cwd=ROOT)
    return proc.stdout.strip() if markdown else fenced(proc.stdout)


def _compare(scenario, controllers=None, plants=None, vehicle: str | None = None):
    import quadsim

    if vehicle is not None:
        scenario = quadsim.load_scenario(scenario).with_overrides(vehicle={"model": vehicle})
    return quadsim.compare(scenario, controllers, plants, workers=2)


def _compare_block(scenario: str, controllers=None, plants=None, vehicle: str | None = None) -> str:
    result = _compare(scenario, controllers, plants, vehicle)
    command = f"quadsim compare {scenario}"
    if vehicle:
        command += f" --vehicle {vehicle}"
    if controllers:
        command += f" --controllers {','.join(controllers)}"
    if plants:
        command += f" --plants {','.join(plants)}"
    return f"`{command}`:\n\n{fenced(result.table())}"


# ------------------------------------------------------------------------------------------------- README
def quickstart_output() -> str:
    """What the quick start's command writes, and how much."""
    with tempfile.TemporaryDirectory() as tmp:
        subprocess.run([sys.executable, "-m", "quadsim", "compare", "thesis", "--out", tmp], check=True,
                       capture_output=True, cwd=tmp)
        files = sorted(Path(tmp).iterdir())
        sizes = ", ".join(f"`{p.name}` ({_size(p.stat().st_size)})" for p in files)
        total = sum(p.stat().st_size for p in files)
    return (f"It writes {sizes}, {_size(total)} in all, to `runs/compare-thesis/` under the folder it is run from "
            "(`--out DIR` puts them elsewhere, `--no-recording` leaves out the recording).")


def _size(n: int) -> str:
    return f"{n / 1e6:.1f} MB" if n >= 1e6 else f"{n / 1e3:.0f} kB"


def readme_figure() -> str:
    """The figure of the README: every design on every plant on the aggressive figure-eight."""
    from quadsim.outputs.plots import compare_figure, save_png

    result = _compare("figure8_fast")
    IMAGES.mkdir(parents=True, exist_ok=True)
    path = save_png(compare_figure(result.runs, "figure8_fast"), IMAGES / "figure8_fast-compare.png")
    rmse = {(run.controller, run.plant): run.metrics["rmse"]["position"] for run in result.runs}
    mm = {k: num(v * 1e3, 2) for k, v in rmse.items()}
    return (f"![Tracking error of every design on every plant, figure8_fast]({path.relative_to(ROOT)})\n\n"
            f"`quadsim compare figure8_fast`, the tracking error of a 3 m x 1.5 m figure-eight flown in 5 s (up to "
            f"about 26 degrees of tilt). On the linear design model, model 3 tracks to {mm['model3', 'linear']} mm "
            f"RMSE; on the rigid body it is off by {mm['model3', 'nonlinear']} mm (nonlinear ODE) and "
            f"{mm['model3', 'mujoco']} mm (MuJoCo): the design model flatters it, and the two nonlinear plants agree. "
            f"The offset-free MPC's estimator takes up part of what the linear model gets wrong "
            f"({mm['mpc', 'mujoco']} mm on MuJoCo). More in [docs/results.md](docs/results.md).")


AERO = {"aero": "hummingbird", "plant": {"motor_model": "speed", "motor_tau": 0.005}}
"""The real-vehicle physics of the aerodynamics table: RotorPy's Hummingbird coefficients, 5 ms rotor-speed lag."""


def aero_table() -> str:
    """Every design and the MPC on MuJoCo, without and with rotor aerodynamics, and in the windy scenario."""
    from quadsim.scenario import load_scenario

    columns = [("figure8", "figure8", {}), ("figure8 + aero", "figure8", AERO),
               ("figure8_fast", "figure8_fast", {}), ("figure8_fast + aero", "figure8_fast", AERO),
               ("windy", "windy", {})]
    rmse: dict[tuple[str, str], float] = {}
    status: dict[tuple[str, str], str] = {}
    for label, name, overrides in columns:
        scenario = load_scenario(name)
        scenario = scenario.with_overrides(**overrides) if overrides else scenario
        for run in _compare(scenario, plants=["mujoco"]).runs:
            rmse[run.controller, label] = run.metrics["rmse"]["position"]
            status[run.controller, label] = run.status.value
    controllers = list(dict.fromkeys(c for c, _ in rmse))

    def cell(c: str, label: str) -> str:
        value = mm(rmse[c, label])
        return value if status[c, label] == "completed" else f"{value} ({status[c, label]})"

    rows = [[c] + [cell(c, label) for label, _, _ in columns] for c in controllers]
    table = markdown_table(["position RMSE [mm], MuJoCo"] + [f"`{label}`" for label, _, _ in columns], rows)
    cost = {c: rmse[c, "figure8 + aero"] / rmse[c, "figure8"] for c in controllers}
    worst = max((c for c in controllers if c != "mpc"), key=lambda c: rmse[c, "figure8 + aero"])
    return (f"{table}\n\n`+ aero`: rotor drag, induced inflow, translational lift and frame drag with RotorPy's "
            f"Hummingbird coefficients, and rotor-speed motors with a 5 ms lag; `windy`: the same in a steady 3 m/s "
            f"wind along x with Dryden turbulence of 0.5 m/s ([scenarios/windy.toml](scenarios/windy.toml)). The "
            f"aerodynamics cost the linear designs {min(cost[c] for c in controllers if c != 'mpc'):.0f} to "
            f"{max(cost[c] for c in controllers if c != 'mpc'):.0f} times their error on `figure8` (up to "
            f"{mm(rmse[worst, 'figure8 + aero'])} mm); the MPC knows no more aerodynamics than "
            f"they do, but its disturbance estimate absorbs most of them: {mm(rmse['mpc', 'figure8 + aero'])} "
            f"mm with them, and {mm(rmse['mpc', 'windy'])} mm in the wind, where model 3 is off by "
            f"{mm(rmse['model3', 'windy'])} mm.")


# ------------------------------------------------------------------------------------------------- results
def compare_thesis() -> str:
    return _compare_block("thesis")


def compare_figure8_fast() -> str:
    return _compare_block("figure8_fast")


def compare_mismatch() -> str:
    return _compare_block("mismatch", ["model1", "model3", "model4", "model5", "model6", "mpc"], ["linear", "mujoco"])


MISMATCH_CONTROLLERS = ["model1", "model3", "model4", "model5", "model6", "mpc"]
"""The designs of the mismatch tables (model 2 flies as model 1 does)."""


def compare_figure8_fast_crazyflie() -> str:
    """figure8_fast on the Crazyflie: the figure and the table."""
    from quadsim.outputs.plots import compare_figure, save_png

    result = _compare("figure8_fast", vehicle="crazyflie")
    IMAGES.mkdir(parents=True, exist_ok=True)
    path = save_png(compare_figure(result.runs, "figure8_fast on the Crazyflie"),
                    IMAGES / "figure8_fast-crazyflie-compare.png")
    return (f"![Tracking error of every design on every plant, figure8_fast, Crazyflie]"
            f"({path.relative_to(ROOT / 'docs')})\n\n`quadsim compare figure8_fast --vehicle crazyflie`:\n\n"
            f"{fenced(result.table())}")


def compare_mismatch_crazyflie() -> str:
    return _compare_block("mismatch", MISMATCH_CONTROLLERS, ["linear", "mujoco"], vehicle="crazyflie")


SLOWER = {"max_angle": 0.5}
"""The model 3 options of the slower design the vehicle-scale paragraph flies on the Crazyflie's identified motors."""
REAL_MOTORS = 0.02
"""s: the rotor-speed lag of the per-vehicle aerodynamics column (both vehicles fly it)."""


def vehicle_scale() -> str:
    """What changes from the Hummingbird to the Crazyflie with the default designs: the closed loop, the share of the
    thrust range, what the aerodynamics cost, and the Crazyflie's identified motor lag."""
    import numpy as np

    import quadsim
    from quadsim.controllers.base import DesignContext
    from quadsim.controllers.design import BrysonWeights
    from quadsim.controllers.lqr import full_state_lqr_gain
    from quadsim.scenario import load_scenario
    from quadsim.sim.vehicle_file import load_vehicle
    from quadsim.sim.world import resolve_model
    from quadsim.vehicle.catalogue import CATALOGUE
    from quadsim.vehicle.linear import hover_model

    rows, notes = [], {}
    for v in CATALOGUE:
        _, p = load_vehicle(resolve_model(v.name))
        model = hover_model(p)
        K = full_state_lqr_gain(DesignContext(params=p, rate_hz=100.0), BrysonWeights())
        fastest = float(np.abs(np.linalg.eigvals(model.A - model.B @ K)).max())
        fast = _compare("figure8_fast", plants=["mujoco"], vehicle=v.name).runs
        peak = max(float(r.thrust.max()) for r in fast) / p.thrust_max
        still = {r.controller: r.metrics["rmse"]["position"] for r in fast}
        base = load_scenario("figure8").with_overrides(vehicle={"model": v.name})
        calm = {r.controller: r.metrics["rmse"]["position"] for r in _compare(base, ["model3", "mpc"],
                                                                             ["mujoco"]).runs}
        aero = base.with_overrides(aero=v.aero, plant={"motor_model": "speed", "motor_tau": REAL_MOTORS})
        windy = {r.controller: r.metrics["rmse"]["position"] for r in _compare(aero, ["model3", "mpc"],
                                                                              ["mujoco"]).runs}
        real = base.with_overrides(aero=v.aero, plant={"motor_model": "speed", "motor_tau": v.motor_tau})
        identified = {r.controller: r for r in _compare(real, ["model3", "mpc"], ["mujoco"]).runs}

        def flown(run) -> str:
            return mm(run.metrics["rmse"]["position"]) if run.status.value == "completed" else str(run.status)

        rows.append([v.name, f"{p.hover_rotor_thrust / p.thrust_max:.0%}", f"{peak:.0%}", f"{fastest:.1f}",
                     mm(still["model3"]), mm(still["mpc"]),
                     f"{windy['model3'] / calm['model3']:.0f}x", f"{windy['mpc'] / calm['mpc']:.0f}x",
                     f"{v.motor_tau * 1e3:g} ms: {flown(identified['model3'])} / {flown(identified['mpc'])}"])
        notes[v.name] = (peak, identified)
    table = markdown_table(
        ["vehicle", "hover / Tmax", "figure8_fast peak rotor thrust / Tmax", "model 3 fastest pole [rad/s]",
         "figure8_fast model 3 [mm]", "figure8_fast MPC [mm]", "aero cost, model 3", "aero cost, MPC",
         "identified motor lag: model 3 / MPC [mm]"], rows)
    (hb_peak, hb_identified), (cf_peak, cf_identified) = notes["hummingbird"], notes["crazyflie"]
    hb, cf = (next(v for v in CATALOGUE if v.name == name) for name in ("hummingbird", "crazyflie"))
    hb_flies = all(r.status.value == "completed" for r in hb_identified.values())
    slow_scenario = load_scenario("figure8").with_overrides(
        vehicle={"model": cf.name}, aero=cf.aero, plant={"motor_model": "speed", "motor_tau": cf.motor_tau})
    slow = quadsim.fly(slow_scenario, "model3", "mujoco", options=SLOWER)
    slow_verdict = (f"flies it, to {mm(slow.metrics['rmse']['position'])} mm" if slow.status.value == "completed"
                    else f"{slow.status} too")
    crashed = [c for c, r in cf_identified.items() if r.status.value != "completed"]
    verdict = (f"ends {' and '.join(f'`{c}`' for c in crashed)} in a crash" if crashed else
               "is flown by `model3` and `mpc`")
    if crashed and hb_flies:
        verdict += f", which fly the Hummingbird's {hb.motor_tau * 1e3:g} ms"
    costs = [(float(r[6][:-1]), float(r[7][:-1])) for r in rows]  # hummingbird, crazyflie
    cheaper = ("less" if all(c < h for h, c in zip(*costs)) else
               "more" if all(c > h for h, c in zip(*costs)) else "about as much")
    return (f"{table}\n\nMuJoCo, default options. `aero cost`: position RMSE on `figure8` with the vehicle's own "
            f"RotorPy coefficients and a {REAL_MOTORS * 1e3:g} ms rotor-speed lag over the RMSE in still air. "
            f"`identified motor lag`: the same with each vehicle's own identified lag (RotorS's for the "
            f"Hummingbird, Eschmann et al.'s for the Crazyflie).\n\n"
            f"With the default maxima scaled by mass and inertia, every design has the same closed loop on both "
            f"vehicles (its fastest pole at {fastest:.1f} rad/s, so the same rate suits a continuous design on "
            f"both) and tracks the same scenario to the same millimetres. What scale changes is the headroom: the "
            f"Crazyflie hovers at {rows[1][1]} of its thrust range where the Hummingbird needs {rows[0][1]}, and "
            f"`figure8_fast` takes its rotors to {cf_peak:.0%} of their limit against {hb_peak:.0%}; a manoeuvre "
            f"that saturates the Crazyflie leaves the Hummingbird margin. Its own aerodynamics cost it "
            f"{cheaper} than the Hummingbird's cost the Hummingbird. Its identified rotor lag "
            f"({cf.motor_tau * 1e3:g} ms) {verdict}. Model 3 with `max_angle = {SLOWER['max_angle']:g}` "
            f"(less weight on tilt errors, a gentler loop) {slow_verdict}: the textbook model hides the motors, and "
            f"the real vehicle does not.")


FAULT = {"t": 5.0, "rotor": 2}
"""The fault of the fault-tolerance table: rotor 2, from t = 5 s."""


HEADING_HELD = 0.5
"""rad: the largest yaw error of a flight that held its heading (beyond it, a weak rotor has set it spinning)."""


def fault_tolerance() -> str:
    """For every design on MuJoCo, the smallest effectiveness of rotor 2 (from t = 5 s) at which it still flies
    ``hover`` and ``figure8`` (completes, its heading held), by bisection to 1 %, and how the weakest rotor flies."""
    import quadsim
    from quadsim.controllers import registry
    from quadsim.vehicle import state as S

    def flight(scenario, controller: str, effectiveness: float):
        weak = scenario.with_overrides(faults=[{**FAULT, "effectiveness": effectiveness}])
        return quadsim.fly(weak, controller, "mujoco")

    def holds(run) -> bool:
        yaw_error = np.abs(run.x[:, S.PSI] - run.x_ref[:, S.PSI])
        return run.status.value == "completed" and float(yaw_error.max()) < HEADING_HELD

    import numpy as np

    names = ("hover", "figure8")
    least: dict[tuple[str, str], float] = {}
    spinning: dict[tuple[str, str], str] = {}
    for name in names:
        scenario = quadsim.load_scenario(name)
        for controller in registry.names():
            lo, hi = 0.0, 1.0  # lo does not fly it (a lost rotor), hi does
            while hi - lo > 0.01:
                mid = 0.5 * (lo + hi)
                lo, hi = (lo, mid) if holds(flight(scenario, controller, mid)) else (mid, hi)
            least[controller, name] = hi
            below = flight(scenario, controller, max(0.0, hi - 0.1))
            spinning[controller, name] = (f"{below.status}, spinning at up to "
                                          f"{np.abs(below.x[:, S.PSIDOT]).max():.0f} rad/s"
                                          if below.status.value == "completed" else str(below.status))
    rows = [[c] + [f"{least[c, n]:.0%}" for n in names] + [spinning[c, "hover"]] for c in registry.names()]
    table = markdown_table(["design"] + [f"`{n}`: least effectiveness it flies" for n in names]
                           + ["`hover`, 10 points below"], rows)
    weak = quadsim.load_scenario("hover").with_overrides(faults=[{**FAULT, "effectiveness": 0.7}])
    mpc, model3 = quadsim.fly(weak, "mpc", "mujoco"), quadsim.fly(weak, "model3", "mujoco")
    linear = [c for c in registry.names() if c != "mpc"]
    best = min(linear, key=lambda c: least[c, "hover"])
    vehicle = mpc.vehicle
    bound = vehicle.hover_rotor_thrust / vehicle.thrust_max
    mpc_error = mpc.metrics["final_position_error_m"]
    mpc_final = "less than 0.01 mm" if mpc_error < 1e-5 else f"{mm(mpc_error)} mm"
    return (f"{table}\n\nMuJoCo, default options; rotor {FAULT['rotor']} keeps a fraction of its thrust and yaw "
            f"torque from t = {FAULT['t']:g} s. A design flies it when the flight completes with its heading held "
            f"(yaw within {HEADING_HELD:g} rad of the reference); the least effectiveness at which it does is "
            f"found by bisection to 1 %. With rotor 2 at 70 % in `hover`, the offset-free MPC ends "
            f"{mpc_final} from the reference and model 3 "
            f"{mm(model3.metrics['final_position_error_m'])} mm: the MPC's disturbance estimate takes up the "
            f"missing force and yaw torque as it takes up a heavier vehicle, while the thesis's designs, without "
            f"integral action, settle where their errors ask the other rotors for the difference. The linear "
            f"designs hold their heading down to {least[best, 'hover']:.0%} ({best}) in `hover`, the MPC down to "
            f"{least['mpc', 'hover']:.0%}, close to what the vehicle allows: to hover level with its heading held, "
            f"roll and yaw balance ask rotor 2 to deliver what each other rotor does, m g / 4, so that its command "
            f"m g / (4 e) must fit under Tmax, e >= m g / (4 Tmax) = {bound:.0%}. Below that, the mixer gives up "
            f"yaw torque first and the vehicle spins; "
            f"some designs still end their flight near the reference that way, which `completed` alone would call "
            f"a success. None flies a lost rotor: a quadrotor that has lost one cannot balance its yaw torque "
            f"while it hovers, and keeps flying only by spinning about a tilted axis and giving up yaw (Mueller "
            f"and D'Andrea, \"Stability and control of a quadrocopter despite the complete loss of one, two, or "
            f"three propellers\", ICRA 2014), a motion no design linearized about level hover commands.")


MARGIN_DT = 0.001
"""s: the physics step of the delay-margin table (half the default, so that a margin of 20 ms is told to 5 %)"""


@functools.cache
def _delay_margins() -> dict:
    """Every design's delay margin on every plant, in physics steps of ``MARGIN_DT``: computed on the hover model,
    flown in the hover trial (every plant) and on ``figure8_fast`` (the rigid-body plants), and what a design flown
    past its computed margin on the linear plant does there (``quadsim.batch.delay_margin``)."""
    import numpy as np

    from quadsim.batch import delay_margin as D
    from quadsim.controllers import registry
    from quadsim.scenario import load_scenario
    from quadsim.sim.flight import prepare_flight
    from quadsim.sim.loop import fly
    from quadsim.vehicle import state as S

    fine = {"physics_dt": MARGIN_DT}
    trial = D.hover_trial(load_scenario("hover").with_overrides(plant=fine))
    eight = load_scenario("figure8_fast").with_overrides(plant=fine)
    out: dict = {"computed": {}, "hover": {}, "eight": {}, "rate": {}, "radius": {}, "beyond": {}}
    for c in registry.names():
        flight = prepare_flight(trial, c, "linear")
        loop = D.HoverLoop.of(flight)
        computed = D.computed_margin(loop) if loop is not None else None
        out["computed"][c], out["rate"][c] = computed, flight.rate_hz
        if loop is not None and computed is not None:
            out["radius"][c] = (loop.radius(computed), loop.radius(computed + 1))
        for plant in PLANTS:
            hover = D.flown_margin(trial, c, plant, guess=computed or 0)
            out["hover"][c, plant] = hover
            if plant in EIGHT_PLANTS:
                out["eight"][c, plant] = D.figure_eight_margin(eight, c, plant, guess=hover or 0)
        if computed is not None and (out["hover"][c, "linear"] or 0) > computed:
            run = fly(prepare_flight(D.late(trial, computed + 1), c, "linear"))
            end = run.t >= run.t[-1] - D.WINDOW_S
            error = np.linalg.norm(run.x[end][:, S.POSITION] - run.x_ref[end][:, S.POSITION], axis=1)
            out["beyond"][c] = (float(error.max()), float(run.thrust[end].min()),
                                float(np.abs(run.x[end][:, S.RATE]).max()))
    return out


PLANTS = ("linear", "nonlinear", "mujoco")
EIGHT_PLANTS = ("nonlinear", "mujoco")
"""the figure-eight's margin is of the rigid body: the linear plant tracks figure8_fast to hundredths of a
millimetre, so that any latency at all doubles its error"""


def _ms(steps: int | None) -> str:
    return "none" if steps is None else f"{steps * MARGIN_DT * 1e3:g}"


def delay_margin() -> str:
    """The delay-margin table: every design on every plant, computed beside flown, and on figure8_fast."""
    from quadsim.batch import delay_margin as D
    from quadsim.controllers import registry

    m = _delay_margins()
    names = registry.names()
    rows = [[c, f"{m['rate'][c]:g}", _ms(m["computed"][c])] + [_ms(m["hover"][c, p]) for p in PLANTS]
            + [_ms(m["eight"][c, p]) for p in EIGHT_PLANTS] for c in names]
    table = markdown_table(["design", "rate [Hz]", "computed, hover model"] + [f"hover, {p}" for p in PLANTS]
                           + [f"`figure8_fast`, {p}" for p in EIGHT_PLANTS], rows)
    linear = [c for c in names if m["computed"][c] is not None]
    equal = [c for c in linear if m["hover"][c, "linear"] == m["computed"][c]]
    shortest = min(linear, key=lambda c: m["computed"][c])
    longest = max(linear, key=lambda c: m["computed"][c])
    worst_eight = min(((c, p) for c in names for p in EIGHT_PLANTS), key=lambda k: m["eight"][k] or 0)
    lo, hi = m["radius"][shortest]

    def periods(c: str) -> str:
        return f"{m['computed'][c] * MARGIN_DT * m['rate'][c]:.2g}"

    parts = [
        f"{table}\n\nThe largest sensor latency (ms; `[sensors] latency`, every channel equally late) at which each "
        f"design still flies, on a physics step of {MARGIN_DT * 1e3:g} ms (the margins are exact to one step). "
        f"*Computed*: the largest latency below the first at which the spectral radius of the design's closed loop "
        f"on the hover model reaches 1, the law (`Controller.linear_law`) updated at its rate and each command held, "
        f"the delay line sampled at the physics step (for {shortest}, the radius is {lo:.4f} at its margin and "
        f"{hi:.4f} one step beyond). *Hover*: the largest latency at which a {D.TRIAL_S:g} s hover started "
        f"{D.OFFSET_M:g} m off in x, y and z and {D.OFFSET_YAW:g} rad off in yaw completes with its position "
        f"error's peak over the last {D.WINDOW_S:g} s below its peak over the first, by bisection. "
        f"*`figure8_fast`*: the largest latency at which it completes within {D.FIGURE_EIGHT_FACTOR:g} times its "
        f"RMSE without latency, on the rigid body (on the linear plant it tracks to hundredths of a millimetre, and "
        f"any latency doubles that).",
        f"On the linear plant the flown margin is the computed one for {', '.join(equal)}: two different "
        f"computations (the eigenvalues of one matrix, and the flight loop with its delay line) agree to the step "
        f"(`tests/test_delay_margin.py`)."]
    for c, (error, thrust, rate) in m["beyond"].items():
        parts.append(
            f"{c} flies the hover past its computed margin ({_ms(m['hover'][c, 'linear'])} ms against "
            f"{_ms(m['computed'][c])} ms): one step beyond it its unconstrained law's loop grows, until its rotor "
            f"commands reach their limits (down to {thrust:.2g} N); held inside them it settles into an "
            f"oscillation that never decays (body rates up to {rate:.2g} rad/s, {mm(error)} mm of position error "
            f"over the last {D.WINDOW_S:g} s) but stays below the start's offset, which the criterion counts as "
            f"flying. Its computed margin is that of the law it flies while no constraint binds.")
    parts.append(
        f"The margins are short: {_ms(m['computed'][shortest])} ms ({shortest}, {periods(shortest)} of its control "
        f"periods) to {_ms(m['computed'][longest])} ms ({longest}, {periods(longest)} of its). The rigid body flies "
        f"the hover about as the hover model says; the aggressive figure-eight tolerates less, down to "
        f"{_ms(m['eight'][worst_eight])} ms ({worst_eight[0]} on {worst_eight[1]}). An estimator that hands on "
        f"readings tens of milliseconds old needs to predict over them (`compensate_latency`, "
        f"[estimators](estimators.md)).")
    return "\n\n".join(parts)


def delay_margin_short() -> str:
    """The README's short version of the delay-margin table: computed and flown on MuJoCo, in one sentence."""
    from quadsim.controllers import registry

    m = _delay_margins()
    each = ", ".join(f"{c} {_ms(m['computed'][c])} / {_ms(m['hover'][c, 'mujoco'])}" for c in registry.names())
    return (f"Delay margins (ms; the largest sensor latency each design flies, from its closed loop's spectral radius "
            f"/ flown on MuJoCo): {each} ([results](docs/results.md#how-late-a-design-may-read)).")


def kalman() -> str:
    """Model 5 against model 4 on the noisy flight, with the scenario's sensors and without velocity."""
    import quadsim

    rows = []
    for label, controller, options in (("model4, raw measurement", "model4", {}),
                                       ("model5, the scenario's four channels (default)", "model5", {}),
                                       ("model5, without velocity", "model5",
                                        {"measure": ["position", "attitude", "rate"]})):
        m = quadsim.fly("noisy", controller, options=options).metrics
        e = m.get("estimate_rmse") or {}
        y = m["measurement_rmse"]
        rows.append([label, num(m["rmse"]["position"]), num(e.get("position")), num(y["position"]),
                     num(e.get("attitude")), num(y["attitude"]), num(m["thrust_variation_N"])])
    table = markdown_table(["controller", "tracking RMSE [m]", "estimate error [m]", "raw error [m]",
                            "estimate error [rad]", "raw error [rad]", "thrust variation [N]"], rows, "lrrrrrr")
    return f"`scenarios/noisy.toml` on MuJoCo:\n\n{table}\n\n`python benchmarks/kalman_tradeoff.py`:\n\n" + \
        benchmark("kalman_tradeoff.py")


def estimator_table() -> str:
    """Every design on hover, figure8 and figure8_fast on MuJoCo, on the true state and on the ekf with
    mocap_ekf's sensing (its [sensors], [noise] and [estimator]): tracking, the estimate's errors and its NEES."""
    import numpy as np

    from quadsim.controllers import registry
    from quadsim.estimators.ekf import Ekf
    from quadsim.scenario import load_scenario
    from quadsim.sim.flight import prepare_flight
    from quadsim.sim.loop import fly
    from quadsim.vehicle import state as S

    class Logged(Ekf):
        def reset(self, x0):
            super().reset(x0)
            self.covariances = []

        def estimate(self, j, t, pending):
            out = super().estimate(j, t, pending)
            self.covariances.append(self.covariance())
            return out

    mocap = load_scenario("mocap_ekf")
    sensing = {"sensors": mocap.sensors.model_dump(exclude_none=True), "noise": mocap.noise.model_dump()}
    index = np.concatenate([S.POSITION, S.VELOCITY, S.ATTITUDE])
    rows = []
    for design in (e.name for e in registry.BUILT_IN):
        for name in ("hover", "figure8", "figure8_fast"):
            scenario = load_scenario(name)
            truth = fly(prepare_flight(scenario, design, "mujoco"))
            flight = prepare_flight(scenario.with_overrides(**sensing), design, "mujoco", estimator=Logged)
            run = fly(flight)
            k = run.update_rows[1:]
            error = run.x[k] - run.y[k]
            error[:, S.PSI] = (error[:, S.PSI] + np.pi) % (2 * np.pi) - np.pi
            covariances = np.array(flight.estimator.covariances[1:len(k) + 1])[:, index][:, :, index]
            nees = np.einsum("ki,kij,kj->k", error[:, index], np.linalg.inv(covariances), error[:, index]).mean()
            position = np.sqrt((error[:, S.POSITION] ** 2).sum(axis=1).mean())
            attitude = np.sqrt((error[:, S.ATTITUDE] ** 2).sum(axis=1).mean())

            def rmse(r):
                return f"{r.metrics['rmse']['position'] * 1e3:.1f}" if r.status.value == "completed" else \
                    str(r.status.value)

            ratio = (f"{run.metrics['rmse']['position'] / truth.metrics['rmse']['position']:.2f}"
                     if run.status.value == truth.status.value == "completed" else "")
            rows.append([design, name, rmse(truth), rmse(run), ratio, f"{position * 1e3:.2f}",
                         f"{attitude * 1e3:.1f}", f"{nees:.1f}"])
    table = markdown_table(["design", "scenario", "true state: RMSE [mm]", "ekf: RMSE [mm]", "ratio",
                            "ekf position error [mm]", "ekf attitude error [mrad]", "NEES (9 dof)"], rows,
                           "llrrrrrr")
    return ("On MuJoCo; the ekf flights sense as `mocap_ekf` does (IMU `adis16448` at 500 Hz, position fixes at "
            "100 Hz, 1 mm, 10 ms late). NEES: the normalized estimation error squared of position, velocity and "
            "attitude, averaged over the flight's updates (9 for a consistent filter).\n\n" + table)


def _sweep(name: str) -> str:
    with tempfile.TemporaryDirectory() as tmp:
        proc = subprocess.run([sys.executable, "-m", "quadsim", "sweep", name, "--out", tmp], check=True,
                              capture_output=True, text=True, cwd=tmp)
    table = proc.stdout.split("\n\nwrote")[0]
    return f"`quadsim sweep {name}`:\n\n{fenced(table)}"


def sweep_mass() -> str:
    return _sweep("mass")


def sweep_wind() -> str:
    return _sweep("wind")


# ------------------------------------------------------------------------------------------------- controllers
def heading_crash_table() -> str:
    """The heading at which each thesis design's world-frame law first crashes on the figure-eight, against the
    heading-aware law at every heading."""
    from quadsim.outputs import metrics as M
    from quadsim.scenario import load_scenario
    from quadsim.sim.flight import prepare_flight
    from quadsim.sim.loop import fly

    step = 0.05
    headings = [k * step for k in range(int(math.pi / step) + 1)]
    spot = [0.0, 0.5, 1.0, 1.5, 2.0, 2.5, 3.0]

    def flight(heading: float, controller: str, world_law: bool):
        scenario = load_scenario("figure8").rotated(heading)
        options = {"heading_frame": False} if world_law else {}
        return fly(prepare_flight(scenario, controller=controller, plant="mujoco", options=options))

    rows = []
    for controller in ("model1", "model2", "model3", "model4", "model5", "model6", "mpc"):
        first, rmse_small = None, None
        for h in headings:
            run = flight(h, controller, world_law=True)
            if h == 0.1:
                rmse_small = M.rmse(run)["position"]
            if run.status.value != "completed":
                first = h
                break
        aware = [flight(h, controller, world_law=False) for h in spot]
        statuses = {r.status.value for r in aware}
        rmse = [M.rmse(r)["position"] for r in aware]
        lost = "none up to pi" if first is None else f"{first:.2f} rad ({math.degrees(first):.0f} deg)"
        rows.append([controller, lost,
                     num(rmse_small) if rmse_small is not None else "-",
                     "all completed" if statuses == {"completed"} else ", ".join(sorted(statuses)),
                     num(rmse[0]) + (" at every heading" if num(min(rmse)) == num(max(rmse)) else
                                     f" to {num(max(rmse))}")])
    table = markdown_table(["design", "world-frame law: first heading that crashes",
                            "world-frame law at 0.1 rad: RMSE [m]",
                            "heading-aware law at 0, 0.5, ..., 3 rad", "heading-aware RMSE [m]"], rows, "lrrrr")
    return (f"The shipped `figure8` turned to heading h (`Scenario.rotated(h)`: the figure and the heading together),\n"
            f"on MuJoCo; headings tried every {step} rad:\n\n{table}")


def heading_source() -> str:
    """Position RMSE of the heading-aware law with the measured yaw, the reference's, and the world-frame law."""
    sys.path.insert(0, str(ROOT / "benchmarks"))
    import heading_source as bench

    rows = [[r["flight"], r["controller"]] + [num(v) if isinstance(v, float) else v for v in
                                              (r["measured"], r["reference"], r["world"])] for r in bench.rows()]
    return markdown_table(["flight", "controller", "measured yaw [m]", "reference yaw [m]", "world frame [m]"],
                          rows, "llrrr")


def controllers_table() -> str:
    """The built-in controllers, from the registry."""
    from quadsim.controllers import registry

    rows = []
    for e in registry.BUILT_IN:
        aliases = ", ".join(f"`{a}`" for a in e.aliases)
        sensors = "all four channels" if e.measures else "what the scenario provides (it estimates the rest)"
        rows.append([f"`{e.name}`" + (f" ({aliases})" if aliases else ""), e.summary, f"{e.default_rate_hz:g} Hz",
                     sensors])
    return markdown_table(["name (aliases)", "design", "default rate", "sensors it reads"], rows, "llll")


def controller_contract() -> str:
    """The controller contract as ``quadsim/controllers/base.py`` states it (its one home): the module's account,
    then ``Controller``'s parts with their defaults."""
    import inspect

    from quadsim.controllers import base

    def markdown(text: str) -> str:
        return text.replace("``", "`")

    paragraphs = [" ".join(p.split()) for p in inspect.cleandoc(base.__doc__ or "").split("\n\n")]
    out = [markdown(paragraphs[0])]
    for paragraph in paragraphs[1:]:  # "What a controller is: ..." -> a bold lead
        lead, _, text = paragraph.partition(": ")
        out.append(f"**{lead}:** {markdown(text)}")
    doc = inspect.cleandoc(base.Controller.__doc__ or "")
    items: list[str] = []
    for line in doc.split("Attributes", 1)[1].splitlines()[1:]:
        if line.startswith("    ") and not line.startswith("        "):
            items.append(line.strip())
        elif line.strip():
            items[-1] += " " + line.strip()
    parts = []
    for item in items:
        name, _, text = item.partition(": ")
        default = getattr(base.Controller, name)
        parts.append(f"* `{name}` (default `{default!r}`): {markdown(text)}")
    return "\n\n".join(out) + "\n\nA `quadsim.Controller`'s parts and their defaults (set them on the instance or " \
        "the class):\n\n" + "\n".join(parts)


def estimator_contract() -> str:
    """The estimator contract as ``quadsim/estimators/__init__.py`` states it (its one home): each paragraph, its
    list kept a list."""
    import inspect

    import quadsim.estimators as estimators

    out = []
    for paragraph in inspect.cleandoc(estimators.__doc__ or "").split("\n\n"):
        text = paragraph.replace("``", "`")
        if text.lstrip().startswith("* "):  # the calls, one item each
            items = [" ".join(item.split()) for item in text.split("\n* ")]
            out.append("\n".join("* " + item.removeprefix("* ") for item in items))
        else:
            out.append(" ".join(text.split()))
    return "\n\n".join(out)


def estimators_table() -> str:
    """The built-in estimators: name, what each hands the controller."""
    from quadsim.estimators import registry

    rows = [[f"`{e.name}`" + (" (default)" if e.name == registry.DEFAULT else ""), e.summary,
             ", ".join(f"`{o}`" for o in registry.option_names(e)) or "none"] for e in registry.BUILT_IN]
    return markdown_table(["name", "what the controller is handed", "options"], rows, "lll")


def controller_options() -> str:
    """The built-in controllers' options, from their schemas: those every design takes, then each one's own."""
    from quadsim.controllers import registry
    from quadsim.controllers.design import DesignOptions

    common = set(DesignOptions.model_fields)
    owners: dict[type, list[str]] = {}
    for e in registry.BUILT_IN:
        owners.setdefault(e.options, []).append(e.name)
    parts = [f"Every built-in design (`{DesignOptions.__module__}.DesignOptions`):\n\n" + _options_table(
        DesignOptions, DesignOptions.model_fields)]
    for schema, names in owners.items():
        own = {k: f for k, f in schema.model_fields.items() if k not in common}
        if own:
            parts.append(f"{' and '.join(names)} also (`{schema.__module__}.{schema.__name__}`):\n\n"
                         + _options_table(schema, own))
    return "\n\n".join(parts)


def _options_table(schema, fields) -> str:
    from quadsim.controllers.design import VEHICLE_SCALED_OPTIONS

    rows = []
    for key, field in fields.items():
        value = None if field.is_required() else field.get_default(call_default_factory=True)
        default = "required" if field.is_required() else (
            "the scenario's channels" if key == "measure" and value is None else
            "scaled to the vehicle" if key in VEHICLE_SCALED_OPTIONS and value is None else f"`{_toml(value)}`")
        meaning = " ".join((field.description or "").split()).replace("|", "\\|")
        rows.append([f"`{key}`", default, meaning])
    return markdown_table(["option", "default", "meaning"], rows, "lll")


def _toml(value) -> str:
    if value is None:
        return "none"
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, str):
        return f'"{value}"'
    if isinstance(value, (list, tuple)):
        return "[" + ", ".join(_toml(v) for v in value) + "]"
    return f"{value:g}" if isinstance(value, float) else str(value)


# ------------------------------------------------------------------------------------------------- scenarios
def shipped_scenarios() -> str:
    """The shipped scenarios and sweeps, with their own description (each file's leading comment)."""
    from quadsim.batch.sweep.spec import available_sweeps
    from quadsim.cli import _first_comment
    from quadsim.scenario import available_scenarios

    rows = [[f"`{n}`", "scenario", _first_comment(p)] for n, p in available_scenarios().items()]
    rows += [[f"`{n}`", "sweep", _first_comment(p)] for n, p in available_sweeps().items()]
    return markdown_table(["name", "kind", "what it flies"], rows, "lll")


def sweep_parameters() -> str:
    """What a sweep may vary, from the sweep module."""
    from quadsim.batch.sweep.spec import UNITS, VARIABLE

    rows = [[f"`{k}`", "3 (x, y, z)" if n == 3 else "1", UNITS[k]] for k, n in VARIABLE.items()]
    rows.append(["`faults.N.effectiveness`", "1", "fraction (of the scenario's fault N, which has one)"])
    return markdown_table(["parameter", "numbers", "unit"], rows, "lrl")


# ------------------------------------------------------------------------------------------------- recordings
def recording_entities() -> str:
    """The recording's entity paths and timelines, from the docstring of the module that writes them."""
    import quadsim.outputs.record as record

    doc = record.__doc__
    table = doc[doc.index("    /world/floor"):doc.index("\n\nThe body pose")]
    tail = " ".join(doc[doc.index("The body pose"):].split()).replace("``POSE_HZ``", f"{record.POSE_HZ:g} Hz")
    return f"{fenced(_dedent(table))}\n\n{tail.replace('``', '`')}"


def _dedent(text: str) -> str:
    import textwrap

    return textwrap.dedent(text)


# ------------------------------------------------------------------------------------------------- speed
def speed_loop() -> str:
    return benchmark("loop_speed.py")


def speed_end_to_end() -> str:
    return benchmark("end_to_end.py")


def speed_sweep() -> str:
    return benchmark("sweep_throughput.py")


def speed_batch() -> str:
    return benchmark("batch_speed.py", markdown=True)


def speed_batch_mpc() -> str:
    return benchmark("batch_mpc.py", markdown=True)


BATCH_BASE = "63267e8"
"""The revision before issue 38's lockstep batches: the "before" of the sweep of 1000 flights."""


def speed_thousand() -> str:
    """The sweep of 1000 flights on each plant, on ``BATCH_BASE`` and on this tree, alternately in one run."""
    lines = []
    for plant in ("mujoco", "nonlinear", "linear"):
        proc = subprocess.run([sys.executable, str(ROOT / "benchmarks" / "revisions.py"), BATCH_BASE, "--rounds", "1",
                               "--", "benchmarks/sweep_thousand.py", "--plant", plant], capture_output=True,
                              text=True, check=True, cwd=ROOT)
        lines += [line for line in proc.stdout.splitlines() if line.strip()]
    return fenced(re.sub(r" \((/[^)]*|\.)\)", "", "\n".join(lines).replace(str(ROOT), ".")) + "\n")


SPEED_BASE = "fd24653"
"""The revision before issue 29's work (the previous round's last commit): the "before" of the before-and-after."""


def speed_before_after() -> str:
    """The sweep, the plants and the commands end to end on ``SPEED_BASE`` and on this tree, alternately in one
    run (``benchmarks/revisions.py``)."""
    parts = []
    for script in (["sweep_throughput.py", "--samples", "10"], ["loop_speed.py", "--plants"],
                   ["end_to_end.py", "--repeats", "1"]):
        proc = subprocess.run([sys.executable, str(ROOT / "benchmarks" / "revisions.py"), SPEED_BASE, "--rounds", "1",
                               "--", f"benchmarks/{script[0]}", *script[1:]], capture_output=True, text=True,
                              check=True, cwd=ROOT)
        parts.append(f"`python benchmarks/revisions.py {SPEED_BASE} --rounds 1 -- benchmarks/{' '.join(script)}`:\n\n"
                     + fenced(re.sub(r" \((/[^)]*|\.)\)", "", proc.stdout.replace(str(ROOT), "."))))
    return "\n\n".join(parts)


def speed_mpc() -> str:
    return benchmark("mpc_solvers.py") + "\n\n" + benchmark("mpc_solvers.py", "--waypoints", "0.05")


def speed_long_flight() -> str:
    return benchmark("long_flight.py") + "\n\n" + benchmark("long_flight.py", "--no-recording")


# -------------------------------------------------------------------------------------------------- export
def export_footprint() -> str:
    """Every design's exported C: data, state, arithmetic, update time beside the Python's, and on a Cortex-M4F
    (cross-compiled when arm-none-eabi-gcc is installed)."""
    proc = subprocess.run([sys.executable, str(ROOT / "benchmarks" / "export_footprint.py")], capture_output=True,
                          text=True, check=True, cwd=ROOT)
    return "`python benchmarks/export_footprint.py`, `figure8_fast`, default options:\n\n" + proc.stdout.strip()


# ------------------------------------------------------------------------------------------------- testing
def mutation_counts() -> str:
    """The mutation tool's counts per group (``tools/mutation.py``; it runs for hours) and when each group's run
    ended (UTC, its last mutant's result). With ``QUADSIM_MUTATION_REUSE=1`` the last run in the tool's work folder
    (``QUADSIM_MUTATION_WORK``, default ``/tmp/quadsim-mutation``) is reported instead of run again;
    ``QUADSIM_MUTATION_GROUPS=mpc,interrupts`` measures those groups only and keeps the other rows of the table as
    last generated (their groups' own run)."""
    import os
    from collections import Counter
    from datetime import UTC, datetime

    sys.path.insert(0, str(ROOT / "tools"))
    try:
        import mutation as M
    finally:
        sys.path.remove(str(ROOT / "tools"))
    work = Path(os.environ.get("QUADSIM_MUTATION_WORK", "/tmp/quadsim-mutation"))
    only = [g for g in os.environ.get("QUADSIM_MUTATION_GROUPS", "").split(",") if g]
    kept = _generated_rows("docs/testing.md", "mutation-counts") if only else {}
    marked = M.equivalent()
    rows = []
    for group in M.GROUPS:
        if only and group.name not in only:
            modules = ", ".join(f"`{m}`" for m in group.modules)
            row = kept.get(group.name, [])
            if len(row) < 3 or row[2] == "not measured yet":
                row = [group.name, modules, "not measured yet", "", "", "", "", "", ""]
            rows.append(row + ["earlier, not dated"] * (9 - len(row)))  # a row from before the table had dates
            continue
        target = work / group.name
        if os.environ.get("QUADSIM_MUTATION_REUSE") != "1" or not (target / "mutants").is_dir():
            target = M.prepare(work, group)
            M.run(target, 2)
        results = M.outcomes(target)
        counts = Counter(results.values())
        equivalent = sum(1 for n, o in results.items() if o == "survived" and n in marked)
        ended = max(meta.stat().st_mtime for meta in (target / "mutants").rglob("*.py.meta"))
        measured = datetime.fromtimestamp(ended, UTC).strftime("%Y-%m-%d %H:%M")
        if counts["not run"]:  # a run stopped part way (``--resume`` goes on with it)
            measured += f", in part: {counts['not run']} not run yet"
        rows.append([group.name, ", ".join(f"`{m}`" for m in group.modules), str(len(results)), str(counts["killed"]),
                     str(counts["survived"] - equivalent), str(equivalent), str(counts["no tests"]),
                     str(counts["timeout"]), measured])
    return markdown_table(["group", "modules", "mutants", "killed", "survived", "equivalent", "no tests", "timeout",
                           "measured"], rows, "llrrrrrrl")



def _generated_rows(file: str, name: str) -> dict[str, list[str]]:
    """The table rows of a generated block as it stands in ``file``, by their first cell."""
    text = (ROOT / file).read_text()
    start = text.index(f"<!-- generated: {name} ")
    block = text[start:text.index(f"<!-- end generated: {name} -->")]
    rows = {}
    for line in block.splitlines()[3:]:  # the marker, the head and the rule
        if line.startswith("|"):
            cells = [c.strip() for c in line.strip().strip("|").split("|")]
            rows[cells[0]] = cells
    return rows
