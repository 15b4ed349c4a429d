"""Dynamics throughput: steps per second through `quad_env.dynamics.rollout`.

Usage: python benchmarks/speed/bench_dynamics.py [--steps-total 4000000] [--integrator rk4]
Prints a Markdown table; numbers are what this machine measured (compilation excluded), with
the trajectory freshly allocated by each call and written into a reused `out` array (a fresh
one costs the operating system zeroing its pages: 136 bytes per vehicle-step).
"""

from __future__ import annotations

import argparse
import os
import platform
import time

import numpy as np

from quad_env import dynamics, vehicles


def measure(n: int, total: int, integrator: str, substeps: int) -> tuple[float, float]:
    """Vehicle-steps/s through rollout: (a fresh trajectory each call, into a reused `out`)."""
    p = vehicles.get("ae352")
    s0 = dynamics.hover_state(p, n)
    steps = max(10, total // n)
    cmds = np.full((steps, n, 4), p.hover_rotor_speed)
    cmds[:, :, 0] *= 1.001  # a slow tumble, so nothing is trivially constant
    dynamics.rollout(p, s0, cmds[:2], 0.01, integrator=integrator, substeps=substeps)  # compile
    buf = np.empty((steps + 1, n, dynamics.STATE_DIM))
    rates = []
    for out in (None, buf):
        best = np.inf
        for _ in range(3):
            t0 = time.perf_counter()
            dynamics.rollout(p, s0, cmds, 0.01, integrator=integrator, substeps=substeps, out=out)
            best = min(best, time.perf_counter() - t0)
        rates.append(steps * n / best)
    return rates[0], rates[1]


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--steps-total", type=int, default=4_000_000,
                    help="vehicle-steps per measurement")
    ap.add_argument("--integrator", default="rk4", choices=list(dynamics.INTEGRATORS))
    ap.add_argument("--substeps", type=int, default=1)
    ap.add_argument("--sizes", type=int, nargs="+", default=[1, 64, 1024, 4096])
    args = ap.parse_args(argv)
    print(f"# dynamics.rollout, integrator={args.integrator}, substeps={args.substeps}, "
          f"{platform.processor() or platform.machine()}, {os.cpu_count()} cores")
    print("| N vehicles | vehicle-steps/s, fresh trajectory | vehicle-steps/s, into `out` |")
    print("|---:|---:|---:|")
    for n in args.sizes:
        fresh, reused = measure(n, args.steps_total, args.integrator, args.substeps)
        print(f"| {n} | {fresh:,.0f} | {reused:,.0f} |")


if __name__ == "__main__":
    main()
