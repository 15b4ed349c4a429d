"""The compiled env step: action map, perturbations, dynamics, termination, reward, task checks,
metrics, info and observation for each vehicle, in one pass (numba).

One function per vehicle and job (`_act_one` before the dynamics, which advance LANES vehicles
at once in SIMD lanes; then `_terminate`, the reward (`reward`), the checks, `_metrics`,
`_write_info`, the observation (`observation`)); `step` runs a range of vehicles (large
batches run as blocks on several threads, `quad_env.threads`; it releases the GIL); `restart`
starts new episodes, also inside `step` for the vehicles whose episode ended (same-step
autoreset). Python (`QuadCore`) only validates the action, refills each vehicle's blocks of
noise and reset draws from its own Generator when they run out, and builds the info dicts.

Layouts of every array: `quad_env.envs.layout`. The formulas are documented in the env
docstring (`quad_env.envs.quad_env`).
"""

from __future__ import annotations

import math

import numpy as np

from ..compilation import inline, kernel
from ..dynamics import kernels as dyn
from ..dynamics import layout as DL
from ..energy import power_per_rotor
from ..rotations import euler_zyx_to_quat_scalar
from ..tasks import checks as C
from ..threads import DONE, atomic_add, claim
from . import layout as L
from .observation import observe
from .reward import (FLARE_ZONE, flare_height_term, flare_term, flight_terms, landing_bonus,
                     takeoff_term)
from .tracking import tracking_errors

# info rows: floats, counts, flags
_row = L.INFO_ROW
I_T, I_POS_ERR, I_YAW_ERR = _row["t"], _row["pos_err"], _row["yaw_err"]
I_TD_SPEED = _row["touchdown_speed"]
I_R0 = _row["reward_position"]  # the 8 reward components follow in REWARD_KEYS order
(I_RMSE, I_MAX_ERR, I_MAX_HEAD, I_ENERGY, I_BATTERY, I_TD_FINAL, I_RETURN) = (
    _row[k] for k in ("pos_rmse", "max_pos_err", "max_heading_err_deg", "energy_wh",
                   "battery_fraction", "touchdown_speed_final", "episode_return"))
I_PHASE, I_STEPS = _row["phase"], _row["episode_steps"]
I_TD, I_CRASHED, I_LANDED, I_SUCCESS, I_HAS_TD = (_row[k] for k in (
    "touchdown", "crashed", "landed", "is_success", "has_touchdown"))
del _row

# autoreset modes of the compiled step (`step`'s `mode`)
NO_RESET, SAME_STEP, NEXT_STEP = 0, 1, 2
SAFE_STATE = (0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0)
STOPPED = (0.0, 0.0, 0.0, 0.0)


@inline
def _command(x, env_consts):
    """The action map for one rotor: (command [rad/s], deviation in [-1, 1] for the effort
    term). Out-of-range values act as the bound."""
    w_h, w_max = env_consts[L.E_W_HOVER], env_consts[L.E_W_MAX]
    if env_consts[L.E_NORMALIZED] > 0:
        x = min(max(x, -1.0), 1.0)
        # one line through hover speed, its slope chosen by the sign: a select, not a branch
        # (a policy's actions change sign at random around hover; branches mispredict)
        return w_h + x * (w_h if x < 0.0 else w_max - w_h), x
    c = min(max(x, 0.0), w_max)
    d = c - w_h  # the deviation in the normalized action's units, as the docstring states
    return c, d / (w_h if d < 0.0 else w_max - w_h)


