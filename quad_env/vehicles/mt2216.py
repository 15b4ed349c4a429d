"""T-motor MT2216-11 KV900 with the T-MOTOR 11x3.7CF propeller at 11.1 V.

Source: the AE352 report, section III.B, Fig. 1 ("Thrust table for a MT-2216 Motor"), the five
rows of the 11*3.7CF propeller at 11.1 V. Units converted here once: grams-force to newtons
(standard gravity), RPM to rad/s. Everything fitted from the table is derived in code.
"""

from __future__ import annotations

import numpy as np

G0 = 9.80665  # standard gravity [m/s^2], for grams-force -> newtons
RPM_TO_RAD_S = 2.0 * np.pi / 60.0

THROTTLE = np.array([0.50, 0.65, 0.75, 0.85, 1.00])  # [-]
CURRENT_A = np.array([3.0, 4.4, 5.7, 7.3, 8.9])  # [A]
POWER_W = np.array([35.0, 50.0, 64.0, 82.0, 98.0])  # electrical input power [W]
THRUST_G = np.array([350.0, 420.0, 530.0, 630.0, 720.0])  # [gf]
RPM = np.array([4900.0, 5400.0, 5900.0, 6500.0, 7000.0])  # [rev/min]
VOLTAGE_V = 11.1  # [V], 3S LiPo nominal

THRUST_N = THRUST_G * G0 * 1e-3  # [N]
OMEGA_RAD_S = RPM * RPM_TO_RAD_S  # [rad/s]

#: Motor efficiency assumed to turn the table's electrical power into shaft power. The report
#: gives none; 0.75 is typical of brushless outrunners of this size at part throttle.
MOTOR_EFFICIENCY = 0.75


def fit_through_origin(x: np.ndarray, y: np.ndarray) -> float:
    """Least-squares slope c of y = c x (no intercept)."""
    return float(np.dot(x, y) / np.dot(x, x))


def thrust_coefficient() -> float:
    """k_t [N/(rad/s)^2]: least-squares fit of thrust = k_t omega^2 to the table."""
    return fit_through_origin(OMEGA_RAD_S**2, THRUST_N)


def moment_coefficient(efficiency: float = MOTOR_EFFICIENCY) -> float:
    """b [N m/(rad/s)^2]: fit of shaft torque tau = eta P / omega to tau = b omega^2."""
    shaft_torque = efficiency * POWER_W / OMEGA_RAD_S
    return fit_through_origin(OMEGA_RAD_S**2, shaft_torque)


def max_rotor_speed() -> float:
    """omega_max [rad/s]: the 100 % throttle row (7000 rpm)."""
    return float(OMEGA_RAD_S[-1])
