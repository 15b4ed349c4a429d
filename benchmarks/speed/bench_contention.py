"""Speed on a busy machine: the vector env and the dynamics, idle and with another process
taking about one core, with the default thread count and with one thread.

Usage: python benchmarks/speed/bench_contention.py [--sizes 1024 4096] [--rounds 5] [--seconds 0.4]

The load is this script's own child processes, stopped at the end (and after --max-load-s in any
case): one busy loop and one half-duty loop (5 ms busy, 5 ms asleep), about one core in all, as
another program, a CI job beside this one or a second Ray trial would take. Every case is built
once in this process; the measurements alternate case by case in rounds of --seconds each, idle
rounds first, and each cell is the median over the rounds (min - max in brackets).
"""

from __future__ import annotations

import argparse
import multiprocessing as mp
import os
import platform
import time

import numpy as np

import quad_env  # noqa: F401  (registers the ids)
from quad_env import dynamics, threads, vehicles
from quad_env.envs import QuadVectorEnv


def _busy(duty: float, until: float) -> None:
    """Spin `duty` of every 10 ms until the wall-clock time `until`."""
    while time.time() < until:
        t0 = time.perf_counter()
        while time.perf_counter() - t0 < 0.01 * duty:
            pass
        if duty < 1.0:
            time.sleep(0.01 * (1.0 - duty))


class Load:
    """One busy and one half-duty process (about one core), for at most `max_s` seconds."""

    def __init__(self, max_s: float):
        until = time.time() + max_s
        ctx = mp.get_context("spawn")
        self.procs = [ctx.Process(target=_busy, args=(d, until), daemon=True) for d in (1.0, 0.5)]

    def __enter__(self):
        for p in self.procs:
            p.start()
        time.sleep(0.5)  # let them start spinning
        return self

    def __exit__(self, *exc):
        for p in self.procs:
            p.terminate()
            p.join()


def env_case(n: int, num_threads: int | None):
    env = QuadVectorEnv("hover", n, max_episode_steps=500, num_threads=num_threads)
    env.reset(seed=0)
    acts = np.random.default_rng(0).uniform(-0.05, 0.05, (64, n, 4)).astype(np.float32)
    for k in range(60):  # compiles, and leaves the start behind
        env.step(acts[k % 64])

    def run(seconds: float) -> float:
        steps, t0 = 0, time.perf_counter()
        while time.perf_counter() - t0 < seconds:
            env.step(acts[steps % 64])
            steps += 1
        return n * steps / (time.perf_counter() - t0)

    return run


def dynamics_case(n: int, num_threads: int | None):
    p = vehicles.get("ae352")
    s0 = dynamics.hover_state(p, n)
    steps = max(10, 400_000 // n)
    cmds = np.full((steps, n, 4), p.hover_rotor_speed)
    cmds[:, :, 0] *= 1.001
    out = np.empty((steps + 1, n, dynamics.STATE_DIM))
    dynamics.rollout(p, s0, cmds[:2], 0.01, num_threads=num_threads)  # compile

    def run(seconds: float) -> float:
        calls, t0 = 0, time.perf_counter()
        while time.perf_counter() - t0 < seconds:
            dynamics.rollout(p, s0, cmds, 0.01, out=out, num_threads=num_threads)
            calls += 1
        return n * steps * calls / (time.perf_counter() - t0)

    return run


def measure(cases: dict, rounds: int, seconds: float) -> dict:
    rates = {name: [] for name in cases}
    for _ in range(rounds):
        for name, run in cases.items():
            rates[name].append(run(seconds))
    return rates


def cell(r: list[float]) -> str:
    return f"{np.median(r) / 1e6:.2f} M ({min(r) / 1e6:.2f} - {max(r) / 1e6:.2f})"


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--sizes", type=int, nargs="+", default=[1024, 4096])
    ap.add_argument("--rounds", type=int, default=5)
    ap.add_argument("--seconds", type=float, default=0.4, help="length of one measurement")
    ap.add_argument("--max-load-s", type=float, default=600.0,
                    help="the load processes stop by themselves after this long")
    args = ap.parse_args(argv)
    if args.rounds < 1 or args.seconds <= 0 or min(args.sizes) < 1:
        ap.error("--rounds, --seconds and --sizes must be positive")
    default = threads.default_threads()
    cases = {}
    for n in args.sizes:
        for nt in (None, 1):
            label = f"default ({default})" if nt is None else "1"
            cases[("native vector env", n, label)] = env_case(n, nt)
    n_dyn = max(args.sizes)
    for nt in (None, 1):
        label = f"default ({default})" if nt is None else "1"
        cases[("dynamics.rollout", n_dyn, label)] = dynamics_case(n_dyn, nt)
    idle = measure(cases, args.rounds, args.seconds)
    with Load(args.max_load_s):
        busy = measure(cases, args.rounds, args.seconds)
    print(f"# {platform.machine()}, {os.cpu_count()} CPUs ({threads.available_cpus()} available "
          f"to this process); env-steps/s (vector env) or vehicle-steps/s (dynamics), median "
          f"(min - max) of {args.rounds} rounds of {args.seconds} s; "
          f"`python benchmarks/speed/bench_contention.py`")
    print("| case | N | threads | idle | one core busy elsewhere | busy / idle | busy / one "
          "thread busy |")
    print("|---|---:|---|---:|---:|---:|---:|")
    for key in cases:
        what, n, label = key
        one = busy[(what, n, "1")]
        print(f"| {what} | {n} | {label} | {cell(idle[key])} | {cell(busy[key])} | "
              f"{np.median(busy[key]) / np.median(idle[key]):.2f} | "
              f"{np.median(busy[key]) / np.median(one):.2f} |")


if __name__ == "__main__":
    main()
