"""The open-loop baseline: the report's precomputed rotor speeds, through the motor lag."""

from __future__ import annotations

import numpy as np

from .base import AnalyticAgent
from .flatness import flat_inputs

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
