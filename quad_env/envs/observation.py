"""The observation: its bounds (the Box) and the compiled writer (layout: `layout.OBS_*` and the
env docstring's table)."""

from __future__ import annotations

import numpy as np

from ..compilation import inline, typed_inline
from . import estimate
from . import layout as L
from .tracking import yaw_diff

# The observation's recent mean position error: an exponential moving average with this time
# constant [s], so that a memoryless policy can learn to cancel steady offsets (wind, mass).
ERR_AVG_TAU = 2.0
# Observation bounds (the Box); values are clipped into them.
POS_ERR_MAX, VEL_MAX, RATE_MAX = 10.0, 20.0, 40.0


FORCE_MAX = 10.0  # bound of the privileged disturbance force [N]


def _parts(task, action_history: int, privileged: bool, filtered: bool,
           progress: bool = False) -> list:
    """The observation's parts in order: (lower bounds, whether this step's sensor noise
    enters them: raw and filtered position, velocity and rate terms; not the attitude, the
    rotors, the yaw terms, the phase, the actions or the moving average, whose noise is a
    fourteenth of the position's)."""
    parts = [(np.full(3, POS_ERR_MAX), True), (np.full(3, VEL_MAX), True),
             (np.full(3, VEL_MAX), True), (np.ones(9), False), (np.full(3, RATE_MAX), True),
             (np.ones(4), False), (np.ones(2), False), (np.full(3, POS_ERR_MAX), False)]
    assert sum(len(b) for b, _ in parts) == L.OBS_BASE_DIM  # what the compiled step writes first
    for _ in task.preview_s:
        parts += [(np.full(3, POS_ERR_MAX), True), (np.full(3, VEL_MAX), True),
                  (np.ones(2), False)]
    if task.phase_obs:
        parts += [(np.ones(task.n_phases), False), (np.full(3, POS_ERR_MAX), True),
                  (np.ones(2), False)]
    parts.append((np.ones(4 * action_history), False))
    if progress:
        parts.append((np.ones(1), False))
    if filtered:
        parts += [(np.full(3, POS_ERR_MAX), True), (np.full(3, VEL_MAX), True),
                  (np.full(3, estimate.D_MAX), True)]
    if privileged:  # noise-free by design
        parts += [(np.full(3, POS_ERR_MAX), False), (np.full(3, VEL_MAX), False),
                  (np.full(3, RATE_MAX), False), (np.full(3, FORCE_MAX), False),
                  (np.ones(L.MISMATCH_DIM), False)]
    return parts


def obs_low(task, action_history: int = 0, privileged: bool = False,
            filtered: bool = False, progress: bool = False) -> np.ndarray:
    """Lower bounds of `task`'s observation (the upper bounds are their negatives), float32,
    with the options at its end: `action_history` actions, the phase's progress, the filtered
    block, the privileged block."""
    parts = _parts(task, action_history, privileged, filtered, progress)
    return -np.concatenate([b for b, _ in parts]).astype(np.float32)


def sensor_entries(task, action_history: int = 0, privileged: bool = False,
                   filtered: bool = False, progress: bool = False) -> np.ndarray:
    """Which entries of `task`'s observation this step's sensor noise enters (bool; see
    `_parts`), whatever the profile's noise levels."""
    parts = _parts(task, action_history, privileged, filtered, progress)
    return np.concatenate([np.full(len(b), noisy) for b, noisy in parts]).astype(bool)


@inline
def _clip(v, lo):
    """v clipped into [lo, -lo].

    Clipping before the rounding to float32 gives the same value as after it: the bounds are
    float32 numbers and rounding is monotonic. (Clipping the row in a second pass after writing
    it was slower: the reads wait on the writes.)
    """
    return min(max(v, lo), -lo)


# typed once: a literal j would compile one version each
@typed_inline("void(float32[:, ::1], int64, int64, float64[::1], float64, float64, float64)")
def _put3(obs, i, j, obs_lo, a, b, c):
    """obs[i, j:j + 3] = a, b, c, clipped into the Box.

    One store per value at a constant offset once inlined (a loop over a tuple of the values
    compiles to a jump table per value).
    """
    obs[i, j] = _clip(a, obs_lo[j])
    obs[i, j + 1] = _clip(b, obs_lo[j + 1])
    obs[i, j + 2] = _clip(c, obs_lo[j + 2])


