"""The batched simulation behind every environment: N vehicles, one task, one profile.

`QuadCore` does everything an env step needs for all N vehicles at once (action map, noise,
dynamics, reference, observation, reward, termination, metrics). The single env is a core with
N = 1, the vector env a core with N = num_envs: one code path. Randomness comes from one
Generator per vehicle (`rngs[i]`), so vehicle i of a vector env seeded `s` draws exactly what a
single env seeded `s + i` draws.
"""

from __future__ import annotations

import numpy as np

from .. import dynamics, energy, vehicles
from ..dynamics.layout import OMEGA, POS, QUAT, ROTOR, VEL
from ..rotations import euler_zyx_to_quat, quat_to_rotmat
from ..tasks.tasks import TASKS, StepView, Task, wrap_angle
from .profiles import Profile, resolve

# Reward weights (per step): every term is bounded so that a step of flight is always worth
# more than zero and crashing early never pays (docs in the env docstring).
# position: a broad term (a gradient from far away) and a sharp one (precision pays)
W_POS, SCALE_POS, SCALE_POS_FINE = 1.0, 0.25, 0.05
W_VEL, SCALE_VEL = 0.3, 0.5  # exp(-|e_v| / 0.5 m/s)
# heading: half peaked (holding heading pays), half (1 + cos) / 2 (a gradient from any error)
W_HEAD, SCALE_YAW = 0.4, 0.35
W_ALIVE = 0.2
W_RATE, RATE_CAP = 0.02, 0.05  # -min(0.02 |omega|^2, 0.05)
W_EFFORT, EFFORT_CAP = 0.05, 0.05  # -min(0.05 mean(a_dev^2), 0.05)
CRASH_PENALTY = 10.0
R_MAX = W_POS + W_VEL + W_HEAD + W_ALIVE  # best possible step
REWARD_KEYS = ("position", "velocity", "heading", "alive", "rates", "effort", "terminal")

# The observation's recent mean position error: an exponential moving average with this time
# constant [s], so that a memoryless policy can learn to cancel steady offsets (wind, mass).
ERR_AVG_TAU = 2.0
# Observation bounds (the Box); values are clipped into them.
POS_ERR_MAX, VEL_MAX, RATE_MAX = 10.0, 20.0, 40.0
NOISE_BLOCK = 256  # per-vehicle noise is drawn in blocks of this many steps
# columns of a step's noise: gust 0:3, observed position 3:6, velocity 6:9, rates 9:12, rotors 12:16
NOISE_DIM = 16


