"""``quadsim vehicle check`` and ``quadsim vehicles``: what quadsim reads from a vehicle file, and a file missing
any element a vehicle needs refused in one line that names the element (exit 2)."""

from __future__ import annotations

import pytest

from quadsim.cli import main
from quadsim.sim.world import resolve_model

SHIPPED = resolve_model("crazyflie").read_text()
CRAZYFLIE = SHIPPED[:SHIPPED.index("  <keyframe>")] + "</mujoco>\n"
"""The shipped Crazyflie without its (optional) hover keyframe, whose sizes MuJoCo checks before anything else."""

MISSING = {
    "the free joint": ('<freejoint name="root"/>', "", "exactly one free-floating body, found 0"),
    "a rotor actuator": ('<motor name="rotor3" site="rotor3" gear="0 0 1 0 0 0.033913" ctrlrange="0 0.14375"/>', "",
                         "no actuator named rotor3"),
    "a rotor site": ('<site name="rotor2" pos="0.0304056 -0.0304056 0"/>', "", "transmission target 'rotor2' not found in actuator 1 (Element name 'rotor2'"),
    "a thrust limit": ('gear="0 0 1 0 0 0.033913" ctrlrange="0 0.14375"/>\n    <motor name="rotor2"',
                       'gear="0 0 1 0 0 0.033913"/>\n    <motor name="rotor2"', "actuator rotor1 needs a ctrlrange"),
    "a spin (yaw gear)": ('name="rotor4" site="rotor4" gear="0 0 1 0 0 -0.033913"',
                          'name="rotor4" site="rotor4" gear="0 0 1 0 0 0"', "actuator rotor4: the sixth gear entry"),
    "a rotor disc": ('<geom name="rotor4_disc" class="rotor_disc" pos="-0.0304056 0.0304056 0.004" material="disc_cw"/>',
                     "", "cylinder geom rotor4_disc"),
    "the mass and inertia": ('<inertial pos="0 0 0" mass="0.03" diaginertia="1.395e-5 1.436e-5 2.173e-5"/>', "",
                             "mass and inertia of moving bodies"),
}


@pytest.mark.parametrize("element", MISSING)
def test_a_file_missing_an_element_is_refused_in_one_line_naming_it(tmp_path, capsys, element):
    old, new, message = MISSING[element]
    assert old in CRAZYFLIE, element
    path = tmp_path / "mine.xml"
    path.write_text(CRAZYFLIE.replace(old, new))
    assert main(["vehicle", "check", str(path)]) == 2
    out, err = capsys.readouterr()
    assert out == "" and err.count("\n") == 1 and err.startswith(f"quadsim: error: {path}: ")
    assert message in err


def test_a_file_without_collision_geoms_is_refused(tmp_path, capsys):
    text = CRAZYFLIE.replace('class="collision" type', 'class="visual" type')
    path = tmp_path / "ghost.xml"
    path.write_text(text)
    assert main(["vehicle", "check", str(path)]) == 2
    assert capsys.readouterr().err == f"quadsim: error: {path}: the vehicle has no collision geoms to stand on\n"


def test_check_prints_what_quadsim_reads(tmp_path, capsys):
    path = tmp_path / "no_speeds.xml"
    path.write_text(CRAZYFLIE.replace('<numeric name="motor_constant" data="2.3e-8"/>', ""))
    assert main(["vehicle", "check", str(path)]) == 0
    out = capsys.readouterr().out
    assert "mass 0.03 kg, inertia diag(1.395e-05, 1.436e-05, 2.173e-05) kg m^2" in out
    assert "layout x: arm 0.043 m" in out and "thrust-to-weight 1.95" in out
    assert "rotor1 at body (+0.03041, +0.03041, +0) m, reaction torque +Cd T" in out
    assert "[aero] and plant.motor_model = \"speed\" are refused" in out  # what it leaves out, said
    assert "      +0.03041   -0.03041   -0.03041   +0.03041" in out  # the mixer's tau_x row: y of each rotor


