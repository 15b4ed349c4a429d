"""The reward, compiled: its weights and the per-step terms (formulas: the env docstring).

With the default weights every term is bounded so that a step of flight is always worth more
than zero and crashing early never pays. The weights are the env's keyword arguments
(`DEFAULT_WEIGHTS`, Gymnasium's `*_weight` convention), held in the env constants
(`layout.RW_*`).
"""

from __future__ import annotations

import math

from ..compilation import inline
from . import layout as L

# position: a broad term (a gradient from far away) and a sharp one (precision pays)
W_POS, SCALE_POS, SCALE_POS_FINE = 1.0, 0.25, 0.05
W_VEL, SCALE_VEL = 0.3, 0.5  # exp(-|e_v| / 0.5 m/s)
# heading: half peaked at the tolerances' scale (4 deg: holding heading pays as precision of
# position does), half broad: 1 - |e| / pi (v1: the same gradient at every error) or
# (1 + cos e) / 2 (v0: no gradient at 180 deg, where PPO Circle seed 2 flew nose-backwards)
W_HEAD, SCALE_YAW = 0.4, 0.07
HEADING_REWARDS = ("linear", "cosine")  # the broad heading term's shapes, v1's first
W_ALIVE = 0.2
W_RATE, RATE_CAP = 0.02, 0.05  # -min(0.02 |omega|^2, 0.05)
W_EFFORT, EFFORT_CAP = 0.05, 0.05  # -min(0.05 mean(a_dev^2), 0.05)
CRASH_PENALTY = 10.0
# Maneuver, a training option (0: off): on the pad before the first takeoff and the first line,
# -w max(1 - T_min / (TAKEOFF_THRUST m g / 4), 0), T_min the weakest rotor's thrust. The ground
# holds the vehicle, so no other term changes with the rotors there: without this slope an
# off-policy critic finds no reason to lift off (docs/training.md). Zero once every rotor
# gives TAKEOFF_THRUST times its share of the weight: a level climb the ground cannot hold.
W_TAKEOFF, TAKEOFF_THRUST = 0.0, 1.2
# Maneuver, a training option (0: off): after the climb, while the reference is below FLARE_ZONE,
# -w min((e_vz / v_td)^2, 1), v_td the touchdown bound. The landing's quality is decided by the
# vertical speed at one instant; this pays for holding it low at every step of the flare. Gated
# by the reference's height, not the vehicle's: a policy could hover above a zone of its own.
# Like the takeoff slope it is outside the bound above: at w = 3 over the 10 s flare it outweighed
# the crash penalty, and SAC learned to dive onto the pad (docs/training.md).
W_FLARE, FLARE_ZONE = 0.0, 0.05
# Maneuver, a training option (0: off): in the same zone, -w min((e_z / FLARE_HEIGHT)^2, 1). The
# flare term lets a policy hover: SAC held 1 to 3 cm above the descending reference and touched
# down seconds late or never; holding the height too is what the baseline's position loop does.
# At w = 1 beside a flare weight of 1 a step in the zone could cost more than it pays, and SAC
# touched down hard where the zone begins (docs/training.md)
W_FLARE_HEIGHT, FLARE_HEIGHT = 0.0, 0.01
DEFAULT_WEIGHTS = dict(zip(L.REWARD_WEIGHTS, (W_POS, W_VEL, W_HEAD, W_ALIVE, W_RATE, W_EFFORT,
                                              CRASH_PENALTY, W_TAKEOFF, W_FLARE, W_FLARE_HEIGHT),
                           strict=True))
# Maneuver landing bonus: full from the reference's touchdown time on, zero this long before
# it [s]. Over 2 s, the bonus gained by waiting (~1,300 per s) matches what a discount of 0.99
# per 20 ms step takes from it, so a learner has no reason to land early.
LANDING_RAMP_S = 2.0
# Maneuver, a training option (0: off): the landing window, how long before the reference's
# touchdown a landing already earns the full bonus (the rest of the episode at the best step).
# Without it a touchdown in the flare ahead of the ramp ends the episode with nothing, and the
# learners held 1 to 3 cm above the reference's last centimetre (docs/training.md). At most
# the reference's flare (27 s to 37 s): earlier, a touchdown could skip the descent.


