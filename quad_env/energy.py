"""Power and battery energy (the report's ER3), from the MT2216 11x3.7 table at 11.1 V.

Electrical power per motor is a function of the thrust it delivers, interpolated linearly
between the table's rows (350 g .. 720 g). Below the 50 % row the table says nothing; there we
follow momentum theory, P ~ T^1.5 (ideal induced power of a rotor at fixed disk area), scaled to
pass through the 50 % row, which gives P = 0 at zero thrust. Above the 100 % row the last
segment's slope is continued (the motor cannot go there anyway: omega_max is the 100 % row).
"""

from __future__ import annotations

import math

import numpy as np

from .compilation import inline, jit
from .vehicles import VehicleParams
from .vehicles.mt2216 import POWER_W, THRUST_N

#: Exponent of the extrapolation below the table (momentum theory, induced power).
LOW_THRUST_EXPONENT = 1.5
_THRUST = np.asarray(THRUST_N, dtype=np.float64)
_POWER = np.asarray(POWER_W, dtype=np.float64)
_SLOPE_ABOVE = float((_POWER[-1] - _POWER[-2]) / (_THRUST[-1] - _THRUST[-2]))


@inline
def power_per_rotor(thrust_n: float) -> float:
    """Electrical input power of one motor [W] at rotor thrust `thrust_n` [N] (compiled scalar;
    the environments' energy metric calls it per rotor and step)."""
    t = max(thrust_n, 0.0)
    if t < _THRUST[0]:
        x = t / _THRUST[0]
        return _POWER[0] * x * math.sqrt(x)  # x ** LOW_THRUST_EXPONENT in a third of the time
    if t > _THRUST[-1]:
        return _POWER[-1] + _SLOPE_ABOVE * (t - _THRUST[-1])
    # linear between rows, as np.interp (which allocates arrays for a scalar in numba:
    # measured 60 ns of the env step's 430 per vehicle)
    j = 0
    while j < _THRUST.size - 2 and t >= _THRUST[j + 1]:
        j += 1
    slope = (_POWER[j + 1] - _POWER[j]) / (_THRUST[j + 1] - _THRUST[j])
    return _POWER[j] + slope * (t - _THRUST[j])


@jit
def _power_many(t, out):
    for i in range(t.size):
        out[i] = power_per_rotor(t[i])


def electrical_power_per_rotor(thrust_n: np.ndarray) -> np.ndarray:
    """Electrical input power of one motor [W] at rotor thrust `thrust_n` [N] (>= 0)."""
    t = np.asarray(thrust_n, dtype=np.float64)
    out = np.empty(t.size)
    _power_many(np.ascontiguousarray(t).ravel(), out)
    return out.reshape(t.shape)


def electrical_power(params: VehicleParams, rotor_speed: np.ndarray) -> np.ndarray:
    """Total electrical power [W] of the four motors; `rotor_speed` is (..., 4) [rad/s]."""
    thrust = params.k_thrust * np.square(rotor_speed)
    return electrical_power_per_rotor(thrust).sum(axis=-1)


def energy_used_wh(params: VehicleParams, rotor_speed: np.ndarray, dt: float) -> np.ndarray:
    """Battery energy [Wh] over a (T + 1, ..., 4) rotor-speed history sampled every `dt` [s].

    Trapezoidal rule over the samples; returns the shape of the axes between the first and last.
    """
    p = electrical_power(params, rotor_speed)
    if p.shape[0] < 2:
        return np.zeros(p.shape[1:])
    return np.trapezoid(p, dx=dt, axis=0) / 3600.0


def hover_power(params: VehicleParams) -> float:
    """Electrical power to hover [W] (four rotors at the hover speed)."""
    return float(electrical_power(params, np.full(4, params.hover_rotor_speed)))


def hover_endurance_min(params: VehicleParams, usable_fraction: float = 1.0) -> float:
    """Hover time [min] on the battery, using `usable_fraction` of its energy."""
    if not 0.0 < usable_fraction <= 1.0:
        raise ValueError(f"usable_fraction must be in (0, 1], got {usable_fraction!r}")
    return 60.0 * usable_fraction * params.battery_energy_wh / hover_power(params)


def motor_torque(params: VehicleParams, rotor_speed: np.ndarray,
                 rotor_accel: np.ndarray) -> np.ndarray:
    """Shaft torque each motor delivers [N m]: aerodynamic k_m w^2 plus J_r w' (spin-up)."""
    return params.k_moment * np.square(rotor_speed) + params.rotor_inertia * rotor_accel


def shaft_power(params: VehicleParams, rotor_speed: np.ndarray,
                rotor_accel: np.ndarray) -> np.ndarray:
    """Mechanical power each motor delivers [W] = torque x speed."""
    return motor_torque(params, rotor_speed, rotor_accel) * rotor_speed
