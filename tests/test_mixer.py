"""Mixer: built from the rotor sites; in the plus layout the thesis's Eq. 2.28-2.30 to the bit, in the X layout MuJoCo's
own actuator wrench (the independent source: MuJoCo applies each actuator's force and torque at its site); round
trip; prioritized saturation."""

from __future__ import annotations

import mujoco
import numpy as np
import pytest

from quadsim.errors import VehicleModelError
from quadsim.sim.world import build_world, resolve_model
from quadsim.vehicle.mixer import Mixer
from quadsim.vehicle.params import VehicleParams
from quadsim.vehicle.state import euler_to_quat, rotation_matrix


@pytest.fixture()
def mixer(params):
    return Mixer.from_params(params)


def _actuator_wrenches(world, params, seed: int, n: int = 20):
    """(thrusts, force_W, torque_B, R) for n random thrusts at random attitudes: the force (world frame) and torque
    (body frame: the free joint's rotational dofs) MuJoCo's actuators apply, and the body-to-world rotation."""
    rng = np.random.default_rng(seed)
    data = mujoco.MjData(world)
    for _ in range(n):
        T = rng.uniform(0.0, params.thrust_max, 4)
        phi, theta, psi = rng.uniform(-0.6, 0.6, 3)
        data.qpos[:7] = [0.0, 0.0, 1.0, *euler_to_quat(phi, theta, psi)]
        data.ctrl[:] = T
        mujoco.mj_forward(world, data)
        yield T, data.qfrc_actuator[:3].copy(), data.qfrc_actuator[3:6].copy(), rotation_matrix(phi, theta, psi)


def test_mujoco_actuator_wrench_equals_thesis_formulas(world, params):
    d, cd = params.arm, params.yaw_coeff
    for T, force_W, torque_B, R in _actuator_wrenches(world, params, 7):
        # thesis Eq. 2.28-2.31 in the body frame; the free joint's rotational dofs are body-frame
        assert torque_B == pytest.approx([d * (T[1] - T[3]), d * (T[0] - T[2]), cd * (-T[0] + T[1] - T[2] + T[3])], abs=1e-12)
        assert force_W == pytest.approx(R @ [0.0, 0.0, T.sum()], abs=1e-12)


def test_round_trip(mixer):
    rng = np.random.default_rng(3)
    T = rng.uniform(0.0, 6.0, (50, 4))
    assert mixer.thrusts(mixer.wrench(T)) == pytest.approx(T, abs=1e-12)
    for t in T:
        out, saturated = mixer.allocate(mixer.wrench(t))
        assert not saturated
        assert out == pytest.approx(t, abs=1e-12)


def test_yaw_is_given_up_first(mixer, params):
    T = params.hover_thrust
    request = np.array([T, 0.05, -0.08, 2.0])  # yaw far beyond reach
    out, saturated = mixer.allocate(request)
    assert saturated
    assert np.all(out >= params.thrust_min - 1e-12) and np.all(out <= params.thrust_max + 1e-12)
    got = mixer.wrench(out)
    assert got[:3] == pytest.approx(request[:3], abs=1e-12)  # thrust, roll and pitch delivered exactly
    assert 0.0 < got[3] < request[3]  # as much yaw as is left, in the requested direction


def test_collective_thrust_gives_way_to_roll_and_pitch(mixer, params):
    Tmax = params.thrust_max
    request = np.array([4.0 * Tmax, 0.3, 0.0, 0.0])  # more thrust than the rotors have, with a roll torque
    out, saturated = mixer.allocate(request)
    assert saturated
    got = mixer.wrench(out)
    assert got[1] == pytest.approx(0.3, abs=1e-12)  # roll kept
    # the most thrust that leaves room for it: pair (2, 4) gives up 2 |tau_x| / (2 d)
    assert got[0] == pytest.approx(4.0 * Tmax - 0.3 / params.arm, abs=1e-9)
    assert out.max() == pytest.approx(Tmax)


def test_impossible_roll_is_clipped_on_its_own_pair(mixer, params):
    request = np.array([params.hover_thrust, 5.0, 0.01, 0.0])
    out, saturated = mixer.allocate(request)
    assert saturated
    got = mixer.wrench(out)
    assert got[1] == pytest.approx(params.arm * params.thrust_max)  # the largest roll torque one pair can give
    assert got[2] == pytest.approx(0.01)  # pitch untouched
    assert np.all(out >= -1e-12) and np.all(out <= params.thrust_max + 1e-12)


