"""Environment throughput: gymnasium.make (default wrappers), the native vector env (obs, reward,
autoreset included) and the SB3 adapter.

Usage: python benchmarks/bench_envs.py [--env quad_env/Hover-v0] [--steps 20000]
Prints a Markdown table of what this machine measured. Actions are the hover command plus
uniform noise of +/-0.05, which crashes vehicles now and then (resets are part of the cost);
the last row uses the hover command exactly (resets only at the 500-step time limit).
"""

from __future__ import annotations

import argparse
import os
import platform
import time

import gymnasium as gym
import numpy as np

import quad_env  # noqa: F401
from quad_env.envs import SB3VecEnv


def bench_single(env_id, steps):
    env = gym.make(env_id)
    env.reset(seed=0)
    a = np.zeros(4, np.float32)
    env.step(a)  # compile (or load the compiled code) outside the timing
    t0 = time.perf_counter()
    for _ in range(steps):
        _, _, te, tr, _ = env.step(a)
        if te or tr:
            env.reset()
    return steps / (time.perf_counter() - t0)


def bench_vector(env_id, n, total, sb3=False, spread=0.05):
    if sb3:
        env = SB3VecEnv.make(env_id, n, max_episode_steps=500)
        env.reset()
    else:
        env = gym.make_vec(env_id, num_envs=n, max_episode_steps=500)
        env.reset(seed=0)
    a = np.random.default_rng(0).uniform(-spread, spread, (n, 4)).astype(np.float32)
    steps = max(20, total // n)
    env.step(a)
    t0 = time.perf_counter()
    for _ in range(steps):
        env.step(a)
    return steps * n / (time.perf_counter() - t0)


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--env", default="quad_env/Hover-v0", help="environment id")
    ap.add_argument("--steps", type=int, default=20_000, help="env-steps per measurement")
    ap.add_argument("--sizes", type=int, nargs="+", default=[1, 64, 1024, 4096])
    args = ap.parse_args(argv)
    print(f"# {args.env}, {platform.machine()}, {os.cpu_count()} cores")
    print("| interface | N | env-steps/s |")
    print("|---|---:|---:|")
    print(f"| gymnasium.make | 1 | {bench_single(args.env, args.steps):,.0f} |")
    for n in args.sizes:
        print(f"| native vector env | {n} | {bench_vector(args.env, n, args.steps * 10):,.0f} |")
    for n in (64, 1024):
        print(f"| SB3 adapter | {n} | {bench_vector(args.env, n, args.steps * 10, True):,.0f} |")
    # the hover command exactly: no crashes, so resets only at the 500-step limit
    print(f"| native vector env, hover actions | 4096 | "
          f"{bench_vector(args.env, 4096, args.steps * 10, spread=0.0):,.0f} |")


if __name__ == "__main__":
    main()
