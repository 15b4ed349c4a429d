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

from .flatness import flat_inputs, rotor_speeds_for, vee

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

    def __call__(self, k: np.ndarray) -> dict[str, np.ndarray]:
        k = np.asarray(k, dtype=np.int64)
        ci = k // self.chunk
        for c in np.unique(ci):
            if c not in self.parts:
                self.parts[c] = self.fn(np.arange(c * self.chunk, (c + 1) * self.chunk))
        first = self.parts[ci[0]]
        out = {key: np.empty((len(k),) + v.shape[1:]) for key, v in first.items()}
        for c in np.unique(ci):
            rows = ci == c
            for key, v in self.parts[c].items():
                out[key][rows] = v[k[rows] - c * self.chunk]
        return out


GAUSS_NODES = 0.5 + 0.5 * np.array([-np.sqrt(0.6), 0.0, np.sqrt(0.6)])  # on [0, 1]
GAUSS_WEIGHTS = np.array([5.0, 8.0, 5.0]) / 18.0


class FeedForwardAgent(AnalyticAgent):
    """Open loop: the flat inputs of the reference by time alone (the report's precomputed
    rotor speeds, done through rotor speeds only). Ignores the observation entirely."""

    name = "feedforward"

    def step_quantities(self, ks):
        """Step average of the reference's squared rotor speeds (Gauss-Legendre), (K, 4)."""
        times = ((ks[:, None] + GAUSS_NODES[None, :]) * self.dt).reshape(-1)
        w_ref = flat_inputs(self.reference.sample(times), self.params).rotor_speed
        return {"mean_sq": np.einsum("nkr,k->nr", w_ref.reshape(len(ks), 3, 4) ** 2,
                                     GAUSS_WEIGHTS)}

    def commands(self, obs, t_k, st):
        dt, w0 = self.dt, st[:, 1:5]
        mean_sq = self.table(np.rint(st[:, 0]))["mean_sq"]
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


def steady_kalman_gain(dt: float, sigma_p: float, sigma_v: float, sigma_a: float,
                       sigma_d: float, iterations: int = 2000) -> np.ndarray:
    """Steady-state Kalman gain (3, 2) of one axis with states [position error, velocity error,
    disturbance acceleration], measured position and velocity errors [m, m/s] with noise
    sigma_p, sigma_v, input-acceleration noise sigma_a [m/s^2] and a random-walk disturbance
    of sigma_d [m/s^2 per sqrt(s)]."""
    a = np.array([[1.0, dt, 0.5 * dt**2], [0.0, 1.0, dt], [0.0, 0.0, 1.0]])
    h = np.array([[1.0, 0.0, 0.0], [0.0, 1.0, 0.0]])
    g = np.array([0.5 * dt**2, dt, 0.0])
    q = np.outer(g, g) * sigma_a**2 + np.diag([0.0, 0.0, sigma_d**2 * dt])
    r = np.diag([sigma_p**2, sigma_v**2])
    p = np.eye(3)
    for _ in range(iterations):
        p = a @ p @ a.T + q
        k = p @ h.T @ np.linalg.inv(h @ p @ h.T + r)
        p = (np.eye(3) - k @ h) @ p
    return k