@inline
def _act_one(i, j, lane, a, state, params, episode, noise, noise_idx, delay, env_consts):
    """The first half of vehicle i's control step: its action map, actuator noise and delay,
    wind and gust, into lane j of the lane buffer with its state (its parameters are there
    since its reset; the dynamics then advance the whole block at once). Its noise is the next
    row of its noise block (which must have one left)."""
    q = noise_idx[i]
    if env_consts[L.E_NOISE] > 0:
        noise_idx[i] = q + 1
    c0, e0 = _command(a[i, 0], env_consts)
    c1, e1 = _command(a[i, 1], env_consts)
    c2, e2 = _command(a[i, 2], env_consts)
    c3, e3 = _command(a[i, 3], env_consts)
    lane[L.LANE_EFFORT * DL.LANES + j] = 0.25 * (e0 * e0 + e1 * e1 + e2 * e2 + e3 * e3)
    nh = int(env_consts[L.E_ACT_HIST])
    if nh > 0:  # the last nh actions (as the effort term sees them), newest first
        h0 = L.EP_ACT_HIST
        for r in range(4 * nh - 1, 3, -1):
            episode[i, h0 + r] = episode[i, h0 + r - 4]
        episode[i, h0], episode[i, h0 + 1], episode[i, h0 + 2], episode[i, h0 + 3] = e0, e1, e2, e3
    if env_consts[L.E_NOISE] > 0 and env_consts[L.E_ACT_NOISE] > 0:
        an, nr = env_consts[L.E_ACT_NOISE], L.NOISE_ROTOR
        c0, c1 = c0 * (1.0 + an * noise[i, q, nr]), c1 * (1.0 + an * noise[i, q, nr + 1])
        c2, c3 = c2 * (1.0 + an * noise[i, q, nr + 2]), c3 * (1.0 + an * noise[i, q, nr + 3])
    nd = int(env_consts[L.E_DELAY])
    if nd > 0:  # the motors get the command of nd steps ago
        for d in range(nd):
            for r in range(4):
                delay[d, i, r] = delay[d + 1, i, r]
        delay[nd, i, 0], delay[nd, i, 1], delay[nd, i, 2], delay[nd, i, 3] = c0, c1, c2, c3
        c0, c1, c2, c3 = delay[0, i, 0], delay[0, i, 1], delay[0, i, 2], delay[0, i, 3]
    gust, wind = L.EP_GUST, L.EP_WIND
    if env_consts[L.E_NOISE] > 0 and env_consts[L.E_GUST_STD] > 0:  # Ornstein-Uhlenbeck gust
        phi = env_consts[L.E_GUST_PHI]
        g = env_consts[L.E_GUST_STD] * math.sqrt(1.0 - phi * phi)
        for r in range(3):
            episode[i, gust + r] = phi * episode[i, gust + r] + g * noise[i, q, L.NOISE_GUST + r]
    fe = (episode[i, wind] + episode[i, gust], episode[i, wind + 1] + episode[i, gust + 1],
          episode[i, wind + 2] + episode[i, gust + 2])
    dyn.lanes_put_state(lane, j, state[i])
    p = params[i if params.shape[0] > 1 else 0]
    dyn.lanes_put_inputs(lane, j, dyn.clip_cmds((c0, c1, c2, c3), p[DL.P_WMAX]), fe)


@inline
def _is_finite(s, w):
    """Whether a state is usable: every value finite and a quaternion that did not over- or
    underflow (normalised to zeros: no attitude left). & rather than and: no branch per value."""
    finite = True
    for r in range(13):
        finite &= math.isfinite(s[r])
    for r in range(4):
        finite &= math.isfinite(w[r])
    finite &= s[6] * s[6] + s[7] * s[7] + s[8] * s[8] + s[9] * s[9] > 0.5
    return finite


@inline
def _terminate(i, s, err, yaw_err, touch, r22, finite, episode, task_consts, env_consts):
    """(crashed, landed, touchdown, touchdown that is a crash) of vehicle i this step; marks it
    airborne once above the task's airborne height. Leaving the flight volume, the sphere of
    E_MAX_POS_ERR around the reference or a heading error beyond E_MAX_YAW_ERR (where set) is
    a crash."""
    out_of_volume = (0.0 < env_consts[L.E_MAX_POS_ERR] < err
                     or 0.0 < env_consts[L.E_MAX_YAW_ERR] < abs(yaw_err))
    for r in range(3):
        out_of_volume = (out_of_volume or s[r] < task_consts[C.C_VOL_LO + r]
                         or s[r] > task_consts[C.C_VOL_HI + r])
    td = not math.isnan(touch)
    airborne = episode[i, L.EP_AIRBORNE] > 0.5
    crash_td = C.touchdown_is_crash(task_consts, touch, r22, airborne)
    landing = False
    if task_consts[C.C_ON_GROUND] > 0:
        landing = td and airborne
        if s[2] > task_consts[C.C_AIRBORNE_H]:
            episode[i, L.EP_AIRBORNE] = 1.0
    too_tilted = r22 < task_consts[C.C_COS_MAX_TILT]
    crashed = (not finite) or out_of_volume or too_tilted or crash_td
    return crashed, landing and not crashed, td, crash_td


