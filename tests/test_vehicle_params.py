"""What quadsim reads from a vehicle file, and each file it refuses, named: the shipped Hummingbird edited one
element at a time, as a user writing their own file would get it wrong.

Each refusal is the one line ``load_vehicle`` raises (what a flight and ``quadsim vehicle check`` print); each
accepted edit is read as the file states it. The independent source is the file itself: the numbers asserted
are the ones written into it here, and the power is momentum theory's (thesis Eq. 2.24) written out by hand.
"""

from __future__ import annotations

import math
import re

import numpy as np
import pytest

from quadsim.errors import VehicleModelError
from quadsim.sim.vehicle_file import load_vehicle
from quadsim.sim.world import resolve_model

HUMMINGBIRD = resolve_model("hummingbird").read_text()
INERTIAL = '<inertial pos="0 0 0" mass="0.68" diaginertia="0.007 0.007 0.012"/>'
ROTOR1 = '<motor name="rotor1" site="rotor1" gear="0 0 1 0 0 -0.016" ctrlrange="0 6.003"/>'
SITE1 = '<site name="rotor1" pos="-0.17 0 0.025"/>'
DISC1 = '<geom name="rotor1_disc" class="rotor_disc" pos="-0.17 0 0.025" material="disc_ccw"/>'
CUSTOM = '<numeric name="air_density" data="1.225"/>'
OPTION = '<option timestep="0.002"/>'


def _edited(tmp_path, *edits: tuple[str, str]):
    text = HUMMINGBIRD
    for old, new in edits:
        assert old in text, old
        text = text.replace(old, new)
    path = tmp_path / "mine.xml"
    path.write_text(text)
    return path


def _all_rotors(old: str, new: str) -> list[tuple[str, str]]:
    """The same edit of the four actuators' attribute text (``old`` in each)."""
    return [(f'name="rotor{i}" site="rotor{i}" gear="0 0 1 0 0 {s}0.016" {old}',
             f'name="rotor{i}" site="rotor{i}" gear="0 0 1 0 0 {s}0.016" {new}') for i, s in zip(range(1, 5), ["-", "", "-", ""])]


REFUSED = {
    "a centre of mass off the frame origin": (
        [(INERTIAL, INERTIAL.replace('pos="0 0 0"', 'pos="0.001 0 0"'))],
        "the vehicle body's centre of mass must be at its frame origin"),
    "inertia axes turned from the frame's": (
        [(INERTIAL, INERTIAL.replace('pos="0 0 0"', 'pos="0 0 0" quat="0.9239 0 0 0.3827"'))],
        "the vehicle body's principal inertia axes must be its frame axes"),
    "a child body that carries mass": (
        [(SITE1, SITE1 + '<body name="payload" pos="0 0 -0.05"><inertial pos="0 0 0" mass="0.01" '
                         'diaginertia="1e-6 1e-6 1e-6"/></body>')],
        r"the vehicle must be one rigid body \(a child body carries mass\)"),
    "a rotor acting on the free joint, not a site": (
        [(ROTOR1, ROTOR1.replace('site="rotor1"', 'joint="root"'))], "actuator rotor1 must act on a site"),
    "a rotor site on the world, not the vehicle": (
        [("<worldbody>", '<worldbody><site name="ground_rotor" pos="0 0 0"/>'),
         (ROTOR1, ROTOR1.replace('site="rotor1"', 'site="ground_rotor"'))],
        "actuator rotor1's site must be on the vehicle body"),
    "a rotor site turned from the body axes": (
        [(SITE1, SITE1.replace("/>", ' quat="0.9239 0.3827 0 0"/>'))],
        "site of rotor1 must be aligned with the body axes"),
    "a rotor pushing sideways": (
        [(ROTOR1, ROTOR1.replace('gear="0 0 1 0 0', 'gear="0 0.1 1 0 0'))],
        r"actuator rotor1: gear must be '0 0 1 0 0 c' \(thrust along z, yaw torque c\)"),
    "a rotor without a spin": (
        [(ROTOR1, ROTOR1.replace("-0.016", "0"))],
        r"actuator rotor1: the sixth gear entry \(its yaw reaction torque per newton, \+Cd or -Cd by its spin\) "
        "must not be zero"),
    "rotors of two yaw coefficients": (
        [(ROTOR1, ROTOR1.replace("-0.016", "-0.02"))], r"all rotors must have the same yaw coefficient \|gear\[5\]\|"),
    "rotors of two thrust ranges": (
        [(ROTOR1, ROTOR1.replace('ctrlrange="0 6.003"', 'ctrlrange="0 5"'))], "all rotors must have the same ctrlrange"),
    "a negative least thrust": (
        _all_rotors('ctrlrange="0 6.003"', 'ctrlrange="-1 6.003"'),
        r"rotor ctrlrange must be \[Tmin, Tmax\] with 0 <= Tmin < Tmax \(N\)"),
    "an empty thrust range (MuJoCo's own refusal)": (
        _all_rotors('ctrlrange="0 6.003"', 'ctrlrange="3 3" ctrllimited="true"'),
        r"invalid control range for actuator \(Element name 'rotor1', id 0, line \d+\)"),
    "gravity along +z": ([(OPTION, '<option timestep="0.002" gravity="0 0 0.5"/>')], "gravity must point along world -z"),
    "no gravity": ([(OPTION, '<option timestep="0.002" gravity="0 0 0"/>')], "gravity must point along world -z"),
    "gravity with a sideways part": (
        [(OPTION, '<option timestep="0.002" gravity="1 0 -9.81"/>')], "gravity must point along world -z"),
    "rotor discs of two radii": (
        [(DISC1, DISC1.replace("/>", ' size="0.05 0.002"/>'))], "all rotor discs must have the same radius"),
    "a fifth actuator": (
        [(ROTOR1, ROTOR1 + '<motor name="winch" site="imu" gear="0 0 1 0 0 0.01" ctrlrange="0 1"/>')],
        "the model must have exactly the four rotor actuators, found 5"),
    "a negative motor constant": (
        [('data="8.54858e-6"', 'data="-8.54858e-6"')],
        r"numeric motor_constant must be a positive number \(N/\(rad/s\)\^2\), got -8.54858e-06"),
    "a motor constant of zero": (
        [('data="8.54858e-6"', 'data="0"')], r"numeric motor_constant must be a positive number \(N/\(rad/s\)\^2\), got 0.0"),
    "pairs of rotors on one line": (
        [(f'pos="{a}"', f'pos="{b}"') for a, b in (("-0.17 0 0.025", "-0.1 -0.1 0.025"), ("0 0.17 0.025", "0.05 0.05 0.025"),
                                                     ("0.17 0 0.025", "0.1 0.1 0.025"), ("0 -0.17 0.025", "-0.05 -0.05 0.025"))],
        r"the rotor pairs \(1, 3\) and \(2, 4\) lie on one line: they cannot give both roll and pitch torque"),
    "a moving body without mass (MuJoCo's own refusal)": (
        [(INERTIAL, INERTIAL.replace('mass="0.68" diaginertia="0.007 0.007 0.012"', 'mass="0" diaginertia="0 0 0"'))],
        r"mass and inertia of moving bodies must be larger than mjMINVAL \(Element name 'quad', id 1, line \d+\)"),
}