@inline
def observe(i, s, w, rot, heading, k, e_pos, e_vel, yaw_err, phase, noise, q, episode, ref,
            ends, env_consts, obs_lo, obs, decay):
    """Write vehicle i's observation into obs[i], clipped into the Box (bounds obs_lo, -obs_lo),
    float32; the observation noise is row q of its noise block. The moving average of the
    position error decays by `decay` (1.0: it stays as it is; a float, not a bool, so that both
    callers share one compiled version)."""
    pn0 = pn1 = pn2 = vn0 = vn1 = vn2 = rn0 = rn1 = rn2 = 0.0
    if env_consts[L.E_NOISE] > 0:
        pn0, pn1, pn2 = (env_consts[L.E_OBS_POS] * noise[i, q, L.NOISE_OBS_POS],
                         env_consts[L.E_OBS_POS] * noise[i, q, L.NOISE_OBS_POS + 1],
                         env_consts[L.E_OBS_POS] * noise[i, q, L.NOISE_OBS_POS + 2])
        vn0, vn1, vn2 = (env_consts[L.E_OBS_VEL] * noise[i, q, L.NOISE_OBS_VEL],
                         env_consts[L.E_OBS_VEL] * noise[i, q, L.NOISE_OBS_VEL + 1],
                         env_consts[L.E_OBS_VEL] * noise[i, q, L.NOISE_OBS_VEL + 2])
        rn0, rn1, rn2 = (env_consts[L.E_OBS_RATE] * noise[i, q, L.NOISE_OBS_RATE],
                         env_consts[L.E_OBS_RATE] * noise[i, q, L.NOISE_OBS_RATE + 1],
                         env_consts[L.E_OBS_RATE] * noise[i, q, L.NOISE_OBS_RATE + 2])
    px, py, pz = s[0] + pn0, s[1] + pn1, s[2] + pn2
    vx, vy, vz = s[3] + vn0, s[4] + vn1, s[5] + vn2
    ex, ey, ez = e_pos[0] + pn0, e_pos[1] + pn1, e_pos[2] + pn2
    d, avg = decay, L.EP_ERR_AVG
    episode[i, avg] = d * episode[i, avg] + (1.0 - d) * ex
    episode[i, avg + 1] = d * episode[i, avg + 1] + (1.0 - d) * ey
    episode[i, avg + 2] = d * episode[i, avg + 2] + (1.0 - d) * ez
    w_max = env_consts[L.E_W_MAX]
    _put3(obs, i, L.OBS_POS_ERR, obs_lo, ex, ey, ez)
    _put3(obs, i, L.OBS_VEL, obs_lo, vx, vy, vz)
    _put3(obs, i, L.OBS_VEL_ERR, obs_lo, e_vel[0] + vn0, e_vel[1] + vn1, e_vel[2] + vn2)
    _put3(obs, i, L.OBS_ROT, obs_lo, rot[0], rot[1], rot[2])
    _put3(obs, i, L.OBS_ROT + 3, obs_lo, rot[3], rot[4], rot[5])
    _put3(obs, i, L.OBS_ROT + 6, obs_lo, rot[6], rot[7], rot[8])
    _put3(obs, i, L.OBS_RATES, obs_lo, s[10] + rn0, s[11] + rn1, s[12] + rn2)
    _put3(obs, i, L.OBS_ROTORS, obs_lo, w[0] / w_max * 2.0 - 1.0, w[1] / w_max * 2.0 - 1.0,
          w[2] / w_max * 2.0 - 1.0)
    # the fourth rotor, then sin and cos of the yaw error (OBS_YAW_ERR follows the rotors)
    _put3(obs, i, L.OBS_ROTORS + 3, obs_lo, w[3] / w_max * 2.0 - 1.0, yaw_err[1], yaw_err[0])
    _put3(obs, i, L.OBS_ERR_AVG, obs_lo, episode[i, avg], episode[i, avg + 1],
          episode[i, avg + 2])
    j = L.OBS_BASE_DIM
    for h in range(1, int(env_consts[L.E_N_PREV]) + 1):
        f = ref[h, k]
        ce, se = yaw_diff(heading[0], heading[1], f)  # of yaw - future yaw
        _put3(obs, i, j, obs_lo, f[L.REF_POS] - px, f[L.REF_POS + 1] - py,
              f[L.REF_POS + 2] - pz)
        _put3(obs, i, j + 3, obs_lo, f[L.REF_VEL] - vx, f[L.REF_VEL + 1] - vy,
              f[L.REF_VEL + 2] - vz)
        obs[i, j + 6] = _clip(-se, obs_lo[j + 6])
        obs[i, j + 7] = _clip(ce, obs_lo[j + 7])
        j += L.OBS_PREVIEW_DIM
    if env_consts[L.E_PHASE_OBS] > 0:
        n_ph = int(env_consts[L.E_N_PHASES])
        for m in range(n_ph):
            obs[i, j + m] = 1.0 if m == phase else 0.0
        j += n_ph
        e = ends[min(phase + 1, n_ph)]
        ce, se = yaw_diff(heading[0], heading[1], e)
        _put3(obs, i, j, obs_lo, e[L.REF_POS] - px, e[L.REF_POS + 1] - py, e[L.REF_POS + 2] - pz)
        obs[i, j + 3] = _clip(-se, obs_lo[j + 3])
        obs[i, j + 4] = _clip(ce, obs_lo[j + 4])
    nh = int(env_consts[L.E_ACT_HIST])
    if nh > 0:
        j, h0 = int(env_consts[L.E_OBS_ACT_HIST]), L.EP_ACT_HIST
        for r in range(4 * nh):
            obs[i, j + r] = episode[i, h0 + r]
    if env_consts[L.E_PROGRESS] > 0:
        obs[i, int(env_consts[L.E_OBS_PROGRESS])] = ref[0, k][L.REF_PROGRESS]
    if env_consts[L.E_FILTERED] > 0:
        estimate.update(i, (px, py, pz, vx, vy, vz), rot, w, episode, env_consts)
        _filtered(i, ref[0, k], episode, obs_lo, obs, int(env_consts[L.E_OBS_FILTERED]))
    if env_consts[L.E_PRIVILEGED] > 0:
        _privileged(i, s, e_pos, e_vel, episode, obs_lo, obs, int(env_consts[L.E_OBS_PRIVILEGED]))