@inline
def _landing(i, s, touch, r22, t, dt, landed, crash_td, episode, acc, task_consts,
             env_consts):
    """The Maneuver's landing: the bonus of a landing (`reward.landing_bonus`, full from the
    reference's touchdown less the landing window), the task's touchdown check, the
    touchdown speed kept for the summary."""
    bonus = 0.0
    ok, quality = C.landing_quality(task_consts, s, touch, r22,
                                    env_consts[L.E_LANDING_SHARPNESS])
    if landed:
        t_full = task_consts[C.C_T_REF_LAND] - env_consts[L.E_LANDING_WINDOW]
        bonus = landing_bonus(t, t_full, task_consts[C.C_DURATION], dt, quality,
                              env_consts[L.E_R_MAX])
        if ok:
            acc[C.A_TD_OK] = 1.0
    if landed or crash_td:
        episode[i, L.EP_TOUCHDOWN] = touch
    return bonus


@inline
def _metrics(i, episode, err, yaw_err, w, rew, landed, env_consts):
    """The episode's running metrics: squared and max errors, energy, return, landed."""
    episode[i, L.EP_SQ_ERR] += err * err
    episode[i, L.EP_MAX_ERR] = max(episode[i, L.EP_MAX_ERR], err)
    episode[i, L.EP_MAX_HEAD] = max(episode[i, L.EP_MAX_HEAD], abs(yaw_err))
    kt = env_consts[L.E_KT_NOMINAL]
    watts = 0.0
    for r in range(4):
        watts += power_per_rotor(kt * w[r] * w[r])
    episode[i, L.EP_ENERGY] += watts * env_consts[L.E_DT] / 3600.0
    episode[i, L.EP_RETURN] += rew
    if landed:
        episode[i, L.EP_LANDED] = 1.0


@inline
def _write_info(i, info, counts, flags, t, err, yaw_err, touch, td, phase, crashed, landed,
                r0, r1, r2, r3, r4, r5, r6, r7, r8, r9):
    """Vehicle i's step keys into its column of the info arrays."""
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
    info[I_R0 + 7, i], info[I_R0 + 8, i], info[I_R0 + 9, i] = r7, r8, r9


@inline
def _summary(i, episode, task_consts, env_consts, crashed, info, counts, flags):
    """The episode summary as if the episode ended now, into vehicle i's summary columns."""
    n = max(episode[i, L.EP_STEPS], 1.0)
    landed = episode[i, L.EP_LANDED] > 0.5
    td = episode[i, L.EP_TOUCHDOWN]
    flags[I_SUCCESS, i] = C.success(task_consts, episode[i, L.EP_ACC:L.EP_ACC + C.A_DIM],
                                    crashed and not landed, landed,
                                    episode[i, L.EP_K] * env_consts[L.E_DT])
    info[I_RMSE, i] = math.sqrt(episode[i, L.EP_SQ_ERR] / n)
    info[I_MAX_ERR, i] = episode[i, L.EP_MAX_ERR]
    info[I_MAX_HEAD, i] = episode[i, L.EP_MAX_HEAD] * 180.0 / np.pi
    info[I_ENERGY, i] = episode[i, L.EP_ENERGY]
    info[I_BATTERY, i] = episode[i, L.EP_ENERGY] / env_consts[L.E_BATTERY_WH]
    flags[I_HAS_TD, i] = not math.isnan(td)
    info[I_TD_FINAL, i] = 0.0 if math.isnan(td) else td
    info[I_RETURN, i] = episode[i, L.EP_RETURN]
    counts[I_STEPS, i] = int(episode[i, L.EP_STEPS])