class GeometricAgent(AnalyticAgent):
    """Feed-forward plus the geometric SE(3) tracking controller of Lee, Leok and McClamroch
    (2010) on the observation, with a disturbance observer.

        F = m (a_d + g e_z - d) - k_x e_x - k_v e_v,   T = F . R e_z
        R_c from F and the reference yaw (as in `agents.flatness`)
        e_R = vee(R_c^T R - R^T R_c) / 2,   e_w = w - R^T R_c w_c
        M = -k_R e_R - k_w e_w + w x J w - J (w^ R^T R_c w_c - R^T R_c w_c')

    with w_c, w_c' the flat rates and angular accelerations of the reference (the usual
    simplification of Lee's exact derivatives of R_c). e_x, e_v and the disturbance
    acceleration d come from a steady-state Kalman filter per world axis on the observed
    position and velocity errors, driven by the commanded feedback acceleration: d takes up
    what the nominal model lacks (mass and thrust-coefficient mismatch, wind, gusts, drag) and
    removes their steady offsets, the job an integral does in Lee's later robust versions and
    in flight stacks, while the filter keeps sensor noise out of the loop (it decides the
    touchdown speed of the landing). Filter design values (a designer's datasheet numbers, not
    read from the env's profile): sensor noise 5 mm and 1 cm/s, input noise 0.5 m/s^2 (the
    attitude loop's lag makes the achieved acceleration differ from the commanded one),
    disturbance random walk 0.3 m/s^2 per sqrt(s).
    Gains come from the vehicle, not from tuning per episode: per attitude axis
    k_R = J w_att^2, k_w = 2 zeta J w_att; position k_x = m w_pos^2, k_v = 2 m w_pos (critically
    damped). Defaults w_att = 12 rad/s (below the 20 rad/s motor pole and the 50 Hz control
    rate), zeta = 0.9, w_pos = 2.5 rad/s horizontally (a factor 5 below the attitude loop) and
    `w_pos_z` = 4 rad/s vertically (thrust acts directly, no attitude loop in between).
    Reads from the observation: position error, velocity error, R, body rates and measured
    rotor speeds (for the lag compensation).
    """

    name = "feedback"
    SENSOR = {"sigma_p": 0.005, "sigma_v": 0.01, "sigma_a": 0.5, "sigma_d": 0.3}

    def __init__(self, reference, params, dt, action_map, start_on_ground=False, *,
                 w_att: float = 12.0, zeta_att: float = 0.9, w_pos: float = 2.5,
                 w_pos_z: float = 4.0):
        super().__init__(reference, params, dt, action_map, start_on_ground)
        self.w_att, self.zeta_att, self.w_pos, self.w_pos_z = w_att, zeta_att, w_pos, w_pos_z
        inertia = np.asarray(params.inertia)
        self.k_r = inertia * w_att**2
        self.k_w = 2.0 * zeta_att * inertia * w_att
        m, w = params.mass, np.array([w_pos, w_pos, w_pos_z])
        self.k_x, self.k_v = m * w**2, 2.0 * m * w
        self.gain = steady_kalman_gain(dt, **self.SENSOR)
        self.d_max = 0.3 * params.gravity  # the observer's disturbance bound [m/s^2]

    def options(self):
        return {"w_att": self.w_att, "zeta_att": self.zeta_att, "w_pos": self.w_pos,
                "w_pos_z": self.w_pos_z}

    def estimate(self, obs, st, fresh):
        """Kalman update of [e_p, e_v, d] (state columns 5:14, per axis) from this
        observation; the prediction used the previous feedback acceleration (columns 14:17)."""
        dt = self.dt
        e_p, e_v, d, u = st[:, 5:8], st[:, 8:11], st[:, 11:14], st[:, 14:17]
        z_p, z_v = obs[:, 0:3], obs[:, 6:9]
        acc = u + d
        p_pred = e_p + e_v * dt + 0.5 * acc * dt**2
        v_pred = e_v + acc * dt
        r_p, r_v = z_p - p_pred, z_v - v_pred
        k = self.gain
        e_p[:] = p_pred + k[0, 0] * r_p + k[0, 1] * r_v
        e_v[:] = v_pred + k[1, 0] * r_p + k[1, 1] * r_v
        d[:] = np.clip(d + k[2, 0] * r_p + k[2, 1] * r_v, -self.d_max, self.d_max)
        e_p[fresh], e_v[fresh], d[fresh] = z_p[fresh], z_v[fresh], 0.0
        return e_p, e_v, d

    def commands(self, obs, t_k, st):
        measured = (obs[:, 21:25] + 1.0) * 0.5 * self.params.omega_max
        e_p, e_v, d = self.estimate(obs, st, t_k == 0.0)
        feedback_acc = -d - (self.k_x * e_p + self.k_v * e_v) / self.params.mass
        st[:, 14:17] = feedback_acc  # the input of the next prediction
        return self.lag_command(self.rotor_targets(obs, t_k, feedback_acc), measured)

    def step_quantities(self, ks):
        ref = self.reference.sample(ks * self.dt + self.lead)
        ff = flat_inputs(ref, self.params)
        yc = np.stack([-np.sin(ref.yaw), np.cos(ref.yaw), np.zeros_like(ref.yaw)], axis=1)
        return {"acc": ref.acc, "y_c": yc, "omega_b": ff.omega_b, "domega_b": ff.domega_b}

    def rotor_targets(self, obs, t_k, feedback_acc):
        p = self.params
        rot = obs[:, 9:18].reshape(-1, 3, 3)
        omega = obs[:, 18:21]
        ff = self.table(np.rint(t_k / self.dt))
        force = p.mass * (ff["acc"] + np.array([0.0, 0.0, p.gravity]) + feedback_acc)
        thrust = np.einsum("ni,ni->n", force, rot[:, :, 2])
        zc = force / np.linalg.norm(force, axis=1, keepdims=True)
        yc = ff["y_c"]
        xc = np.cross(yc, zc)
        xc /= np.linalg.norm(xc, axis=1, keepdims=True)
        rc = np.stack([xc, np.cross(zc, xc), zc], axis=2)
        rt = np.transpose(rot, (0, 2, 1))
        rel = rt @ rc  # R^T R_c
        e_r = 0.5 * vee(np.transpose(rel, (0, 2, 1)) - rel)
        w_c = np.einsum("nij,nj->ni", rel, ff["omega_b"])
        dw_c = np.einsum("nij,nj->ni", rel, ff["domega_b"])
        e_w = omega - w_c
        inertia = np.asarray(p.inertia)
        torque = (-self.k_r * e_r - self.k_w * e_w + np.cross(omega, omega * inertia)
                  - inertia * (np.cross(omega, w_c) - dw_c))
        return rotor_speeds_for(p, np.maximum(thrust, 0.0), torque)


AGENTS = {"feedforward": FeedForwardAgent, "feedback": GeometricAgent}
