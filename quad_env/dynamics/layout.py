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

# Lane buffer: up to LANES vehicles in structure-of-arrays form, one flat float64 array of
# LANE_ROWS rows of LANES values (row r, vehicle j at r * LANES + j), so that the compiled
# integrator runs the vehicles side by side in SIMD lanes (`kernels.advance_lanes`). Flat with a
# constant row length: LLVM then proves the rows apart and vectorizes the loop over vehicles
# (with 2-D or separate arrays it gave up: "too many memory checks needed").
LANES = 64
L_STATE = 0  # 0:17, the state (layout above)
L_PARAM = 17  # 17:37, the packed parameters
L_CMD = 37  # 37:41, rotor commands [rad/s], clipped to [0, omega_max]
L_FORCE = 41  # 41:44, external force, world [N]
L_TORQUE = 44  # 44:47, external torque, world [N m]
L_DECAY = 47  # motor_decay(p, dt / substeps)
L_TOUCH = 48  # out: touchdown speed [m/s] within the step, NaN if none
LANE_ROWS = 49