@inline
def _evaluate_one(i, j, lane, state, episode, noise, noise_idx, ref, ends, task_consts,
                  env_consts, obs_lo, obs, reward, term, trunc, info, counts, flags):
    """The second half of vehicle i's control step, once the dynamics advanced lane j: its
    state back, then termination, reward, task checks, metrics, info and observation (a
    non-finite state is scored as a crash from a safe stand-in)."""
    x = state[i]
    dyn.lanes_get(lane, j, x)
    s, w = dyn.load_state(x)
    touch = lane[DL.L_TOUCH * DL.LANES + j]
    effort = lane[L.LANE_EFFORT * DL.LANES + j]
    q = noise_idx[i] - 1 if env_consts[L.E_NOISE] > 0 else noise_idx[i]  # the row `_act_one` took
    dt = env_consts[L.E_DT]
    episode[i, L.EP_K] += 1.0
    episode[i, L.EP_STEPS] += 1.0
    k = int(episode[i, L.EP_K])
    t = k * dt
    finite = _is_finite(s, w)
    if not finite:
        s, w = SAFE_STATE, STOPPED
    rot, heading, e_pos, e_vel, yaw_e, phase = tracking_errors(s, ref, k)
    yaw_err = yaw_e[2]
    err = math.sqrt(e_pos[0] ** 2 + e_pos[1] ** 2 + e_pos[2] ** 2)
    crashed, landed, td, crash_td = _terminate(i, s, err, yaw_err, touch, rot[8], finite,
                                               episode, task_consts, env_consts)
    ev = math.sqrt(e_vel[0] ** 2 + e_vel[1] ** 2 + e_vel[2] ** 2)
    om2 = s[10] ** 2 + s[11] ** 2 + s[12] ** 2
    r0 = r1 = r2 = r3 = r4 = r5 = 0.0  # scalars, written into the info row once (no views)
    if finite:
        r0, r1, r2, r3, r4, r5 = flight_terms(err, ev, yaw_e[0], yaw_err, om2, effort,
                                              env_consts)
    r6 = -env_consts[L.RW_CRASH] if crashed else 0.0
    acc = episode[i, L.EP_ACC:L.EP_ACC + C.A_DIM]
    if task_consts[C.C_ON_GROUND] > 0:
        r6 += _landing(i, s, touch, rot[8], t, dt, landed, crash_td, episode, acc, task_consts,
                       env_consts)
    r7 = 0.0
    if (env_consts[L.RW_TAKEOFF] > 0 and task_consts[C.C_ON_GROUND] > 0 and s[2] <= 0.0
            and episode[i, L.EP_AIRBORNE] < 0.5 and phase < task_consts[C.C_PH_LINE1]):
        r7 = takeoff_term(w, env_consts)
    r8 = r9 = 0.0
    if ((env_consts[L.RW_FLARE] > 0 or env_consts[L.RW_FLARE_HEIGHT] > 0)
            and task_consts[C.C_ON_GROUND] > 0 and finite
            and s[2] - e_pos[2] < FLARE_ZONE and episode[i, L.EP_AIRBORNE] > 0.5):
        r8 = flare_term(e_vel[2], task_consts[C.C_TD_SPEED_MAX], env_consts)
        r9 = flare_height_term(e_pos[2], env_consts)
    rew = r0 + r1 + r2 + r3 + r4 + r5 + r6 + r7 + r8 + r9
    C.check_step(task_consts, acc, t, dt, s[0:3], s[3:6], yaw_err, heading, e_pos, phase)
    _metrics(i, episode, err, yaw_err, w, rew, landed, env_consts)
    reward[i] = rew
    term[i] = crashed or landed
    steps_max = env_consts[L.E_MAX_STEPS]
    # as gymnasium's TimeLimit: truncated at the limit even where also terminated
    trunc[i] = steps_max > 0 and episode[i, L.EP_STEPS] >= steps_max
    _write_info(i, info, counts, flags, t, err, yaw_err, touch, td, phase, crashed, landed,
                r0, r1, r2, r3, r4, r5, r6, r7, r8, r9)
    _summary(i, episode, task_consts, env_consts, crashed, info, counts, flags)
    observe(i, s, w, rot, heading, k, e_pos, e_vel, yaw_e, phase, noise, q, episode, ref, ends,
            env_consts, obs_lo, obs, env_consts[L.E_ERR_DECAY])


