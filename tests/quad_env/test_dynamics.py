"""Physics of the dynamics core: equilibria, exact solutions, conservation laws, order."""

import numpy as np
import pytest

from quad_env import dynamics as d
from quad_env import vehicles
from quad_env.rotations import euler_zyx_to_quat, quat_to_rotmat

PRESETS = ["ae352", "ae352_paper"]


def const_cmds(value, steps, n=1):
    return np.broadcast_to(np.asarray(value, dtype=float), (steps, n, 4)).copy()


@pytest.mark.parametrize("name", PRESETS)
def test_hover_is_an_equilibrium(name):
    p = vehicles.get(name)
    s = d.hover_state(p)
    deriv = d.derivative(p, s, np.full((1, 4), p.hover_rotor_speed))
    np.testing.assert_allclose(deriv, 0.0, atol=1e-12)
    traj = d.rollout(p, s, const_cmds(p.hover_rotor_speed, 1000), 0.01)  # 10 s
    np.testing.assert_allclose(traj[-1], s[0][None], atol=1e-9)


@pytest.mark.parametrize("integrator", ["rk4", "report"])
def test_free_fall_is_exact(integrator):
    p = vehicles.get("ae352")
    s = d.make_state(pos_w=(1.0, 2.0, 100.0), vel_w=(0.5, 0.0, 0.0))
    dt, steps = 0.01, 300
    traj = d.rollout(p, s, const_cmds(0.0, steps), dt, integrator=integrator)
    t = dt * np.arange(steps + 1)
    np.testing.assert_allclose(traj[:, 0, 2], 100.0 - 0.5 * p.gravity * t**2, atol=1e-9)
    np.testing.assert_allclose(traj[:, 0, 0], 1.0 + 0.5 * t, atol=1e-12)
    np.testing.assert_allclose(traj[:, 0, 5], -p.gravity * t, atol=1e-9)


def test_report_climb_and_sink_speeds_give_half_g():
    """The report's table: 824.90 rad/s climbs at +0.5 m/s^2, 783.875 rad/s sinks at -0.5."""
    p = vehicles.get("ae352_paper")
    s = d.hover_state(p, 2)
    cmds = np.array([[824.90] * 4, [783.875] * 4])
    s[:, 13:] = cmds
    acc = d.derivative(p, s, cmds)[:, 5]
    np.testing.assert_allclose(acc, [0.5, -0.5], atol=2e-4)


def _body_accel(p, rotor_speed):
    s = d.hover_state(p)
    s[0, 13:] = rotor_speed
    return d.derivative(p, s, np.asarray(rotor_speed, dtype=float)[None])[0]


def test_torque_signs_follow_the_plus_layout():
    p = vehicles.get("ae352")
    wh = p.hover_rotor_speed
    delta = 20.0
    # rotor 1 (+y arm) faster -> roll torque +x; rotor 2 (-x arm) faster -> pitch +y
    acc = _body_accel(p, [wh + delta, wh, wh, wh])
    assert acc[10] > 0 and abs(acc[11]) < 1e-12
    acc = _body_accel(p, [wh, wh + delta, wh, wh])
    assert acc[11] > 0 and abs(acc[10]) < 1e-12
    # rotor 2 spins counter-clockwise seen from above: speeding it up yaws the body clockwise
    assert acc[12] < 0
    acc = _body_accel(p, [wh + delta, wh, wh + delta, wh])  # clockwise pair 1, 3
    assert acc[12] > 0


def test_differential_pairs_change_no_thrust():
    p = vehicles.get("ae352")
    wh2 = p.hover_rotor_speed**2
    d2 = 0.1 * wh2
    for w2 in ([wh2 + d2, wh2, wh2 - d2, wh2], [wh2, wh2 + d2, wh2, wh2 - d2],
               [wh2 + d2, wh2 - d2, wh2 + d2, wh2 - d2]):
        acc = _body_accel(p, np.sqrt(w2))
        np.testing.assert_allclose(acc[3:6], 0.0, atol=1e-12)
        assert np.abs(acc[10:13]).max() > 0.1


