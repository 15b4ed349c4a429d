"""What the perturbed profile's sensors allow a landing, in one dimension: the vertical axis with
the profile's velocity and position noise, its gust and an actuator noise, flown by the optimal
linear (LQG) loop, with the actuation ideal (no motor lag, no attitude, no mismatch). The loop
holds a target that descends slowly from a few millimetres up; the touchdown speed is the true
vertical speed when the height first reaches zero.

Usage: python benchmarks/baselines/landing_bound.py [--episodes 4000]

Prints, per design (the LQR's weight on height against speed, the target's descent), the share
of touchdowns within 1 cm/s and the closed loop's speed swing. An upper estimate for the full
vehicle, whose actuation is none of those ideals.
"""

from __future__ import annotations

import argparse

import numpy as np
from scipy.linalg import solve_discrete_are

from quad_env.envs.profiles import PROFILES
from quad_env.vehicles import get as vehicle

DT = 0.02  # control period [s]
ACTUATOR_ACC = 0.05  # white acceleration noise per step [m/s^2] (1 % rotor noise through the lag)
TD_MAX = 0.01  # touchdown bound [m/s]


def loop(q_height: float):
    """(A, B, Kalman gain, LQR gain, gust factor, gust std) of the axis [height, speed, gust]."""
    prof, mass = PROFILES["perturbed"], vehicle("ae352").mass
    phi = np.exp(-DT / prof.gust_tau_s)
    sg = prof.gust_std_n / mass
    a = np.array([[1, DT, 0.5 * DT * DT], [0, 1, DT], [0, 0, phi]])
    b = np.array([0.5 * DT * DT, DT, 0.0])
    q = np.outer(b, b) * ACTUATOR_ACC**2
    q[2, 2] += sg**2 * (1 - phi**2)
    h = np.array([[1.0, 0, 0], [0, 1, 0]])
    r = np.diag([prof.obs_noise_pos**2, prof.obs_noise_vel**2])
    p = solve_discrete_are(a.T, h.T, q, r)
    k = p @ h.T @ np.linalg.inv(h @ p @ h.T + r)
    ru = 1e-5
    s = solve_discrete_are(a, b[:, None], np.diag([q_height, 1.0, 0.0]), np.array([[ru]]))
    lg = (np.linalg.inv(b[None] @ s @ b[:, None] + ru) @ b[None] @ s @ a)[0]
    return a, b, k, lg, phi, sg, prof


def fly(q_height: float, descent: float, n: int, seed: int = 1, h0: float = 0.003):
    """(share within TD_MAX, speed swing [m/s]) of n landings from h0 [m] at `descent` [m/s]."""
    a, b, k, lg, phi, sg, prof = loop(q_height)
    rng = np.random.default_rng(seed)
    x, xh = np.zeros((n, 3)), np.zeros((n, 3))  # relative to the target: height, speed, gust
    z_target, td, swing = h0, np.full(n, np.nan), []
    for step in range(500 + 30000):
        u = -(xh @ lg)
        x = x @ a.T + np.outer(u + ACTUATOR_ACC * rng.standard_normal(n), b)
        x[:, 2] += sg * np.sqrt(1 - phi**2) * rng.standard_normal(n)
        if step >= 500:  # after a settling hold, the target descends
            z_target -= descent * DT
            hit = np.isnan(td) & (z_target + x[:, 0] <= 0)
            td[hit] = x[hit, 1] - descent
            swing.append(x[np.isnan(td), 1])
            if not np.isnan(td).any():
                break
        y = x[:, :2] + rng.standard_normal((n, 2)) * [prof.obs_noise_pos, prof.obs_noise_vel]
        xp = xh @ a.T + np.outer(u, b)
        xh = xp + (y - xp[:, :2]) @ k.T
    return float(np.mean(-td <= TD_MAX)), float(np.std(np.concatenate(swing)))


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--episodes", type=int, default=4000)
    args = ap.parse_args(argv)
    print("| height weight | descent [mm/s] | touchdowns <= 1 cm/s | speed swing [cm/s] |\n"
          "|---|---|---|---|")
    for q_height in (0.01, 0.1, 1.0, 10.0):
        for descent in (0.0001, 0.0003, 0.0005, 0.001):
            share, swing = fly(q_height, descent, args.episodes)
            print(f"| {q_height} | {descent * 1000:.1f} | {share:.1%} | {swing * 100:.3f} |",
                  flush=True)


if __name__ == "__main__":
    main()