def test_allocations_out_of_reach_stay_exactly_within_the_rotor_limits(mixer):
    """The prioritised allocation's sums leave round-off of order 1e-16 N; it must not show as a thrust below 0 or
    above Tmax (the run summary printed ``rotors -4.44e-16..6 N``)."""
    rng = np.random.default_rng(0)
    for wrench in rng.uniform([-2.0, -1.0, -1.0, -0.1], [30.0, 1.0, 1.0, 0.1], size=(2000, 4)):
        thrusts, _ = mixer.allocate(wrench)
        assert mixer.thrust_min <= thrusts.min() and thrusts.max() <= mixer.thrust_max


def _lexicographic(mixer: Mixer, wrench) -> np.ndarray:
    """The prioritized allocation computed independently, by three linear programs (scipy's HiGHS): the rotor
    thrusts within [Tmin, Tmax] that come closest to the asked roll and pitch torques (L1), then, keeping those,
    to the asked thrust, then, keeping that, to the asked yaw torque."""
    from scipy.optimize import linprog

    M = mixer.matrix  # wrench = M @ thrusts
    bounds = [(mixer.thrust_min, mixer.thrust_max)] * 4 + [(0, None)] * 2
    fixed_rows, fixed_values = [], []
    for rows in ([1, 2], [0], [3]):  # roll and pitch, then thrust, then yaw
        k = len(rows)
        # variables: 4 thrusts, k slacks s >= |M_r f - w_r|
        c = np.r_[np.zeros(4), np.ones(k)]
        A_ub = np.vstack([np.hstack([M[rows], -np.eye(k)]), np.hstack([-M[rows], -np.eye(k)])])
        b_ub = np.r_[np.asarray(wrench)[rows], -np.asarray(wrench)[rows]]
        A_eq = np.hstack([np.array(fixed_rows).reshape(-1, 4), np.zeros((len(fixed_rows), k))]) if fixed_rows else None
        res = linprog(c, A_ub=A_ub, b_ub=b_ub, A_eq=A_eq, b_eq=fixed_values or None, bounds=bounds[:4 + k],
                      method="highs")
        assert res.status == 0
        achieved = M[rows] @ res.x[:4]
        fixed_rows += [M[r] for r in rows]
        fixed_values += [float(v) for v in achieved]
    delivered = np.empty(4)
    delivered[[1, 2, 0, 3]] = fixed_values
    return np.linalg.solve(M, delivered)


@pytest.mark.extended
def test_saturation_is_the_lexicographic_optimum(mixer, params):
    """Random wrenches from well inside to far beyond what the rotors can do: the mixer's closed-form allocation is
    the independent lexicographic optimum (roll and pitch first, then thrust, then yaw) to 1e-9 N, and it says it
    saturated exactly when the wrench it delivers is not the one asked."""
    rng = np.random.default_rng(3)
    count = 0
    scale = np.array([4 * params.thrust_max, 2 * params.arm * params.thrust_max, 2 * params.arm * params.thrust_max,
                      4 * params.yaw_coeff * params.thrust_max])
    for _ in range(300):
        wrench = rng.uniform(-0.2, 1.2, 4) * scale * rng.choice([0.3, 1.0, 2.0]) * np.array([1, 1, 1, 1])
        wrench[1:] -= 0.5 * scale[1:] * rng.choice([0.0, 0.6, 1.0])
        thrusts, saturated = mixer.allocate(wrench)
        expected = _lexicographic(mixer, wrench)
        assert thrusts == pytest.approx(expected, abs=1e-9), wrench
        delivered = mixer.matrix @ thrusts
        assert saturated == (not np.allclose(delivered, wrench, atol=1e-9, rtol=0)), wrench
        count += saturated
    assert 100 < count < 290  # both kinds of wrench were tried