def _tumble(p, omega_b, dt, steps):
    s = d.make_state(pos_w=(0, 0, 10), omega_b=omega_b)
    return d.rollout(p, s, const_cmds(0.0, steps), dt)[:, 0]


def _rot_energy_momentum(p, traj):
    inertia = np.array(p.inertia)
    w = traj[:, 10:13]
    energy = 0.5 * np.sum(inertia * w**2, axis=1)
    mom_w = np.einsum("tij,tj->ti", quat_to_rotmat(traj[:, 6:10]), inertia * w)
    return energy, mom_w


def test_torque_free_tumble_conserves_energy_and_angular_momentum():
    p = vehicles.get("ae352")  # Ixx < Iyy < Izz: an asymmetric top
    traj = _tumble(p, (1.0, 3.0, 0.5), 1e-3, 10_000)  # 10 s; near the unstable middle axis
    energy, mom = _rot_energy_momentum(p, traj)
    assert np.abs(energy / energy[0] - 1).max() < 1e-9
    assert np.abs(mom - mom[0]).max() / np.linalg.norm(mom[0]) < 1e-9
    assert np.abs(traj[:, 10:13] - traj[0, 10:13]).max() > 0.5  # it really tumbles


def test_axisymmetric_precession_rate():
    p = vehicles.get("ae352").replace(inertia=(0.004, 0.004, 0.008))
    a, wz = 0.3, 2.0
    dt, steps = 1e-3, 5000
    traj = _tumble(p, (a, 0.0, wz), dt, steps)
    rate = (0.008 - 0.004) / 0.004 * wz
    t = dt * np.arange(steps + 1)
    np.testing.assert_allclose(traj[:, 10], a * np.cos(rate * t), atol=1e-10)
    np.testing.assert_allclose(traj[:, 11], a * np.sin(rate * t), atol=1e-10)
    np.testing.assert_allclose(traj[:, 12], wz, atol=1e-12)


def test_rk4_global_order_is_four():
    p = vehicles.get("ae352")
    horizon = 2.0
    ref = _tumble(p, (1.0, 3.0, 0.5), horizon / 6400, 6400)[-1]
    errors = [np.abs(_tumble(p, (1.0, 3.0, 0.5), horizon / n, n)[-1] - ref).max()
              for n in (100, 200, 400)]
    ratios = np.array(errors[:-1]) / np.array(errors[1:])
    assert np.all((ratios > 13) & (ratios < 19)), ratios


def test_batched_equals_single_runs_bit_for_bit():
    """A vehicle gets the same bits in a batch (SIMD lanes) as alone (the scalar loop), touchdowns
    included."""
    p = vehicles.get("ae352")
    rng = np.random.default_rng(0)
    # above PARALLEL_MIN_VEHICLES; the last chunk of 46 ends in 2 vehicles that no 4-wide SIMD
    # step takes (the scalar loop), as every lone vehicle
    n, steps = 302, 50
    s = d.hover_state(p, n, pos_w=(0, 0, 5))
    s[::2, 2], s[::2, 5] = 0.05, -0.5  # every other vehicle about to touch down
    s[:, 6:10] = euler_zyx_to_quat(*rng.uniform(-0.3, 0.3, (3, n)))
    s[:, 10:13] = rng.normal(0, 0.5, (n, 3))
    cmds = p.hover_rotor_speed * rng.uniform(0.8, 1.2, (steps, n, 4))
    params = [p.replace(mass=p.mass * f) for f in rng.uniform(0.9, 1.1, n)]
    kw = dict(drag=True, ground=True, ext_force_w=rng.normal(0, 0.1, (n, 3)))
    batch = d.simulate(params, s, cmds, 0.01, substeps=2, **kw)
    assert np.isfinite(batch.touchdown_speed[:, ::2]).any(axis=0).all()
    for i in range(n):
        single = d.simulate(params[i], s[i:i + 1], cmds[:, i:i + 1], 0.01, substeps=2, drag=True,
                            ground=True, ext_force_w=kw["ext_force_w"][i])
        assert np.array_equal(batch.states[:, i], single.states[:, 0])
        assert np.array_equal(batch.touchdown_speed[:, i], single.touchdown_speed[:, 0],
                              equal_nan=True)


