"""Gymnasium environments: `QuadEnv` (single) and `QuadVectorEnv` (natively batched)."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
from gymnasium.vector import AutoresetMode, VectorEnv
from gymnasium.utils import seeding
from gymnasium.vector.utils import batch_space

from .core import QuadCore
from .layout import STEP_KEYS, SUMMARY_KEYS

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

    Hover: 30 values; Circle: 46; Maneuver: 62.

    ## Rewards
    reward = position + velocity + heading + alive + rates + effort + terminal, each in
    `info["reward_<name>"]`:
    position = (exp(-|e_p| / 0.25 m) + exp(-|e_p| / 0.05 m)) / 2, velocity = 0.3 exp(-|e_v| / 0.5 m/s),
    heading = 0.2 exp(-|e_yaw| / 0.35 rad) + 0.1 (1 + cos e_yaw), alive = 0.2, rates = -min(0.02 |omega|^2, 0.05),
    effort = -min(0.05 mean(a^2), 0.05) (a relative to hover), terminal = -10 on a crash;
    Maneuver: on landing + ramp x q x 1.9 x (steps from max(t, 37 s) to 60 s), q =
    exp(-max(v_td - 0.005, 0) / 0.01) exp(-d_pad / 0.2), ramp = clip(1 - (37 s - t) / 2 s, 0, 1):
    landing softly is worth as much as flying on, and landing ahead of the reference's
    touchdown (37 s) pays less, nothing from 2 s early. Every non-terminal step is worth at
    least 0.1, so crashing early never pays.

    ## Starting State
    Hover: at rest at (0, 0, 1), yaw 0, rotors at hover speed. Circle: at rest at (2, 0, 1)
    facing +y. Maneuver: at rest on the ground at the origin, rotors stopped. With
    `start_spread` s > 0 (profile `perturbed`: 1) airborne starts are offset uniformly by
    +/-0.2 s m in position, +/-0.2 s m/s in velocity, +/-10 s deg roll and pitch, +/-15 s deg
    yaw, +/-0.3 s rad/s body rates. `random_start_time=True` starts at a uniformly drawn time
    of the reference on the control grid (Maneuver: its 37 s; Circle: the lead-in and one lap):
    the training curriculum. (The reference is tabulated per control step; times are k dt.)

    ## Episode End
    Terminated: crash (ground contact for Hover and Circle; Maneuver: touchdown faster than
    0.5 m/s or tilted beyond 30 deg), tilt beyond 60 deg, leaving the flight volume
    (Hover/Circle |x|, |y| <= 6 m; Maneuver -3 .. 8 m; z <= 5 m), non-finite state; Maneuver:
    landed (touchdown after climbing above 0.2 m). Truncated: the registered time limit at
    50 Hz: Hover 6000 steps (120 s), Circle 3250 (65 s), Maneuver 3000 (60 s); pass
    `max_episode_steps` to `gymnasium.make` to change it (also when changing `control_hz`).
    Every step's info carries the running episode summary, `info["is_success"]` (success if
    the episode ended now) and pos_rmse, max_pos_err, max_heading_err_deg, energy_wh,
    battery_fraction, has_touchdown, touchdown_speed_final, episode_return, episode_steps: read
    it at the
    step that ends the episode (the vector env adds them only for the finished sub-envs).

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
    | start_spread | profile's | scale of the random start offsets |
    | random_start_time | False | start at a random time of the reference |

    ## Version History
    - v0: initial release. Changed before the first Maneuver policy that succeeds: the landing
      bonus counted from the touchdown time itself, which paid for landing early (it now counts
      from the reference's touchdown and fades out for earlier touchdowns), and its
      quality was exp(-max(v_td - 0.01, 0) / 0.05). Random start times lie on the control
      grid; the effort term uses the clipped action. The default `substeps` went from 2 to 1:
      measured with the feedback baseline, one RK4 step per 20 ms stays within 1.5e-7 m of 8
      substeps over a whole nominal Maneuver (2 substeps: 9e-9 m), and the second substep
      cost a third of the env step (the shipped policies, trained with 2, were re-evaluated).
      The Maneuver reference's landing flare went from 4 mm/s (from 2 cm) to 1 mm/s (from
      1 cm), so the reference touches down at 37 s instead of 32 s: the touchdown happens when
      the height first reaches zero, more often during a downward fluctuation of the vertical
      speed, so a slower mean descent leaves more touchdowns within 1 cm/s (measured with the
      feedback baseline in `perturbed`, 150 episodes: 55 % -> 74 %; the Maneuver policies
      were retrained). The dynamics moved to SIMD lanes with strict IEEE arithmetic
      (2026-12-17): trajectories changed in the last bits only (the main job's table moved by
      one printed digit, an energy of 0.614 -> 0.615 Wh). The yaw error's atan2 became the
      package's own (within one unit in the last place of libm's) and the action map one line
      through hover speed per sign, w_h + a s with s = w_h or omega_max - w_h (2026-12-18):
      last bits again; the main job's table did not move.
"""


def _rows_of(a: np.ndarray) -> np.ndarray:
    """(m, D) array -> (m,) object array of its rows (views of `a`). Assigning a list to an
    object array stores its items as they are (measured for 1 and 30 rows: 3.8 and 8.6 us;
    np.frompyfunc 6.7 and 15 us; a Python loop 2.1 and 11 us)."""
    out = np.empty(a.shape[0], dtype=object)
    out[:] = list(a)
    return out


