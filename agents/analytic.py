"""The analytic baselines: open-loop feed-forward and feed-forward + geometric SE(3) feedback.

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

from .flatness import _vee, flat_inputs, rotor_speeds_for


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
        # state columns: [steps since the episode start, predicted rotor speeds 1..4,
        # integral of the position error (feedback) x, y, z]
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

    def commands(self, obs, t_k, st):
        """(rotor commands, predicted rotor speeds after the step), each (N, 4) [rad/s];
        `st` is the recurrent state (a subclass may update its own columns in place)."""
        raise NotImplementedError


STATE_COLS = 8
GAUSS_NODES = 0.5 + 0.5 * np.array([-np.sqrt(0.6), 0.0, np.sqrt(0.6)])  # on [0, 1]
GAUSS_WEIGHTS = np.array([5.0, 8.0, 5.0]) / 18.0


class FeedForwardAgent(AnalyticAgent):
    """Open loop: the flat inputs of the reference by time alone (the report's precomputed
    rotor speeds, done through rotor speeds only). Ignores the observation entirely."""

    name = "feedforward"

    def commands(self, obs, t_k, st):
        n, dt, w0 = len(t_k), self.dt, st[:, 1:5]
        times = (t_k[:, None] + dt * GAUSS_NODES[None, :]).reshape(-1)
        w_ref = flat_inputs(self.reference.sample(times), self.params).rotor_speed
        mean_sq = np.einsum("nkr,k->nr", w_ref.reshape(n, 3, 4) ** 2, GAUSS_WEIGHTS)
        w_max = self.params.omega_max
        if self.e == 0.0:
            cmd = np.sqrt(mean_sq)
            return np.clip(cmd, 0.0, w_max), np.clip(cmd, 0.0, w_max)
        # integral of (c + (w0 - c) exp(-s / tau))^2 over the step = qa c^2 + qb c + qc
        tau = self.params.motor_tau
        a1, a2 = tau * (1.0 - self.e), 0.5 * tau * (1.0 - self.e**2)
        qa = dt - 2.0 * a1 + a2
        qb = 2.0 * w0 * (a1 - a2)
        qc = w0**2 * a2 - mean_sq * dt
        disc = np.maximum(qb**2 - 4.0 * qa * qc, 0.0)
        cmd = np.clip((-qb + np.sqrt(disc)) / (2.0 * qa), 0.0, w_max)
        return cmd, cmd + (w0 - cmd) * self.e


class GeometricAgent(AnalyticAgent):
    """Feed-forward plus the geometric SE(3) tracking controller of Lee, Leok and McClamroch
    (2010) on the observation, with integral action on the position error.

        F = m (a_d + g e_z) - k_x e_x - k_v e_v - k_i int(e_x),   T = F . R e_z
        R_c from F and the reference yaw (as in `agents.flatness`)
        e_R = vee(R_c^T R - R^T R_c) / 2,   e_w = w - R^T R_c w_c
        M = -k_R e_R - k_w e_w + w x J w - J (w^ R^T R_c w_c - R^T R_c w_c')

    with w_c, w_c' the flat rates and angular accelerations of the reference (the usual
    simplification of Lee's exact derivatives of R_c). The integral (not in Lee 2010; as in
    their later robust versions and every flight stack) removes the steady offsets of a mass,
    thrust-coefficient or wind mismatch, which the `perturbed` profile has (10 % mass alone is
    a 0.16 m altitude offset for the proportional loop). Gains come from the vehicle, not from
    tuning per episode: per attitude axis k_R = J w_att^2, k_w = 2 zeta J w_att; the position
    loop places a triple pole at -w_pos: k_x = 3 m w_pos^2, k_v = 3 m w_pos, k_i = m w_pos^3.
    Defaults w_att = 12 rad/s (below the 20 rad/s motor pole and the 50 Hz control rate),
    zeta = 0.9, w_pos = 2 rad/s (a factor 6 below the attitude loop). The integral is clamped
    to +/- 0.3 m g of force (anti-windup).
    Reads from the observation: position error, velocity error, R, body rates and measured
    rotor speeds (for the lag compensation).
    """

    name = "feedback"

    def __init__(self, reference, params, dt, action_map, start_on_ground=False, *,
                 w_att: float = 12.0, zeta_att: float = 0.9, w_pos: float = 2.0):
        super().__init__(reference, params, dt, action_map, start_on_ground)
        self.w_att, self.zeta_att, self.w_pos = w_att, zeta_att, w_pos
        inertia = np.asarray(params.inertia)
        self.k_r = inertia * w_att**2
        self.k_w = 2.0 * zeta_att * inertia * w_att
        m = params.mass
        self.k_x, self.k_v, self.k_i = 3.0 * m * w_pos**2, 3.0 * m * w_pos, m * w_pos**3
        self.i_max = 0.3 * params.weight / self.k_i  # [m s]

    def options(self):
        return {"w_att": self.w_att, "zeta_att": self.zeta_att, "w_pos": self.w_pos}

    def commands(self, obs, t_k, st):
        measured = (obs[:, 21:25] + 1.0) * 0.5 * self.params.omega_max
        e_x = obs[:, 0:3]
        integral = st[:, 5:8]
        integral[:] = np.clip(integral + e_x * self.dt, -self.i_max, self.i_max)
        return self.lag_command(self.rotor_targets(obs, t_k, integral), measured)

    def rotor_targets(self, obs, t_k, integral):
        p = self.params
        e_x, e_v = obs[:, 0:3], obs[:, 6:9]
        rot = obs[:, 9:18].reshape(-1, 3, 3)
        omega = obs[:, 18:21]
        ref = self.reference.sample(t_k + self.lead)
        ff = flat_inputs(ref, p)
        force = (p.mass * (ref.acc + np.array([0.0, 0.0, p.gravity])) - self.k_x * e_x
                 - self.k_v * e_v - self.k_i * integral)
        thrust = np.einsum("ni,ni->n", force, rot[:, :, 2])
        zc = force / np.linalg.norm(force, axis=1, keepdims=True)
        yc = np.stack([-np.sin(ref.yaw), np.cos(ref.yaw), np.zeros_like(ref.yaw)], axis=1)
        xc = np.cross(yc, zc)
        xc /= np.linalg.norm(xc, axis=1, keepdims=True)
        rc = np.stack([xc, np.cross(zc, xc), zc], axis=2)
        rt = np.transpose(rot, (0, 2, 1))
        rel = rt @ rc  # R^T R_c
        e_r = 0.5 * _vee(np.transpose(rel, (0, 2, 1)) - rel)
        w_c = np.einsum("nij,nj->ni", rel, ff.omega_b)
        dw_c = np.einsum("nij,nj->ni", rel, ff.domega_b)
        e_w = omega - w_c
        inertia = np.asarray(p.inertia)
        torque = (-self.k_r * e_r - self.k_w * e_w + np.cross(omega, omega * inertia)
                  - inertia * (np.cross(omega, w_c) - dw_c))
        return rotor_speeds_for(p, np.maximum(thrust, 0.0), torque)


AGENTS = {"feedforward": FeedForwardAgent, "feedback": GeometricAgent}