def test_rollout_into_a_given_buffer():
    p = vehicles.get("ae352")
    s = d.hover_state(p, 3)
    cmds = p.hover_rotor_speed * np.random.default_rng(2).uniform(0.9, 1.1, (40, 3, 4))
    buf = np.full((41, 3, 17), np.nan)
    traj = d.rollout(p, s, cmds, 0.02, out=buf)
    assert traj is buf and np.array_equal(buf, d.rollout(p, s, cmds, 0.02))
    with pytest.raises(ValueError, match=r"\(41, 3, 17\)"):
        d.rollout(p, s, cmds, 0.02, out=np.zeros((40, 3, 17)))
    with pytest.raises(ValueError, match="float64"):
        d.rollout(p, s, cmds, 0.02, out=np.zeros((41, 3, 17), np.float32))


def test_stepper_equals_rollout():
    p = vehicles.get("ae352")
    rng = np.random.default_rng(1)
    s = d.hover_state(p, 5)
    cmds = p.hover_rotor_speed * rng.uniform(0.9, 1.1, (20, 5, 4))
    traj = d.rollout(p, s, cmds, 0.02, substeps=3)
    stepper = d.Stepper(p, 5, 0.02, substeps=3)
    x = s.copy()
    for t in range(20):
        stepper.step(x, cmds[t])
    assert np.array_equal(x, traj[-1])


def test_motor_lag_reaches_63_percent_at_one_time_constant():
    p = vehicles.get("ae352")
    tau = p.motor_tau
    s = d.hover_state(p, pos_w=(0, 0, 10))
    s[0, 13:] = 300.0
    steps = 10
    traj = d.rollout(p, s, const_cmds(500.0, steps), tau / steps)
    frac = (traj[-1, 0, 13:] - 300.0) / 200.0
    np.testing.assert_allclose(frac, 1 - np.exp(-1), atol=1e-12)
    ideal = d.rollout(p.replace(motor_tau=0.0), s, const_cmds(500.0, 1), 0.01)
    np.testing.assert_allclose(ideal[-1, 0, 13:], 500.0)


def test_commands_are_clipped_to_the_rotor_limits():
    p = vehicles.get("ae352").replace(motor_tau=0.0)
    s = d.hover_state(p, pos_w=(0, 0, 10))
    traj = d.rollout(p, s, np.array([[[-50.0, 1e6, 100.0, p.omega_max]]]), 0.01)
    np.testing.assert_allclose(traj[-1, 0, 13:], [0.0, p.omega_max, 100.0, p.omega_max])


def test_resting_on_the_ground_with_rotors_off():
    p = vehicles.get("ae352")
    s = d.make_state()
    tr = d.simulate(p, s, const_cmds(0.0, 500), 0.01, ground=True)
    np.testing.assert_allclose(tr.states[:, 0, :6], 0.0, atol=0)
    assert np.all(np.isnan(tr.touchdown_speed))


@pytest.mark.parametrize("integrator", d.INTEGRATORS)
def test_the_ground_holds_a_resting_vehicle_against_torques_and_side_forces(integrator):
    # rotor 1 at 0.8 full speed, 3 stopped (a torque), 2 and 4 at half hover: less thrust than
    # the weight, so the vehicle stays; a side push of 0.2 N too. On flat ground its legs hold
    # it (the weight's moment about a leg, m g x arm, exceeds one rotor's at full speed)
    p = vehicles.get("ae352")
    assert p.mass * p.gravity * p.arm_length > p.k_thrust * p.omega_max**2 * p.arm_length
    s = d.make_state()
    s[0, 6:10] = euler_zyx_to_quat(0.02, -0.01, 0.3)  # resting slightly tilted, yawed
    cmd = const_cmds([0.8 * p.omega_max, 0.5 * p.hover_rotor_speed, 0.0, 0.5 * p.hover_rotor_speed],
                     400)
    assert p.k_thrust * np.sum(cmd[0, 0] ** 2) < p.mass * p.gravity
    tr = d.simulate(p, s, cmd, 0.01, ground=True, integrator=integrator,
                    ext_force_w=(0.2, 0.0, 0.0))
    np.testing.assert_array_equal(tr.states[:, 0, :6], 0.0)
    np.testing.assert_array_equal(tr.states[:, 0, 6:10], np.repeat(s[:, 6:10], 401, axis=0))
    np.testing.assert_array_equal(tr.states[:, 0, 10:13], 0.0)


