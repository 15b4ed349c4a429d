"""Gymnasium environments: `QuadEnv` (single) and `QuadVectorEnv` (natively batched)."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
from gymnasium.vector import AutoresetMode, VectorEnv
from gymnasium.utils import seeding
from gymnasium.vector.utils import batch_space

from gymnasium.error import ResetNeeded

from . import kernels
from .core import QuadCore
from .layout import INFO_KEYS
from ..extras import require

ENV_DOC = """
    ## Description
    The AE352 quadrotor (`quad_env.vehicles`, default preset `ae352`) flies one of the report's
    three performance goals, controlled only through its four rotor speeds. Physics:
    `docs/physics.md`; task definitions and success: `quad_env/tasks/tasks.py`.

    ## Action Space
    `Box(-1, 1, (4,), float32)`: commanded speed of rotors 1..4 (rotor i at azimuth i x 90 deg
    from body +x; 1 and 3 clockwise). Map (continuous, monotonic, piecewise linear):
    a = -1 -> 0 rad/s, a = 0 -> hover speed (383.1 rad/s for ae352), a = +1 -> omega_max
    (733.0 rad/s). Motors follow with a first-order lag (50 ms for ae352). With
    `action_type="rotor_speed"` the action is the command in rad/s, `Box(0, omega_max)`.
    Out-of-range values act as the bound; NaN, inf or a wrong shape raise ValueError.

    ## Observation Space
    `Box(float32)` with finite bounds (values are clipped into them); errors are
    vehicle minus reference:

    | index | observation | unit |
    |---|---|---|
    | 0:3 | position error, world | m |
    | 3:6 | velocity, world | m/s |
    | 6:9 | velocity error, world | m/s |
    | 9:18 | rotation matrix body to world, row-major | - |
    | 18:21 | body angular rates | rad/s |
    | 21:25 | rotor speeds, 2 w / omega_max - 1 | - |
    | 25:27 | sin, cos of the yaw error | - |
    | 27:30 | recent mean of observed position error (exponential, 2 s time constant) | m |
    | Circle, Maneuver: 30:46 | at t + 0.5 s, then t + 1.0 s: reference position minus position, reference velocity minus velocity, sin and cos of reference yaw minus yaw | m, m/s, - |
    | Maneuver: 46:57 | phase one-hot (11 phases) | - |
    | Maneuver: 57:60 | end point of the current phase minus position | m |
    | Maneuver: 60:62 | sin, cos of the end yaw minus yaw | - |

    Hover: 30 values; Circle: 46; Maneuver: 62. Options append, in this order:

    | option | values | observation |
    |---|---|---|
    | `action_history=k` | 4 k | the last k actions as applied (clipped to [-1, 1]; `rotor_speed` actions as their normalized deviation from hover), newest first; zeros (hover) at a reset |
    | `progress_obs=True` | 1 | Maneuver: the elapsed share of the reference's current phase, 0 at its start to 1 at its end (1 after the reference's end): when a hold or stop ends, which the errors do not show, and how far the flare is, which they show only to a millimetre |
    | `filtered_obs=True` | 9 | a Kalman estimate from what the policy observes: position error [m], velocity error [m/s] (3 each, world), the disturbance acceleration [m/s^2] (3, world, within +/-5); see Filtered observation |
    | `privileged_obs=True` | 19 | for critics only (asymmetric actor-critic): noise-free position error [m], velocity error [m/s] and body rates [rad/s] (3 each), the disturbance force, wind plus gust, world [N] (3), the episode's relative parameter mismatch (mass, Ixx, Iyy, Izz, k_t, k_m, motor tau) |

    The envs' `privileged_dim` is the length of the privileged block (0 without it): an actor
    takes `obs[..., :-privileged_dim]`, a critic all of it (`agents.learned.policies`). Offsets:
    `quad_env.envs.layout` (`OBS_*`, `PRIV_*`, `FILTERED_DIM`). The envs' `sensor_entries`
    (bool, one per value) marks the values this step's sensor noise enters: the position,
    velocity and rate terms, raw, previewed and filtered (not the attitude, rotors, yaw terms,
    phase, actions, the privileged block or the moving average, whose noise is a fourteenth
    of the position's): for regularisers that should act along the noise only.

    Filtered observation (`quad_env.envs.estimate`): per world axis a steady-state Kalman
    filter with states position p, velocity v and disturbance acceleration d. Prediction over
    a step: acceleration u + d, u the mean of the nominal model's thrust acceleration at the
    step's two observations (R e_z k_t sum w^2 / m - g e_z, from the observed attitude and
    rotor speeds and the preset's k_t and m); correction by the steady gain for the profile's
    position and velocity noise (at least 1e-4), input noise 0.1 m/s^2 and a disturbance
    random walk of 0.1 m/s^2 per sqrt(s). d takes up mass and thrust mismatch, wind, gusts
    and drag. On the ground (below it, or under 5 cm on less than half the weight's thrust)
    the estimate stays on it at no downward speed and d is held. At a reset the estimate is
    the observation and d = 0. It reads nothing the observation does not hold, so a policy
    may use it (its accuracy under the perturbed profile: `docs/training.md`).

    ## Rewards
    reward = position + velocity + heading + alive + rates + effort + terminal, each in
    `info["reward_<name>"]`:
    position = (exp(-|e_p| / 0.25 m) + exp(-|e_p| / 0.05 m)) / 2, velocity = 0.3 exp(-|e_v| / 0.5 m/s),
    heading = 0.2 exp(-|e_yaw| / 0.07 rad) + 0.2 (1 - |e_yaw| / pi) (e_yaw in [-pi, pi]; v0 and
    `heading_reward="cosine"`: + 0.1 (1 + cos e_yaw), which has no gradient at 180 deg), alive = 0.2, rates = -min(0.02 |omega|^2, 0.05),
    effort = -min(0.05 mean(a^2), 0.05) (a relative to hover), terminal = -10 on a crash,
    takeoff = -w max(1 - min_i w_i^2 / (1.2 w_hover^2), 0) (Maneuver, `takeoff_weight` w,
    default 0: off; zero once every rotor gives 1.2 times its share of the nominal weight) on
    the pad before the first climb above 0.2 m, until the first line begins: the ground holds
    the vehicle, so no other term changes with the rotor speeds there (a slope for learners
    that need one to lift off), flare = -w min((e_vz / 0.01 m/s)^2, 1) (Maneuver,
    `flare_weight` w, default 0: off; e_vz the vertical velocity error) after the climb while
    the reference is below 5 cm: the landing's quality is the vertical speed at one instant,
    this pays for holding it low at every step of the flare (a large w makes crashing pay),
    flare_height = -w min((e_z / 0.01 m)^2, 1) (Maneuver, `flare_height_weight` w, default 0:
    off; e_z the height error) in the same zone: with the flare term alone a policy may hover
    above the descending reference;
    Maneuver: on landing + ramp x q x 1.9 x (steps from max(t, 37 s) to 60 s), q =
    exp(-k max(v_td - 0.005, 0) / 0.01) exp(-d_pad / 0.2) (`landing_sharpness` k, a training
    option, default 1), ramp = clip(1 - (37 s - t) / 2 s, 0, 1):
    landing softly is worth as much as flying on, and landing ahead of the reference's
    touchdown (37 s) pays less, nothing from 2 s early; with `landing_window_s` w (a training
    option, default 0, at most the 10 s flare) 37 s - w takes the place of 37 s in both: a
    soft touchdown anywhere in the last w seconds of the flare earns the full bonus. Every
    non-terminal step is worth at least 0.1, so crashing early never pays.
    The weights are keyword arguments (Gymnasium's `*_weight` convention), defaults as above:
    `position_weight` 1, `velocity_weight` 0.3, `heading_weight` 0.4, `alive_weight` 0.2,
    `rate_weight` 0.02, `effort_weight` 0.05 (the caps 0.05 stay), `crash_penalty` 10,
    `takeoff_weight` 0, `flare_weight` 0, `flare_height_weight` 0; the
    landing bonus pays the best step of the weights given. `set_reward_weights(**w)` changes
    them from the next step on (a training curriculum).

    ## Starting State
    Hover: at rest at (0, 0, 1), yaw 0, rotors at hover speed. Circle: at rest at (2, 0, 1)
    facing +y. Maneuver: at rest on the ground at the origin, rotors stopped. With
    `start_spread` s > 0 (profile `perturbed`: 1) airborne starts are offset uniformly by
    +/-0.2 s m in position, +/-0.2 s m/s in velocity, +/-10 s deg roll and pitch, +/-15 s deg
    yaw, +/-0.3 s rad/s body rates. `random_start_time=True` starts at a uniformly drawn time
    of the reference on the control grid (Maneuver: its 37 s; Circle: the lead-in and one lap):
    the training curriculum; a share f in [0, 1] instead starts that share of the episodes so
    and the others at t = 0 (True is 1, False 0); `start_time_min` t draws the random times
    from [t, span) instead (practice on the late phases). (The reference is tabulated per control
    step; times are k dt.) A Maneuver episode started after the reference's takeoff (2.1 s)
    counts as having climbed, so its touchdown lands; an airborne start drawn below the ground
    starts as far above it.
    Training starts: `start_ranges` replaces the half-widths above at s = 1 (keys `pos_m`,
    `vel_mps`, `tilt_deg` (roll and pitch each), `rate_radps`, `yaw_deg`); with
    `guided_start_fraction` f, a fraction f of the episodes starts on the reference itself
    (its position, velocity and yaw, level, no rates).

    ## Episode End
    Terminated: crash (ground contact for Hover and Circle; Maneuver: touchdown faster than
    0.5 m/s or tilted beyond 30 deg), tilt beyond 60 deg, leaving the flight volume
    (Hover/Circle |x|, |y| <= 6 m; Maneuver -3 .. 8 m; z <= 5 m) or, with `max_pos_err` d,
    a position error beyond d [m], with `max_yaw_err_deg` h a heading error beyond h [deg]
    (training options: each ends the episode as a crash), non-finite state; Maneuver: landed
    (touchdown after climbing above 0.2 m, or from a start after the reference's takeoff). Truncated: the registered time limit at
    50 Hz: Hover 6000 steps (120 s), Circle 3250 (65 s), Maneuver 3000 (60 s); pass
    `max_episode_steps` to `gymnasium.make` to change it (also when changing `control_hz`).
    Every step's info carries the running episode summary, `info["is_success"]` (success if
    the episode ended now) and pos_rmse, max_pos_err, max_heading_err_deg, energy_wh,
    battery_fraction, has_touchdown, touchdown_speed_final, episode_return, episode_steps (numpy
    scalars): read it at the step that ends the episode. Stepping after `terminated` raises
    `gymnasium.error.ResetNeeded`. `reset(seed, options)` takes no options (the vector env:
    `reset_mask`); an unknown key raises ValueError.

    ## Arguments
    | argument | default | meaning |
    |---|---|---|
    | vehicle | "ae352" | preset name (`quad_env.vehicles.names()`) |
    | profile | "nominal" | "nominal" or "perturbed" (`quad_env.envs.profiles`) |
    | profile_overrides | None | dict of Profile fields to change, e.g. {"wind_mean_n": 0.3} |
    | control_hz | 50 | control rate [Hz] |
    | substeps | 1 | RK4 substeps per control step (see the version history) |
    | integrator | "rk4" | "rk4", "report" or "euler" |
    | action_type | "normalized" | or "rotor_speed" (rad/s) |
    | start_spread | profile's | scale of the random start offsets, 0 to 10 |
    | random_start_time | False | start at a random time of the reference (or that share of the episodes) |
    | start_time_min | 0 | earliest random start time [s] (with random_start_time) |
    | start_ranges | None | start offset half-widths replacing the task's (Starting State) |
    | guided_start_fraction | 0 | share of episodes that start on the reference |
    | max_pos_err | None | terminate beyond this position error [m] |
    | max_yaw_err_deg | None | terminate beyond this heading error [deg], (0, 180] |
    | action_history | 0 | append the last k actions to the observation |
    | progress_obs | False | append the phase's progress (Maneuver) |
    | filtered_obs | False | append the filtered block (a state estimate) |
    | privileged_obs | False | append the privileged block (for critics) |
    | position_weight ... flare_height_weight | see Rewards | the reward's weights |
    | heading_reward | "linear" | the broad heading term: "linear" (v1) or "cosine" (v0) |
    | landing_window_s | 0 | Maneuver: the full landing bonus from this long before the reference's touchdown [s] |
    | landing_sharpness | 1 | Maneuver: k in the landing quality's speed term (Rewards) |
    | render_mode | None | "rgb_array" (frames, `quad_env.envs.rendering`) or "human" (live rerun viewer) |
    | render_size | (640, 480) | frame width and height [pixels] |

    ## Contracts
    Every argument, action and profile override works (equal to its clipped or converted
    equivalent) or raises ValueError/TypeError naming it before any state changes; buffers that
    would not fit raise MemoryError at once; memory is bounded by N and the episode length; the
    same seed gives the same bits on every path (fresh or cached compile, any N or thread count).

    ## Version History
    - v1: the heading reward's broad term is 0.2 (1 - |e_yaw| / pi), linear in the yaw error,
      instead of 0.1 (1 + cos e_yaw): its gradient is the same at every error, where the
      cosine's vanishes at 180 deg (a PPO Circle policy flew the lap nose-backwards there).
      Equal at e_yaw = 0 and 180 deg. The -v0 ids stay registered with their reward
      (`heading_reward="cosine"`); the scripts (train, evaluate, sweep) take -v1 ids only and
      name the -v1 id when given a -v0 one. Changes within v1: a vehicle resting on the
      ground keeps its place and attitude (it had crept under uneven rotor commands: the
      Maneuver's pad only); `takeoff_weight`, `flare_weight` and `flare_height_weight`, off
      by default, and `info["reward_takeoff"]`, `info["reward_flare"]`,
      `info["reward_flare_height"]`; the `sensor_entries` attribute; `start_time_min`;
      `progress_obs`; `landing_window_s` and `landing_sharpness` (training options, the
      reward unchanged at their defaults); random start times: a Maneuver start after the
      takeoff has climbed (its touchdown lands; it had sat on the pad through the flare), and
      no airborne start is put on the ground.
    - v0: initial release. Changes within v0, one line each (details in `CHANGELOG.md`):
      - the Maneuver's landing bonus counts from the reference's touchdown and fades out for
        earlier touchdowns; its quality is exp(-max(v_td - v_ok, 0) / v_max) exp(-d_pad / 0.2)
      - random start times lie on the control grid; the effort term uses the clipped action
      - default `substeps` 2 -> 1 (within 1.5e-7 m of 8 substeps over a nominal Maneuver)
      - the Maneuver reference's landing flare 4 mm/s from 2 cm -> 1 mm/s from 1 cm (touchdown
        at 37 s instead of 32 s)
      - dynamics in SIMD lanes, strict arithmetic; our own atan2; the action map w_h + a s:
        trajectories changed in the last bits
      - strict arithmetic in the env step too (last bits); `render_mode` "rgb_array" and
        "human"; info values are numpy scalars; stepping after termination raises ResetNeeded;
        `reset(options=...)` rejects unknown keys
      - vector env: autoreset modes (default NEXT_STEP, was same-step only), the episode
        summary in every step's info, `final_info` as SyncVectorEnv, `num_threads`
      - the heading reward's peaked term is sharper, exp(-|e_yaw| / 0.07 rad) (was 0.35): a
        10 deg yaw offset cost PPO Hover policies little, and failed their 5 deg bound
      - training options, off by default (the defaults are the same env, bit for bit):
        `action_history`, `privileged_obs`, `start_ranges`, `guided_start_fraction`,
        `max_pos_err`, the reward weights and `set_reward_weights`; later `max_yaw_err_deg`,
        `filtered_obs` and a share for `random_start_time`
"""


def _rows_of(a: np.ndarray) -> np.ndarray:
    """(m, D) array -> (m,) object array of its rows (views of `a`)."""
    out = np.empty(a.shape[0], dtype=object)
    out[:] = list(a)
    return out


def check_options(options, allowed: tuple[str, ...]) -> dict:
    """reset's options as a dict; ValueError naming an unknown key, TypeError for a non-dict."""
    if options is None:
        return {}
    if not isinstance(options, dict):
        raise TypeError(f"options must be a dict or None, got {type(options).__name__}")
    unknown = sorted(set(options) - set(allowed), key=str)
    if unknown:
        raise ValueError(f"unknown reset option(s) {unknown}; this env accepts "
                         f"{list(allowed) if allowed else 'none'}")
    return options


def check_render_mode(render_mode, offered: list[str]) -> str | None:
    if render_mode is not None and render_mode not in offered:
        raise ValueError(f"render_mode {render_mode!r} is not supported; expected one of "
                         f"{offered} or None")
    if render_mode == "human":  # the live viewer is rerun's
        require("rerun", "render_mode='human'")
    return render_mode


class QuadEnv(gym.Env):
    __doc__ = "A quadrotor task driven by rotor speeds (single environment).\n" + ENV_DOC

    metadata = {"render_modes": ["rgb_array", "human"], "render_fps": 50}

    def __init__(self, task: str = "hover", render_mode: str | None = None,
                 render_size: tuple[int, int] = (640, 480), **kwargs):
        self.render_mode = check_render_mode(render_mode, self.metadata["render_modes"])
        self.task_name = task
        self.kwargs = dict(kwargs)
        self.core = QuadCore(task, 1, **kwargs)
        self.privileged_dim = self.core.privileged_dim  # the observation's last values
        self.sensor_entries = self.core.sensor_entries()
        lo, hi = self.core.action_bounds()
        self.action_space = gym.spaces.Box(np.float32(lo), np.float32(hi), (4,), np.float32)
        low = self.core.obs_low()
        self.observation_space = gym.spaces.Box(low, -low, dtype=np.float32)
        self.metadata = {**self.metadata, "render_fps": int(round(1.0 / self.core.dt))}
        self._ended = False  # terminated: step again only after reset
        self._view = None
        if self.render_mode is not None:
            from .rendering import EpisodeView

            self._view = EpisodeView(self.core, 0, self.render_mode, render_size)

    def reset(self, *, seed: int | None = None, options: dict | None = None):
        check_options(options, ())
        super().reset(seed=seed)
        if seed is not None or not hasattr(self, "_seeded"):
            self.core.set_rngs([self.np_random])
            self._seeded = True
        obs = self.core.restart(np.ones(1, dtype=bool))[0]
        self._ended = False
        if self._view is not None:
            self._view.restart()
        return obs, {"t": self.core.t[0].copy()}

    def step(self, action):
        if self._ended:
            raise ResetNeeded("the episode has ended (terminated); call reset() before step()")
        shape = action.shape if type(action) is np.ndarray else np.shape(action)
        if shape != (4,):
            raise ValueError(f"action must have shape (4,), got {shape}")
        obs, reward, self._ended, info = self.core.step_single(action)
        # The running episode summary rides along every step: the env cannot see the TimeLimit
        # around it, so whichever step ends the episode carries is_success and the metrics.
        if self._view is not None:
            self._view.advance(restarted=False)
        return obs, reward, self._ended, False, info

    def set_reward_weights(self, **weights) -> None:
        """Change reward weights from the next step on (`QuadCore.set_reward_weights`)."""
        self.core.set_reward_weights(**weights)

    def render(self):
        if self._view is None:
            return None
        return self._view.render()

    def close(self):
        if self._view is not None:
            self._view.close()
            self._view = None


_MASKS = tuple("_" + k for k in INFO_KEYS)  # gymnasium's vector info masks
_MODES = {m.name.lower(): m for m in AutoresetMode} | {m.value.lower(): m for m in AutoresetMode}
_KERNEL_MODE = {AutoresetMode.NEXT_STEP: kernels.NEXT_STEP,
                AutoresetMode.SAME_STEP: kernels.SAME_STEP,
                AutoresetMode.DISABLED: kernels.NO_RESET}


def check_autoreset_mode(mode) -> AutoresetMode:
    """An AutoresetMode from itself or its name or value, any case ("next_step", "NextStep")."""
    if isinstance(mode, AutoresetMode):
        return mode
    if isinstance(mode, str) and mode.strip().lower() in _MODES:
        return _MODES[mode.strip().lower()]
    raise ValueError(f"autoreset_mode must be a gymnasium.vector.AutoresetMode or one of "
                     f"{[m.name for m in AutoresetMode]}, got {mode!r}")


class QuadVectorEnv(VectorEnv):
    __doc__ = ("N quadrotors in one batched simulation (a native gymnasium VectorEnv; the step "
               "is compiled and runs large batches on several threads).\n\n" + """
    Sub-env i seeded `seed + i` equals a single `QuadEnv` seeded `seed + i`, step by step, in
    every autoreset mode (`gymnasium.vector.SyncVectorEnv` of single envs is the reference):

    - `NEXT_STEP` (default, Gymnasium's): the step that ends an episode returns its last
      observation and info; the next step resets that sub-env instead of stepping it (its
      action is ignored; reward 0, not terminated or truncated, info: the reset's "t" only,
      the other keys' masks False).
    - `SAME_STEP`: a finished sub-env restarts within the step; its new first observation is in
      the batch, the finished episode's last observation in `infos["final_obs"]` (object array)
      and its info in `infos["final_info"]` (a dict of arrays with `_key` masks), with masks
      `infos["_final_obs"]`, `infos["_final_info"]`; also its last simulator state (17 values,
      `quad_env.dynamics.layout`) in row i of `infos["final_state"]` (zero elsewhere). At the
      top level such a sub-env carries the reset's "t"; the other keys' masks are False.
    - `DISABLED`: nothing restarts by itself; `reset(options={"reset_mask": mask})` resets
      the sub-envs in `mask` (a bool array of shape (N,)); stepping a finished one raises.

    infos are dicts of (N,) numpy arrays with `_key` masks; values where a mask is False are
    unspecified. Truncated is set at the time limit even where terminated is too, as
    gymnasium's TimeLimit does. `render()` returns a tuple of (H, W, 3) frames, one per
    sub-env in `render_envs`.

    Extra arguments: `num_envs`, `max_episode_steps`, `autoreset_mode` (an AutoresetMode or its
    name), `num_threads` (default: the CPUs this process may use, `quad_env.threads`),
    `render_mode` (None or "rgb_array"), `render_size`, `render_envs` (default (0,)).
""" + ENV_DOC)

    metadata = {"autoreset_mode": AutoresetMode.NEXT_STEP, "render_modes": ["rgb_array"],
                "render_fps": 50}

    def __init__(self, task: str = "hover", num_envs: int = 1, max_episode_steps: int | None = None,
                 render_mode: str | None = None, autoreset_mode=AutoresetMode.NEXT_STEP,
                 render_size: tuple[int, int] = (640, 480), render_envs=(0,), **kwargs):
        if isinstance(num_envs, bool) or not isinstance(num_envs, int | np.integer):
            raise TypeError(f"num_envs must be a positive integer, got {num_envs!r}")
        if num_envs < 1:
            raise ValueError(f"num_envs must be >= 1, got {num_envs!r}")
        self.render_mode = check_render_mode(render_mode, self.metadata["render_modes"])
        self.autoreset_mode = check_autoreset_mode(autoreset_mode)
        self.num_envs = int(num_envs)
        self.task_name = task
        self.kwargs = dict(kwargs)
        self.core = QuadCore(task, self.num_envs, **kwargs)
        self.privileged_dim = self.core.privileged_dim  # the observation's last values
        self.sensor_entries = self.core.sensor_entries()
        self.max_episode_steps = max_episode_steps
        self.core.set_time_limit(max_episode_steps)
        self.metadata = {**self.metadata, "autoreset_mode": self.autoreset_mode,
                         "render_fps": int(round(1.0 / self.core.dt))}
        lo, hi = self.core.action_bounds()
        self.single_action_space = gym.spaces.Box(np.float32(lo), np.float32(hi), (4,),
                                                  np.float32)
        low = self.core.obs_low()
        self.single_observation_space = gym.spaces.Box(low, -low, dtype=np.float32)
        self.action_space = batch_space(self.single_action_space, self.num_envs)
        self.observation_space = batch_space(self.single_observation_space, self.num_envs)
        self._seeded = False
        self._needs_reset = True  # step only after the first reset
        self._resetting = np.zeros(self.num_envs, dtype=bool)  # NEXT_STEP: reset at this step
        self._ended = np.zeros(self.num_envs, dtype=bool)  # DISABLED: waiting for reset_mask
        self._obs = None
        self._all = np.ones(self.num_envs, dtype=bool)
        self._views = []
        if self.render_mode is not None:
            from .rendering import EpisodeView

            idx = [int(i) for i in np.atleast_1d(render_envs)]
            bad = [i for i in idx if not 0 <= i < self.num_envs]
            if bad or not idx:
                raise ValueError(f"render_envs must be sub-env indices in [0, {self.num_envs}), "
                                 f"got {render_envs!r}")
            self._views = [EpisodeView(self.core, i, self.render_mode, render_size)
                           for i in idx]

    def _seed(self, seed, mask: np.ndarray) -> None:
        """One Generator per sub-env in `mask`, as SyncVectorEnv seeds them (seed + i)."""
        if isinstance(seed, bool) or not (seed is None or isinstance(seed, int | np.integer)
                                          or isinstance(seed, list | tuple)):
            raise TypeError(f"seed must be None, an int or a list of {self.num_envs} ints or "
                            f"None, got {seed!r}")
        if seed is None or isinstance(seed, int | np.integer):
            seeds = [None if seed is None else int(seed) + i for i in range(self.num_envs)]
        else:
            seeds = list(seed)
            if len(seeds) != self.num_envs:
                raise ValueError(f"need {self.num_envs} seeds, got {len(seeds)}")
            for s in seeds:
                if s is not None and (isinstance(s, bool) or not isinstance(s, int | np.integer)):
                    raise TypeError(f"seeds must be ints or None, got {s!r} in {seed!r}")
        if all(s is None for s in seeds) and self._seeded:
            return
        rngs = list(self.core.rngs) or [None] * self.num_envs
        for i in np.flatnonzero(mask):
            if seeds[i] is not None or not self._seeded:
                rngs[i] = seeding.np_random(seeds[i])[0]
        self.core.set_rngs(rngs, mask)
        self._seeded = True

    def reset(self, *, seed=None, options=None):
        options = check_options(options, ("reset_mask",))
        mask = self._all
        if "reset_mask" in options:
            mask = options["reset_mask"]
            if not isinstance(mask, np.ndarray) or mask.dtype != np.bool_:
                raise TypeError(f"options['reset_mask'] must be a numpy bool array, got "
                                f"{type(mask).__name__} {getattr(mask, 'dtype', '')}")
            if mask.shape != (self.num_envs,):
                raise ValueError(f"options['reset_mask'] must have shape ({self.num_envs},), "
                                 f"got {mask.shape}")
            if not mask.any():
                raise ValueError("options['reset_mask'] must select at least one sub-env")
            if self._needs_reset and not mask.all():
                raise ResetNeeded("the first reset must reset every sub-env (no reset_mask)")
        self._seed(seed, mask)
        obs = self.core.restart(mask, None if self._obs is None else self._obs.copy())
        self._resetting[mask] = False
        self._ended[mask] = False
        self._needs_reset = False
        self._obs = obs
        for view in self._views:
            if mask[view.i]:
                view.restart()
        return obs, {"t": self.core.t, "_t": mask.copy()}

    def step(self, actions):
        if self._needs_reset:
            raise ResetNeeded("call reset() before step()")
        mode = self.autoreset_mode
        if mode == AutoresetMode.DISABLED and self._ended.any():
            idx = np.flatnonzero(self._ended)
            raise ResetNeeded(f"sub-env(s) {idx[:8].tolist()}{' ...' if len(idx) > 8 else ''} "
                              "ended; with autoreset_mode DISABLED, reset them first: "
                              "reset(options={'reset_mask': mask})")
        core = self.core
        res = core.step(actions, _KERNEL_MODE[mode], resetting=self._resetting)
        obs, terminated, truncated = res.obs, res.terminated, res.truncated
        done = terminated | truncated
        infos = core.info_dict(res.info, res.counts, res.flags)
        reset_now = self._resetting
        if mode == AutoresetMode.NEXT_STEP:
            self._resetting = done
            if reset_now.any():
                infos.update(dict.fromkeys(_MASKS, ~reset_now))
                infos["_t"] = self._all.copy()
            else:
                infos.update(dict.fromkeys(_MASKS, self._all.copy()))
        elif mode == AutoresetMode.SAME_STEP and done.any():
            final = dict(infos)
            final.update(dict.fromkeys(_MASKS, done))
            infos["t"] = np.where(done, core.t, infos["t"])  # the new episode's, as a reset's
            infos.update(dict.fromkeys(_MASKS, ~done))
            infos["_t"] = self._all.copy()
            idx = np.flatnonzero(done)
            final_obs = np.empty(self.num_envs, dtype=object)
            final_obs[idx] = _rows_of(res.final_obs[idx].copy())
            infos["final_obs"], infos["_final_obs"] = final_obs, done
            infos["final_info"], infos["_final_info"] = final, done
            # the simulator state at the end (for logging and recording, not for agents)
            infos["final_state"], infos["_final_state"] = res.final_state, done
        else:
            infos.update(dict.fromkeys(_MASKS, self._all.copy()))
            if mode == AutoresetMode.DISABLED:
                self._ended |= done
        self._obs = obs
        if self._views:
            restarted = {AutoresetMode.NEXT_STEP: reset_now, AutoresetMode.SAME_STEP: done}.get(
                mode, np.zeros_like(done))
            for view in self._views:
                view.advance(restarted=bool(restarted[view.i]))
        return obs, res.reward, terminated, truncated, infos

    def set_reward_weights(self, **weights) -> None:
        """Change reward weights of every sub-env from the next step on (a curriculum)."""
        self.core.set_reward_weights(**weights)

    def render(self):
        if not self._views:
            return None
        return tuple(view.render() for view in self._views)

    def close_extras(self, **kwargs):
        for view in self._views:
            view.close()
        self._views = []
