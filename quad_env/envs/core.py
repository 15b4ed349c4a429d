"""The batched simulation behind every environment: N vehicles, one task, one profile.

`QuadCore` does everything an env step needs for all N vehicles at once (action map, noise,
dynamics, reference, observation, reward, termination, metrics). The single env is a core with
N = 1, the vector env a core with N = num_envs: one code path. Randomness comes from one
Generator per vehicle (`rngs[i]`), so vehicle i of a vector env seeded `s` draws exactly what a
single env seeded `s + i` draws.
"""

from __future__ import annotations

import functools

import numpy as np

from .. import dynamics, vehicles
from ..tasks import checks
from ..tasks.tasks import TASKS, Task
from . import kernels
from .layout import (BOOL_KEYS, E_ACT_NOISE, E_ALWAYS_SUMMARY, E_BATTERY_WH, E_DELAY, E_DIM, E_DRAG,
                     E_DT, E_ERR_DECAY, E_GUST_PHI, E_GUST_STD, E_INTEG, E_KT_NOMINAL, E_MAX_STEPS,
                     E_NOISE, E_NORMALIZED, E_N_PHASES, E_N_PREV, E_OBS_POS, E_OBS_RATE, E_OBS_VEL,
                     E_PHASE_OBS, E_SUBSTEPS, E_W_HOVER, E_W_MAX, INFO_DIM, INFO_KEYS, INT_KEYS, I_,
                     RC_AIRBORNE_H, RC_ATT_SPREAD, RC_DIM, RC_HALF_SUBSTEP, RC_INERTIA, RC_KM,
                     RC_KT, RC_MASS, RC_ON_GROUND, RC_POS_SPREAD, RC_RANDOMIZE, RC_RATE_SPREAD,
                     RC_TAU, RC_VEL_SPREAD, RC_WIND, RC_W_HOVER, RC_YAW_SPREAD, REF_DIM,
                     REWARD_KEYS, R_COS, R_PHASE, R_POS, R_SIN, R_VEL, R_YAW, SUMMARY_KEYS, VB_DIM,
                     V_ACC, V_AIRBORNE, V_DECAY, V_ERR_AVG, V_K, V_STEPS, V_TOUCHDOWN, V_WIND)
from .profiles import Profile, resolve

R_MAX = kernels.R_MAX  # best possible step reward
__all__ = ["QuadCore", "R_MAX", "REWARD_KEYS", "SUMMARY_KEYS", "INFO_KEYS"]

# The observation's recent mean position error: an exponential moving average with this time
# constant [s], so that a memoryless policy can learn to cancel steady offsets (wind, mass).
ERR_AVG_TAU = 2.0
# Observation bounds (the Box); values are clipped into them.
POS_ERR_MAX, VEL_MAX, RATE_MAX = 10.0, 20.0, 40.0
NOISE_BLOCK = 256  # per-vehicle noise is drawn in blocks of this many steps
# columns of a step's noise: gust 0:3, observed position 3:6, velocity 6:9, rates 9:12, rotors 12:16
NOISE_DIM = 16
# uniform draws per reset: start time 0, offsets 1:13, parameter factors 13:20, wind 20:22;
# drawn in blocks of RESET_BLOCK resets per vehicle (one Generator call per block, not per reset)
RESET_DRAWS = 22
RESET_BLOCK = 16


@functools.cache
def _info_plan(keys: tuple[str, ...]):
    """For `info_dict`: the rows of `keys` (a slice where they are consecutive) and the runs of
    consecutive bool keys and of int keys, each as (keys, slice of positions in `keys`)."""
    rows = [I_[k] for k in keys]
    sel = (slice(rows[0], rows[-1] + 1) if rows == list(range(rows[0], rows[-1] + 1))
           else np.array(rows))

    def runs(kind):
        out, start = [], None
        for j, k in enumerate((*keys, None)):
            if k is not None and k in kind:
                start = j if start is None else start
            elif start is not None:
                out.append((keys[start:j], slice(start, j)))
                start = None
        return tuple(out)

    return sel, runs(BOOL_KEYS), runs(INT_KEYS)


