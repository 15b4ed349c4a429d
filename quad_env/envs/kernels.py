"""The compiled env step: action map, perturbations, dynamics, reference, termination, reward,
task checks, metrics and observation for each vehicle, in one pass (numba).

One function per vehicle (`_act_one` and `_evaluate_one` around the dynamics, which advance
LANES vehicles at once in SIMD lanes; `_reset_one`, `_observe_one`); `step` runs a range of
vehicles (large batches run as blocks on several threads, `quad_env.threads`; it releases the
GIL); `restart` starts new episodes, also inside `step` for the vehicles whose episode ended
(same-step autoreset).
Python (`QuadCore`) only validates the action, refills each vehicle's blocks of noise and reset
draws from its own Generator when they run out, and builds the info dicts.
Measured (`docs/speed.md`): the numpy version of this step ran 3,150 single steps/s and
323 k vehicle-steps/s at N = 4096.

Layouts of every array: `quad_env.envs.layout`. The formulas are documented in the env
docstring (`quad_env.envs.quad_env`); the weights are here.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from ..dynamics import kernels as dyn
from ..dynamics.layout import (L_TOUCH, LANES, P_INV_I, P_INV_MASS, P_IXX, P_KM, P_KT, P_MASS,
                               P_TAU, P_WMAX, STATE_DIM)
from ..energy import power_per_rotor
from ..rotations import euler_zyx_to_quat_scalar, rotmat_rows
from ..scalar_math import atan2
from ..threads import DONE, atomic_add, claim
from ..tasks import checks as C
from .layout import (COUNT_DIM, E_ACT_NOISE, E_BATTERY_WH, E_DELAY, E_DRAG, E_DT,
                     E_ERR_DECAY, E_GUST_PHI, E_GUST_STD, E_INTEG, E_KT_NOMINAL, E_MAX_STEPS,
                     E_NOISE, E_NORMALIZED, E_N_PHASES, E_N_PREV, E_OBS_POS, E_OBS_RATE, E_OBS_VEL,
                     E_PHASE_OBS, E_SUBSTEPS, E_W_HOVER, E_W_MAX, FLAG_DIM, I_, INFO_DIM,
                     OBS_BASE_DIM, RC_AIRBORNE_H, RC_ATT_SPREAD,
                     RC_HALF_SUBSTEP, RC_INERTIA, RC_KM, RC_KT, RC_MASS, RC_ON_GROUND,
                     RC_POS_SPREAD, RC_RANDOMIZE, RC_RATE_SPREAD, RC_SPAN_STEPS, RC_TAU,
                     RC_VEL_SPREAD, RC_WIND, RC_W_HOVER, RC_YAW_SPREAD, R_COS, R_PHASE, R_POS,
                     R_SIN, R_VEL, R_YAW, V_ACC, V_AIRBORNE, V_ENERGY, V_ERR_AVG,
                     V_GUST, V_K, V_LANDED, V_MAX_ERR, V_MAX_HEAD, V_RETURN, V_SQ_ERR, V_STEPS,
                     V_TOUCHDOWN, V_WIND, X_EFFORT)

# Reward weights (per step): every term is bounded so that a step of flight is always worth
# more than zero and crashing early never pays (docs in the env docstring).
# position: a broad term (a gradient from far away) and a sharp one (precision pays)
W_POS, SCALE_POS, SCALE_POS_FINE = 1.0, 0.25, 0.05
W_VEL, SCALE_VEL = 0.3, 0.5  # exp(-|e_v| / 0.5 m/s)
# heading: half peaked at the tolerances' scale (4 deg: holding heading pays as precision of
# position does), half (1 + cos) / 2 (a gradient from any error)
W_HEAD, SCALE_YAW = 0.4, 0.07
W_ALIVE = 0.2
W_RATE, RATE_CAP = 0.02, 0.05  # -min(0.02 |omega|^2, 0.05)
W_EFFORT, EFFORT_CAP = 0.05, 0.05  # -min(0.05 mean(a_dev^2), 0.05)
CRASH_PENALTY = 10.0
# Maneuver landing bonus: full from the reference's touchdown time on, zero this long before
# it [s]. Over 2 s, the bonus gained by waiting (~1,300 per s) matches what a discount of 0.99
# per 20 ms step takes from it, so a learner has no reason to land early.
LANDING_RAMP_S = 2.0
R_MAX = W_POS + W_VEL + W_HEAD + W_ALIVE  # best possible step
# exp(-e / 0.05) = exp(-e / 0.25) ** 5: one exp for both position terms
POS_FINE_POWER = round(SCALE_POS / SCALE_POS_FINE)
assert abs(SCALE_POS / SCALE_POS_FINE - POS_FINE_POWER) < 1e-12

# info rows: floats
I_T, I_POS_ERR, I_YAW_ERR, I_TD_SPEED = I_["t"], I_["pos_err"], I_["yaw_err"], I_["touchdown_speed"]
I_R0 = I_["reward_position"]  # the 7 reward components follow in REWARD_KEYS order
(I_RMSE, I_MAX_ERR, I_MAX_HEAD, I_ENERGY, I_BATTERY, I_TD_FINAL, I_RETURN) = (
    I_[k] for k in ("pos_rmse", "max_pos_err", "max_heading_err_deg", "energy_wh",
                    "battery_fraction", "touchdown_speed_final", "episode_return"))
I_PHASE, I_STEPS = I_["phase"], I_["episode_steps"]  # counts
I_TD, I_CRASHED, I_LANDED, I_SUCCESS, I_HAS_TD = (I_[k] for k in (  # flags
    "touchdown", "crashed", "landed", "is_success", "has_touchdown"))

# Strict IEEE arithmetic (no fast-math), as in the dynamics: every compiled copy of this code
# (the serial step, the parallel one, a fresh compile or the cache) rounds alike, so a vehicle's
# trajectory does not depend on the path that ran it (fast-math cost 5 % at N = 4096 to lose
# that). Numba's reference counting (NRT) off: every array here belongs to the Python caller,
# which holds it for the whole call, and nothing here allocates (an array expression would not
# compile); with NRT on, the step took 950 ns per vehicle-step against 600 ns (`docs/speed.md`).
_FLAGS = dict(cache=True, error_model="numpy", nogil=True, _nrt=False)
jit = njit(**_FLAGS)
# Per-vehicle helpers: compiled once each, inlined by LLVM (see `quad_env.dynamics.kernels`).
inline = njit(forceinline=True, **_FLAGS)


@inline
def _clip(v, lo):
    """v clipped into [lo, -lo].

    Clipping before the rounding to float32 gives the same value as after it: the bounds are
    float32 numbers and rounding is monotonic. (Clipping the row in a second pass after
    writing it was 7 % slower: the reads wait on the writes.)
    """
    return min(max(v, lo), -lo)


@njit("void(float32[:, ::1], int64, int64, float64[::1], float64, float64, float64)",
      forceinline=True, **_FLAGS)  # typed once (a literal j would compile one version each)
def _put3(obs, i, j, obs_lo, a, b, c):
    """obs[i, j:j + 3] = a, b, c, clipped into the Box.

    One store per value at a constant offset once inlined. (A loop over a tuple of the values,
    by index or by `literal_unroll`, compiled to a jump table per value: in a perf profile the
    observation's 30 indirect jumps took a quarter of the compiled step.)
    """
    obs[i, j] = _clip(a, obs_lo[j])
    obs[i, j + 1] = _clip(b, obs_lo[j + 1])
    obs[i, j + 2] = _clip(c, obs_lo[j + 2])


@inline
def _observe_one(i, s, w, rot, heading, k, e_pos, e_vel, yaw_err, phase, noise, q, vb, ref,
                 ends, ec, obs_lo, obs, decay):
    """Write vehicle i's observation (layout: env docstring) into obs[i], clipped into the Box
    (bounds obs_lo, -obs_lo), float32; the observation noise is row q of its noise block. The
    moving average of the position error decays by `decay` (1.0: it stays as it is; a float,
    not a bool, so that both callers share one compiled version)."""
    pn0 = pn1 = pn2 = vn0 = vn1 = vn2 = rn0 = rn1 = rn2 = 0.0
    if ec[E_NOISE] > 0:
        pn0, pn1, pn2 = (ec[E_OBS_POS] * noise[i, q, 3], ec[E_OBS_POS] * noise[i, q, 4],
                         ec[E_OBS_POS] * noise[i, q, 5])
        vn0, vn1, vn2 = (ec[E_OBS_VEL] * noise[i, q, 6], ec[E_OBS_VEL] * noise[i, q, 7],
                         ec[E_OBS_VEL] * noise[i, q, 8])
        rn0, rn1, rn2 = (ec[E_OBS_RATE] * noise[i, q, 9], ec[E_OBS_RATE] * noise[i, q, 10],
                         ec[E_OBS_RATE] * noise[i, q, 11])
    px, py, pz = s[0] + pn0, s[1] + pn1, s[2] + pn2
    vx, vy, vz = s[3] + vn0, s[4] + vn1, s[5] + vn2
    ex, ey, ez = e_pos[0] + pn0, e_pos[1] + pn1, e_pos[2] + pn2
    d = decay
    vb[i, V_ERR_AVG] = d * vb[i, V_ERR_AVG] + (1.0 - d) * ex
    vb[i, V_ERR_AVG + 1] = d * vb[i, V_ERR_AVG + 1] + (1.0 - d) * ey
    vb[i, V_ERR_AVG + 2] = d * vb[i, V_ERR_AVG + 2] + (1.0 - d) * ez
    w_max = ec[E_W_MAX]
    _put3(obs, i, 0, obs_lo, ex, ey, ez)
    _put3(obs, i, 3, obs_lo, vx, vy, vz)
    _put3(obs, i, 6, obs_lo, e_vel[0] + vn0, e_vel[1] + vn1, e_vel[2] + vn2)
    _put3(obs, i, 9, obs_lo, rot[0], rot[1], rot[2])
    _put3(obs, i, 12, obs_lo, rot[3], rot[4], rot[5])
    _put3(obs, i, 15, obs_lo, rot[6], rot[7], rot[8])
    _put3(obs, i, 18, obs_lo, s[10] + rn0, s[11] + rn1, s[12] + rn2)
    _put3(obs, i, 21, obs_lo, w[0] / w_max * 2.0 - 1.0, w[1] / w_max * 2.0 - 1.0,
          w[2] / w_max * 2.0 - 1.0)
    _put3(obs, i, 24, obs_lo, w[3] / w_max * 2.0 - 1.0, yaw_err[1], yaw_err[0])  # sin, cos
    _put3(obs, i, 27, obs_lo, vb[i, V_ERR_AVG], vb[i, V_ERR_AVG + 1], vb[i, V_ERR_AVG + 2])
    j = OBS_BASE_DIM
    for h in range(1, int(ec[E_N_PREV]) + 1):
        f = ref[h, k]
        ce, se = _yaw_diff(heading[0], heading[1], f)  # of yaw - future yaw
        _put3(obs, i, j, obs_lo, f[R_POS] - px, f[R_POS + 1] - py, f[R_POS + 2] - pz)
        _put3(obs, i, j + 3, obs_lo, f[R_VEL] - vx, f[R_VEL + 1] - vy, f[R_VEL + 2] - vz)
        obs[i, j + 6] = _clip(-se, obs_lo[j + 6])
        obs[i, j + 7] = _clip(ce, obs_lo[j + 7])
        j += 8
    if ec[E_PHASE_OBS] > 0:
        n_ph = int(ec[E_N_PHASES])
        for m in range(n_ph):
            obs[i, j + m] = 1.0 if m == phase else 0.0
        j += n_ph
        e = ends[min(phase + 1, n_ph)]
        ce, se = _yaw_diff(heading[0], heading[1], e)
        _put3(obs, i, j, obs_lo, e[R_POS] - px, e[R_POS + 1] - py, e[R_POS + 2] - pz)
        obs[i, j + 3] = _clip(-se, obs_lo[j + 3])
        obs[i, j + 4] = _clip(ce, obs_lo[j + 4])


@inline
def _pow_int(x, n):
    """x ** n for a small integer n >= 1, by multiplication."""
    y = x
    for _ in range(n - 1):
        y *= x
    return y


@inline
def _kinematics(s, ref, k):
    """Rotation rows, heading (cos, sin of the yaw), position and velocity errors and the yaw
    error (cos, sin, angle) against the reference row k, and its phase. No trigonometry but
    one atan2 (`quad_env.scalar_math`, inlined): sines and cosines of yaw differences come
    from the heading vector and the tabulated cos/sin of the reference yaw."""
    rot = rotmat_rows(s[6], s[7], s[8], s[9])
    hx, hy = rot[0], rot[3]  # body x projected on the ground, yaw = atan2(hy, hx)
    h = math.sqrt(hx * hx + hy * hy)
    cy, sy = (hx / h, hy / h) if h > 0.0 else (1.0, 0.0)
    r = ref[0, k]
    e_pos = (s[0] - r[R_POS], s[1] - r[R_POS + 1], s[2] - r[R_POS + 2])
    e_vel = (s[3] - r[R_VEL], s[4] - r[R_VEL + 1], s[5] - r[R_VEL + 2])
    ce, se = _yaw_diff(cy, sy, r)
    return rot, (cy, sy), e_pos, e_vel, (ce, se, atan2(se, ce)), int(r[R_PHASE])


@inline
def _yaw_diff(cy, sy, r):
    """cos and sin of (yaw - reference yaw of table row r)."""
    return cy * r[R_COS] + sy * r[R_SIN], sy * r[R_COS] - cy * r[R_SIN]


@inline
def _command(x, ec):
    """The action map for one rotor: (command [rad/s], deviation in [-1, 1] for the effort
    term). Out-of-range values act as the bound."""
    w_h, w_max = ec[E_W_HOVER], ec[E_W_MAX]
    if ec[E_NORMALIZED] > 0:
        x = min(max(x, -1.0), 1.0)
        # one line through hover speed, its slope chosen by the sign: a select, not a branch
        # (a policy's actions change sign at random around hover; branches mispredict)
        return w_h + x * (w_h if x < 0.0 else w_max - w_h), x
    c = min(max(x, 0.0), w_max)
    d = c - w_h  # the deviation in the normalized action's units, as the docstring states
    return c, d / (w_h if d < 0.0 else w_max - w_h)


@inline
def _act_one(i, j, W, a, state, params, vb, noise, noise_idx, delay, ec):
    """The first half of vehicle i's control step: its action map, actuator noise and delay,
    wind and gust, into lane j of the lane buffer W with its state (its parameters are there
    since its reset; the dynamics then advance the whole block at once). Its noise is the next
    row of its noise block (which must have one left)."""
    q = noise_idx[i]
    if ec[E_NOISE] > 0:
        noise_idx[i] = q + 1
    # ---- action map; out-of-range values act as the bound
    c0, e0 = _command(a[i, 0], ec)
    c1, e1 = _command(a[i, 1], ec)
    c2, e2 = _command(a[i, 2], ec)
    c3, e3 = _command(a[i, 3], ec)
    W[X_EFFORT * LANES + j] = 0.25 * (e0 * e0 + e1 * e1 + e2 * e2 + e3 * e3)
    if ec[E_NOISE] > 0 and ec[E_ACT_NOISE] > 0:
        an = ec[E_ACT_NOISE]
        c0, c1 = c0 * (1.0 + an * noise[i, q, 12]), c1 * (1.0 + an * noise[i, q, 13])
        c2, c3 = c2 * (1.0 + an * noise[i, q, 14]), c3 * (1.0 + an * noise[i, q, 15])
    nd = int(ec[E_DELAY])
    if nd > 0:  # the motors get the command of nd steps ago
        for d in range(nd):
            for r in range(4):
                delay[d, i, r] = delay[d + 1, i, r]
        delay[nd, i, 0], delay[nd, i, 1], delay[nd, i, 2], delay[nd, i, 3] = c0, c1, c2, c3
        c0, c1, c2, c3 = delay[0, i, 0], delay[0, i, 1], delay[0, i, 2], delay[0, i, 3]
    if ec[E_NOISE] > 0 and ec[E_GUST_STD] > 0:  # Ornstein-Uhlenbeck gust
        phi = ec[E_GUST_PHI]
        g = ec[E_GUST_STD] * math.sqrt(1.0 - phi * phi)
        for r in range(3):
            vb[i, V_GUST + r] = phi * vb[i, V_GUST + r] + g * noise[i, q, r]
    fe = (vb[i, V_WIND] + vb[i, V_GUST], vb[i, V_WIND + 1] + vb[i, V_GUST + 1],
          vb[i, V_WIND + 2] + vb[i, V_GUST + 2])
    dyn.lanes_put_state(W, j, state[i])
    p = params[i if params.shape[0] > 1 else 0]
    dyn.lanes_put_inputs(W, j, dyn.clip_cmds((c0, c1, c2, c3), p[P_WMAX]), fe)


@inline
def _evaluate_one(i, j, W, state, vb, noise, noise_idx, ref, ends, tc, ec, obs_lo, obs, reward,
                  term, trunc, info, counts, flags):
    """The second half of vehicle i's control step, once the dynamics advanced lane j of W:
    its state back, then reference, termination, reward, task checks, metrics and observation
    (see the module docstring)."""
    x = state[i]
    dyn.lanes_get(W, j, x)
    s, w = dyn.load_state(x)
    touch = W[L_TOUCH * LANES + j]
    eff = W[X_EFFORT * LANES + j]
    q = noise_idx[i] - 1 if ec[E_NOISE] > 0 else noise_idx[i]  # the row `_act_one` took
    dt = ec[E_DT]
    vb[i, V_K] += 1.0
    vb[i, V_STEPS] += 1.0
    k = int(vb[i, V_K])
    t = k * dt
    # ---- evaluation (a non-finite state is scored as a crash from a safe stand-in)
    finite = True
    for r in range(13):  # & rather than and: no branch per value
        finite &= math.isfinite(s[r])
    for r in range(4):
        finite &= math.isfinite(w[r])
    # a quaternion that over- or underflowed is normalised to zeros: no attitude left
    finite &= s[6] * s[6] + s[7] * s[7] + s[8] * s[8] + s[9] * s[9] > 0.5
    if not finite:
        s = (0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0)
        w = (0.0, 0.0, 0.0, 0.0)
    rot, heading, e_pos, e_vel, yaw_e, phase = _kinematics(s, ref, k)
    yaw_err = yaw_e[2]
    out_of_volume = False
    for r in range(3):
        out_of_volume = (out_of_volume or s[r] < tc[C.C_VOL_LO + r]
                         or s[r] > tc[C.C_VOL_HI + r])
    td = not math.isnan(touch)
    airborne = vb[i, V_AIRBORNE] > 0.5
    crash_td = C.touchdown_is_crash(tc, touch, rot[8], airborne)
    landing = False
    if tc[C.C_ON_GROUND] > 0:
        landing = td and airborne
        if s[2] > tc[C.C_AIRBORNE_H]:
            vb[i, V_AIRBORNE] = 1.0
    too_tilted = rot[8] < tc[C.C_COS_MAX_TILT]
    crashed = (not finite) or out_of_volume or too_tilted or crash_td
    landed = landing and not crashed
    # ---- reward
    err = math.sqrt(e_pos[0] ** 2 + e_pos[1] ** 2 + e_pos[2] ** 2)
    ev = math.sqrt(e_vel[0] ** 2 + e_vel[1] ** 2 + e_vel[2] ** 2)
    om2 = s[10] ** 2 + s[11] ** 2 + s[12] ** 2
    r0 = r1 = r2 = r3 = r4 = r5 = 0.0  # scalars, written into the info row once (no views)
    if finite:
        broad = math.exp(-err / SCALE_POS)
        r0 = W_POS * 0.5 * (broad + _pow_int(broad, POS_FINE_POWER))  # with the fine term
        r1 = W_VEL * math.exp(-ev / SCALE_VEL)
        r2 = W_HEAD * (0.5 * math.exp(-abs(yaw_err) / SCALE_YAW) + 0.25 * (1.0 + yaw_e[0]))
        r3 = W_ALIVE
        r4 = -min(W_RATE * om2, RATE_CAP)
        r5 = -min(W_EFFORT * eff, EFFORT_CAP)
    r6 = -CRASH_PENALTY if crashed else 0.0
    acc = vb[i, V_ACC:V_ACC + C.A_DIM]
    if tc[C.C_ON_GROUND] > 0:
        ok, quality = C.landing_quality(tc, s, touch, rot[8])
        if landed:
            # Paid for the steps from the reference's own touchdown on, and fading to nothing
            # for touchdowns up to LANDING_RAMP_S ahead of it, so that rushing to the pad
            # never pays, discounted or not. (It did: paid from the touchdown itself, a policy
            # landed 5 s early and tracked nothing on the way.)
            t_ref = tc[C.C_T_REF_LAND]
            ramp = min(max(1.0 - (t_ref - t) / LANDING_RAMP_S, 0.0), 1.0)
            r6 += ramp * quality * R_MAX * max(tc[C.C_DURATION] - max(t, t_ref), 0.0) / dt
            if ok:
                acc[C.A_TD_OK] = 1.0
        if landed or crash_td:
            vb[i, V_TOUCHDOWN] = touch
    rew = r0 + r1 + r2 + r3 + r4 + r5 + r6
    # ---- task checks and metrics
    C.check_step(tc, acc, t, dt, s[0:3], s[3:6], yaw_err, heading, e_pos, phase)
    vb[i, V_SQ_ERR] += err * err
    vb[i, V_MAX_ERR] = max(vb[i, V_MAX_ERR], err)
    vb[i, V_MAX_HEAD] = max(vb[i, V_MAX_HEAD], abs(yaw_err))
    kt = ec[E_KT_NOMINAL]
    watts = 0.0
    for r in range(4):
        watts += power_per_rotor(kt * w[r] * w[r])
    vb[i, V_ENERGY] += watts * dt / 3600.0
    vb[i, V_RETURN] += rew
    if landed:
        vb[i, V_LANDED] = 1.0
    reward[i] = rew
    term[i] = crashed or landed
    steps_max = ec[E_MAX_STEPS]
    # as gymnasium's TimeLimit: truncated at the limit even where also terminated
    trunc[i] = steps_max > 0 and vb[i, V_STEPS] >= steps_max
    info[I_T, i] = t
    info[I_POS_ERR, i] = err
    info[I_YAW_ERR, i] = yaw_err
    info[I_TD_SPEED, i] = touch if td else 0.0
    counts[I_PHASE, i] = phase
    flags[I_TD, i] = td
    flags[I_CRASHED, i] = crashed
    flags[I_LANDED, i] = landed
    info[I_R0, i], info[I_R0 + 1, i], info[I_R0 + 2, i], info[I_R0 + 3, i] = r0, r1, r2, r3
    info[I_R0 + 4, i], info[I_R0 + 5, i], info[I_R0 + 6, i] = r4, r5, r6
    _summary(i, vb, tc, ec, crashed, info, counts, flags)
    _observe_one(i, s, w, rot, heading, k, e_pos, e_vel, yaw_e, phase, noise, q, vb, ref, ends,
                 ec, obs_lo, obs, ec[E_ERR_DECAY])


@inline
def _summary(i, vb, tc, ec, crashed, info, counts, flags):
    """The episode summary as if the episode ended now, into vehicle i's summary columns."""
    n = max(vb[i, V_STEPS], 1.0)
    landed = vb[i, V_LANDED] > 0.5
    td = vb[i, V_TOUCHDOWN]
    flags[I_SUCCESS, i] = C.success(tc, vb[i, V_ACC:V_ACC + C.A_DIM], crashed and not landed,
                                    landed, vb[i, V_K] * ec[E_DT])
    info[I_RMSE, i] = math.sqrt(vb[i, V_SQ_ERR] / n)
    info[I_MAX_ERR, i] = vb[i, V_MAX_ERR]
    info[I_MAX_HEAD, i] = vb[i, V_MAX_HEAD] * 180.0 / np.pi
    info[I_ENERGY, i] = vb[i, V_ENERGY]
    info[I_BATTERY, i] = vb[i, V_ENERGY] / ec[E_BATTERY_WH]
    flags[I_HAS_TD, i] = not math.isnan(td)
    info[I_TD_FINAL, i] = 0.0 if math.isnan(td) else td
    info[I_RETURN, i] = vb[i, V_RETURN]
    counts[I_STEPS, i] = int(vb[i, V_STEPS])


# autoreset modes of the compiled step (`step`'s `mode`)
NO_RESET, SAME_STEP, NEXT_STEP = 0, 1, 2


@jit
def step(lo, hi, mode, a, obs, reward, term, trunc, info, counts, flags, state, packed,
         packed_all, vb, noise, draws, cursors, delay, lanes, ref, ends, tc, ec, rc, obs_lo,
         final_obs, final_state, resetting, pending):
    """Vehicles lo .. hi - 1 (lo a multiple of LANES), on the calling thread, LANES at a time:
    each vehicle's first half (`_act_one`) into lane buffer lanes[first vehicle // LANES], the
    dynamics of all of them (`dyn.advance_lanes`, in SIMD lanes), each one's second half
    (`_evaluate_one`). `cursors`: the next row of each vehicle's noise block and of its
    reset-draw block (one argument, as each costs the call 0.2 us here).

    `mode` (autoreset): NO_RESET steps every vehicle. SAME_STEP: a vehicle whose episode ended
    is restarted in the same call (`restart`), final_obs[i] and final_state[i] are its last
    observation and state (final_state is zero for the vehicles whose episode goes on).
    NEXT_STEP: the vehicles in `resetting` (whose episode ended at the last step) are not
    stepped but restarted, with reward 0, no episode end and zero info but the time. pending[i]
    is left True where a restart found its buffered draws used up (Python refills them and calls
    `restart` for those), False elsewhere. Python passes int64 bounds and an int mode, so that
    one compiled version serves every caller."""
    noise_idx = cursors[0]
    params = packed_all if rc[RC_RANDOMIZE] > 0 else packed
    dt, substeps, integ, drag = ec[E_DT], int(ec[E_SUBSTEPS]), int(ec[E_INTEG]), ec[E_DRAG] > 0
    skip = mode == NEXT_STEP
    for b0 in range(lo, hi, LANES):
        b1 = min(b0 + LANES, hi)
        W = lanes[b0 // LANES]
        for i in range(b0, b1):
            if not (skip and resetting[i]):
                _act_one(i, i - b0, W, a, state, params, vb, noise, noise_idx, delay, ec)
        dyn.advance_lanes(W, b1 - b0, dt, substeps, integ, drag, True)  # ground plane on
        for i in range(b0, b1):
            if not (skip and resetting[i]):
                _evaluate_one(i, i - b0, W, state, vb, noise, noise_idx, ref, ends, tc, ec,
                              obs_lo, obs, reward, term, trunc, info, counts, flags)
    if mode == SAME_STEP:
        for i in range(lo, hi):
            pending[i] = term[i] or trunc[i]
            if not pending[i]:  # still flying: a zero row (a finished one's is its last state)
                for j in range(STATE_DIM):
                    final_state[i, j] = 0.0
        restart(lo, hi, pending, True, state, packed, packed_all, vb, noise, draws, cursors,
                delay, lanes, ref, ends, ec, rc, obs_lo, obs, final_obs, final_state)
    elif mode == NEXT_STEP:
        for i in range(lo, hi):
            pending[i] = resetting[i]
            if resetting[i]:
                reward[i] = 0.0
                term[i] = trunc[i] = False
                for r in range(INFO_DIM):  # (constant bounds: unrolled)
                    info[r, i] = 0.0
                for r in range(COUNT_DIM):
                    counts[r, i] = 0
                for r in range(FLAG_DIM):
                    flags[r, i] = False
        restart(lo, hi, pending, False, state, packed, packed_all, vb, noise, draws, cursors,
                delay, lanes, ref, ends, ec, rc, obs_lo, obs, final_obs, final_state)
        for i in range(lo, hi):
            if resetting[i]:
                info[I_T, i] = vb[i, V_K] * dt
    else:
        for i in range(lo, hi):
            pending[i] = False


@jit
def step_claimed(counter, threads, mode, a, obs, reward, term, trunc, info, counts, flags,
                 state, packed, packed_all, vb, noise, draws, cursors, delay, lanes, ref, ends,
                 tc, ec, rc, obs_lo, final_obs, final_state, resetting, pending):
    """`step` for ranges of vehicles claimed from `counter` until none is left, on each of the
    `threads` threads of a parallel step (`quad_env.threads.run_claimed`); returns the number of
    lane blocks done after this thread's last range."""
    n = state.shape[0]
    units = (n + LANES - 1) // LANES
    done = 0
    while True:
        b0, b1 = claim(counter, units, threads)
        if b0 >= units:
            return done
        step(b0 * LANES, min(b1 * LANES, n), mode, a, obs, reward, term, trunc, info, counts,
             flags, state, packed, packed_all, vb, noise, draws, cursors, delay, lanes, ref, ends,
             tc, ec, rc, obs_lo, final_obs, final_state, resetting, pending)
        done = atomic_add(counter, DONE, b1 - b0) + b1 - b0


@jit
def restart(lo, hi, mask, copy_final, state, packed, packed_all, vb, noise, draws, cursors, delay,
            lanes, ref, ends, ec, rc, obs_lo, obs, final_obs, final_state):
    """New episodes, with their first observation in obs[i], for the vehicles i in lo .. hi - 1
    where mask[i], each from the next row of its block of reset draws and (noisy profiles) of
    its noise block; mask[i] is cleared where done and stays set where a block has no row left
    (for Python to refill from the vehicle's Generator, then call again). With `copy_final`,
    obs[i] and state[i] are first copied into final_obs[i] and final_state[i] (the finished
    episode's last observation and state)."""
    noise_idx, draws_idx = cursors[0], cursors[1]
    noisy = ec[E_NOISE] > 0
    for i in range(lo, hi):
        if not mask[i]:
            continue
        if copy_final:
            for j in range(obs.shape[1]):
                final_obs[i, j] = obs[i, j]
            for j in range(state.shape[1]):
                final_state[i, j] = state[i, j]
        if draws_idx[i] >= draws.shape[1] or (noisy and noise_idx[i] >= noise.shape[1]):
            continue
        mask[i] = False
        _reset_one(i, draws[i, draws_idx[i]], ref[0], rc, packed, packed_all, state, vb, delay,
                   lanes)
        draws_idx[i] += 1
        q = noise_idx[i]
        if noisy:
            noise_idx[i] = q + 1
        s, w = dyn.load_state(state[i])
        k = int(vb[i, V_K])
        rot, heading, e_pos, e_vel, yaw_e, phase = _kinematics(s, ref, k)
        _observe_one(i, s, w, rot, heading, k, e_pos, e_vel, yaw_e, phase, noise, q, vb, ref,
                     ends, ec, obs_lo, obs, 1.0)


@jit
def copy_finite(src, dst):
    """dst[:] = src (1-D, into float64); returns whether no element is NaN or infinite.

    One pass without a branch per value, so that it vectorizes: v * 0 is 0 for finite v and NaN
    for inf and NaN. At N = 4096: 3 us for the float32 actions; numpy's conversion and a check
    here with an early exit took 23 us per step in the env step.
    """
    acc = 0.0
    for i in range(src.shape[0]):
        v = np.float64(src[i])
        dst[i] = v
        acc += v * 0.0
    return acc == 0.0


@inline
def _signed(x):
    """A uniform draw in [0, 1) mapped onto [-1, 1) (the start offsets and parameter factors)."""
    return 2.0 * x - 1.0


@inline
def _reset_one(i, x, ref0, rc, packed, packed_all, state, vb, delay, lanes):
    """A new episode for vehicle i from the uniform draws x (layout: `QuadCore.restart`): start at
    reference row floor(x[0] rc[RC_SPAN_STEPS]), start state, parameter mismatch, mean wind, cleared
    buffer."""
    k = int(math.floor(x[0] * rc[RC_SPAN_STEPS]))  # on the control grid
    r = ref0[k]
    air = 0.0 if rc[RC_ON_GROUND] > 0 and r[R_POS + 2] <= 1e-9 else 1.0
    s = state[i]
    for q in range(3):
        s[q] = r[R_POS + q] + air * _signed(x[1 + q]) * rc[RC_POS_SPREAD]
        s[3 + q] = air * (r[R_VEL + q] + _signed(x[7 + q]) * rc[RC_VEL_SPREAD])
        s[10 + q] = air * _signed(x[10 + q]) * rc[RC_RATE_SPREAD]
    s[2] = max(s[2], 0.0)
    tilt = air * rc[RC_ATT_SPREAD]
    s[6], s[7], s[8], s[9] = euler_zyx_to_quat_scalar(
        _signed(x[4]) * tilt, _signed(x[5]) * tilt, r[R_YAW] + _signed(x[6]) * rc[RC_YAW_SPREAD])
    for q in range(4):
        s[13 + q] = air * rc[RC_W_HOVER]
        for d in range(delay.shape[0]):
            delay[d, i, q] = s[13 + q]
    if rc[RC_RANDOMIZE] > 0:
        pa = packed_all[i]
        for q in range(pa.shape[0]):  # (a slice assignment's error message would allocate)
            pa[q] = packed[0, q]
        pa[P_MASS] *= 1.0 + rc[RC_MASS] * _signed(x[13])
        for q in range(3):
            pa[P_IXX + q] *= 1.0 + rc[RC_INERTIA] * _signed(x[14 + q])
            pa[P_INV_I + q] = 1.0 / pa[P_IXX + q]
        pa[P_INV_MASS] = 1.0 / pa[P_MASS]
        pa[P_KT] *= 1.0 + rc[RC_KT] * _signed(x[17])
        pa[P_KM] *= 1.0 + rc[RC_KM] * _signed(x[18])
        pa[P_TAU] *= 1.0 + rc[RC_TAU] * _signed(x[19])
    b = vb[i]
    for q in range(b.shape[0]):
        b[q] = 0.0
    mag, ang = x[20] * rc[RC_WIND], x[21] * 2.0 * np.pi
    b[V_WIND], b[V_WIND + 1] = mag * math.cos(ang), mag * math.sin(ang)
    b[V_TOUCHDOWN] = np.nan
    for q in range(len(C.A_FRESH)):
        b[V_ACC + q] = C.A_FRESH[q]
    b[V_K] = k
    b[V_AIRBORNE] = 1.0 if s[2] > rc[RC_AIRBORNE_H] else 0.0
    # into the vehicle's lane: its parameters and motor decay (one exp per episode, not per step)
    p = packed_all[i] if rc[RC_RANDOMIZE] > 0 else packed[0]
    dyn.lanes_put_vehicle(lanes[i // LANES], i % LANES, p,
                          dyn.motor_decay(p, rc[RC_HALF_SUBSTEP]))
