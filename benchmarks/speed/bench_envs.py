"""Environment throughput: gymnasium.make (default wrappers), the native vector env (obs, reward,
autoreset included) and the SB3 adapter.

Usage: python benchmarks/speed/bench_envs.py [--env quad_env/Hover-v1] [--steps 20000]
       [--profile nominal] [--sizes 1 64 1024 4096]
Prints a Markdown table of what this machine measured. Actions (Hover, from its start):
- jitter: the hover command plus fresh uniform noise of +/-0.05 every step (cycled from 64
  pre-drawn arrays): diverse states, like an untrained policy's; the vehicles wander off and
  crash after about 70 steps (median), so about 1.2 % of them reset every step;
- offset: hover plus a constant +/-0.05 per vehicle and rotor: vehicles drift off and crash,
  about 3 % of them end their episode and reset every step (a worst case for resets);
- hover: the hover command exactly (nothing varies: every branch goes the same way each step,
  libm's exp takes its fast path on the exact zeros, and episodes end only at the 500-step
  limit, so this is an upper bound).
Each vector row is the median of 3 runs of a whole number of 256-step blocks (at least one:
the noisy profiles draw each vehicle's noise 256 steps at a time, so every run pays the same
share of that; this machine's timings vary by +/- 20 % from run to run); the column
"ends/step" is the fraction of vehicles whose episode ended per step.
"""

from __future__ import annotations

import argparse
import os
import platform
import sys
import time

import gymnasium as gym
import numpy as np

import quad_env  # noqa: F401
from quad_env.envs import PROFILES, SB3VecEnv
from quad_env.envs.core import NOISE_BLOCK


def action_bank(n: int, mode: str) -> np.ndarray:
    """(64, n, 4) actions to cycle through (see the module docstring)."""
    rng = np.random.default_rng(0)
    if mode == "jitter":
        return rng.uniform(-0.05, 0.05, (64, n, 4)).astype(np.float32)
    if mode == "offset":
        return np.repeat(rng.uniform(-0.05, 0.05, (1, n, 4)), 64, axis=0).astype(np.float32)
    if mode == "hover":
        return np.zeros((64, n, 4), np.float32)
    raise ValueError(f"unknown action mode {mode!r}; expected jitter, offset or hover")


def bench_single(env_id, steps, profile, mode="jitter", render=False):
    env = gym.make(env_id, profile=profile, render_mode="rgb_array" if render else None)
    env.reset(seed=0)
    bank = action_bank(1, mode)[:, 0]
    env.step(bank[0])  # compile (or load the compiled code) outside the timing
    steps = steps // 40 if render else steps
    t0 = time.perf_counter()
    for k in range(steps):
        _, _, te, tr, _ = env.step(bank[k % 64])
        if render:
            env.render()
        if te or tr:
            env.reset()
    return steps / (time.perf_counter() - t0)


def bench_vector(env_id, n, total, profile, sb3=False, mode="jitter", autoreset="next_step"):
    """(env-steps/s, fraction of vehicles whose episode ended per step). With autoreset
    "disabled", the finished sub-envs are reset after each step (reset_mask), as a user must."""
    if sb3:
        env = SB3VecEnv.make(env_id, n, max_episode_steps=500, profile=profile)
        env.reset()
    else:
        env = gym.make_vec(env_id, num_envs=n, max_episode_steps=500, profile=profile,
                           autoreset_mode=autoreset)
        env.reset(seed=0)
    manual = not sb3 and env.autoreset_mode.name == "DISABLED"
    bank = action_bank(n, mode)
    steps = NOISE_BLOCK * max(1, round(total / n / NOISE_BLOCK))
    env.step(bank[0])
    rates, ends = [], 0
    for _ in range(3):
        t0 = time.perf_counter()
        for k in range(steps):
            if sb3:
                env.step_async(bank[k % 64])
                _, _, done, _ = env.step_wait()
            else:
                _, _, te, tr, _ = env.step(bank[k % 64])
                done = te | tr
                if manual and done.any():
                    env.reset(options={"reset_mask": done})
            ends += int(done.sum())
        rates.append(steps * n / (time.perf_counter() - t0))
    return float(np.median(rates)), ends / (3 * steps * n)


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--env", default="quad_env/Hover-v1", help="environment id")
    ap.add_argument("--steps", type=int, default=20_000, help="env-steps per measurement")
    ap.add_argument("--sizes", type=int, nargs="+", default=[1, 64, 1024, 4096])
    ap.add_argument("--profile", default="nominal", choices=sorted(PROFILES))
    args = ap.parse_args(argv)
    print(f"# {args.env}, profile {args.profile}, {platform.machine()}, {os.cpu_count()} cores, "
          f"{time.strftime('%Y-%m-%d %H:%M %Z')}; "
          f"`python benchmarks/speed/bench_envs.py "
          f"{' '.join(sys.argv[1:] if argv is None else argv)}`")
    print("| interface | autoreset | N | actions | ends/step | env-steps/s |")
    print("|---|---|---:|---|---:|---:|")
    rate = bench_single(args.env, args.steps, args.profile)
    print(f"| gymnasium.make | - | 1 | jitter | - | {rate:,.0f} |")
    rate = bench_single(args.env, args.steps, args.profile, render=True)
    print(f"| gymnasium.make, render_mode='rgb_array', a frame every step | - | 1 | jitter | - | "
          f"{rate:,.0f} |")
    big = max(args.sizes)
    rows = [("native vector env", "next_step", n, False, "jitter") for n in args.sizes]
    rows += [("native vector env", m, big, False, "jitter") for m in ("same_step", "disabled")]
    rows += [("SB3 adapter", "same_step", n, True, "jitter") for n in (64, 1024)]
    rows += [("native vector env", "next_step", big, False, m) for m in ("offset", "hover")]
    for name, autoreset, n, sb3, mode in rows:
        rate, ends = bench_vector(args.env, n, args.steps * 10, args.profile, sb3, mode,
                                  autoreset)
        print(f"| {name} | {autoreset} | {n} | {mode} | {ends:.2%} | {rate:,.0f} |")


if __name__ == "__main__":
    main()