def test_the_plus_mixer_is_the_thesis_mixer_to_the_bit(params, mixer):
    """Eq. 2.28-2.30 with the Hummingbird's d and Cd, evaluated as written, against the mixer built from the rotor
    sites: the matrix and the scalar wrench agree in every bit, not to a tolerance."""
    d, cd = 0.17, 0.016
    assert params.layout == "plus" and params.yaw_signs == (-1.0, 1.0, -1.0, 1.0)
    thesis = np.array([[1.0, 1.0, 1.0, 1.0], [0.0, d, 0.0, -d], [d, 0.0, -d, 0.0], [-cd, cd, -cd, cd]])
    assert np.array_equal(mixer.matrix, thesis) and not np.signbit(mixer.matrix).any(where=mixer.matrix == 0.0)
    rng = np.random.default_rng(11)
    for T1, T2, T3, T4 in rng.uniform(0.0, params.thrust_max, (500, 4)).tolist():
        assert mixer.wrench_of(T1, T2, T3, T4) == (T1 + T2 + T3 + T4, d * (T2 - T4), d * (T1 - T3),
                                                   cd * (-T1 + T2 - T3 + T4))


@pytest.fixture(scope="module")
def crazyflie():
    world = build_world(resolve_model("crazyflie"))
    return world, VehicleParams.from_model(world)


def test_the_x_mixer_is_mujocos_actuator_wrench(crazyflie):
    """The Crazyflie's rotors on the diagonals: the mixer's wrench of random thrusts at random attitudes equals the
    force and torque MuJoCo's actuators apply to the free joint (torque in the body frame)."""
    world, params = crazyflie
    mixer = Mixer.from_params(params)
    assert params.layout == "x"
    for T, force_W, torque_B, R in _actuator_wrenches(world, params, 5):
        wrench = mixer.wrench(T)
        assert torque_B == pytest.approx(wrench[1:], rel=1e-12, abs=1e-15)
        assert force_W == pytest.approx(R @ [0.0, 0.0, wrench[0]], rel=1e-12, abs=1e-15)
    # rotor 1 at front left (+x, +y): more thrust on it rolls right side down (+tau_x) and pitches nose down (-tau_y)
    assert np.sign(mixer.matrix[1:3, 0]).tolist() == [1.0, -1.0]


def test_the_x_mixer_allocates_exactly_and_saturates_within_the_limits(crazyflie):
    world, params = crazyflie
    mixer = Mixer.from_params(params)
    rng = np.random.default_rng(2)
    for t in rng.uniform(0.0, params.thrust_max, (50, 4)):
        out, saturated = mixer.allocate(mixer.wrench(t))
        assert not saturated and out == pytest.approx(t, abs=1e-15)
    # yaw far beyond reach is given up first: thrust, roll and pitch delivered, yaw in the asked direction
    request = np.array([params.hover_thrust, 2e-3, -1e-3, 1.0])
    out, saturated = mixer.allocate(request)
    got = mixer.wrench(out)
    assert saturated and got[:3] == pytest.approx(request[:3], abs=1e-12) and 0.0 < got[3] < request[3]
    for wrench in rng.uniform([-0.1, -0.02, -0.02, -0.01], [1.0, 0.02, 0.02, 0.01], size=(2000, 4)):
        thrusts, _ = mixer.allocate(wrench)
        assert params.thrust_min <= thrusts.min() and thrusts.max() <= params.thrust_max


@pytest.mark.parametrize(("edit", "message"), [
    (('site name="rotor3" pos="-0.0304056 -0.0304056 0"', 'site name="rotor3" pos="-0.0304056 -0.0303 0"'),
     r"^rotor1 at body \(x, y\) = \(0.03041, 0.03041\) and rotor3 at \(-0.03041, -0.0303\) must be opposite each "
     r"other through the centre of mass \(quadsim's rotors are two opposite pairs, 1 and 3, 2 and 4\)$"),
    (('name="rotor3" site="rotor3" gear="0 0 1 0 0 0.033913"', 'name="rotor3" site="rotor3" gear="0 0 1 0 0 -0.033913"'),
     r"^rotor1 and rotor3 are a pair and must spin the same way \(their yaw gears must have the same sign\)$"),
    (('gear="0 0 1 0 0 -0.033913"', 'gear="0 0 1 0 0 0.033913"'),
     r"^rotors 1 and 3 must spin the other way from rotors 2 and 4 \(the yaw gears of rotor1 and rotor2 must have "
     r"opposite signs\), or no yaw torque is possible$"),
    (('site name="rotor2" pos="0.0304056 -0.0304056 0"', 'site name="rotor2" pos="0.06 0.06 0"'),
     r"^rotor2 at body .* and rotor4 at .* must be opposite"),
])
def test_rotors_that_are_not_two_opposite_pairs_are_refused_naming_them(tmp_path, edit, message):
    """Each refusal in full; an offset of 0.4 mm (1 % of the arm) is refused, one of a micrometre's thousandth is
    round-off and flies (``test_sites_within_round_off_of_opposite_are_a_pair``)."""
    text = resolve_model("crazyflie").read_text()
    assert edit[0] in text
    bad = tmp_path / "bad.xml"
    bad.write_text(text.replace(*edit))
    with pytest.raises(VehicleModelError, match=message):
        VehicleParams.from_model(build_world(bad))


