"""Each place where the AE352 report is wrong or inconsistent (docs/physics.md, "Errata")."""

import numpy as np
import pytest

from quad_env import dynamics as d
from quad_env import vehicles
from quad_env.rotations import euler_zyx_to_quat, euler_zyx_to_rotmat, quat_to_euler_zyx
from quad_env.vehicles import mt2216

RPM = 60 / (2 * np.pi)


def test_e1_paper_thrust_coefficient_contradicts_the_thrust_table():
    paper, fitted = vehicles.get("ae352_paper"), vehicles.get("ae352")
    assert fitted.k_thrust / paper.k_thrust == pytest.approx(4.41, abs=0.01)
    assert paper.hover_rotor_speed * RPM == pytest.approx(7684, abs=1)
    assert paper.hover_rotor_speed * RPM > mt2216.RPM[-1]  # above full throttle (7000 rpm)
    limited = vehicles.get("ae352_paper_7000rpm")
    assert limited.max_thrust < limited.weight
    # and so it falls at full throttle
    s = d.hover_state(limited)
    traj = d.rollout(limited, s, np.full((100, 1, 4), limited.omega_max), 0.01)
    assert traj[-1, 0, 2] < 1.0 - 0.4


def test_e2_paper_inertia_is_impossible_for_a_flat_cross():
    ixx, iyy, izz = vehicles.get("ae352_paper").inertia
    assert izz < ixx and izz < iyy
    ixx, iyy, izz = vehicles.get("ae352").inertia
    assert izz == pytest.approx(ixx + iyy, rel=0.1)  # perpendicular-axis theorem, nearly flat


def test_e3_yaw_torque_needs_the_alternating_sign():
    p = vehicles.get("ae352_paper")
    # the report's printed sum b (w1^2 + w2^2 + w3^2 + w4^2) would spin the vehicle at hover:
    printed_yaw_accel = p.k_moment * 4 * p.hover_rotor_speed**2 / p.inertia[2]
    assert printed_yaw_accel > 1000.0  # rad/s^2
    # the report's own yaw speeds satisfy 2 b (w_cw^2 - w_ccw^2) = Izz * 0.5 (its code's sign)
    w_cw, w_ccw = 804.821845, 804.47610
    assert 2 * p.k_moment * (w_cw**2 - w_ccw**2) == pytest.approx(p.inertia[2] * 0.5, rel=1e-3)
    assert p.mixer[3].sum() == 0.0  # ours: no yaw torque at equal speeds


def test_e4_position_update_needs_dt_squared():
    p = vehicles.get("ae352")
    dt, steps = 0.01, 100
    traj = d.rollout(p, d.make_state(pos_w=(0, 0, 10)), np.zeros((steps, 1, 4)), dt,
                     integrator="report")
    exact = 10 - 0.5 * p.gravity * 1.0**2
    assert traj[-1, 0, 2] == pytest.approx(exact, abs=1e-9)  # x += v dt + a dt^2 / 2
    z, v = 10.0, 0.0
    for n in range(steps):  # as printed: x += v dt + a t^2 / 2 with t the elapsed time
        t = n * dt
        z, v = z + v * dt - 0.5 * p.gravity * t**2, v - p.gravity * dt
    assert abs(z - exact) > 10.0


def test_e5_equal_rotor_speeds_never_move_the_vehicle_sideways():
    """The report's line flights came from resetting x' inside its simulator (breaks ER2)."""
    p = vehicles.get("ae352_paper")
    traj = d.rollout(p, d.hover_state(p), np.full((500, 1, 4), p.hover_rotor_speed), 0.01)
    assert np.abs(traj[:, 0, :2]).max() == 0.0