def test_drop_onto_the_ground_stops_and_records_touchdown_speed():
    p = vehicles.get("ae352")
    h = 0.5
    s = d.make_state(pos_w=(0.0, 0.0, h))
    dt = 0.001
    tr = d.simulate(p, s, const_cmds(0.0, 1000), dt, ground=True)
    hits = np.flatnonzero(~np.isnan(tr.touchdown_speed[:, 0]))
    assert len(hits) == 1
    v_impact = np.sqrt(2 * p.gravity * h)
    assert abs(tr.touchdown_speed[hits[0], 0] - v_impact) <= p.gravity * dt
    assert np.all(tr.states[hits[0] + 1:, 0, 2] == 0.0)
    assert np.all(tr.states[hits[0] + 1:, 0, 3:6] == 0.0)


def test_takeoff_from_the_ground():
    p = vehicles.get("ae352")
    s = d.make_state()
    climb = p.rotor_speed_for_thrust(p.mass * (p.gravity + 1.0))
    tr = d.simulate(p.replace(motor_tau=0.0), s, const_cmds(climb, 100), 0.01, ground=True)
    np.testing.assert_allclose(tr.states[-1, 0, 2], 0.5 * 1.0 * 1.0**2, rtol=1e-9)


def test_external_force_and_torque_act_in_the_world_frame():
    p = vehicles.get("ae352")
    s = d.hover_state(p)
    s[0, 6:10] = euler_zyx_to_quat(0.0, 0.0, np.pi / 2)  # yawed: body x = world y
    cmd = np.full((1, 4), p.hover_rotor_speed)
    acc = d.derivative(p, s, cmd, ext_force_w=(1.0, 0.0, 0.0), ext_torque_w=(0.1, 0.0, 0.0))[0]
    np.testing.assert_allclose(acc[3:6], [1.0 / p.mass, 0, 0], atol=1e-12)
    # world x torque is body -y after a +90 deg yaw
    np.testing.assert_allclose(acc[10:13], [0, -0.1 / p.inertia[1], 0], atol=1e-12)


def test_drag_opposes_motion():
    p = vehicles.get("ae352")
    s = d.hover_state(p)
    s[0, 3:6] = (2.0, -1.0, 0.5)
    cmd = np.full((1, 4), p.hover_rotor_speed)
    acc = d.derivative(p, s, cmd, drag=True)[0]
    assert np.all(np.sign(acc[3:6]) == -np.sign(s[0, 3:6]))
    np.testing.assert_allclose(d.derivative(p, s, cmd)[0, 3:6], 0.0, atol=1e-12)


@pytest.mark.parametrize("bad, match", [
    (dict(dt=0.0), "dt"), (dict(dt=-1.0), "dt"), (dict(substeps=0), "substeps"),
    (dict(integrator="rk5"), "rk5"), (dict(cmds=np.full((3, 1, 4), np.nan)), "finite"),
    (dict(cmds=np.zeros((3, 2, 4))), r"\(T, N, 4\)"), (dict(cmds=np.zeros((3, 1, 3))), "4"),
])
def test_bad_input_names_the_value(bad, match):
    p = vehicles.get("ae352")
    kw = dict(dt=0.01, substeps=1, integrator="rk4")
    cmds = bad.pop("cmds", np.zeros((3, 1, 4)))
    kw.update(bad)
    with pytest.raises(ValueError, match=match):
        d.rollout(p, d.hover_state(p), cmds, **kw)


def test_bad_state_is_rejected():
    p = vehicles.get("ae352")
    s = d.hover_state(p)
    s[0, 6] = 2.0
    with pytest.raises(ValueError, match="unit quaternion"):
        d.rollout(p, s, np.zeros((1, 1, 4)), 0.01)
    with pytest.raises(ValueError, match=r"\(N, 17\)"):
        d.rollout(p, np.zeros((1, 13)), np.zeros((1, 1, 4)), 0.01)