class QuadCore:
    """N vehicles flying one task. See `quad_env.envs.quad_env.QuadEnv` for the spec.

    The step itself is compiled (`quad_env.envs.kernels`); this class holds its arrays
    (layouts in `quad_env.envs.layout`), validates actions, draws noise and resets vehicles.
    The reference is tabulated on the control grid (row k: t = k dt, plus one table per
    preview time), so episodes start on that grid.
    """

    def __init__(self, task: str | Task, n: int, *, vehicle="ae352", profile="nominal",
                 profile_overrides=None, control_hz: float = 50.0, substeps: int = 1,
                 integrator: str = "rk4", action_type: str = "normalized",
                 random_start_time: bool = False, start_spread: float | None = None):
        if isinstance(task, str):
            if task not in TASKS:
                raise ValueError(f"unknown task {task!r}; expected one of {sorted(TASKS)}")
            task = TASKS[task]()
        self.task = task
        self.n = n = int(n)
        self.params = vehicles.get(vehicle)
        prof = resolve(profile, profile_overrides)
        self.profile: Profile = prof
        if not (np.isfinite(control_hz) and control_hz > 0):
            raise ValueError(f"control_hz must be a positive frequency [Hz], got {control_hz!r}")
        if action_type not in ("normalized", "rotor_speed"):
            raise ValueError(f"action_type must be 'normalized' or 'rotor_speed', got "
                             f"{action_type!r}")
        self.action_type = action_type
        self.dt = 1.0 / float(control_hz)
        integ = dynamics.check_integration(self.dt, substeps, integrator)
        self.start_spread = prof.start_spread if start_spread is None else start_spread
        if not (np.isfinite(self.start_spread) and self.start_spread >= 0):
            raise ValueError(f"start_spread must be >= 0, got {start_spread!r}")
        self.w_hover = self.params.hover_rotor_speed
        self.w_max = self.params.omega_max
        self._obs_lo = self.obs_low().astype(np.float64)
        self.obs_dim = len(self._obs_lo)
        # compiled-step inputs
        ec = np.zeros(E_DIM)
        ec[E_DT], ec[E_SUBSTEPS], ec[E_INTEG], ec[E_DRAG] = self.dt, substeps, integ, prof.drag
        ec[E_W_HOVER], ec[E_W_MAX] = self.w_hover, self.w_max
        ec[E_NORMALIZED] = action_type == "normalized"
        ec[E_N_PREV], ec[E_PHASE_OBS] = len(task.preview_s), task.phase_obs
        ec[E_N_PHASES] = task.n_phases
        ec[E_ERR_DECAY] = np.exp(-self.dt / ERR_AVG_TAU)
        ec[E_KT_NOMINAL], ec[E_BATTERY_WH] = self.params.k_thrust, self.params.battery_energy_wh
        ec[E_ACT_NOISE], ec[E_GUST_STD] = prof.actuator_noise, prof.gust_std_n
        ec[E_GUST_PHI] = np.exp(-self.dt / prof.gust_tau_s)
        ec[E_OBS_POS], ec[E_OBS_VEL], ec[E_OBS_RATE] = (prof.obs_noise_pos, prof.obs_noise_vel,
                                                       prof.obs_noise_rate)
        ec[E_NOISE], ec[E_DELAY] = prof.per_step_noise, prof.action_delay_steps
        ec[E_ALWAYS_SUMMARY] = 1.0
        self.ec = ec
        self.tc = task.constants()
        rc = np.zeros(RC_DIM)  # start distribution (draws: reset) and parameter mismatch
        sp = self.start_spread
        rc[RC_POS_SPREAD] = sp * task.start_pos_spread
        rc[RC_VEL_SPREAD] = sp * task.start_vel_spread
        rc[RC_ATT_SPREAD] = sp * task.start_att_spread
        rc[RC_RATE_SPREAD] = sp * task.start_rate_spread
        rc[RC_YAW_SPREAD], rc[RC_ON_GROUND] = sp * task.start_yaw_spread, task.start_on_ground
        rc[RC_W_HOVER], rc[RC_AIRBORNE_H] = self.w_hover, task.airborne_height
        rc[RC_RANDOMIZE], rc[RC_MASS] = prof.randomizes_params, prof.mass
        rc[RC_INERTIA] = prof.inertia
        rc[RC_KT], rc[RC_KM], rc[RC_TAU] = prof.k_thrust, prof.k_moment, prof.motor_tau
        rc[RC_WIND] = prof.wind_mean_n
        rc[RC_HALF_SUBSTEP] = self.dt / substeps  # the substep h of motor_decay(p, h)
        self.rc = rc
        self.state = np.zeros((n, dynamics.STATE_DIM))
        self.vb = np.zeros((n, VB_DIM))
        self.rngs: list[np.random.Generator] = [np.random.default_rng(i) for i in range(n)]
        self.delay = np.zeros((prof.action_delay_steps + 1, n, 4))
        self.noise = np.zeros((n, NOISE_BLOCK, NOISE_DIM))
        self.noise_idx = np.full(n, NOISE_BLOCK)
        self.draws = np.zeros((n, RESET_BLOCK, RESET_DRAWS))
        self.draws_idx = np.full(n, RESET_BLOCK)
        self._no_noise = np.zeros((n, NOISE_DIM))
        self._everyone = np.ones(n, dtype=bool)
        self.packed = dynamics.pack_params(self.params)
        self.packed_all = np.repeat(self.packed, n, axis=0)
        self._step = kernels.step_parallel if n >= dynamics.PARALLEL_MIN_VEHICLES else kernels.step
        ends = task.reference.sample(getattr(task.reference, "starts", np.zeros(1)))
        self._ends = self._rows(ends)
        self._k_hi = 0  # no vehicle's reference index exceeds this
        span = task.reference.start_span if random_start_time else 0.0
        self._span_steps = span / self.dt  # start rows: floor(uniform draw * this)
        self._tabulate(int(np.ceil((span + 2 * task.duration_s) / self.dt)) + 1)  # covers them
        self.vb[:, V_TOUCHDOWN] = np.nan
        self.vb[:, V_ACC:V_ACC + checks.A_DIM] = checks.A_FRESH
        self.vb[:, V_DECAY] = dynamics.kernels.motor_decay(self.packed[0], self.dt / substeps)

    # ---- reference tables --------------------------------------------------------------------
    @staticmethod
    def _rows(ref) -> np.ndarray:
        out = np.empty((len(ref.yaw), REF_DIM))
        out[:, R_POS:R_POS + 3], out[:, R_VEL:R_VEL + 3] = ref.pos, ref.vel
        out[:, R_YAW], out[:, R_PHASE] = ref.yaw, ref.phase
        out[:, R_COS], out[:, R_SIN] = np.cos(ref.yaw), np.sin(ref.yaw)
        return out

    def _tabulate(self, rows: int) -> None:
        """Reference tables for t = k dt (+ each preview time), k < rows."""
        t = np.arange(rows) * self.dt
        hs = (0.0, *self.task.preview_s)
        self.ref = np.ascontiguousarray(
            np.stack([self._rows(self.task.reference.sample(t + h)) for h in hs]))

    def _ensure_table(self, k: int) -> None:
        if k >= self.ref.shape[1]:
            self._tabulate(max(2 * self.ref.shape[1], k + 1))

    # ---- views of the per-vehicle buffer --------------------------------------------------------
    @property
    def t(self) -> np.ndarray:
        """(N,) time of each vehicle's episode [s] (its reference index times dt)."""
        return self.vb[:, V_K] * self.dt

    @property
    def steps(self) -> np.ndarray:
        """(N,) steps taken in each vehicle's episode."""
        return self.vb[:, V_STEPS].astype(np.int64)

    @property
    def wind(self) -> np.ndarray:
        """(N, 3) mean wind force of each vehicle's episode, world [N]."""
        return self.vb[:, V_WIND:V_WIND + 3]

    @property
    def err_avg(self) -> np.ndarray:
        """(N, 3) the observation's moving average of the observed position error [m]."""
        return self.vb[:, V_ERR_AVG:V_ERR_AVG + 3]

    def set_time(self, i: int, t: float, airborne: bool | None = None) -> None:
        """Put vehicle i at time t of the reference (rounded to the control grid).

        `airborne` optionally marks it as having taken off (tests and scenario setups).
        """
        k = int(round(t / self.dt))
        self._ensure_table(k + 1)
        self.vb[i, V_K] = k
        self._k_hi = max(self._k_hi, k)
        if airborne is not None:
            self.vb[i, V_AIRBORNE] = float(airborne)

    # ---- spaces ------------------------------------------------------------------------------
    def obs_low(self) -> np.ndarray:
        """Lower bounds of the observation (the upper bounds are their negatives)."""
        parts = [np.full(3, POS_ERR_MAX), np.full(3, VEL_MAX), np.full(3, VEL_MAX), np.ones(9),
                 np.full(3, RATE_MAX), np.ones(4), np.ones(2), np.full(3, POS_ERR_MAX)]
        for _ in self.task.preview_s:
            parts += [np.full(3, POS_ERR_MAX), np.full(3, VEL_MAX), np.ones(2)]
        if self.task.phase_obs:
            parts += [np.ones(self.task.n_phases), np.full(3, POS_ERR_MAX), np.ones(2)]
        return -np.concatenate(parts).astype(np.float32)

    def action_bounds(self) -> tuple[float, float]:
        return (-1.0, 1.0) if self.action_type == "normalized" else (0.0, self.w_max)

    def action_to_rotor_speed(self, action: np.ndarray) -> np.ndarray:
        """The action map (the compiled step applies the same one, `kernels._command`).

        normalized: a in [-1, 1], piecewise linear and continuous with a = -1 -> 0, a = 0 ->
        hover speed, a = +1 -> omega_max (nominal vehicle). rotor_speed: the action is the
        command in rad/s. Out-of-range values act as the bound.
        """
        lo, hi = self.action_bounds()
        a = np.clip(action, lo, hi)
        if self.action_type == "rotor_speed":
            return a.astype(np.float64)
        a = a.astype(np.float64)
        return np.where(a < 0.0, self.w_hover * (1.0 + a),
                        self.w_hover + a * (self.w_max - self.w_hover))

    def rotor_speed_to_action(self, w: np.ndarray) -> np.ndarray:
        """Inverse of the action map (for analytic agents)."""
        w = np.clip(np.asarray(w, dtype=np.float64), 0.0, self.w_max)
        if self.action_type == "rotor_speed":
            return w.astype(np.float32)
        a = np.where(w < self.w_hover, w / self.w_hover - 1.0,
                     (w - self.w_hover) / (self.w_max - self.w_hover))
        return a.astype(np.float32)

    def check_action(self, action) -> np.ndarray:
        a = np.asarray(action)
        want = (self.n, 4)
        if a.shape != want and not (self.n == 1 and a.shape == (4,)):
            raise ValueError(f"action must have shape {want[1:] if self.n == 1 else want}, "
                             f"got {a.shape}")
        if a.dtype.kind not in "fiu":
            raise ValueError(f"action must be real numbers (float or int), got dtype {a.dtype}")
        a = np.ascontiguousarray(a.reshape(want), dtype=np.float64)
        if not kernels.all_finite(a):
            raise ValueError(f"action must be finite, got {a.tolist()}")
        return a

    # ---- reset -------------------------------------------------------------------------------
    def set_rngs(self, rngs: list[np.random.Generator]) -> None:
        """One Generator per vehicle; buffered draws are discarded (drawn anew)."""
        if len(rngs) != self.n:
            raise ValueError(f"need {self.n} generators, got {len(rngs)}")
        self.rngs = list(rngs)
        self.noise_idx[:] = NOISE_BLOCK
        self.draws_idx[:] = RESET_BLOCK

    def reset(self, mask: np.ndarray) -> None:
        """Draw new starts (and perturbations) for the vehicles in `mask`."""
        idx = np.flatnonzero(mask)
        if idx.size == 0:
            return
        empty = self.draws_idx[idx] >= RESET_BLOCK
        if empty.any():
            for i in idx[empty]:  # each from its own Generator
                self.draws[i] = self.rngs[i].random((RESET_BLOCK, RESET_DRAWS))
                self.draws_idx[i] = 0
        k0 = kernels.reset(idx, self.draws, self.draws_idx, self._span_steps, self.ref[0],
                           self.rc, self.packed, self.packed_all, self.state, self.vb, self.delay)
        self._k_hi = max(self._k_hi, k0)

    # ---- per-step noise ----------------------------------------------------------------------
    def _noise(self, mask: np.ndarray | None = None) -> np.ndarray:
        """(N, NOISE_DIM) standard normal draws for this step, per vehicle from its own
        Generator; only the vehicles in `mask` (default all) draw, the other rows are zero."""
        take = self._everyone if mask is None else np.asarray(mask, dtype=bool)
        empty = take & (self.noise_idx >= NOISE_BLOCK)
        if empty.any():
            for i in np.flatnonzero(empty):
                self.noise[i] = self.rngs[i].standard_normal((NOISE_BLOCK, NOISE_DIM))
                self.noise_idx[i] = 0
        out = np.empty((self.n, NOISE_DIM))
        kernels.take_noise(self.noise, self.noise_idx, take, out)
        return out

    # ---- step --------------------------------------------------------------------------------
    def set_time_limit(self, max_steps: int | None, summary_every_step: bool) -> None:
        """Truncate episodes after `max_steps` (None: never; the single env leaves it to
        gymnasium's TimeLimit) and compute the summary rows every step or only at the end of an
        episode (the vector env reads them only there)."""
        if max_steps is not None and (int(max_steps) != max_steps or max_steps < 1):
            raise ValueError(f"max_episode_steps must be a positive integer, got {max_steps!r}")
        self.ec[E_MAX_STEPS] = 0 if max_steps is None else int(max_steps)
        self.ec[E_ALWAYS_SUMMARY] = float(summary_every_step)

    def step(self, action: np.ndarray):
        """Advance all vehicles: obs (N, D) float32, reward (N,), terminated (N,), truncated
        (N,) and the info array (INFO_DIM, N), rows in INFO_KEYS order (`info_dict` turns it
        into a dict; the summary rows only where set, see `set_time_limit`). Key-major, so that
        each key is one contiguous array (vehicle-major, reading 16 keys cost 100 us at
        N = 4096)."""
        a = self.check_action(action)
        noise = self._noise() if self.profile.per_step_noise else self._no_noise
        self._k_hi += 1
        self._ensure_table(self._k_hi)
        n = self.n
        obs = np.empty((n, self.obs_dim), np.float32)
        reward, info = np.empty(n), np.empty((INFO_DIM, n))  # a column per vehicle
        term, trunc = np.empty(n, dtype=bool), np.empty(n, dtype=bool)
        params = self.packed_all if self.profile.randomizes_params else self.packed
        self._step(a, self.state, params, self.vb, noise, self.delay, self.ref, self._ends,
                   self.tc, self.ec, self._obs_lo, obs, reward, term, trunc, info)
        return obs, reward, term, trunc, info

    @staticmethod
    def info_dict(info: np.ndarray, keys=INFO_KEYS, where=None) -> dict[str, np.ndarray]:
        """Info array (INFO_DIM, N) -> {key: (N,) array}, bool and int keys converted; with
        `where`, indices of the vehicles whose rows are set, the others are zero (summaries
        are set only where an episode ended). One array operation per run of consecutive bool
        or int keys (the layout keeps them together), whatever the number of keys: one per
        key cost 40 us per step at N = 4096, fancy indexing 40 us at N = 64. Zeroing the
        unset summaries in the compiled step instead cost 40 ns per vehicle-step."""
        sel, bools, ints = _info_plan(tuple(keys))
        block = info[sel]
        if where is not None:
            full = np.zeros_like(block)
            full[:, where] = block[:, where]
            block = full
        out = dict(zip(keys, block, strict=True))  # views of the rows
        for ks, pos in bools:
            out.update(zip(ks, block[pos] > 0.5, strict=True))
        for ks, pos in ints:
            out.update(zip(ks, block[pos].astype(np.int64), strict=True))
        return out

    def observe_now(self, mask: np.ndarray, out: np.ndarray | None = None) -> np.ndarray:
        """Observation of the current state without stepping (after a reset of `mask`; only
        those rows are meaningful and only those vehicles draw noise). With `out` (N, D)
        float32, the rows of `mask` are written there and the other rows are left alone."""
        noise = self._noise(mask) if self.profile.per_step_noise else self._no_noise
        obs = np.zeros((self.n, self.obs_dim), np.float32) if out is None else out
        kernels.observe(np.asarray(mask, dtype=np.bool_), self.state, self.vb, noise, self.ref,
                        self._ends, self.ec, self._obs_lo, obs)
        return obs