def best_step(weights: dict) -> float:
    """The best possible step reward with these weights (the landing bonus pays it per step)."""
    return (weights["position_weight"] + weights["velocity_weight"] + weights["heading_weight"]
            + weights["alive_weight"])


R_MAX = best_step(DEFAULT_WEIGHTS)  # best possible step (default weights)

# exp(-e / 0.05) = exp(-e / 0.25) ** 5: one exp for both position terms
POS_FINE_POWER = round(SCALE_POS / SCALE_POS_FINE)
assert abs(SCALE_POS / SCALE_POS_FINE - POS_FINE_POWER) < 1e-12


@inline
def _pow_int(x, n):
    """x ** n for a small integer n >= 1, by multiplication."""
    y = x
    for _ in range(n - 1):
        y *= x
    return y


@inline
def flight_terms(err, ev, cos_yaw_err, yaw_err, om2, effort, ec):
    """The six terms of a step in flight (position, velocity, heading, alive, rates, effort)
    from the position and velocity error norms [m, m/s], the yaw error (its cosine and angle
    [rad] in [-pi, pi]), |omega|^2 [rad^2/s^2], the mean squared action deviation, and the
    weights and the heading term's shape (`layout.E_HEAD_COSINE`) in the env constants `ec`."""
    broad = math.exp(-err / SCALE_POS)
    r0 = ec[L.RW_POS] * 0.5 * (broad + _pow_int(broad, POS_FINE_POWER))  # with the fine term
    r1 = ec[L.RW_VEL] * math.exp(-ev / SCALE_VEL)
    if ec[L.E_HEAD_COSINE] > 0:
        broad_yaw = 0.5 * (1.0 + cos_yaw_err)
    else:
        broad_yaw = 1.0 - abs(yaw_err) / math.pi
    r2 = ec[L.RW_HEAD] * 0.5 * (math.exp(-abs(yaw_err) / SCALE_YAW) + broad_yaw)
    r3 = ec[L.RW_ALIVE]
    r4 = -min(ec[L.RW_RATE] * om2, RATE_CAP)
    r5 = -min(ec[L.RW_EFFORT] * effort, EFFORT_CAP)
    return r0, r1, r2, r3, r4, r5


@inline
def takeoff_term(w, ec):
    """The takeoff term (weight `layout.RW_TAKEOFF` in the env constants `ec`) for rotor speeds
    w [rad/s] on the pad: the weakest rotor's thrust as a share of a quarter of the nominal
    weight is min(w)^2 / w_hover^2."""
    share = min(min(w[0], w[1]), min(w[2], w[3])) ** 2 / ec[L.E_W_HOVER] ** 2
    return -ec[L.RW_TAKEOFF] * max(1.0 - share / TAKEOFF_THRUST, 0.0)


@inline
def flare_term(e_vz, v_td, ec):
    """The flare term (weight `layout.RW_FLARE` in the env constants `ec`) for the vertical
    velocity error e_vz [m/s] against the touchdown bound v_td [m/s]."""
    return -ec[L.RW_FLARE] * min((e_vz / v_td) ** 2, 1.0)


@inline
def flare_height_term(e_z, ec):
    """The flare height term (weight `layout.RW_FLARE_HEIGHT` in the env constants `ec`) for the
    height error e_z [m]."""
    return -ec[L.RW_FLARE_HEIGHT] * min((e_z / FLARE_HEIGHT) ** 2, 1.0)


@inline
def landing_bonus(t, t_full, duration, dt, quality, r_max):
    """The Maneuver's bonus for landing at time t [s] with `quality` in [0, 1]: the best step
    reward for every step left of the episode from t_full on (the reference's touchdown, or as
    much earlier as the landing window), fading to nothing for touchdowns up to LANDING_RAMP_S
    ahead of it, so that rushing to the pad never pays, discounted or not; r_max: the best
    step reward (`best_step`)."""
    ramp = min(max(1.0 - (t_full - t) / LANDING_RAMP_S, 0.0), 1.0)
    return ramp * quality * r_max * max(duration - max(t, t_full), 0.0) / dt