def test_sites_within_round_off_of_opposite_are_a_pair(tmp_path):
    text = resolve_model("crazyflie").read_text()
    nudged = tmp_path / "nudged.xml"
    nudged.write_text(text.replace('site name="rotor3" pos="-0.0304056 -0.0304056 0"',
                                   'site name="rotor3" pos="-0.0304056 -0.030405600001 0"'))
    assert VehicleParams.from_model(build_world(nudged)).layout == "x"


def test_rotor_pairs_on_one_line_are_refused(tmp_path):
    """All four rotors on the body x axis: the pairs give pitch but no roll torque."""
    text = resolve_model("hummingbird").read_text()
    for name, pos in (("rotor2", "0.1 0 0.025"), ("rotor4", "-0.1 0 0.025")):
        old = f'site name="{name}" pos="0 {"" if name == "rotor2" else "-"}0.17 0.025"'
        assert old in text
        text = text.replace(old, f'site name="{name}" pos="{pos}"')
    path = tmp_path / "inline.xml"
    path.write_text(text)
    with pytest.raises(VehicleModelError, match=r"^the rotor pairs \(1, 3\) and \(2, 4\) lie on one line: they "
                                                r"cannot give both roll and pitch torque$"):
        VehicleParams.from_model(build_world(path))


def test_a_batch_of_wrenches_is_allocated_as_each_alone():
    """``allocate_rows`` (the batched loop's allocation) gives each row's exact thrusts bit for bit as ``allocate``
    does for that wrench alone, and names exactly the rows the rotors cannot deliver exactly (out of their limits,
    either way, or not finite), which ``allocate`` would saturate."""
    from quadsim.sim.vehicle_file import load_vehicle

    _, params = load_vehicle(resolve_model("crazyflie"))  # an x layout: every rotor in every torque
    mixer = Mixer.from_params(params)
    hover = params.hover_thrust
    wrenches = np.array([[hover, 0.0, 0.0, 0.0], [hover, 1e-3, -2e-3, 5e-4], [0.1 * hover, 0.0, 0.0, 0.0],
                         [4.0 * hover, 0.0, 0.0, 0.0], [hover, 0.0, 0.0, 0.5], [np.nan, 0.0, 0.0, 0.0],
                         [hover, -1e-3, 0.0, -2e-4]])
    out = np.empty((len(wrenches), 4))
    outside = mixer.allocate_rows(wrenches, out)
    alone = [mixer.allocate(w) for w in wrenches[[0, 1, 6]]]
    assert all(not saturated for _, saturated in alone)
    for row, (thrusts, _) in zip((0, 1, 6), alone):
        assert out[row].tobytes() == np.asarray(thrusts, dtype=float).tobytes()
    assert outside.tolist() == [3, 4, 5]  # too much thrust, too much yaw, NaN
    assert np.all(out[2] >= mixer.thrust_min) and mixer.allocate(wrenches[2])[1] is False  # low but within


def test_the_scalar_wrench_of_an_x_vehicle_is_the_mixer_matrix_and_a_negative_zero_comes_out_positive():
    """``wrench_of`` (the hot loops' scalar form) is ``matrix @ thrusts`` for the Crazyflie, whose pairs each reach
    both roll and pitch; a zero term comes out +0.0, as the thesis's formulas have it (``_unsigned_zero``)."""
    import math

    from quadsim.sim.vehicle_file import load_vehicle
    from quadsim.vehicle.mixer import _unsigned_zero

    _, params = load_vehicle(resolve_model("crazyflie"))
    mixer = Mixer.from_params(params)
    thrusts = np.array([0.05, 0.09, 0.07, 0.11])
    np.testing.assert_allclose(mixer.wrench_of(*thrusts), mixer.matrix @ thrusts, rtol=1e-12, atol=1e-16)
    assert math.copysign(1.0, _unsigned_zero(-0.0)) == 1.0


