"""A vehicle's errors against its reference, compiled: what the reward, the checks and the
observation are computed from."""

from __future__ import annotations

import math

from ..compilation import inline
from ..rotations import rotmat_rows
from ..scalar_math import atan2
from . import layout as L


@inline
def yaw_diff(cy, sy, r):
    """cos and sin of (yaw - reference yaw of table row r), from cos, sin of the yaw."""
    return cy * r[L.REF_COS] + sy * r[L.REF_SIN], sy * r[L.REF_COS] - cy * r[L.REF_SIN]


@inline
def tracking_errors(s, ref, k):
    """Rotation rows, heading (cos, sin of the yaw), position and velocity errors and the yaw
    error (cos, sin, angle) of state s against the reference row k, and its phase. No
    trigonometry but one atan2 (`quad_env.scalar_math`, inlined): sines and cosines of yaw
    differences come from the heading vector and the tabulated cos/sin of the reference yaw."""
    rot = rotmat_rows(s[6], s[7], s[8], s[9])
    hx, hy = rot[0], rot[3]  # body x projected on the ground, yaw = atan2(hy, hx)
    h = math.sqrt(hx * hx + hy * hy)
    cy, sy = (hx / h, hy / h) if h > 0.0 else (1.0, 0.0)
    r = ref[0, k]
    e_pos = (s[0] - r[L.REF_POS], s[1] - r[L.REF_POS + 1], s[2] - r[L.REF_POS + 2])
    e_vel = (s[3] - r[L.REF_VEL], s[4] - r[L.REF_VEL + 1], s[5] - r[L.REF_VEL + 2])
    ce, se = yaw_diff(cy, sy, r)
    return rot, (cy, sy), e_pos, e_vel, (ce, se, atan2(se, ce)), int(r[L.REF_PHASE])
