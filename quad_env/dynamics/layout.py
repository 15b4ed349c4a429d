"""Array layouts shared by the compiled kernels and the Python API (written once, here).

State of one vehicle, 17 float64 values:

=====  ===========  =========================================  ========
index  name         meaning                                    unit
=====  ===========  =========================================  ========
0:3    pos_w        position of the centre of mass, world      m
3:6    vel_w        velocity, world                            m/s
6:10   quat_wxyz    attitude, body to world, (w, x, y, z)      -
10:13  omega_b      angular velocity, body axes                rad/s
13:17  rotor_speed  rotor speeds, rotors 1..4 (always >= 0)    rad/s
=====  ===========  =========================================  ========

World frame: x, y horizontal, z up, gravity along -z. Body frame: x forward (rotor 4's arm),
y left (rotor 1's arm), z up along the thrust.
"""

from __future__ import annotations

POS = slice(0, 3)
VEL = slice(3, 6)
QUAT = slice(6, 10)
OMEGA = slice(10, 13)
ROTOR = slice(13, 17)
STATE_DIM = 17
RIGID_DIM = 13  # everything but the rotor speeds, which are integrated in closed form

# Packed parameter vector, one row per vehicle (so each vehicle may have its own parameters).
P_MASS, P_IXX, P_IYY, P_IZZ, P_ARM, P_KT, P_KM, P_WMAX, P_TAU, P_G = range(10)
P_DRAG_LIN = 10  # 10, 11, 12
P_DRAG_QUAD = 13  # 13, 14, 15
# Derived, filled in by `pack_params`: 1 / mass and 1 / (Ixx, Iyy, Izz), so that the kernels
# multiply instead of dividing (divisions were the longest chains in a derivative).
P_INV_MASS = 16
P_INV_I = 17  # 17, 18, 19
PARAM_DIM = 20

INTEGRATORS = {"rk4": 0, "report": 1, "euler": 2}