class QuadCore:
    """N vehicles flying one task. See `quad_env.envs.quad_env.QuadEnv` for the spec."""

    def __init__(self, task: str | Task, n: int, *, vehicle="ae352", profile="nominal",
                 profile_overrides=None, control_hz: float = 50.0, substeps: int = 2,
                 integrator: str = "rk4", action_type: str = "normalized",
                 random_start_time: bool = False, start_spread: float | None = None):
        if isinstance(task, str):
            if task not in TASKS:
                raise ValueError(f"unknown task {task!r}; expected one of {sorted(TASKS)}")
            task = TASKS[task]()
        self.task = task
        self.n = int(n)
        self.params = vehicles.get(vehicle)
        self.profile: Profile = resolve(profile, profile_overrides)
        if not (np.isfinite(control_hz) and control_hz > 0):
            raise ValueError(f"control_hz must be a positive frequency [Hz], got {control_hz!r}")
        if action_type not in ("normalized", "rotor_speed"):
            raise ValueError(f"action_type must be 'normalized' or 'rotor_speed', got "
                             f"{action_type!r}")
        self.action_type = action_type
        self.dt = 1.0 / float(control_hz)
        self.random_start_time = bool(random_start_time)
        self.start_spread = self.profile.start_spread if start_spread is None else start_spread
        if not (np.isfinite(self.start_spread) and self.start_spread >= 0):
            raise ValueError(f"start_spread must be >= 0, got {start_spread!r}")
        self.stepper = dynamics.Stepper(self.params, self.n, self.dt, substeps=substeps,
                                        integrator=integrator, drag=self.profile.drag,
                                        ground=True)
        self.w_hover = self.params.hover_rotor_speed
        self.w_max = self.params.omega_max
        self._obs_lo = self.obs_low().astype(np.float64)
        self._obs_hi = -self._obs_lo
        self.obs_dim = len(self._obs_lo)
        n = self.n
        self.state = np.zeros((n, dynamics.STATE_DIM))
        self.t = np.zeros(n)
        self.steps = np.zeros(n, dtype=np.int64)
        self.rngs: list[np.random.Generator] = [np.random.default_rng(i) for i in range(n)]
        self.wind = np.zeros((n, 3))
        self.gust = np.zeros((n, 3))
        self.fext = np.zeros((n, 3))
        self.delay = np.zeros((self.profile.action_delay_steps + 1, n, 4))
        self.noise = np.zeros((n, NOISE_BLOCK, NOISE_DIM))
        self.noise_idx = np.full(n, NOISE_BLOCK)
        self.packed = dynamics.pack_params(self.params)
        self.packed_all = np.repeat(self.packed, n, axis=0)
        self.last_action = np.zeros((n, 4))
        self.err_avg = np.zeros((n, 3))  # moving average of the observed position error [m]
        self.err_decay = float(np.exp(-self.dt / ERR_AVG_TAU))
        if task.phase_obs:  # the reference at every phase boundary (targets in the observation)
            self._phase_ends = task.reference.sample(task.reference.starts)
        self._reset_metrics(np.ones(n, dtype=bool))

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
        """The action map. normalized: a in [-1, 1], piecewise linear and continuous with
        a = -1 -> 0, a = 0 -> hover speed, a = +1 -> omega_max (nominal vehicle). rotor_speed:
        the action is the command in rad/s. Out-of-range values act as the bound."""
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
        a = a.reshape(want)
        if not np.issubdtype(a.dtype, np.number):
            raise ValueError(f"action must be numeric, got dtype {a.dtype}")
        if not np.all(np.isfinite(a)):
            raise ValueError(f"action must be finite, got {a.tolist()}")
        return a

    # ---- reset -------------------------------------------------------------------------------
    def set_rngs(self, rngs: list[np.random.Generator]) -> None:
        """One Generator per vehicle; buffered per-step noise is discarded (drawn anew)."""
        if len(rngs) != self.n:
            raise ValueError(f"need {self.n} generators, got {len(rngs)}")
        self.rngs = list(rngs)
        self.noise_idx[:] = NOISE_BLOCK

    def _reset_metrics(self, mask):
        if not hasattr(self, "acc"):
            self.acc = self.task.new_checks(self.n)
            self.m_sq_err = np.zeros(self.n)
            self.m_max_err = np.zeros(self.n)
            self.m_max_head = np.zeros(self.n)
            self.m_energy = np.zeros(self.n)
            self.m_return = np.zeros(self.n)
            self.m_touchdown = np.full(self.n, np.nan)
            self.airborne = np.zeros(self.n, dtype=bool)
            self.landed = np.zeros(self.n, dtype=bool)
        fresh = self.task.new_checks(self.n)
        for k, v in fresh.items():
            self.acc[k][mask] = v[mask]
        for arr, val in ((self.m_sq_err, 0.0), (self.m_max_err, 0.0), (self.m_max_head, 0.0),
                         (self.m_energy, 0.0), (self.m_return, 0.0), (self.m_touchdown, np.nan),
                         (self.airborne, False), (self.landed, False)):
            arr[mask] = val

    def reset(self, mask: np.ndarray) -> None:
        """Draw new starts (and perturbations) for the vehicles in `mask`."""
        prof, task, spread = self.profile, self.task, self.start_spread
        for i in np.flatnonzero(mask):
            rng = self.rngs[i]
            span = task.reference.start_span
            t0 = rng.uniform(0.0, span) if self.random_start_time and span > 0 else 0.0
            ref = task.reference.sample(np.array([t0]))
            u = rng.uniform(-1.0, 1.0, 12) * spread
            s = np.zeros(dynamics.STATE_DIM)
            on_ground = task.start_on_ground and ref.pos[0, 2] <= 1e-9
            if on_ground:
                s[POS] = ref.pos[0]
                s[QUAT] = euler_zyx_to_quat(0.0, 0.0, ref.yaw[0] + u[5] * task.start_yaw_spread)[0]
                s[ROTOR] = 0.0
            else:
                s[POS] = ref.pos[0] + u[:3] * task.start_pos_spread
                s[VEL] = ref.vel[0] + u[6:9] * task.start_vel_spread
                s[QUAT] = euler_zyx_to_quat(u[3] * task.start_att_spread,
                                            u[4] * task.start_att_spread,
                                            ref.yaw[0] + u[5] * task.start_yaw_spread)[0]
                s[OMEGA] = u[9:12] * task.start_rate_spread
                s[ROTOR] = self.w_hover
            s[2] = max(s[2], 0.0)
            self.state[i] = s
            self.t[i] = t0
            self.steps[i] = 0
            if prof.randomizes_params:
                f = rng.uniform(-1.0, 1.0, 7)
                p = self.params
                self.packed_all[i] = dynamics.pack_params(p.replace(
                    mass=p.mass * (1 + prof.mass * f[0]),
                    inertia=tuple(float(v * (1 + prof.inertia * f[1 + k]))
                                  for k, v in enumerate(p.inertia)),
                    k_thrust=p.k_thrust * (1 + prof.k_thrust * f[4]),
                    k_moment=p.k_moment * (1 + prof.k_moment * f[5]),
                    motor_tau=p.motor_tau * (1 + prof.motor_tau * f[6])))[0]
            if prof.wind_mean_n > 0:
                mag, ang = rng.uniform(0.0, prof.wind_mean_n), rng.uniform(0.0, 2 * np.pi)
                self.wind[i] = (mag * np.cos(ang), mag * np.sin(ang), 0.0)
            self.gust[i] = 0.0
            self.err_avg[i] = 0.0
            self.delay[:, i] = s[ROTOR]
            self.last_action[i] = self.rotor_speed_to_action(s[ROTOR])
        if prof.randomizes_params:
            self.stepper.set_params(self.packed_all)
        self._reset_metrics(mask)
        self.airborne[mask] = self.state[mask, 2] > task.airborne_height

    # ---- per-step noise ----------------------------------------------------------------------
    def _noise(self, mask: np.ndarray | None = None) -> np.ndarray:
        """(N, NOISE_DIM) standard normal draws for this step, per vehicle from its own
        Generator; only the vehicles in `mask` (default all) draw, the other rows are zero."""
        take = np.ones(self.n, dtype=bool) if mask is None else mask
        empty = take & (self.noise_idx >= NOISE_BLOCK)
        for i in np.flatnonzero(empty):
            self.noise[i] = self.rngs[i].standard_normal((NOISE_BLOCK, NOISE_DIM))
        self.noise_idx[empty] = 0
        out = self.noise[np.arange(self.n), np.minimum(self.noise_idx, NOISE_BLOCK - 1)]
        out[~take] = 0.0
        self.noise_idx[take] += 1
        return out

    # ---- step --------------------------------------------------------------------------------
    def step(self, action: np.ndarray):
        """Advance all vehicles; returns obs, reward, terminated, info (dict of arrays)."""
        a = self.check_action(action)
        prof = self.profile
        cmd = self.action_to_rotor_speed(a)
        noise = self._noise() if prof.per_step_noise else None
        if noise is not None and prof.actuator_noise > 0:
            cmd = cmd * (1.0 + prof.actuator_noise * noise[:, 12:16])
        if prof.action_delay_steps:
            self.delay = np.roll(self.delay, -1, axis=0)
            self.delay[-1] = cmd
            cmd = self.delay[0]
        if noise is not None and prof.gust_std_n > 0:
            phi = np.exp(-self.dt / prof.gust_tau_s)
            self.gust = phi * self.gust + prof.gust_std_n * np.sqrt(1 - phi**2) * noise[:, :3]
        fext = self.wind + self.gust
        touchdown = self.stepper.step(self.state, np.ascontiguousarray(cmd),
                                      np.ascontiguousarray(fext))
        self.t += self.dt
        self.steps += 1
        dev = a if self.action_type == "normalized" else a / self.w_max * 2 - 1
        return self._evaluate(touchdown.copy(), dev, noise)

    def _evaluate(self, touchdown, action_dev, noise):
        task, s = self.task, self.state
        finite = np.all(np.isfinite(s), axis=1)
        s_safe = np.where(finite[:, None], s, 0.0)
        if not np.all(finite):
            s_safe[~finite, 6] = 1.0
        ref, previews = self._references()
        rot = quat_to_rotmat(s_safe[:, QUAT])
        yaw = np.arctan2(rot[:, 1, 0], rot[:, 0, 0])
        tilt = np.arccos(np.clip(rot[:, 2, 2], -1.0, 1.0))
        pos, vel, omega = s_safe[:, POS], s_safe[:, VEL], s_safe[:, OMEGA]
        e_pos = pos - ref.pos
        e_vel = vel - ref.vel
        yaw_err = wrap_angle(yaw - ref.yaw)
        view = StepView(self.t, pos, vel, yaw, tilt, ref.pos, ref.vel, ref.yaw, ref.phase,
                        touchdown)
        # --- termination
        out_of_volume = np.any((pos < task.volume_lo) | (pos > task.volume_hi), axis=1)
        too_tilted = tilt > task.max_tilt
        td = ~np.isnan(touchdown)
        if task.start_on_ground:
            landing = td & self.airborne
            crash_td = task.ground_contact_is_crash(view, self.airborne)
            self.airborne |= pos[:, 2] > task.airborne_height
        else:
            landing = np.zeros(self.n, dtype=bool)
            crash_td = td
        crashed = ~finite | out_of_volume | too_tilted | crash_td
        landed = landing & ~crashed
        terminated = crashed | landed
        # --- reward
        err = np.linalg.norm(e_pos, axis=1)
        r = {
            "position": W_POS * 0.5 * (np.exp(-err / SCALE_POS) + np.exp(-err / SCALE_POS_FINE)),
            "velocity": W_VEL * np.exp(-np.linalg.norm(e_vel, axis=1) / SCALE_VEL),
            "heading": W_HEAD * (0.5 * np.exp(-np.abs(yaw_err) / SCALE_YAW)
                                + 0.25 * (1.0 + np.cos(yaw_err))),
            "alive": np.full(self.n, W_ALIVE),
            "rates": -np.minimum(W_RATE * np.sum(omega**2, axis=1), RATE_CAP),
            "effort": -np.minimum(W_EFFORT * np.mean(action_dev**2, axis=1), EFFORT_CAP),
            "terminal": np.where(crashed, -CRASH_PENALTY, 0.0),
        }
        if task.start_on_ground:
            ok, quality = task.landing_quality(view)
            remaining = np.maximum(task.duration_s - self.t, 0.0) / self.dt
            r["terminal"] = r["terminal"] + np.where(landed, quality * R_MAX * remaining, 0.0)
            self.acc["td_ok"] |= landed & ok
            self.m_touchdown = np.where(landed | crash_td, touchdown, self.m_touchdown)
        for k in ("position", "velocity", "heading", "alive", "rates", "effort"):
            r[k] = np.where(finite, r[k], 0.0)
        reward = sum(r[k] for k in REWARD_KEYS)
        # --- metrics
        task.check(view, self.acc, self.dt)
        self.m_sq_err += err**2
        self.m_max_err = np.maximum(self.m_max_err, err)
        self.m_max_head = np.maximum(self.m_max_head, np.abs(yaw_err))
        self.m_energy += energy.electrical_power(self.params, s_safe[:, ROTOR]) * self.dt / 3600
        self.m_return += reward
        self.landed |= landed
        info = {"t": self.t.copy(), "pos_err": err, "yaw_err": yaw_err, "phase": ref.phase,
                "touchdown": td, "touchdown_speed": np.where(td, touchdown, 0.0),
                "crashed": crashed, "landed": landed}
        for k in REWARD_KEYS:
            info["reward_" + k] = r[k]
        obs = self._observe(s_safe, rot, yaw, e_pos, e_vel, yaw_err, ref, previews, noise,
                            update_average=True)
        return obs, reward, terminated, info

    def episode_summary(self, terminated: np.ndarray) -> dict[str, np.ndarray]:
        """The episode-end metrics and success flags for all vehicles (read at episode end)."""
        n = np.maximum(self.steps, 1)
        success = self.task.success(self.acc, terminated & ~self.landed, self.landed, self.t)
        return {"is_success": success, "pos_rmse": np.sqrt(self.m_sq_err / n),
                "max_pos_err": self.m_max_err.copy(),
                "max_heading_err_deg": np.degrees(self.m_max_head),
                "energy_wh": self.m_energy.copy(),
                "battery_fraction": self.m_energy / self.params.battery_energy_wh,
                "has_touchdown": ~np.isnan(self.m_touchdown),
                "touchdown_speed_final": np.nan_to_num(self.m_touchdown, nan=0.0),
                "episode_return": self.m_return.copy(), "episode_steps": self.steps.copy()}

    def _references(self):
        """The reference now and at the preview times, from one batched sample."""
        hs = (0.0, *self.task.preview_s)
        both = self.task.reference.sample(np.concatenate([self.t + h for h in hs]))
        n = self.n
        return both.take(slice(0, n)), [both.take(slice(k * n, (k + 1) * n))
                                        for k in range(1, len(hs))]

    def _observe(self, s, rot, yaw, e_pos, e_vel, yaw_err, ref, previews, noise,
                 update_average=False):
        prof = self.profile
        pos_noise = vel_noise = rate_noise = 0.0
        if noise is not None:
            pos_noise = prof.obs_noise_pos * noise[:, 3:6]
            vel_noise = prof.obs_noise_vel * noise[:, 6:9]
            rate_noise = prof.obs_noise_rate * noise[:, 9:12]
        pos = s[:, POS] + pos_noise
        vel = s[:, VEL] + vel_noise
        e_obs = e_pos + pos_noise
        if update_average:
            self.err_avg = self.err_decay * self.err_avg + (1.0 - self.err_decay) * e_obs
        parts = [e_obs, vel, e_vel + vel_noise, rot.reshape(self.n, 9),
                 s[:, OMEGA] + rate_noise, s[:, ROTOR] / self.w_max * 2.0 - 1.0,
                 np.stack([np.sin(yaw_err), np.cos(yaw_err)], axis=1), self.err_avg]
        task = self.task
        for fut in previews:
            dyaw = wrap_angle(fut.yaw - yaw)
            parts += [fut.pos - pos, fut.vel - vel, np.stack([np.sin(dyaw), np.cos(dyaw)], axis=1)]
        if task.phase_obs:
            onehot = np.zeros((self.n, task.n_phases))
            onehot[np.arange(self.n), ref.phase] = 1.0
            nxt = np.minimum(ref.phase + 1, task.n_phases)
            end = self._phase_ends.take(nxt)
            dyaw = wrap_angle(end.yaw - yaw)
            parts += [onehot, end.pos - pos, np.stack([np.sin(dyaw), np.cos(dyaw)], axis=1)]
        obs = np.concatenate(parts, axis=1)
        return np.clip(obs, self._obs_lo, self._obs_hi).astype(np.float32)

    def observe_now(self, mask: np.ndarray) -> np.ndarray:
        """Observation of the current state without stepping (after a reset of `mask`; only
        those rows are meaningful and only those vehicles draw noise)."""
        s = self.state
        ref, previews = self._references()
        rot = quat_to_rotmat(s[:, QUAT])
        yaw = np.arctan2(rot[:, 1, 0], rot[:, 0, 0])
        noise = self._noise(mask) if self.profile.per_step_noise else None
        return self._observe(s, rot, yaw, s[:, POS] - ref.pos, s[:, VEL] - ref.vel,
                             wrap_angle(yaw - ref.yaw), ref, previews, noise)