def _floored(params):
    """The vehicle with rotors that idle at 0.5 N (a least thrust above zero: the range is no longer [0, Tmax])."""
    import dataclasses

    return Mixer.from_params(dataclasses.replace(params, thrust_min=0.5))


@pytest.mark.parametrize("sign", [1.0, -1.0])
def test_a_torque_out_of_reach_takes_its_pairs_whole_range_either_way(params, sign):
    """Roll beyond reach: the pair (2, 4) gives its whole range, T2 - T4 = +/-(Tmax - Tmin), with rotors that idle
    above zero too; pitch beyond reach the same on the pair (1, 3) (the plus layout, thesis Eq. 2.28-2.29:
    tau_x = d (T2 - T4), tau_y = d (T1 - T3)); both said as saturated, every rotor within its limits."""
    mixer = _floored(params)
    lo, hi, mid = mixer.thrust_min, mixer.thrust_max, 2.0 * (mixer.thrust_min + mixer.thrust_max)
    for axis, (i, j) in ((1, (1, 3)), (2, (0, 2))):
        wrench = np.array([mid, 0.0, 0.0, 0.0])
        wrench[axis] = sign * 100.0
        thrusts, saturated = mixer.allocate(wrench)
        assert saturated and np.all(thrusts >= lo) and np.all(thrusts <= hi)
        assert thrusts[i] - thrusts[j] == pytest.approx(sign * (hi - lo), rel=1e-12)


def test_a_small_vehicles_torques_out_of_reach_are_clipped_the_way_they_were_asked(crazyflie):
    """On the Crazyflie (rotor limits of 0.14 N, an x layout: every rotor in every torque) a roll or pitch torque
    out of reach, either way, is delivered at its limit with its own sign."""
    _, params = crazyflie
    mixer = Mixer.from_params(params)
    hover = params.hover_thrust
    for axis in (1, 2):
        for sign in (1.0, -1.0):
            wrench = np.array([hover, 0.0, 0.0, 0.0])
            wrench[axis] = sign * 0.1
            thrusts, saturated = mixer.allocate(wrench)
            delivered = mixer.wrench(thrusts)
            assert saturated and np.sign(delivered[axis]) == sign and abs(delivered[axis]) < 0.1
            assert np.all(thrusts >= mixer.thrust_min) and np.all(thrusts <= mixer.thrust_max)


def test_collective_and_yaw_out_of_reach_are_clipped_and_said(params):
    """Too much or too little collective thrust is met at the rotors' limits, too much yaw torque as far as the
    rotors allow; each said as saturated."""
    mixer = _floored(params)
    lo, hi = mixer.thrust_min, mixer.thrust_max
    for T, limit in ((100.0, hi), (-5.0, lo)):
        thrusts, saturated = mixer.allocate(np.array([T, 0.0, 0.0, 0.0]))
        assert saturated and np.allclose(thrusts, limit, rtol=1e-12)
    for tau_z in (5.0, -5.0):
        thrusts, saturated = mixer.allocate(np.array([2.0 * (lo + hi), 0.0, 0.0, tau_z]))
        assert saturated and np.sign(mixer.wrench(thrusts)[3]) == np.sign(tau_z)
        assert np.all(thrusts >= lo - 1e-12) and np.all(thrusts <= hi + 1e-12)
    with pytest.raises(ValueError, match=r"^non-finite wrench \[nan, 0.0, 0.0, 0.0\]$"):
        mixer.allocate(np.array([np.nan, 0.0, 0.0, 0.0]))


