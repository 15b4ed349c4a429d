"""What the analytic baselines share: binding to an env, time from the recurrent state, motor lag.

The baselines are open-loop feed-forward (`feedforward`) and feed-forward + geometric SE(3)
feedback (`feedback`).

Both implement SB3's `predict(observation, state, episode_start, deterministic)`, batched or
single, so evaluation runs them through the same loop as trained policies.

What they read (the documented path): at `bind(env)` (or `for_env(env)`) the task reference,
the nominal vehicle preset, the control period and the action map, from the env's public
`core` (`env.unwrapped.core`: `task.reference`, `params`, `dt`, `rotor_speed_to_action`). Per
step the time comes from the recurrent `state` SB3 passes back (steps since `episode_start`),
so episodes must start at t = 0 of the reference (not `random_start_time`). The feed-forward
agent reads nothing else: no observation, no simulator state. The feedback agent reads the
observation only (noisy where the profile says so). Neither sees the per-episode randomised
parameters, wind or gusts.

Motor lag: a command c held over a control step moves a rotor from w0 exponentially towards c
(time constant tau, e = exp(-dt / tau)). Thrust and torques are linear in the squared rotor
speeds, so the feed-forward agent matches impulses: it solves for the c whose exponential path
has the same integral of w^2 over the step as the reference rotor speeds (3-point Gauss-Legendre
over the step), a quadratic in c. It tracks w0 with its own model of the motor (it cannot see
the rotors). The feedback agent brings the measured rotor speed to its target at the end of the
step, c = (w* - e w0) / (1 - e), with the target taken at t_k + dt (1.5 - gamma),
gamma = (1 - beta) / (1 - e), beta = tau (1 - e) / dt, so that the step-average rotor speed of
a linear ramp is the reference value at mid-step (t_k + dt / 2 for an ideal motor).
"""

from __future__ import annotations

import numpy as np

from quad_env.tasks.reference import Reference
from quad_env.vehicles.params import VehicleParams


# recurrent state columns: [steps since the episode start, predicted rotor speeds 1..4, then the
# feedback agent's filter: estimated position and velocity errors, disturbance, last feedback
# acceleration (3 each)]
STATE_COLS = 17


class AnalyticAgent:
    """Shared machinery: binding, time from the recurrent state, motor-lag compensation."""

    name = "analytic"

    def __init__(self, reference: Reference, params: VehicleParams, dt: float, action_map,
                 start_on_ground: bool = False):
        self.reference, self.params, self.dt = reference, params, float(dt)
        self.action_map = action_map
        self.start_rotor_speed = 0.0 if start_on_ground else params.hover_rotor_speed
        tau = params.motor_tau
        if tau > 0:
            self.e = float(np.exp(-self.dt / tau))
            beta = tau * (1.0 - self.e) / self.dt
            gamma = (1.0 - beta) / (1.0 - self.e)
        else:
            self.e, gamma = 0.0, 1.0
        self.lead = self.dt + self.dt * (0.5 - gamma)  # target time after t_k [s]
        self.table = StepTable(self.step_quantities)

    @classmethod
    def for_env(cls, env, **kwargs):
        core = env.unwrapped.core
        return cls(core.task.reference, core.params, core.dt, core.rotor_speed_to_action,
                   core.task.start_on_ground, **kwargs)

    def bind(self, env) -> None:
        """Re-read the reference, vehicle, period and action map from `env`."""
        core = env.unwrapped.core
        self.__init__(core.task.reference, core.params, core.dt, core.rotor_speed_to_action,
                      core.task.start_on_ground, **self.options())

    def options(self) -> dict:
        return {}

    def lag_command(self, target, current):
        """Rotor commands that bring `current` to `target` in one step, and the predicted
        speeds after the step (the command clipped to the motor's range)."""
        w_max = self.params.omega_max
        cmd = np.clip((target - self.e * current) / (1.0 - self.e), 0.0, w_max)
        return cmd, cmd + (current - cmd) * self.e

    def predict(self, observation, state=None, episode_start=None, deterministic=True):
        obs = np.asarray(observation, dtype=np.float64)
        single = obs.ndim == 1
        obs = np.atleast_2d(obs)
        n = obs.shape[0]
        st = np.zeros((n, STATE_COLS)) if state is None else np.array(state, dtype=np.float64)
        fresh = np.ones(n, dtype=bool) if state is None else np.zeros(n, dtype=bool)
        if episode_start is not None:
            fresh |= np.asarray(episode_start, dtype=bool).reshape(-1)
        st[fresh] = 0.0
        st[fresh, 1:5] = self.start_rotor_speed
        t_k = st[:, 0] * self.dt
        cmd, predicted = self.commands(obs, t_k, st)
        st[:, 0] += 1.0
        st[:, 1:5] = predicted
        action = self.action_map(cmd)
        return (action[0] if single else action), st

    def step_quantities(self, ks: np.ndarray) -> dict[str, np.ndarray]:
        """What depends on the step index alone (cached in `self.table`)."""
        raise NotImplementedError

    def commands(self, obs, t_k, st):
        """(rotor commands, predicted rotor speeds after the step), each (N, 4) [rad/s];
        `st` is the recurrent state (a subclass may update its own columns in place)."""
        raise NotImplementedError


class StepTable:
    """Quantities that depend on the control step k alone (reference and flat inputs), computed
    by `fn(ks)` in chunks on first use and reused by every episode and vehicle."""

    def __init__(self, fn, chunk: int = 256):
        self.fn, self.chunk, self.parts = fn, chunk, {}

    def _part(self, c: int) -> dict[str, np.ndarray]:
        if c not in self.parts:
            self.parts[c] = self.fn(np.arange(c * self.chunk, (c + 1) * self.chunk))
        return self.parts[c]

    def __call__(self, k: np.ndarray) -> dict[str, np.ndarray]:
        k = np.asarray(k, dtype=np.int64)
        ci = k // self.chunk
        c0 = int(ci[0])
        if (ci == c0).all():  # one chunk (one vehicle, or a batch in step): rows of it
            return {key: v[k - c0 * self.chunk] for key, v in self._part(c0).items()}
        for c in np.unique(ci):
            self._part(int(c))
        first = self.parts[ci[0]]
        out = {key: np.empty((len(k),) + v.shape[1:]) for key, v in first.items()}
        for c in np.unique(ci):
            rows = ci == c
            for key, v in self.parts[c].items():
                out[key][rows] = v[k[rows] - c * self.chunk]
        return out