@inline
def _filtered(i, r, episode, obs_lo, obs, j):
    """The filtered block of vehicle i's observation, from offset j: the estimated position
    and velocity minus reference row r's, the disturbance estimate."""
    f = L.EP_FILT
    p, v, d = f + L.FILT_POS, f + L.FILT_VEL, f + L.FILT_DIST
    _put3(obs, i, j, obs_lo, episode[i, p] - r[L.REF_POS], episode[i, p + 1] - r[L.REF_POS + 1],
          episode[i, p + 2] - r[L.REF_POS + 2])
    _put3(obs, i, j + 3, obs_lo, episode[i, v] - r[L.REF_VEL],
          episode[i, v + 1] - r[L.REF_VEL + 1], episode[i, v + 2] - r[L.REF_VEL + 2])
    _put3(obs, i, j + 6, obs_lo, episode[i, d], episode[i, d + 1], episode[i, d + 2])


@inline
def _privileged(i, s, e_pos, e_vel, episode, obs_lo, obs, j):
    """The privileged block (`layout.PRIV_*`) of vehicle i's observation, from offset j: the
    noise-free errors and rates, the disturbance force and the parameter mismatch."""
    _put3(obs, i, j + L.PRIV_POS_ERR, obs_lo, e_pos[0], e_pos[1], e_pos[2])
    _put3(obs, i, j + L.PRIV_VEL_ERR, obs_lo, e_vel[0], e_vel[1], e_vel[2])
    _put3(obs, i, j + L.PRIV_RATES, obs_lo, s[10], s[11], s[12])
    g, w = L.EP_GUST, L.EP_WIND
    _put3(obs, i, j + L.PRIV_FORCE, obs_lo, episode[i, w] + episode[i, g],
          episode[i, w + 1] + episode[i, g + 1], episode[i, w + 2] + episode[i, g + 2])
    for r in range(L.MISMATCH_DIM):
        obs[i, j + L.PRIV_MISMATCH + r] = episode[i, L.EP_MISMATCH + r]