def test_e6_printed_rotation_matrix_is_zxz():
    rng = np.random.default_rng(0)
    phi, theta, psi = rng.uniform(-1, 1, 3)
    s, c = np.sin, np.cos
    printed = np.array([
        [-s(phi) * s(psi) * c(theta) + c(phi) * c(psi), -s(phi) * c(psi) - s(psi) * c(phi) * c(theta),
         s(psi) * s(theta)],
        [s(phi) * c(psi) * c(theta) + s(psi) * c(phi), -s(phi) * s(psi) + c(phi) * c(psi) * c(theta),
         -s(theta) * c(psi)],
        [s(phi) * s(theta), s(theta) * c(phi), c(theta)],
    ])

    def rz(a):
        return np.array([[c(a), -s(a), 0], [s(a), c(a), 0], [0, 0, 1]])

    def rx(a):
        return np.array([[1, 0, 0], [0, c(a), -s(a)], [0, s(a), c(a)]])

    np.testing.assert_allclose(printed, rz(psi) @ rx(theta) @ rz(phi), atol=1e-15)
    zyx = euler_zyx_to_rotmat(phi, theta, psi)[0]
    assert np.abs(printed - zyx).max() > 0.1
    # its thrust direction T_G is the ZYX matrix's third column
    t_g = [c(phi) * s(theta) * c(psi) + s(psi) * s(phi), c(phi) * s(theta) * s(psi) - c(psi) * s(phi),
           c(phi) * c(theta)]
    np.testing.assert_allclose(zyx[:, 2], t_g, atol=1e-15)


def test_e7_body_rates_are_not_euler_angle_rates():
    """Banked at 0.73 deg and turning at 0.25 rad/s: body z rate is not the yaw rate."""
    p = vehicles.get("ae352_paper")
    bank, yaw_rate = np.arctan(0.25 / (p.gravity * 2)), 0.25
    s = d.hover_state(p, pos_w=(0, 0, 50))
    s[0, 6:10] = euler_zyx_to_quat(bank, 0.0, 0.0)[0]
    omega_b = np.array([0.0, np.sin(bank), np.cos(bank)]) * yaw_rate  # R^T (0, 0, yaw_rate)
    s[0, 10:13] = omega_b
    # torque-free for this check: the gyroscopic term is what the report's scheme misses
    q = d.rollout(p.replace(inertia=(0.005, 0.005, 0.005)), s, np.zeros((100, 1, 4)), 0.01)
    eul = quat_to_euler_zyx(q[:, 0, 6:10])
    np.testing.assert_allclose(eul[:, 0], bank, atol=1e-9)
    np.testing.assert_allclose(eul[-1, 2], yaw_rate * 1.0, atol=1e-9)
    assert omega_b[2] != yaw_rate  # integrating omega_z as psi'' / psi' would turn slower


def test_e8_circle_initial_velocity_is_rotated_by_the_bank_angle():
    """Report eqs. (10)-(11): x0' = v cos(phi0), y0' = v sin(phi0) instead of the tangent."""
    bank = np.arctan(0.5**2 / (9.81 * 2.0))
    v0 = 0.5 * np.array([np.cos(bank), np.sin(bank)])
    heading = np.arctan2(v0[1], v0[0])
    assert heading == pytest.approx(bank)  # 0.73 deg off a tangent to any circle through (0, 0)
    assert heading != 0.0  # yaw psi0 = 0: the nose and the velocity disagree


def test_e9_component_inertia_arithmetic():
    arm_formula = 0.05 * (3 * 0.015**2 + 0.3**2) / 12
    assert arm_formula == pytest.approx(3.778e-4, rel=1e-3)
    assert abs(arm_formula - 0.0006375) > 2e-4  # the report's value for the same formula
    motor_axial_printed = 0.5 * 0.075 * 0.1375**2  # radius typed as 0.1375 m, 10x too large
    assert motor_axial_printed / (0.5 * 0.075 * 0.01375**2) == pytest.approx(100.0)
    motor_radial = 0.075 * (3 * 0.01375**2 + 0.034**2) / 12
    assert abs(motor_radial - 0.000013102) > 2e-6


def test_e10_battery_energy_uses_3_6_volts_per_cell():
    assert vehicles.get("ae352").battery_energy_wh == pytest.approx(56.16)
    assert 3 * 3.7 * 5.2 == pytest.approx(57.72)  # at the 11.1 V nominal the table uses


def test_e11_paper_yaw_coefficient_is_implausible():
    paper, fitted = vehicles.get("ae352_paper"), vehicles.get("ae352")
    assert paper.k_moment / paper.k_thrust == pytest.approx(0.52, abs=0.01)
    assert paper.k_moment / paper.k_thrust > paper.arm_length
    assert fitted.k_moment / fitted.k_thrust == pytest.approx(0.0147, abs=1e-4)