def test_a_request_beyond_the_limits_by_round_off_is_met_at_the_limit_without_counting_as_clipped(params):
    """``SATURATION_TOLERANCE``: thrust or a pair's difference asked for 1e-12 N beyond reach (round-off of a
    design at the limit) is delivered at the limit and not counted as saturated; 1e-6 N beyond is."""
    from quadsim.vehicle.mixer import SATURATION_TOLERANCE

    assert SATURATION_TOLERANCE == 1e-9
    mixer = _floored(params)
    lo, hi, d = mixer.thrust_min, mixer.thrust_max, params.arm
    for excess, counted in ((1e-12, False), (1e-6, True)):
        for T in (4.0 * hi + 4.0 * excess, 4.0 * lo - 4.0 * excess):
            thrusts, saturated = mixer.allocate(np.array([T, 0.0, 0.0, 0.0]))
            assert saturated is counted and np.all(thrusts >= lo) and np.all(thrusts <= hi)
        half = 0.5 * (hi - lo) + excess  # each rotor of the pair beyond its limit by the excess
        for axis in (1, 2):
            wrench = np.array([2.0 * (lo + hi), 0.0, 0.0, 0.0])
            wrench[axis] = 2.0 * d * half
            assert mixer.allocate(wrench)[1] is counted, (axis, excess)
        for sign in (1.0, -1.0):  # yaw: tau_z = 4 Cd s2 delta, each pair shifted by delta from the mid collective
            wrench = np.array([2.0 * (lo + hi), 0.0, 0.0, sign * 4.0 * params.yaw_coeff * params.yaw_signs[1] * half])
            assert mixer.allocate(wrench)[1] is counted, ("yaw", sign, excess)


@pytest.mark.parametrize("degrees", [30.0, -65.0, 120.0])
def test_a_layout_turned_by_any_angle_allocates_every_wrench_within_reach_exactly(tmp_path, degrees):
    """Rotor pairs that are neither on the body axes (plus) nor on the diagonals (x): the allocation's pair normals
    (``_normal``) point the right way for any turn of the layout, so that a wrench within reach comes back exactly
    from its thrusts (``wrench``: the rotor positions' own matrix), and one just beyond reach saturates."""
    from vehicles import turned_hummingbird

    from quadsim.sim.vehicle_file import load_vehicle

    _, params = load_vehicle(turned_hummingbird(tmp_path, degrees))
    mixer = Mixer.from_params(params)
    rng = np.random.default_rng(11)
    hover = params.hover_thrust
    for _ in range(50):
        wrench = np.array([hover, *rng.uniform(-0.2, 0.2, 2), rng.uniform(-0.02, 0.02)])
        thrusts, saturated = mixer.allocate(wrench)
        assert not saturated and np.allclose(mixer.wrench(thrusts), wrench, rtol=1e-12, atol=1e-12)


def test_a_torque_out_of_reach_keeps_the_collective_thrust_there_is_room_for(params):
    """Pitch beyond reach on a vehicle whose rotors idle at 0.5 N, at a collective below mid-range: the pair (1, 3)
    gives its whole range and the collective asked for is still delivered, the other pair making up the rest
    (the priorities of ``allocate``: roll and pitch, then thrust, then yaw)."""
    mixer = _floored(params)
    lo, hi = mixer.thrust_min, mixer.thrust_max
    T = 10.0  # N: below the mid-range 4 (lo + hi) / 2 = 13.0 N, above what the pitch pair alone gives
    thrusts, saturated = mixer.allocate(np.array([T, 0.0, 2.0, 0.0]))
    assert saturated and thrusts[0] - thrusts[2] == pytest.approx(hi - lo, rel=1e-12)
    assert thrusts.sum() == pytest.approx(T, rel=1e-12) and thrusts[1] == pytest.approx(thrusts[3], rel=1e-12)


@pytest.mark.parametrize("vehicle", ["hummingbird", "crazyflie"])
def test_the_saturating_path_agrees_with_the_exact_one_at_the_limits(vehicle):
    """Where the exact thrusts touch a rotor limit, the prioritized allocation (``_saturate``, which takes a
    request out of reach) gives the same thrusts to rounding (1e-14 N) and does not count it as saturated: which
    of the two a request exactly at a limit takes changes nothing a flight could show."""
    from quadsim.sim.vehicle_file import load_vehicle

    _, params = load_vehicle(resolve_model(vehicle))
    mixer = Mixer.from_params(params)
    lo, hi = mixer.thrust_min, mixer.thrust_max
    rng = np.random.default_rng(5)
    touching = 0
    for _ in range(3000):
        f = rng.uniform(lo, hi, 4)
        f[rng.integers(4)] = hi if rng.random() < 0.5 else lo
        wrench = mixer.wrench(f)
        exact = mixer._exact(*wrench)
        if not all(lo <= t <= hi for t in exact) or not any(t in (lo, hi) for t in exact):
            continue
        touching += 1
        thrusts, saturated = mixer._saturate(wrench)
        assert not saturated and np.allclose(thrusts, exact, rtol=0.0, atol=1e-14)
    assert touching > 500