class QuadEnv(gym.Env):
    __doc__ = "A quadrotor task driven by rotor speeds (single environment).\n" + ENV_DOC

    metadata = {"render_modes": [], "render_fps": 50}

    def __init__(self, task: str = "hover", render_mode=None, **kwargs):
        if render_mode is not None:
            raise ValueError(f"render_mode {render_mode!r} is not supported; record episodes "
                             "with quad_env's rerun wrapper instead")
        self.task_name = task
        self.kwargs = dict(kwargs)
        self.core = QuadCore(task, 1, **kwargs)
        lo, hi = self.core.action_bounds()
        self.action_space = gym.spaces.Box(np.float32(lo), np.float32(hi), (4,), np.float32)
        low = self.core.obs_low()
        self.observation_space = gym.spaces.Box(low, -low, dtype=np.float32)
        self.metadata = {**self.metadata, "render_fps": int(round(1.0 / self.core.dt))}

    def reset(self, *, seed: int | None = None, options: dict | None = None):
        super().reset(seed=seed)
        if seed is not None or not hasattr(self, "_seeded"):
            self.core.set_rngs([self.np_random])
            self._seeded = True
        obs = self.core.restart(np.ones(1, dtype=bool))[0]
        return obs, {"t": float(self.core.t[0])}

    def step(self, action):
        # the core's own output arrays (fresh=False), copied out below
        obs, (reward, terminated, _, info, counts, flags), _ = self.core._advance(
            action, fresh=False)
        # The running episode summary rides along every step: the env cannot see the TimeLimit
        # around it, so whichever step ends the episode carries is_success and the metrics.
        return (obs[0], float(reward[0]), bool(terminated[0]), False,
                self.core.info_row(info, counts, flags, 0))


_STEP_MASKS = tuple("_" + k for k in STEP_KEYS)  # gymnasium's vector info masks
_SUMMARY_MASKS = tuple("_" + k for k in SUMMARY_KEYS)


class QuadVectorEnv(VectorEnv):
    __doc__ = ("N quadrotors in one batched simulation (native gymnasium VectorEnv, same-step "
               "autoreset, done inside the compiled step).\n\n    Sub-env i seeded `seed + i` "
               "equals a single `QuadEnv` seeded `seed + i`. infos are dicts of arrays with "
               "`_key` masks; a finished sub-env's last observation is in infos['final_obs'] "
               "(object array, mask '_final_obs'), its last simulator state (17 values, "
               "`quad_env.dynamics.layout`) in row i of the (N, 17) infos['final_state'] (for "
               "logs and recordings) and its episode summary (is_success, metrics) in the same "
               "step's infos. Truncated is set at the time limit even where terminated is too, "
               "as gymnasium's TimeLimit does.\n" + ENV_DOC)

    metadata = {"autoreset_mode": AutoresetMode.SAME_STEP, "render_modes": []}

    def __init__(self, task: str = "hover", num_envs: int = 1, max_episode_steps: int | None = None,
                 render_mode=None, **kwargs):
        if render_mode is not None:
            raise ValueError(f"render_mode {render_mode!r} is not supported")
        if int(num_envs) < 1:
            raise ValueError(f"num_envs must be >= 1, got {num_envs!r}")
        self.num_envs = int(num_envs)
        self.task_name = task
        self.kwargs = dict(kwargs)
        self.core = QuadCore(task, self.num_envs, **kwargs)
        self.max_episode_steps = max_episode_steps
        self.core.set_time_limit(max_episode_steps, summary_every_step=False)
        lo, hi = self.core.action_bounds()
        self.single_action_space = gym.spaces.Box(np.float32(lo), np.float32(hi), (4,),
                                                  np.float32)
        low = self.core.obs_low()
        self.single_observation_space = gym.spaces.Box(low, -low, dtype=np.float32)
        self.action_space = batch_space(self.single_action_space, self.num_envs)
        self.observation_space = batch_space(self.single_observation_space, self.num_envs)
        self._seeded = False

    def reset(self, *, seed=None, options=None):
        if seed is not None or not self._seeded:
            if isinstance(seed, int | np.integer) or seed is None:
                seeds = [None if seed is None else int(seed) + i for i in range(self.num_envs)]
            else:
                seeds = list(seed)
                if len(seeds) != self.num_envs:
                    raise ValueError(f"need {self.num_envs} seeds, got {len(seeds)}")
            self.core.set_rngs([seeding.np_random(s)[0] for s in seeds])
            self._seeded = True
        obs = self.core.restart(np.ones(self.num_envs, dtype=bool))
        return obs, {"t": self.core.t.copy(), "_t": np.ones(self.num_envs, dtype=bool)}

    def step(self, actions):
        core = self.core
        # finished sub-envs restart inside the compiled step (same-step autoreset)
        res = core.step(actions, autoreset=True)
        obs, terminated, truncated = res.obs, res.terminated, res.truncated
        done = terminated | truncated
        infos = core.info_dict(res)
        infos.update(dict.fromkeys(_STEP_MASKS, np.ones(self.num_envs, dtype=bool)))
        if done.any():
            idx = np.flatnonzero(done)
            infos.update(core.info_dict(res, summary=True))  # zero where no episode ended
            infos.update(dict.fromkeys(_SUMMARY_MASKS, done))
            # gymnasium's final_obs: an object array of per-row copies (rows of final_obs[idx])
            final = np.empty(self.num_envs, dtype=object)
            final[idx] = _rows_of(res.final_obs[idx])
            infos["final_obs"] = final
            infos["_final_obs"] = done
            # The simulator state at the end (for logging and recording, not for agents): an
            # (N, 17) array, zero where no episode ended, as gymnasium batches array infos.
            infos["final_state"] = res.final_state
            infos["_final_state"] = done
            if res.pending.any():  # their buffered draws ran out: refilled, then restarted
                core.restart(res.pending, obs)
        return obs, res.reward, terminated, truncated, infos

    def close_extras(self, **kwargs):
        pass
