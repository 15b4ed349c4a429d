"""Building states: hover and resting states, Euler-angle starts."""

from __future__ import annotations

import numpy as np

from ..rotations import euler_zyx_to_quat
from ..vehicles import VehicleParams
from .layout import OMEGA, POS, QUAT, ROTOR, STATE_DIM, VEL


def make_state(n: int = 1, *, pos_w=(0.0, 0.0, 0.0), vel_w=(0.0, 0.0, 0.0),
               quat_wxyz=(1.0, 0.0, 0.0, 0.0), omega_b=(0.0, 0.0, 0.0),
               rotor_speed=(0.0, 0.0, 0.0, 0.0)) -> np.ndarray:
    """(n, 17) state; each part broadcasts to (n, its width)."""
    s = np.zeros((n, STATE_DIM))
    s[:, POS] = pos_w
    s[:, VEL] = vel_w
    s[:, QUAT] = quat_wxyz
    s[:, OMEGA] = omega_b
    s[:, ROTOR] = rotor_speed
    return s


def hover_state(params: VehicleParams, n: int = 1, *, pos_w=(0.0, 0.0, 1.0),
                yaw: float = 0.0) -> np.ndarray:
    """At rest at `pos_w` with heading `yaw` [rad], rotors at the hover speed."""
    return make_state(n, pos_w=pos_w, quat_wxyz=euler_zyx_to_quat(0.0, 0.0, yaw)[0],
                      rotor_speed=params.hover_rotor_speed)