@pytest.mark.parametrize("case", REFUSED)
def test_a_file_quadsim_cannot_fly_is_refused_in_one_line_saying_why(tmp_path, case):
    edits, message = REFUSED[case]
    with pytest.raises(VehicleModelError) as refused:
        load_vehicle(_edited(tmp_path, *edits))
    assert re.fullmatch(message, str(refused.value)), str(refused.value)


def test_what_a_file_may_leave_out_or_add_is_read_as_it_says(tmp_path):
    """A massless child body (a marker) is no second rigid body; a rotor disc may be the body's first geom; a file
    without an air density flies at the ISA sea-level one, one with its own at its own; a file without a motor
    constant flies without rotor speeds, and says so where they are needed."""
    marker = '<body name="marker" pos="0 0 0.1"><site name="marker" pos="0 0 0"/></body>'
    first_geom = '<inertial pos="0 0 0" mass="0.68" diaginertia="0.007 0.007 0.012"/>'
    _, p = load_vehicle(_edited(tmp_path, (SITE1, SITE1 + marker), (DISC1, ""),
                                (first_geom, first_geom + DISC1), (CUSTOM, '<numeric name="air_density" data="1.0"/>')))
    assert p.mass == 0.68 and p.rotor_radius == 0.1 and p.air_density == 1.0
    _, p = load_vehicle(_edited(tmp_path, (CUSTOM, ""), ('<numeric name="motor_constant" data="8.54858e-6"/>', "")))
    assert p.air_density == 1.225 and p.motor_constant is None  # ISA sea level, kg/m^3
    with pytest.raises(VehicleModelError, match=r'^the vehicle model has no <numeric name="motor_constant"> \(k_eta, '
                                                r"thrust per squared rotor speed, N/\(rad/s\)\^2\): rotor speeds, and "
                                                "with them rotor-speed motors and rotor aerodynamics, need it$"):
        p.needs_motor_constant()


def test_the_ideal_power_is_momentum_theory_per_rotor_and_a_scaled_vehicle_scales_each_axis(tmp_path):
    """Thesis Eq. 2.24 per rotor, P = T^1.5 / sqrt(2 rho A), summed over the four of each row (a rotor asked for
    negative thrust draws nothing); ``scaled`` multiplies the mass and each principal inertia, and scales nothing
    by default."""
    _, p = load_vehicle(resolve_model("hummingbird"))
    thrusts = np.array([[1.0, 2.0, 0.0, -1.0], [1.5, 1.5, 1.5, 1.5]])
    per_rotor = np.sqrt(2.0 * 1.225 * math.pi * 0.1**2)
    expected = [(1.0 + 2.0**1.5) / per_rotor, 4 * 1.5**1.5 / per_rotor]
    assert p.ideal_power(thrusts) == pytest.approx(expected, rel=1e-12)
    assert p.ideal_power(thrusts[1]) == pytest.approx(expected[1], rel=1e-12)
    heavy = p.scaled(2.0, 3.0)
    assert heavy.mass == 2.0 * 0.68 and heavy.inertia == pytest.approx((0.021, 0.021, 0.036), rel=1e-12)
    assert p.scaled().mass == p.mass and p.scaled().inertia == p.inertia
    assert p.scaled(inertia_scale=2.0).inertia == pytest.approx((0.014, 0.014, 0.024), rel=1e-12)