def test_check_reports_the_shipped_crazyflie_line_by_line(capsys):
    """Every line of the report of models/crazyflie.xml, the numbers from its file (RotorPy's Crazyflie): hover at
    m g / 4 = 0.0736 N of 0.14375 N, sqrt(0.0736 / 2.3e-8) = 1789 rad/s, the rotor spins RotorPy's."""
    assert main(["vehicle", "check", str(resolve_model("crazyflie"))]) == 0
    lines = capsys.readouterr().out.splitlines()[1:]
    assert lines[0] == "  mass 0.03 kg, inertia diag(1.395e-05, 1.436e-05, 2.173e-05) kg m^2, gravity 9.81 m/s^2"
    assert lines[1] == "  layout x: arm 0.043 m, yaw coefficient Cd 0.03391 m, rotor radius 0.02313 m"
    spins = ["+Cd T (spins clockwise", "-Cd T (spins counter-clockwise"] * 2
    for line, spin in zip(lines[2:6], spins):
        assert f"reaction torque {spin} seen from above)" in line
    assert lines[6] == ("  thrust per rotor 0 .. 0.1437 N; hover 0.07358 N per rotor (51 % of the range), "
                        "thrust-to-weight 1.95")
    assert lines[7] == "  motor constant 2.3e-08 N/(rad/s)^2: rotor speed up to 2500 rad/s, 1789 rad/s at hover"
    assert lines[-1].startswith("  hover model: m g = 0.2943 N; open loop 12 poles at 0")


def test_vehicles_lists_the_catalogue_with_the_same_closed_loop(capsys):
    assert main(["vehicles"]) == 0
    out = capsys.readouterr().out
    assert "hummingbird: AscTec Hummingbird" in out and "crazyflie: Bitcraze Crazyflie 2.x" in out
    assert out.count("fastest pole at 42.6 rad/s") == 2  # default designs scale with the vehicle
    assert 'aero = "crazyflie"' in out and "plant.motor_tau = 0.072" in out


def test_load_vehicle_says_what_is_missing(tmp_path):
    from quadsim.errors import VehicleModelError
    from quadsim.sim.vehicle_file import load_vehicle

    with pytest.raises(FileNotFoundError, match=f"^no MJCF file at {tmp_path / 'nope.xml'}$"):
        load_vehicle(tmp_path / "nope.xml")
    bad = tmp_path / "bad.xml"
    bad.write_text(CRAZYFLIE.replace('<freejoint name="root"/>', '<freejoint name="root"/><bogus/>'))
    with pytest.raises(VehicleModelError, match=r"^XML Error: Schema violation: unrecognized element "
                                                r"\(Element 'bogus', line \d+\)$"):
        load_vehicle(bad)


def test_a_missing_file_is_one_line(tmp_path, capsys):
    assert main(["vehicle", "check", str(tmp_path / "nope.xml")]) == 2
    assert capsys.readouterr().err == f"quadsim: error: {tmp_path / 'nope.xml'}: no such file\n"


def test_run_flies_the_vehicle_of_the_flag(tmp_path, capsys):
    import json

    assert main(["run", "hover", "--vehicle", "crazyflie", "--no-recording", "--out", str(tmp_path / "cf")]) == 0
    metrics = json.loads((tmp_path / "cf" / "metrics.json").read_text())
    assert metrics["vehicle"] == "crazyflie" and metrics["status"] == "completed"
    assert metrics["rotor_thrust_max_N"] < 0.14375  # the Crazyflie's rotors, not the Hummingbird's
    assert "hover: model3 on mujoco (crazyflie)" in capsys.readouterr().out


@pytest.mark.parametrize(("vehicle", "message"), [
    ("blimp", "--vehicle: unknown vehicle model 'blimp' (shipped: "),
    ("mine.xml", "--vehicle: no MJCF file at "),
])
def test_a_bad_vehicle_flag_is_one_line_naming_it(tmp_path, capsys, vehicle, message):
    assert main(["compare", "hover", "--vehicle", vehicle, "--out", str(tmp_path / "out")]) == 2
    err = capsys.readouterr().err
    assert err.startswith(f"quadsim: error: {message}") and err.count("\n") == 1
    assert not (tmp_path / "out").exists()  # nothing written


def test_check_reports_a_plus_vehicle_rotor_by_rotor(tmp_path, capsys):
    """The Hummingbird's rotors sit on the body axes (each line's x and y differ), its mixer under its header, and a
    least thrust above zero counted in the hover's share of the range: (0.68 * 9.81 / 4 - 0.5) / (6.003 - 0.5)
    = 21 %."""
    path = tmp_path / "floored.xml"
    path.write_text(resolve_model("hummingbird").read_text().replace('ctrlrange="0 6.003"', 'ctrlrange="0.5 6.003"'))
    assert main(["vehicle", "check", str(path)]) == 0
    out = capsys.readouterr().out
    assert ("  rotor1 at body (-0.17, +0, +0.025) m, reaction torque -Cd T (spins counter-clockwise seen from above)"
            in out)
    assert "  rotor2 at body (+0, +0.17, +0.025) m, reaction torque +Cd T (spins clockwise seen from above)" in out
    assert "thrust per rotor 0.5 .. 6.003 N; hover 1.668 N per rotor (21 % of the range)" in out
    assert "\n  mixer, wrench [T, tau_x, tau_y, tau_z] = M @ [T1, T2, T3, T4]:\n" in out
