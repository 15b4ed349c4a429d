"""The tasks' per-step checks, crash rules and success definitions, compiled (numba).

This is the one implementation of what `quad_env.tasks.tasks` states in words: the environments
call it per vehicle and step from their compiled step (`quad_env.envs.kernels`). Each task packs
its constants into a float64 vector (`Task.constants()`, indices below); a vehicle's
accumulators are a float64 vector too (indices A_*), a slice of the env's per-vehicle buffer
(`quad_env.envs.layout`).
"""

from __future__ import annotations

import math

from ..compilation import inline


HOVER, CIRCLE, MANEUVER = 0, 1, 2

# Accumulators of one vehicle's episode: all checks passed so far (1/0), a successful
# touchdown happened (1/0), sum of horizontal speeds and number of scored steps (Circle).
A_OK, A_TD_OK, A_SPEED_SUM, A_SCORED = range(4)
A_DIM = 4
A_FRESH = (1.0, 0.0, 0.0, 0.0)  # values at an episode start

# Constants vector: common part
C_KIND = 0
C_VOL_LO = 1  # 1, 2, 3
C_VOL_HI = 4  # 4, 5, 6
# cos of the max tilt: compared with R[2, 2], so no acos per step
C_COS_MAX_TILT, C_HARD_LANDING, C_AIRBORNE_H, C_ON_GROUND, C_DURATION = 7, 8, 9, 10, 11
# Hover
C_SETTLE, C_POS_TOL, C_YAW_TOL = 12, 13, 14
# Circle
(C_LEAD_IN, C_RADIUS, C_ALT, C_RADIAL_TOL, C_ALT_TOL, C_HEAD_TOL, C_SPEED,
 C_SPEED_TOL) = range(12, 20)
# Maneuver
C_LINE_TOL, C_STOP_TOL, C_STOP_SPEED, C_TURN_YAW_TOL = 12, 13, 14, 15
C_PAD = 16  # 16, 17, 18
C_PAD_TOL, C_TD_SPEED_MAX, C_TD_TILT_MAX, C_CRASH_TILT = 19, 20, 21, 22
C_PH_LINE1, C_PH_LINE2, C_T_STOP1_END, C_T_STOP2_END, C_T_HOLD2_END, C_T_REF_LAND = range(23, 29)
C_DIM = 29



@inline
def tilt_of(r22):
    """Angle between body z and world z [rad] from the rotation matrix entry R[2, 2]."""
    return math.acos(min(max(r22, -1.0), 1.0))


@inline
def touchdown_is_crash(c, touch, r22, airborne):
    """A touchdown (speed `touch`, NaN if none) that ends the episode as a crash."""
    if math.isnan(touch):
        return False
    if c[C_KIND] != MANEUVER:
        return True  # Hover and Circle: any ground contact
    return airborne and (touch > c[C_HARD_LANDING] or tilt_of(r22) > c[C_CRASH_TILT])


@inline
def landing_quality(c, pos, touch, r22, sharpness):
    """(success flag, quality in [0, 1]) of a Maneuver touchdown with vertical speed `touch`;
    `sharpness` k scales the speed's exponent (1: the default curve)."""
    if math.isnan(touch):
        return False, 0.0
    dist = math.hypot(pos[0] - c[C_PAD], pos[1] - c[C_PAD + 1])
    ok = (dist <= c[C_PAD_TOL] and touch <= c[C_TD_SPEED_MAX]
          and tilt_of(r22) <= c[C_TD_TILT_MAX])
    # full marks up to half the allowed speed (a margin against gusts), 1/e at 1.5 times it;
    # measured: with exp(-max(v - 0.01, 0) / 0.05) a trained policy landed at 1 to 4 cm/s
    v_ok = 0.5 * c[C_TD_SPEED_MAX]
    quality = (math.exp(-sharpness * max(touch - v_ok, 0.0) / c[C_TD_SPEED_MAX])
               * math.exp(-dist / 0.2))
    return ok, quality


@inline
def check_step(c, acc, t, dt, pos, vel, yaw_err, heading, e_pos, phase):
    """Update one vehicle's accumulators `acc` (its row of the env buffer) with one step.

    yaw_err: yaw minus the reference's, wrapped [rad]; heading: (cos, sin) of the yaw.
    """
    kind = c[C_KIND]
    good = True
    if kind == HOVER:
        if t >= c[C_SETTLE] - 1e-9:
            err = math.sqrt(e_pos[0] ** 2 + e_pos[1] ** 2 + e_pos[2] ** 2)
            good = err <= c[C_POS_TOL] and abs(yaw_err) <= c[C_YAW_TOL]
    elif kind == CIRCLE:
        if t > c[C_LEAD_IN] + 1e-9:
            radial = abs(math.hypot(pos[0], pos[1]) - c[C_RADIUS])
            alt = abs(pos[2] - c[C_ALT])
            head = abs(yaw_err)
            good = radial <= c[C_RADIAL_TOL] and alt <= c[C_ALT_TOL] and head <= c[C_HEAD_TOL]
            acc[A_SPEED_SUM] += math.hypot(vel[0], vel[1])
            acc[A_SCORED] += 1.0
    else:
        if phase == c[C_PH_LINE1]:  # cross-track: y and z on line 1, x and z on line 2
            good = math.hypot(e_pos[1], e_pos[2]) <= c[C_LINE_TOL]
        elif phase == c[C_PH_LINE2]:
            good = math.hypot(e_pos[0], e_pos[2]) <= c[C_LINE_TOL]
        for k in (C_T_STOP1_END, C_T_STOP2_END):
            if abs(t - c[k]) < 0.5 * dt:
                err = math.sqrt(e_pos[0] ** 2 + e_pos[1] ** 2 + e_pos[2] ** 2)
                speed = math.sqrt(vel[0] ** 2 + vel[1] ** 2 + vel[2] ** 2)
                good = good and err <= c[C_STOP_TOL] and speed < c[C_STOP_SPEED]
        if abs(t - c[C_T_HOLD2_END]) < 0.5 * dt:
            # yaw - 90 deg from the heading vector: sin = -cos(yaw), cos = sin(yaw)
            good = good and abs(math.atan2(-heading[0], heading[1])) <= c[C_TURN_YAW_TOL]
    if not good:
        acc[A_OK] = 0.0


@inline
def success(c, acc, crashed, landed, t):
    """Success flag if the episode ended now (`crashed`: terminated other than by landing)."""
    ok = acc[A_OK] > 0.5
    kind = c[C_KIND]
    if kind == MANEUVER:
        return ok and acc[A_TD_OK] > 0.5 and landed and t <= c[C_DURATION] + 1e-9
    if crashed:
        return False
    if kind == CIRCLE:
        n = acc[A_SCORED]
        mean_speed = acc[A_SPEED_SUM] / max(n, 1.0)
        return ok and n > 0 and abs(mean_speed - c[C_SPEED]) <= c[C_SPEED_TOL]
    return ok
