"""The batched simulation behind every environment: N vehicles, one task, one profile.

`QuadCore` does everything an env step needs for all N vehicles at once (action map, noise,
dynamics, reference, observation, reward, termination, metrics). The single env is a core with
N = 1, the vector env a core with N = num_envs: one code path. Randomness comes from one
Generator per vehicle (`rngs[i]`), so vehicle i of a vector env seeded `s` draws exactly what a
single env seeded `s + i` draws.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

from .. import arguments, compilation, dynamics, threads, vehicles
from ..dynamics.layout import L_DECAY, L_PARAM, LANES, PARAM_DIM
from ..tasks import checks
from ..tasks.tasks import TASKS, Task
from . import estimate, kernels
from . import layout as L
from .observation import ERR_AVG_TAU, obs_low, sensor_entries
from .profiles import Profile, resolve
from .reward import DEFAULT_WEIGHTS, HEADING_REWARDS, R_MAX, best_step  # R_MAX: default weights

__all__ = ["QuadCore", "R_MAX", "REWARD_KEYS", "SUMMARY_KEYS", "INFO_KEYS"]
REWARD_KEYS, SUMMARY_KEYS, INFO_KEYS = L.REWARD_KEYS, L.SUMMARY_KEYS, L.INFO_KEYS

NOISE_BLOCK = 256  # per-vehicle noise is drawn in blocks of this many steps (layout.NOISE_*)
RESET_BLOCK = 16  # reset draws (layout.DRAW_*) in blocks of this many resets per vehicle
MAX_START_SPREAD = 10.0  # start offsets up to 10x the task's (tilts of +/-100 deg)
MAX_ACTION_HISTORY = 256
# keyword arguments that change what a policy observes (an evaluation must pass them too) ...
OBSERVATION_OPTIONS = ("action_history", "progress_obs", "filtered_obs", "privileged_obs")
# ... and those that only shape training episodes: their starts, ends and reward
TRAINING_OPTIONS = ("start_spread", "random_start_time", "start_time_min", "start_ranges",
                    "guided_start_fraction", "landing_window_s", "landing_sharpness",
                    "max_pos_err", "max_yaw_err_deg", "heading_reward", *L.REWARD_WEIGHTS)
# start_ranges keys -> (the task's attribute it replaces, the factor into SI, the largest value)
START_RANGES = {"pos_m": ("start_pos_spread", 1.0, 5.0),
                "vel_mps": ("start_vel_spread", 1.0, 10.0),
                "tilt_deg": ("start_att_spread", np.pi / 180.0, 90.0),
                "rate_radps": ("start_rate_spread", 1.0, 20.0),
                "yaw_deg": ("start_yaw_spread", np.pi / 180.0, 180.0)}
_FLOAT32 = np.dtype(np.float32)


def _checked_weights(weights: dict) -> dict:
    return {k: arguments.number(k, v, low=0.0) for k, v in weights.items()}


class StepResult(NamedTuple):
    """What `QuadCore.step` returns (all fresh arrays, except final_obs and pending, which are
    the core's and valid until the next step, and final_state but in SAME_STEP mode): the
    observation, reward and episode ends, the info arrays `info` (INFO_DIM, N) float64, `counts`
    (COUNT_DIM, N) int64 and `flags` (FLAG_DIM, N) bool, rows in the order of FLOAT_KEYS,
    INT_KEYS and BOOL_KEYS; in SAME_STEP mode, the last observation and state of the episodes
    that ended (rows where terminated | truncated; final_state is zero in the other rows); the
    vehicles still to restart (`pending`, handled by `step`)."""

    obs: np.ndarray
    reward: np.ndarray
    terminated: np.ndarray
    truncated: np.ndarray
    info: np.ndarray
    counts: np.ndarray
    flags: np.ndarray
    final_obs: np.ndarray
    final_state: np.ndarray
    pending: np.ndarray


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
                 random_start_time: bool | float = False, start_time_min: float = 0.0,
                 start_spread: float | None = None,
                 start_ranges: dict | None = None, guided_start_fraction: float = 0.0,
                 action_history: int = 0, filtered_obs: bool = False,
                 privileged_obs: bool = False, progress_obs: bool = False,
                 max_pos_err: float | None = None, max_yaw_err_deg: float | None = None,
                 position_weight: float = DEFAULT_WEIGHTS["position_weight"],
                 velocity_weight: float = DEFAULT_WEIGHTS["velocity_weight"],
                 heading_weight: float = DEFAULT_WEIGHTS["heading_weight"],
                 alive_weight: float = DEFAULT_WEIGHTS["alive_weight"],
                 rate_weight: float = DEFAULT_WEIGHTS["rate_weight"],
                 effort_weight: float = DEFAULT_WEIGHTS["effort_weight"],
                 crash_penalty: float = DEFAULT_WEIGHTS["crash_penalty"],
                 takeoff_weight: float = DEFAULT_WEIGHTS["takeoff_weight"],
                 flare_weight: float = DEFAULT_WEIGHTS["flare_weight"],
                 flare_height_weight: float = DEFAULT_WEIGHTS["flare_height_weight"],
                 heading_reward: str = HEADING_REWARDS[0], landing_window_s: float = 0.0,
                 landing_sharpness: float = 1.0,
                 num_threads: int | None = None):
        if isinstance(task, str):
            if task not in TASKS:
                raise ValueError(f"unknown task {task!r}; expected one of {sorted(TASKS)}")
            task = TASKS[task]()
        self.task = task
        self.n = n = arguments.number("num_envs", n, low=1, integer=True)
        self.params = vehicles.get(vehicle)
        self.profile: Profile = resolve(profile, profile_overrides)
        control_hz = arguments.number("control_hz", control_hz, low=0.0, low_open=True)
        if not np.isfinite(1.0 / control_hz):  # a denormal rate: no finite time step
            raise ValueError(f"control_hz must give a finite time step 1 / control_hz, got "
                             f"{control_hz!r}")
        if action_type not in ("normalized", "rotor_speed"):
            raise ValueError(f"action_type must be 'normalized' or 'rotor_speed', got "
                             f"{action_type!r}")
        self.action_type = action_type
        self.dt = 1.0 / control_hz
        substeps = arguments.number("substeps", substeps, low=1, integer=True)
        integ = dynamics.check_integration(self.dt, substeps, integrator)
        # a share of the episodes at a random time of the reference, the rest at t = 0
        if isinstance(random_start_time, bool | np.bool_):
            self.random_start_share = float(random_start_time)
        elif isinstance(random_start_time, int | float | np.integer | np.floating):
            self.random_start_share = arguments.number("random_start_time", random_start_time,
                                                       low=0.0, high=1.0)
        else:
            raise TypeError(f"random_start_time must be True, False or a share in [0, 1], got "
                            f"{random_start_time!r}")
        # random starts are drawn from [start_time_min, the reference's start span)
        self.start_time_min = arguments.number("start_time_min", start_time_min, low=0.0)
        if self.start_time_min > 0 and not (self.random_start_share > 0 and self.start_time_min
                                            < task.reference.start_span):
            raise ValueError(f"start_time_min [s] must be below the reference's start span "
                             f"({task.reference.start_span:g} s) and needs random_start_time, got "
                             f"{start_time_min!r} with random_start_time={random_start_time!r}")
        self.start_spread = (self.profile.start_spread if start_spread is None
                             else arguments.number("start_spread", start_spread, low=0.0,
                                                   high=MAX_START_SPREAD))
        self.start_ranges = self._check_start_ranges(start_ranges)
        self.guided_start_fraction = arguments.number(
            "guided_start_fraction", guided_start_fraction, low=0.0, high=1.0)
        self.action_history = arguments.number("action_history", action_history, low=0,
                                               high=MAX_ACTION_HISTORY, integer=True)
        self.filtered_obs = arguments.flag("filtered_obs", filtered_obs)
        self.privileged_obs = arguments.flag("privileged_obs", privileged_obs)
        self.progress_obs = arguments.flag("progress_obs", progress_obs)
        if self.progress_obs and not task.phase_obs:
            raise ValueError(f"progress_obs=True needs a task with phases (Maneuver), got "
                             f"{type(task).__name__}")
        self.max_pos_err = (None if max_pos_err is None else arguments.number(
            "max_pos_err", max_pos_err, low=0.0, low_open=True))
        self.max_yaw_err_deg = (None if max_yaw_err_deg is None else arguments.number(
            "max_yaw_err_deg", max_yaw_err_deg, low=0.0, high=180.0, low_open=True))
        weights = dict(zip(L.REWARD_WEIGHTS, (position_weight, velocity_weight, heading_weight,
                                              alive_weight, rate_weight, effort_weight,
                                              crash_penalty, takeoff_weight, flare_weight,
                                              flare_height_weight), strict=True))
        self.reward_weights = _checked_weights(weights)
        if heading_reward not in HEADING_REWARDS:
            raise ValueError(f"heading_reward must be one of {list(HEADING_REWARDS)}, got "
                             f"{heading_reward!r}")
        self.heading_reward = heading_reward
        self.landing_window_s, self.landing_sharpness = self._check_landing(landing_window_s,
                                                                            landing_sharpness)
        span = task.reference.start_span if self.random_start_share > 0 else 0.0
        self._check_fits(span, control_hz, profile)
        self.w_hover = self.params.hover_rotor_speed
        self.w_max = self.params.omega_max
        self._obs_lo = self.obs_low().astype(np.float64)
        self.obs_dim = len(self._obs_lo)
        self.privileged_dim = L.PRIVILEGED_DIM if self.privileged_obs else 0
        self.env_consts = self._env_constants(substeps, integ)
        self.task_consts = task.constants()
        self.start_consts = self._start_constants(substeps, span)
        self._allocate()
        self.num_threads = threads.resolve_threads(num_threads)
        # threads of the compiled step (`quad_env.threads`); small batches run on one
        self._threads = self.num_threads if n >= dynamics.PARALLEL_MIN_VEHICLES else 1
        starts = getattr(task.reference, "starts", np.zeros(1))
        self._ends = self._rows(task.reference.sample(starts), task.reference.progress(starts))
        # No vehicle's reference index exceeds this (start rows are below the span).
        self._k_hi = int(np.ceil(self.start_consts[L.S_SPAN_STEPS]))
        self._tabulate(int(np.ceil((span + 2 * task.duration_s) / self.dt)) + 1)  # covers them
        self.set_time_limit(None)  # the single env's; see the method
        self._link()
        compilation.announce("the env step", kernels.step)

    @staticmethod
    def _check_start_ranges(ranges) -> dict:
        """start_ranges as {key: value in SI}: the task's start spreads it replaces."""
        if ranges is None:
            return {}
        if not isinstance(ranges, dict):
            raise TypeError(f"start_ranges must be a dict of {sorted(START_RANGES)}, got "
                            f"{ranges!r}")
        unknown = sorted(set(ranges) - set(START_RANGES), key=str)
        if unknown:
            raise ValueError(f"unknown start_ranges key(s) {unknown}; expected some of "
                             f"{sorted(START_RANGES)}")
        return {k: arguments.number(f"start_ranges[{k!r}]", v, low=0.0,
                                    high=START_RANGES[k][2]) * START_RANGES[k][1]
                for k, v in ranges.items()}

    def set_reward_weights(self, **weights) -> None:
        """Change reward weights (`layout.REWARD_WEIGHTS` names) from the next step on, e.g. a
        training curriculum; ValueError naming an unknown one, TypeError/ValueError for a bad
        value (nothing changes then)."""
        unknown = sorted(set(weights) - set(L.REWARD_WEIGHTS))
        if unknown:
            raise ValueError(f"unknown reward weight(s) {unknown}; expected some of "
                             f"{list(L.REWARD_WEIGHTS)}")
        # a new dict, not an update: a holder of the old one keeps the weights it was paid at
        self.reward_weights = {**self.reward_weights, **_checked_weights(weights)}
        self._write_weights(self.env_consts)

    def _write_weights(self, ec: np.ndarray) -> None:
        """The reward weights and the best step they allow into the env constants."""
        ec[L.E_WEIGHTS:L.E_WEIGHTS + len(L.REWARD_WEIGHTS)] = [
            self.reward_weights[k] for k in L.REWARD_WEIGHTS]
        ec[L.E_R_MAX] = best_step(self.reward_weights)

    def _start_spread_of(self, key: str) -> float:
        """The start offset's half-width of `key` (START_RANGES) at start_spread 1 [SI]."""
        return self.start_ranges.get(key, getattr(self.task, START_RANGES[key][0]))

    def _check_fits(self, span: float, control_hz: float, profile) -> None:
        """MemoryError at once where the buffers of this core would not fit."""
        n, prof, task = self.n, self.profile, self.task
        table_rows = (span + 2 * task.duration_s) / self.dt + 1
        noise_rows = NOISE_BLOCK if prof.per_step_noise else 1
        arguments.check_fits(
            f"{task.name} with num_envs={n}, control_hz={control_hz:g}, profile {profile!r}",
            # the table, and the reference sampler's arrays while it is filled (~20 per row)
            8 * ((1 + len(task.preview_s)) * L.REF_DIM * table_rows + 40 * table_rows
                 + n * (noise_rows * L.NOISE_DIM + RESET_BLOCK * (L.RESET_DRAWS + 1)
                        + L.ENV_LANE_ROWS + L.EP_DIM + 4 * self.action_history
                        + 4 * dynamics.STATE_DIM
                        + 4 * (prof.action_delay_steps + 1)
                        + 3 * (self.obs_low().size + L.INFO_DIM + L.COUNT_DIM + L.FLAG_DIM))
                 + n * 2000 / 8))  # a Generator per vehicle

    def _check_landing(self, window, sharpness) -> tuple[float, float]:
        """`landing_window_s` in [0, the reference's flare] [s] and `landing_sharpness` > 0,
        other than their defaults (0, 1) for a task that lands only."""
        window = arguments.number("landing_window_s", window, low=0.0)
        sharpness = arguments.number("landing_sharpness", sharpness, low=0.0, low_open=True)
        ref = self.task.reference
        t_flare = ref.phase_start("flare")
        if t_flare is None:
            for name, v, default in (("landing_window_s", window, 0.0),
                                     ("landing_sharpness", sharpness, 1.0)):
                if v != default:
                    raise ValueError(f"{name} needs a task that lands (Maneuver), got {v!r} "
                                     f"for {type(self.task).__name__}")
            return window, sharpness
        flare = ref.duration - t_flare
        if window > flare:
            raise ValueError(f"landing_window_s [s] must be at most the reference's flare "
                             f"({flare:g} s before its touchdown), got {window!r}")
        return window, sharpness

    def _env_constants(self, substeps: int, integ: int) -> np.ndarray:
        """The env constants (`layout.E_*`): time step, dynamics, action map, perturbations."""
        prof, task = self.profile, self.task
        ec = np.zeros(L.E_DIM)
        ec[L.E_DT], ec[L.E_SUBSTEPS], ec[L.E_INTEG] = self.dt, substeps, integ
        ec[L.E_DRAG] = prof.drag
        ec[L.E_W_HOVER], ec[L.E_W_MAX] = self.w_hover, self.w_max
        ec[L.E_NORMALIZED] = self.action_type == "normalized"
        ec[L.E_N_PREV], ec[L.E_PHASE_OBS] = len(task.preview_s), task.phase_obs
        ec[L.E_N_PHASES] = task.n_phases
        ec[L.E_ERR_DECAY] = np.exp(-self.dt / ERR_AVG_TAU)
        ec[L.E_KT_NOMINAL] = self.params.k_thrust
        ec[L.E_BATTERY_WH] = self.params.battery_energy_wh
        ec[L.E_ACT_NOISE], ec[L.E_GUST_STD] = prof.actuator_noise, prof.gust_std_n
        ec[L.E_GUST_PHI] = np.exp(-self.dt / prof.gust_tau_s)
        ec[L.E_OBS_POS], ec[L.E_OBS_VEL] = prof.obs_noise_pos, prof.obs_noise_vel
        ec[L.E_OBS_RATE] = prof.obs_noise_rate
        ec[L.E_NOISE], ec[L.E_DELAY] = prof.per_step_noise, prof.action_delay_steps
        self._write_weights(ec)
        ec[L.E_HEAD_COSINE] = self.heading_reward == "cosine"
        ec[L.E_MAX_POS_ERR] = self.max_pos_err or 0.0
        ec[L.E_MAX_YAW_ERR] = np.deg2rad(self.max_yaw_err_deg or 0.0)
        ec[L.E_ACT_HIST] = self.action_history
        filtered_dim = L.FILTERED_DIM if self.filtered_obs else 0
        ec[L.E_PROGRESS] = self.progress_obs
        ec[L.E_LANDING_WINDOW] = self.landing_window_s
        ec[L.E_LANDING_SHARPNESS] = self.landing_sharpness
        ec[L.E_OBS_PROGRESS] = (self.obs_dim - self.privileged_dim - filtered_dim
                                - self.progress_obs)
        ec[L.E_OBS_ACT_HIST] = ec[L.E_OBS_PROGRESS] - 4 * self.action_history
        ec[L.E_FILTERED] = self.filtered_obs
        ec[L.E_OBS_FILTERED] = self.obs_dim - self.privileged_dim - filtered_dim
        if self.filtered_obs:
            estimate.write_constants(ec, self.dt, prof, self.params)
        ec[L.E_PRIVILEGED] = self.privileged_obs
        ec[L.E_OBS_PRIVILEGED] = self.obs_dim - self.privileged_dim
        return ec

    def _start_constants(self, substeps: int, span: float) -> np.ndarray:
        """The start constants (`layout.S_*`): start distribution and parameter mismatch."""
        prof, task, sp = self.profile, self.task, self.start_spread
        sc = np.zeros(L.S_DIM)
        sc[L.S_POS_SPREAD] = sp * self._start_spread_of("pos_m")
        sc[L.S_VEL_SPREAD] = sp * self._start_spread_of("vel_mps")
        sc[L.S_ATT_SPREAD] = sp * self._start_spread_of("tilt_deg")
        sc[L.S_RATE_SPREAD] = sp * self._start_spread_of("rate_radps")
        sc[L.S_YAW_SPREAD] = sp * self._start_spread_of("yaw_deg")
        sc[L.S_ON_GROUND] = task.start_on_ground
        sc[L.S_W_HOVER], sc[L.S_AIRBORNE_H] = self.w_hover, task.airborne_height
        sc[L.S_RANDOMIZE], sc[L.S_MASS] = prof.randomizes_params, prof.mass
        sc[L.S_INERTIA] = prof.inertia
        sc[L.S_KT], sc[L.S_KM], sc[L.S_TAU] = prof.k_thrust, prof.k_moment, prof.motor_tau
        sc[L.S_WIND] = prof.wind_mean_n
        sc[L.S_SUBSTEP_DT] = self.dt / substeps  # the substep h of motor_decay(p, h)
        sc[L.S_SPAN_STEPS] = span / self.dt  # start rows: floor(uniform draw * this)
        sc[L.S_SPAN_LO] = self.start_time_min / self.dt  # > 0 only with random starts
        sc[L.S_GUIDED] = self.guided_start_fraction
        sc[L.S_RANDOM_SHARE] = self.random_start_share
        sc[L.S_AIRBORNE_ROW] = np.inf
        if task.start_on_ground:
            t = np.arange(int(np.ceil(task.reference.duration / self.dt)) + 1) * self.dt
            aloft = np.flatnonzero(task.reference.sample(t).pos[:, 2] > task.airborne_height)
            sc[L.S_AIRBORNE_ROW] = aloft[0] if aloft.size else np.inf
        return sc

    def _allocate(self) -> None:
        """The arrays the compiled step works on (layouts: `layout`)."""
        n, prof = self.n, self.profile
        self.state = np.zeros((n, dynamics.STATE_DIM))
        self.episode = np.zeros((n, L.EP_DIM + 4 * self.action_history))
        self.episode[:, L.EP_TOUCHDOWN] = np.nan
        self.episode[:, L.EP_ACC:L.EP_ACC + checks.A_DIM] = checks.A_FRESH
        self.rngs: list[np.random.Generator] = []  # one per vehicle: `set_rngs` (reset)
        self.delay = np.zeros((prof.action_delay_steps + 1, n, 4))
        # the compiled step's scratch: one lane buffer per LANES vehicles (`kernels.step`),
        # each holding its vehicles' parameters (written anew at each reset)
        self._lanes = np.zeros((-(-n // LANES), L.ENV_LANE_ROWS * LANES))
        self.packed = dynamics.pack_params(self.params)
        self.packed_all = np.repeat(self.packed, n, axis=0)
        lanes = self._lanes.reshape(len(self._lanes), L.ENV_LANE_ROWS, LANES)
        lanes[:, L_PARAM:L_PARAM + PARAM_DIM] = self.packed[0][:, None]
        lanes[:, L_DECAY] = dynamics.kernels.motor_decay(
            self.packed[0], self.start_consts[L.S_SUBSTEP_DT])
        self._noisy = bool(prof.per_step_noise)
        noise_rows = NOISE_BLOCK if self._noisy else 1  # one unused row without noise
        self.noise = np.zeros((n, noise_rows, L.NOISE_DIM))
        # (one more draw per reset for the guided starts: without them, the draws are as before)
        draws = L.RESET_DRAWS + (self.guided_start_fraction > 0)
        self.draws = np.zeros((n, RESET_BLOCK, draws))
        # next row of each vehicle's noise block and of its reset-draw block (views of one
        # array: one argument of the compiled step)
        self._cursors = np.array([np.full(n, NOISE_BLOCK), np.full(n, RESET_BLOCK)])
        self._everyone = np.ones(n, dtype=bool)
        self._nobody = np.zeros(n, dtype=bool)
        self._action = np.zeros((n, 4))  # the checked action (`check_action`)
        # autoreset outputs of the compiled step (valid until the next step); the final states
        # go into a fresh array per step (`_advance`), this one stands in where none is written
        self._final_obs = np.zeros((n, self.obs_dim), np.float32)
        self._final_state = np.zeros((n, dynamics.STATE_DIM))
        self._pending = np.zeros(n, dtype=bool)
        # the single env's step outputs, reused (it converts them to Python values at once)
        self._outs = self._new_outputs()
        self._obs_single = np.zeros((1, self.obs_dim), np.float32)

    def _link(self) -> None:
        """Make the views of the core's arrays (again after unpickling: pickle copies views
        apart): the cursors, the flat action buffer, the single env's flat info rows; forget the
        held arguments of the compiled step."""
        self.noise_idx, self.draws_idx = self._cursors
        self._action_flat = self._action.reshape(-1)
        self._out_rows = tuple(x.reshape(-1) for x in self._outs[3:]) if self.n == 1 else None
        self._obs_single_row = self._obs_single[0]
        self._held_args = self._single_args = self._single_fn = None

    def __getstate__(self) -> dict:
        return {k: v for k, v in self.__dict__.items()
                if k not in ("_held_args", "_single_args", "_single_fn")}

    def __setstate__(self, state: dict) -> None:
        self.__dict__.update(state)
        self._link()

    # ---- reference tables --------------------------------------------------------------------
    @staticmethod
    def _rows(ref, progress) -> np.ndarray:
        out = np.empty((len(ref.yaw), L.REF_DIM))
        out[:, L.REF_PROGRESS] = progress
        out[:, L.REF_POS:L.REF_POS + 3], out[:, L.REF_VEL:L.REF_VEL + 3] = ref.pos, ref.vel
        out[:, L.REF_YAW], out[:, L.REF_PHASE] = ref.yaw, ref.phase
        out[:, L.REF_COS], out[:, L.REF_SIN] = np.cos(ref.yaw), np.sin(ref.yaw)
        return out

    def _tabulate(self, rows: int) -> None:
        """Reference tables for t = k dt (+ each preview time), k < rows."""
        t = np.arange(rows) * self.dt
        hs = (0.0, *self.task.preview_s)
        self._held_args = None  # holds the old table
        self.ref = np.ascontiguousarray(
            np.stack([self._rows(self.task.reference.sample(t + h),
                                 self.task.reference.progress(t + h)) for h in hs]))

    def _ensure_table(self, k: int) -> None:
        if k >= self.ref.shape[1]:
            self._tabulate(max(2 * self.ref.shape[1], k + 1))

    def _held(self) -> tuple:
        """The compiled step's arguments that are the core's own arrays (after the outputs);
        cached, dropped when the reference table grows."""
        if self._held_args is None:
            self._held_args = (self.state, self.packed, self.packed_all, self.episode,
                               self.noise, self.draws, self._cursors, self.delay, self._lanes,
                               self.ref, self._ends, self.task_consts, self.env_consts,
                               self.start_consts, self._obs_lo, self._final_obs)
        return self._held_args

    def reference_now(self, i: int) -> tuple[np.ndarray, int]:
        """Vehicle i's reference position [m] and phase at its current time (from the table)."""
        row = self.ref[0, min(int(self.episode[i, L.EP_K]), self.ref.shape[1] - 1)]
        return row[L.REF_POS:L.REF_POS + 3], int(row[L.REF_PHASE])

    # ---- views of the per-vehicle buffer --------------------------------------------------------
    @property
    def t(self) -> np.ndarray:
        """(N,) time of each vehicle's episode [s] (its reference index times dt)."""
        return self.episode[:, L.EP_K] * self.dt

    @property
    def steps(self) -> np.ndarray:
        """(N,) steps taken in each vehicle's episode."""
        return self.episode[:, L.EP_STEPS].astype(np.int64)

    @property
    def wind(self) -> np.ndarray:
        """(N, 3) mean wind force of each vehicle's episode, world [N]."""
        return self.episode[:, L.EP_WIND:L.EP_WIND + 3]

    def set_time(self, i: int, t: float, airborne: bool | None = None) -> None:
        """Put vehicle i at time t of the reference (rounded to the control grid).

        `airborne` optionally marks it as having taken off (tests and scenario setups).
        """
        k = int(round(t / self.dt))
        self._ensure_table(k + 1)
        self.episode[i, L.EP_K] = k
        self._k_hi = max(self._k_hi, k)
        if airborne is not None:
            self.episode[i, L.EP_AIRBORNE] = float(airborne)

    # ---- spaces ------------------------------------------------------------------------------
    def obs_low(self) -> np.ndarray:
        """Lower bounds of the observation (the upper bounds are their negatives)."""
        return obs_low(self.task, self.action_history, self.privileged_obs, self.filtered_obs,
                       self.progress_obs)

    def sensor_entries(self) -> np.ndarray:
        """Which observation entries this step's sensor noise enters (bool)."""
        return sensor_entries(self.task, self.action_history, self.privileged_obs,
                              self.filtered_obs, self.progress_obs)

    def action_bounds(self) -> tuple[float, float]:
        return (-1.0, 1.0) if self.action_type == "normalized" else (0.0, self.w_max)

    def action_to_rotor_speed(self, action: np.ndarray) -> np.ndarray:
        """The action map (the compiled step applies the same one, `kernels._command`).

        normalized: a in [-1, 1], piecewise linear and continuous with a = -1 -> 0, a = 0 ->
        hover speed, a = +1 -> omega_max (nominal vehicle). rotor_speed: the action is the
        command in rad/s. Out-of-range values act as the bound.
        """
        lo, hi = self.action_bounds()
        # in float64 first, as the compiled step (clipping float32 at omega_max rounds it)
        a = np.clip(np.asarray(action, dtype=np.float64), lo, hi)
        if self.action_type == "rotor_speed":
            return a
        return self.w_hover + a * np.where(a < 0.0, self.w_hover, self.w_max - self.w_hover)

    def rotor_speed_to_action(self, w: np.ndarray) -> np.ndarray:
        """Inverse of the action map (for analytic agents)."""
        w = np.clip(np.asarray(w, dtype=np.float64), 0.0, self.w_max)
        if self.action_type == "rotor_speed":
            return w.astype(np.float32)
        a = np.where(w < self.w_hover, w / self.w_hover - 1.0,
                     (w - self.w_hover) / (self.w_max - self.w_hover))
        return a.astype(np.float32)

    def check_action(self, action) -> np.ndarray:
        """The action as the compiled step reads it: (N, 4) float64, in a buffer of the core's
        (valid until the next call); ValueError for a wrong shape or type, NaN or inf."""
        a = action if type(action) is np.ndarray else np.asarray(action)
        want = (self.n, 4)
        if a.shape != want and not (self.n == 1 and a.shape == (4,)):
            raise ValueError(f"action must have shape {want[1:] if self.n == 1 else want}, "
                             f"got {a.shape}")
        if a.dtype.kind not in "fiu":
            raise ValueError(f"action must be real numbers (float or int), got dtype {a.dtype}")
        if a.dtype != np.float32:  # one compiled check for float32 (policies), one for float64
            a = a.astype(np.float64, copy=False)
        if not kernels.copy_finite(a.ravel(), self._action_flat):
            a = a.reshape(want)
            i, r = np.argwhere(~np.isfinite(a))[0]
            raise ValueError(f"action must be finite, got action[{i}, {r}] = {a[i, r]}"
                             + (f" in {a[0].tolist()}" if self.n == 1 else ""))
        return self._action

    # ---- reset -------------------------------------------------------------------------------
    def set_rngs(self, rngs: list[np.random.Generator], mask: np.ndarray | None = None) -> None:
        """One Generator per vehicle; the buffered draws of the vehicles in `mask` (default:
        all) are discarded (drawn anew from their new Generators)."""
        if len(rngs) != self.n:
            raise ValueError(f"need {self.n} generators, got {len(rngs)}")
        self.rngs = list(rngs)
        mask = self._everyone if mask is None else mask
        self.noise_idx[mask] = NOISE_BLOCK
        self.draws_idx[mask] = RESET_BLOCK

    def _refill(self, mask: np.ndarray) -> None:
        """Refill the empty blocks of reset draws, then of noise (noisy profiles), of the
        vehicles in `mask`: in this order, the order in which a restart uses them."""
        self._refill_blocks(self.draws, self.draws_idx, mask, "random")
        if self._noisy:
            self._refill_blocks(self.noise, self.noise_idx, mask, "standard_normal")

    def _refill_blocks(self, blocks: np.ndarray, cursor: np.ndarray, mask: np.ndarray,
                       draw: str) -> None:
        """blocks[i] anew from vehicle i's own Generator (its method `draw`), cursor[i] = 0,
        for the vehicles in `mask` whose block has no row left. The Generator writes into the
        block itself (`out=`: the same numbers as drawing a new array, without the copy)."""
        if not self.rngs:  # never seeded (the envs seed at their first reset)
            self.set_rngs([np.random.default_rng(i) for i in range(self.n)])
        empty = mask & (cursor >= blocks.shape[1])
        if empty.any():
            for i in np.flatnonzero(empty):
                getattr(self.rngs[i], draw)(out=blocks[i])
                cursor[i] = 0

    def restart(self, mask: np.ndarray, obs: np.ndarray | None = None) -> np.ndarray:
        """New episodes (start state, perturbations) for the vehicles in `mask`, and their first
        observations: rows of `mask` in `obs` (N, D) float32, the other rows are left alone
        (without `obs`, a new array of zeros)."""
        mask = np.array(mask, dtype=bool)  # a copy: the kernel clears it
        obs = np.zeros((self.n, self.obs_dim), np.float32) if obs is None else obs
        if not mask.any():
            return obs
        self._refill(mask)
        kernels.restart(0, self.n, mask, False, self.state, self.packed, self.packed_all,
                        self.episode, self.noise, self.draws, self._cursors, self.delay,
                        self._lanes, self.ref, self._ends, self.env_consts, self.start_consts,
                        self._obs_lo, obs, self._final_obs, self._final_state)
        return obs

    # ---- step --------------------------------------------------------------------------------
    def set_time_limit(self, max_steps: int | None) -> None:
        """Truncate episodes after `max_steps` (None: never; the single env leaves it to
        gymnasium's TimeLimit)."""
        if max_steps is not None and (isinstance(max_steps, bool) or int(max_steps) != max_steps
                                      or max_steps < 1):
            raise ValueError(f"max_episode_steps must be a positive integer, got {max_steps!r}")
        self.env_consts[L.E_MAX_STEPS] = 0 if max_steps is None else int(max_steps)

    def _new_outputs(self) -> tuple:
        """reward, terminated, truncated, info, counts, flags: empty arrays for one step."""
        n = self.n
        return (np.empty(n), np.empty(n, dtype=bool), np.empty(n, dtype=bool),
                np.empty((L.INFO_DIM, n)), np.empty((L.COUNT_DIM, n), np.int64),
                np.empty((L.FLAG_DIM, n), bool))

    def step(self, action: np.ndarray, mode: int = kernels.NO_RESET, fresh: bool = True,
             resetting: np.ndarray | None = None) -> StepResult:
        """Advance all vehicles one control step (see `StepResult`); every step's info holds the
        running episode summary (as if the episode ended now). `mode` (`kernels.NO_RESET`,
        `SAME_STEP`, `NEXT_STEP`): in SAME_STEP the vehicles whose episode ended start a new one
        in the same step (their new first observation is in `obs`); in NEXT_STEP the vehicles
        in `resetting` start a new episode instead of stepping (reward 0, no episode end).
        `fresh=False` reuses the core's arrays for all but the observation (for a caller that
        copies them out before the next step). Info arrays are key-major, so that each key is
        one contiguous array."""
        obs, outs, final_state = self._advance(action, mode, fresh, resetting)
        if self._pending.any():  # their buffered draws ran out: refilled, then restarted
            self.restart(self._pending, obs)
            if mode == kernels.NEXT_STEP:
                outs[3][L.INFO_ROW["t"], self._pending] = self.t[self._pending]
        return StepResult(obs, *outs, self._final_obs, final_state, self._pending)

    def _advance(self, action, mode: int = kernels.NO_RESET, fresh: bool = True,
                 resetting: np.ndarray | None = None) -> tuple:
        """`step` without the StepResult and the second restart: obs, the outputs, the final
        state."""
        a = self.check_action(action)
        if resetting is None or mode != kernels.NEXT_STEP:
            resetting = self._nobody
        elif resetting.any():
            self._refill(resetting)  # as a reset draws them: reset draws, then noise
        if self._noisy:
            self._refill_blocks(self.noise, self.noise_idx, self._everyone, "standard_normal")
        self._count_rows()
        obs = np.empty((self.n, self.obs_dim), np.float32)
        outs = self._new_outputs() if fresh else self._outs
        # in SAME_STEP mode, a fresh final state (N, 17), filled in the compiled step
        same = mode == kernels.SAME_STEP
        final_state = np.empty_like(self._final_state) if same else self._final_state
        args = (int(mode), a, obs, *outs, *self._held(), final_state, resetting, self._pending)
        if self._threads > 1:
            step = kernels.step_claimed
            nt = self._threads
            threads.run_claimed(lambda counter: step(counter, nt, *args), -(-self.n // LANES), nt)
        else:
            kernels.step(0, self.n, *args)
        return obs, outs, final_state

    def _count_rows(self) -> None:
        """Keep the reference table ahead of every vehicle's index before a step."""
        self._k_hi += 1  # an upper bound of the reference rows this step reads
        if self._k_hi >= self.ref.shape[1]:  # recount: episodes that restarted need fewer
            self._k_hi = int(self.episode[:, L.EP_K].max()) + 1
            self._ensure_table(self._k_hi)

    def step_single(self, action) -> tuple[np.ndarray, float, bool, dict]:
        """The single env's step (N = 1, no autoreset, the core's reused outputs): the
        observation (D,) float32 (a fresh array), reward, terminated and the info of numpy
        scalars (`info_row`). The same compiled step as `_advance`'s, with every argument held
        between calls and called through its entry point (without numba's dispatch by type);
        a float32 action of shape (4,) is checked in one compiled pass."""
        if type(action) is np.ndarray and action.shape == (4,) and action.dtype == _FLOAT32:
            if not kernels.copy_finite(action, self._action_flat):
                self.check_action(action)  # raises, naming the value
        else:
            self.check_action(action)
        if self._noisy and self.noise_idx[0] >= self.noise.shape[1]:
            self._refill_blocks(self.noise, self.noise_idx, self._everyone, "standard_normal")
        self._count_rows()
        if self._single_args is None or self._held_args is None:
            self._single_args = (0, 1, kernels.NO_RESET, self._action, self._obs_single,
                                 *self._outs, *self._held(), self._final_state, self._nobody,
                                 self._pending)
        if self._single_fn is None:
            kernels.step(*self._single_args)
            self._single_fn = kernels.entry_point(kernels.step, self._single_args)
        else:
            self._single_fn(*self._single_args)
        return (self._obs_single_row.copy(), self._outs[0].item(), self._outs[1].item(),
                self._info_of(*self._out_rows))

    @staticmethod
    def info_dict(info: np.ndarray, counts: np.ndarray, flags: np.ndarray
                  ) -> dict[str, np.ndarray]:
        """{key: (N,) array} of every info key, views of the rows of a step's info arrays."""
        out = dict(zip(L.FLOAT_KEYS, info, strict=True))
        out.update(zip(L.INT_KEYS, counts, strict=True))
        out.update(zip(L.BOOL_KEYS, flags, strict=True))
        return out

    @staticmethod
    def info_row(info: np.ndarray, counts: np.ndarray, flags: np.ndarray, i: int) -> dict:
        """Vehicle i's info as numpy scalars (float64, int64, bool_), every key: the floats,
        then the counts, then the flags (the layout's order)."""
        return QuadCore._info_of(info[:, i], counts[:, i], flags[:, i])

    @staticmethod
    def _info_of(floats: np.ndarray, ints: np.ndarray, bools: np.ndarray) -> dict:
        """The info dict of one vehicle's columns (1-D each; iterating them makes the numpy
        scalars in C)."""
        out = dict(zip(L.FLOAT_KEYS, floats, strict=True))
        out.update(zip(L.INT_KEYS, ints, strict=True))
        out.update(zip(L.BOOL_KEYS, bools, strict=True))
        return out
