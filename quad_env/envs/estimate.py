"""The filtered observation (`filtered_obs=True`): a steady-state Kalman filter per world axis
over the noisy observed position and velocity, driven by the thrust the observed rotor speeds
and attitude give through the nominal model, with a disturbance-acceleration state for what
that model lacks (mass and thrust mismatch, wind, gusts, drag). Formulas: the env docstring;
layout: `layout.EP_FILT*`, `layout.FILT_*`.

It reads only what the policy observes (noisy position and velocity, attitude, rotor speeds)
and the nominal vehicle: an estimate any on-board computer could make, not privileged state.
"""

from __future__ import annotations

from functools import lru_cache

import numpy as np

from ..compilation import inline
from . import layout as L

# design values of the filter (not the profile's draws, which it does not know): the input's
# noise (the thrust model between observations: actuator noise, motor-lag path) [m/s^2] and
# the disturbance's random walk [m/s^2 per sqrt(s)] (gusts: 0.05 N std over 1 s on 0.79 kg)
SIGMA_INPUT, SIGMA_DISTURBANCE = 0.1, 0.1
SENSOR_FLOOR = 1e-4  # the sensor noise the gain assumes at least (noise-free profiles) [m, m/s]
GROUND_H = 0.05  # [m] below this height, a thrust under half the weight means on the ground
D_MAX = 5.0  # bound of the disturbance estimate [m/s^2] (about half of g)


@lru_cache(maxsize=64)
def _gain(dt, sigma_p, sigma_v, sigma_a, sigma_d, iterations) -> np.ndarray:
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
    k.flags.writeable = False  # shared by every caller of the same design
    return k


def steady_kalman_gain(dt: float, sigma_p: float, sigma_v: float, sigma_a: float,
                       sigma_d: float, iterations: int = 2000) -> np.ndarray:
    """Steady-state Kalman gain (3, 2) of one axis with states [position, velocity,
    disturbance acceleration], measured position and velocity [m, m/s] with noise sigma_p,
    sigma_v, input-acceleration noise sigma_a [m/s^2] and a random-walk disturbance of
    sigma_d [m/s^2 per sqrt(s)] (read-only; computed once per design)."""
    return _gain(float(dt), float(sigma_p), float(sigma_v), float(sigma_a), float(sigma_d),
                 int(iterations))


def write_constants(ec: np.ndarray, dt: float, profile, params) -> None:
    """The filter's constants into the env constants `ec` (`layout.E_FILT_*`), for an env with
    the filtered block: its gain for the profile's sensor noise, the nominal thrust per squared
    rotor speed and mass, gravity."""
    k = steady_kalman_gain(dt, max(profile.obs_noise_pos, SENSOR_FLOOR),
                           max(profile.obs_noise_vel, SENSOR_FLOOR), SIGMA_INPUT,
                           SIGMA_DISTURBANCE)
    ec[L.E_FILT_GAIN:L.E_FILT_GAIN + 6] = k.ravel()
    ec[L.E_FILT_KT_M] = params.k_thrust / params.mass
    ec[L.E_GRAVITY] = params.gravity


@inline
def _thrust_acc(rot, w, ec):
    """World acceleration of the nominal vehicle at attitude `rot` (row-major) and rotor speeds
    w: thrust along body z, gravity (no drag, no disturbance)."""
    f = ec[L.E_FILT_KT_M] * (w[0] * w[0] + w[1] * w[1] + w[2] * w[2] + w[3] * w[3])
    return rot[2] * f, rot[5] * f, rot[8] * f - ec[L.E_GRAVITY]


@inline
def update(i, z, rot, w, episode, ec):
    """One filter step of vehicle i on the observed position and velocity z (6 values): at
    an episode's first observation the estimate is the observation (no disturbance); else
    the prediction over the last step (the mean of the thrust accelerations at its two ends
    plus the disturbance; on the ground (`GROUND_H`): on it, at no downward speed, the
    disturbance held) corrected by the steady gain."""
    b = L.EP_FILT
    a_now = _thrust_acc(rot, w, ec)
    if episode[i, L.EP_STEPS] == 0.0:
        for r in range(3):
            episode[i, b + L.FILT_POS + r] = z[r]
            episode[i, b + L.FILT_VEL + r] = z[3 + r]
            episode[i, b + L.FILT_DIST + r] = 0.0
    else:
        dt = ec[L.E_DT]
        g = L.E_FILT_GAIN
        for r in range(3):
            u = 0.5 * (episode[i, b + L.FILT_ACC + r] + a_now[r])
            p0, v0 = episode[i, b + L.FILT_POS + r], episode[i, b + L.FILT_VEL + r]
            acc = u + episode[i, b + L.FILT_DIST + r]
            p = p0 + v0 * dt + 0.5 * acc * dt * dt
            v = v0 + acc * dt
            # on the ground: below it, or near it on less than half the weight's thrust (which
            # no flight is); it holds the vehicle up with a force the model does not know
            contact = r == 2 and (p < 0.0 or (u < -0.5 * ec[L.E_GRAVITY] and p0 < GROUND_H))
            if contact:
                p, v = 0.0, max(v, 0.0)
            rp, rv = z[r] - p, z[3 + r] - v
            episode[i, b + L.FILT_POS + r] = p + ec[g] * rp + ec[g + 1] * rv
            episode[i, b + L.FILT_VEL + r] = v + ec[g + 2] * rp + ec[g + 3] * rv
            if not contact:  # (on the ground the residual says nothing of the disturbance)
                d = episode[i, b + L.FILT_DIST + r] + ec[g + 4] * rp + ec[g + 5] * rv
                episode[i, b + L.FILT_DIST + r] = min(max(d, -D_MAX), D_MAX)
    for r in range(3):
        episode[i, b + L.FILT_ACC + r] = a_now[r]