@kernel
def step(lo, hi, mode, a, obs, reward, term, trunc, info, counts, flags, state, packed,
         packed_all, episode, noise, draws, cursors, delay, lanes, ref, ends, task_consts,
         env_consts, start_consts, obs_lo, final_obs, final_state, resetting, pending):
    """Vehicles lo .. hi - 1 (lo a multiple of LANES), on the calling thread, LANES at a time:
    each vehicle's first half (`_act_one`) into lane buffer lanes[first vehicle // LANES], the
    dynamics of all of them (`dyn.advance_lanes`, in SIMD lanes), each one's second half
    (`_evaluate_one`). `cursors`: the next row of each vehicle's noise block and of its
    reset-draw block (one argument: each argument costs the call time). `task_consts`,
    `env_consts`, `start_consts`: the task's, env's and start distribution's constants
    (`layout`).

    `mode` (autoreset): NO_RESET steps every vehicle. SAME_STEP: a vehicle whose episode ended
    is restarted in the same call (`restart`), final_obs[i] and final_state[i] are its last
    observation and state (final_state is zero for the vehicles whose episode goes on).
    NEXT_STEP: the vehicles in `resetting` (whose episode ended at the last step) are not
    stepped but restarted, with reward 0, no episode end and zero info but the time. pending[i]
    is left True where a restart found its buffered draws used up (Python refills them and calls
    `restart` for those), False elsewhere. Python passes int64 bounds and an int mode, so that
    one compiled version serves every caller."""
    noise_idx = cursors[0]
    params = packed_all if start_consts[L.S_RANDOMIZE] > 0 else packed
    dt, substeps = env_consts[L.E_DT], int(env_consts[L.E_SUBSTEPS])
    integ = int(env_consts[L.E_INTEG])
    drag = env_consts[L.E_DRAG] > 0
    skip = mode == NEXT_STEP
    for b0 in range(lo, hi, DL.LANES):
        b1 = min(b0 + DL.LANES, hi)
        lane = lanes[b0 // DL.LANES]
        for i in range(b0, b1):
            if not (skip and resetting[i]):
                _act_one(i, i - b0, lane, a, state, params, episode, noise, noise_idx, delay,
                         env_consts)
        dyn.advance_lanes(lane, b1 - b0, dt, substeps, integ, drag, True)  # ground plane on
        for i in range(b0, b1):
            if not (skip and resetting[i]):
                _evaluate_one(i, i - b0, lane, state, episode, noise, noise_idx, ref, ends,
                              task_consts, env_consts, obs_lo, obs, reward, term, trunc, info,
                              counts, flags)
    if mode == SAME_STEP:
        for i in range(lo, hi):
            pending[i] = term[i] or trunc[i]
            if not pending[i]:  # still flying: a zero row (a finished one's is its last state)
                for j in range(DL.STATE_DIM):
                    final_state[i, j] = 0.0
        restart(lo, hi, pending, True, state, packed, packed_all, episode, noise, draws,
                cursors, delay, lanes, ref, ends, env_consts, start_consts, obs_lo, obs,
                final_obs, final_state)
    elif mode == NEXT_STEP:
        for i in range(lo, hi):
            pending[i] = resetting[i]
            if resetting[i]:
                reward[i] = 0.0
                term[i] = trunc[i] = False
                for r in range(L.INFO_DIM):  # (constant bounds: unrolled)
                    info[r, i] = 0.0
                for r in range(L.COUNT_DIM):
                    counts[r, i] = 0
                for r in range(L.FLAG_DIM):
                    flags[r, i] = False
        restart(lo, hi, pending, False, state, packed, packed_all, episode, noise, draws,
                cursors, delay, lanes, ref, ends, env_consts, start_consts, obs_lo, obs,
                final_obs, final_state)
        for i in range(lo, hi):
            if resetting[i]:
                info[I_T, i] = episode[i, L.EP_K] * dt
    else:
        for i in range(lo, hi):
            pending[i] = False


@kernel
def step_claimed(counter, threads, mode, a, obs, reward, term, trunc, info, counts, flags,
                 state, packed, packed_all, episode, noise, draws, cursors, delay, lanes, ref,
                 ends, task_consts, env_consts, start_consts, obs_lo, final_obs, final_state,
                 resetting, pending):
    """`step` for ranges of vehicles claimed from `counter` until none is left, on each of the
    `threads` threads of a parallel step (`quad_env.threads.run_claimed`); returns the number of
    lane blocks done after this thread's last range."""
    n = state.shape[0]
    units = (n + DL.LANES - 1) // DL.LANES
    done = 0
    while True:
        b0, b1 = claim(counter, units, threads)
        if b0 >= units:
            return done
        step(b0 * DL.LANES, min(b1 * DL.LANES, n), mode, a, obs, reward, term, trunc, info,
             counts, flags, state, packed, packed_all, episode, noise, draws, cursors, delay,
             lanes, ref, ends, task_consts, env_consts, start_consts, obs_lo, final_obs,
             final_state, resetting, pending)
        done = atomic_add(counter, DONE, b1 - b0) + b1 - b0


@kernel
def restart(lo, hi, mask, copy_final, state, packed, packed_all, episode, noise, draws, cursors,
            delay, lanes, ref, ends, env_consts, start_consts, obs_lo, obs, final_obs, final_state):
    """New episodes, with their first observation in obs[i], for the vehicles i in lo .. hi - 1
    where mask[i], each from the next row of its block of reset draws and (noisy profiles) of
    its noise block; mask[i] is cleared where done and stays set where a block has no row left
    (for Python to refill from the vehicle's Generator, then call again). With `copy_final`,
    obs[i] and state[i] are first copied into final_obs[i] and final_state[i] (the finished
    episode's last observation and state)."""
    noise_idx, draws_idx = cursors[0], cursors[1]
    noisy = env_consts[L.E_NOISE] > 0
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
        _reset_one(i, draws[i, draws_idx[i]], ref[0], start_consts, packed, packed_all, state,
                   episode, delay, lanes)
        draws_idx[i] += 1
        q = noise_idx[i]
        if noisy:
            noise_idx[i] = q + 1
        s, w = dyn.load_state(state[i])
        k = int(episode[i, L.EP_K])
        rot, heading, e_pos, e_vel, yaw_e, phase = tracking_errors(s, ref, k)
        observe(i, s, w, rot, heading, k, e_pos, e_vel, yaw_e, phase, noise, q, episode, ref,
                ends, env_consts, obs_lo, obs, 1.0)


def entry_point(dispatcher, args: tuple):
    """The compiled function `dispatcher` runs for `args`, callable without numba's dispatch by
    argument type (1 us of the single env's step): only for later calls with arguments of the
    same types. The dispatcher itself where numba has no such entry."""
    import numba

    try:
        return dispatcher.overloads[tuple(numba.typeof(x) for x in args)].entry_point
    except (AttributeError, KeyError, TypeError, ValueError):
        return dispatcher


@kernel
def copy_finite(src, dst):
    """dst[:] = src (1-D, into float64); returns whether no element is NaN or infinite.

    One pass without a branch per value, so that it vectorizes: v * 0 is 0 for finite v and NaN
    for inf and NaN.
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
def _start_state(x, r, start_consts, s):
    """The start state from the uniform draws x (layout: `layout.DRAW_*`) around reference row
    r, into s; whether it starts in the air (1.0) or on the ground (0.0). A guided start (a
    fraction S_GUIDED of them) is the reference's own position, velocity and yaw, level, with
    no rates."""
    air = 0.0 if start_consts[L.S_ON_GROUND] > 0 and r[L.REF_POS + 2] <= 1e-9 else 1.0
    if start_consts[L.S_GUIDED] > 0 and x[L.DRAW_GUIDED] < start_consts[L.S_GUIDED]:
        for q in range(3):
            s[q] = r[L.REF_POS + q]
            s[3 + q] = air * r[L.REF_VEL + q]
            s[10 + q] = 0.0
        s[6], s[7], s[8], s[9] = euler_zyx_to_quat_scalar(0.0, 0.0, r[L.REF_YAW])
        return air
    for q in range(3):
        s[q] = r[L.REF_POS + q] + air * _signed(x[L.DRAW_POS + q]) * start_consts[L.S_POS_SPREAD]
        s[3 + q] = air * (r[L.REF_VEL + q]
                          + _signed(x[L.DRAW_VEL + q]) * start_consts[L.S_VEL_SPREAD])
        s[10 + q] = air * _signed(x[L.DRAW_RATE + q]) * start_consts[L.S_RATE_SPREAD]
    s[2] = abs(s[2])  # an airborne start drawn below the ground: as far above it
    tilt = air * start_consts[L.S_ATT_SPREAD]
    s[6], s[7], s[8], s[9] = euler_zyx_to_quat_scalar(
        _signed(x[L.DRAW_ATT]) * tilt, _signed(x[L.DRAW_ATT + 1]) * tilt,
        r[L.REF_YAW] + _signed(x[L.DRAW_ATT + 2]) * start_consts[L.S_YAW_SPREAD])
    return air


@inline
def _mismatch(x, start_consts, packed, pa):
    """The episode's parameters: the nominal ones times the drawn mismatch factors, into pa."""
    for q in range(pa.shape[0]):  # (a slice assignment's error message would allocate)
        pa[q] = packed[0, q]
    pa[DL.P_MASS] *= 1.0 + start_consts[L.S_MASS] * _signed(x[L.DRAW_MASS])
    for q in range(3):
        pa[DL.P_IXX + q] *= 1.0 + start_consts[L.S_INERTIA] * _signed(x[L.DRAW_INERTIA + q])
        pa[DL.P_INV_I + q] = 1.0 / pa[DL.P_IXX + q]
    pa[DL.P_INV_MASS] = 1.0 / pa[DL.P_MASS]
    pa[DL.P_KT] *= 1.0 + start_consts[L.S_KT] * _signed(x[L.DRAW_KT])
    pa[DL.P_KM] *= 1.0 + start_consts[L.S_KM] * _signed(x[L.DRAW_KM])
    pa[DL.P_TAU] *= 1.0 + start_consts[L.S_TAU] * _signed(x[L.DRAW_TAU])


@inline
def _reset_one(i, x, ref0, start_consts, packed, packed_all, state, episode, delay, lanes):
    """A new episode for vehicle i from the uniform draws x: start at reference row
    floor(lo + u / f (S_SPAN_STEPS - lo)), lo = S_SPAN_LO, for a draw u = x[DRAW_START] below
    the random share f (S_RANDOM_SHARE), else row 0; start state, parameter mismatch, mean
    wind, a cleared episode buffer. f = 1, lo = 0 give floor(u S_SPAN_STEPS), bit for bit."""
    u, f = x[L.DRAW_START], start_consts[L.S_RANDOM_SHARE]
    lo = start_consts[L.S_SPAN_LO]
    k = int(math.floor(lo + u / f * (start_consts[L.S_SPAN_STEPS] - lo))) if u < f else 0
    s = state[i]
    air = _start_state(x, ref0[k], start_consts, s)
    for q in range(4):
        s[13 + q] = air * start_consts[L.S_W_HOVER]
        for d in range(delay.shape[0]):
            delay[d, i, q] = s[13 + q]
    if start_consts[L.S_RANDOMIZE] > 0:
        _mismatch(x, start_consts, packed, packed_all[i])
    b = episode[i]
    for q in range(b.shape[0]):
        b[q] = 0.0
    if start_consts[L.S_RANDOMIZE] > 0:  # the mismatch as drawn (the privileged observation)
        m = L.EP_MISMATCH
        b[m] = start_consts[L.S_MASS] * _signed(x[L.DRAW_MASS])
        for q in range(3):
            b[m + 1 + q] = start_consts[L.S_INERTIA] * _signed(x[L.DRAW_INERTIA + q])
        b[m + 4] = start_consts[L.S_KT] * _signed(x[L.DRAW_KT])
        b[m + 5] = start_consts[L.S_KM] * _signed(x[L.DRAW_KM])
        b[m + 6] = start_consts[L.S_TAU] * _signed(x[L.DRAW_TAU])
    mag, ang = x[L.DRAW_WIND] * start_consts[L.S_WIND], x[L.DRAW_WIND + 1] * 2.0 * np.pi
    b[L.EP_WIND], b[L.EP_WIND + 1] = mag * math.cos(ang), mag * math.sin(ang)
    b[L.EP_TOUCHDOWN] = np.nan
    for q in range(len(C.A_FRESH)):
        b[L.EP_ACC + q] = C.A_FRESH[q]
    b[L.EP_K] = k
    # climbed: started high enough, or after the reference's takeoff (a touchdown then lands)
    b[L.EP_AIRBORNE] = 1.0 if (s[2] > start_consts[L.S_AIRBORNE_H]
                               or k >= start_consts[L.S_AIRBORNE_ROW]) else 0.0
    # into the vehicle's lane: its parameters and motor decay (one exp per episode, not per step)
    p = packed_all[i] if start_consts[L.S_RANDOMIZE] > 0 else packed[0]
    dyn.lanes_put_vehicle(lanes[i // DL.LANES], i % DL.LANES, p,
                          dyn.motor_decay(p, start_consts[L.S_SUBSTEP_DT]))
