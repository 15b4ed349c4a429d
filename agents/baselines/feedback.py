"""The closed-loop baseline: feed-forward plus geometric SE(3) feedback on a Kalman estimate."""

from __future__ import annotations

import numpy as np

from quad_env.envs import layout as L
from quad_env.envs.estimate import steady_kalman_gain

from .base import AnalyticAgent, StepTable
from .flatness import cross, flat_inputs, rotor_speeds_for, vee

W_POS, W_POS_LANDING = 2.5, 2.0  # horizontal position loop [rad/s]: without / with a landing
LANDING_SPEED = 0.0005  # the landing's descent in the reference's flare [m/s]


class FeedbackAgent(AnalyticAgent):
    """Feed-forward plus the geometric SE(3) tracking controller of Lee, Leok and McClamroch
    (2010) on the observation, with a disturbance observer.

        F = m (a_d + g e_z - d) - k_x e_x - k_v e_v,   T = F . R e_z
        R_c from F and the reference yaw (as in `agents.baselines.flatness`)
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
    rate), zeta = 0.9, `w_pos_z` = 4 rad/s vertically (thrust acts directly, no attitude loop
    in between) and horizontally `w_pos` = 2.5 rad/s (a factor 5 below the attitude loop) where
    the task judges position (Hover, Circle), 2 rad/s for a flight plan that lands (the
    Maneuver judges the speed at its stops, which the softer loop swings less; at 3 rad/s the
    perturbed loop oscillates); None picks by the reference.

    Landing: in the reference's flare (the Maneuver's last 10 mm, which it descends at 1 mm/s)
    the vertical target descends from the flare's start at `landing_speed` (0.5 mm/s) instead,
    on a softer vertical loop (`w_land` = 2 rad/s, `zeta_land` = 2: 4 s^-2 and 8 s^-1). The
    vehicle touches down when its height first reaches zero, most likely while its velocity
    swings downwards, so the touchdown speed is about the swing weighted by speed around the
    mean descent: a slower descent and a loop that feeds less of the velocity noise into the
    thrust both lower it. It touches down some seconds after the reference does, well within
    the episode (docs/baselines.md).
    Reads from the observation: position error, velocity error, R, body rates and measured
    rotor speeds (for the lag compensation).
    """

    name = "feedback"
    SENSOR = {"sigma_p": 0.005, "sigma_v": 0.01, "sigma_a": 0.5, "sigma_d": 0.3}

    def __init__(self, reference, params, dt, action_map, start_on_ground=False, *,
                 w_att: float = 12.0, zeta_att: float = 0.9, w_pos: float | None = None,
                 w_pos_z: float = 4.0, landing_speed: float = LANDING_SPEED,
                 w_land: float = 2.0, zeta_land: float = 2.0):
        for name, v in (("landing_speed", landing_speed), ("w_land", w_land),
                        ("zeta_land", zeta_land)):
            if not (isinstance(v, (int, float)) and np.isfinite(v) and v > 0):
                raise ValueError(f"FeedbackAgent {name} must be a finite number > 0, got {v!r}")
        # start of the reference's flare [s]; None: a flight plan without a landing
        self.t_flare = reference.phase_start("flare")
        super().__init__(reference, params, dt, action_map, start_on_ground)
        self.w_pos_given = w_pos
        if w_pos is None:
            w_pos = W_POS_LANDING if self.t_flare is not None else W_POS
        self.w_att, self.zeta_att, self.w_pos, self.w_pos_z = w_att, zeta_att, w_pos, w_pos_z
        self.landing_speed, self.w_land, self.zeta_land = landing_speed, w_land, zeta_land
        self.landing_table = StepTable(self.landing_quantities)
        inertia = np.asarray(params.inertia)
        self.k_r = inertia * w_att**2
        self.k_w = 2.0 * zeta_att * inertia * w_att
        m, w = params.mass, np.array([w_pos, w_pos, w_pos_z])
        self.k_x, self.k_v = m * w**2, 2.0 * m * w
        self.gain = steady_kalman_gain(dt, **self.SENSOR)
        self.d_max = 0.3 * params.gravity  # the observer's disturbance bound [m/s^2]

    def options(self):
        return {"w_att": self.w_att, "zeta_att": self.zeta_att, "w_pos": self.w_pos_given,
                "w_pos_z": self.w_pos_z, "landing_speed": self.landing_speed,
                "w_land": self.w_land, "zeta_land": self.zeta_land}

    def estimate(self, obs, st, fresh):
        """Kalman update of [e_p, e_v, d] (state columns 5:14, per axis) from this
        observation; the prediction used the previous feedback acceleration (columns 14:17)."""
        dt = self.dt
        e_p, e_v, d, u = st[:, 5:8], st[:, 8:11], st[:, 11:14], st[:, 14:17]
        z_p = obs[:, L.OBS_POS_ERR:L.OBS_POS_ERR + 3]
        z_v = obs[:, L.OBS_VEL_ERR:L.OBS_VEL_ERR + 3]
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
        measured = (obs[:, L.OBS_ROTORS:L.OBS_ROTORS + 4] + 1.0) * 0.5 * self.params.omega_max
        e_p, e_v, d = self.estimate(obs, st, t_k == 0.0)
        feedback_acc = -d - (self.k_x * e_p + self.k_v * e_v) / self.params.mass
        if self.t_flare is not None:
            self.land(feedback_acc, t_k, e_p, e_v, d)
        st[:, 14:17] = feedback_acc  # the input of the next prediction
        return self.lag_command(self.rotor_targets(obs, t_k, feedback_acc), measured)

    def land(self, feedback_acc, t_k, e_p, e_v, d):
        """In the flare, the vertical feedback (in place) on the landing's own target."""
        q = self.landing_table(np.rint(t_k / self.dt))
        on = q["on"] > 0.5
        if on.any():
            e_z = e_p[on, 2] + q["dz"][on]
            e_vz = e_v[on, 2] + q["dvz"][on]
            w = self.w_land
            feedback_acc[on, 2] = -d[on, 2] - w * w * e_z - 2.0 * self.zeta_land * w * e_vz

    def landing_quantities(self, ks):
        """Per step: in the flare (`on`), the reference's height and vertical speed less the
        landing target's (`dz`, `dvz`), at the observation's time."""
        t = ks * self.dt
        ref = self.reference.sample(t)
        start = self.reference.sample(np.array([self.t_flare])).pos[0, 2]
        on = t >= self.t_flare
        z_target = start - self.landing_speed * (t - self.t_flare)
        return {"on": on.astype(float), "dz": np.where(on, ref.pos[:, 2] - z_target, 0.0),
                "dvz": np.where(on, ref.vel[:, 2] + self.landing_speed, 0.0)}

    def step_quantities(self, ks):
        ref = self.reference.sample(ks * self.dt + self.lead)
        ff = flat_inputs(ref, self.params)
        yc = np.stack([-np.sin(ref.yaw), np.cos(ref.yaw), np.zeros_like(ref.yaw)], axis=1)
        return {"acc": ref.acc, "y_c": yc, "omega_b": ff.omega_b, "domega_b": ff.domega_b}

    def rotor_targets(self, obs, t_k, feedback_acc):
        p = self.params
        rot = obs[:, L.OBS_ROT:L.OBS_ROT + 9].reshape(-1, 3, 3)
        omega = obs[:, L.OBS_RATES:L.OBS_RATES + 3]
        ff = self.table(np.rint(t_k / self.dt))
        force = p.mass * (ff["acc"] + np.array([0.0, 0.0, p.gravity]) + feedback_acc)
        thrust = np.einsum("ni,ni->n", force, rot[:, :, 2])
        zc = force / np.linalg.norm(force, axis=1, keepdims=True)
        yc = ff["y_c"]
        xc = cross(yc, zc)
        xc /= np.linalg.norm(xc, axis=1, keepdims=True)
        rc = np.stack([xc, cross(zc, xc), zc], axis=2)
        rt = np.transpose(rot, (0, 2, 1))
        rel = rt @ rc  # R^T R_c
        e_r = 0.5 * vee(np.transpose(rel, (0, 2, 1)) - rel)
        w_c = np.einsum("nij,nj->ni", rel, ff["omega_b"])
        dw_c = np.einsum("nij,nj->ni", rel, ff["domega_b"])
        e_w = omega - w_c
        inertia = np.asarray(p.inertia)
        torque = (-self.k_r * e_r - self.k_w * e_w + cross(omega, omega * inertia)
                  - inertia * (cross(omega, w_c) - dw_c))
        return rotor_speeds_for(p, np.maximum(thrust, 0.0), torque)
