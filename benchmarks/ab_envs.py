"""A/B speed of the native vector env: this checkout against another commit, in one process.

Usage: python benchmarks/ab_envs.py --rev COMMIT [--num-envs 4096] [--task hover]
       [--profile nominal] [--pairs 8]

This machine's speed drifts by up to 2x within minutes, so runs of `bench_envs.py` minutes apart
compare the machine as much as the code. Here both versions live in one process: the other
commit's `quad_env` is extracted with `git archive`, this checkout's copied, both imported under
other names and compiled afresh by numba (about two minutes); their timings alternate, A B B A
..., on the same jittered actions as `bench_envs.py`. Prints the median env-steps/s of each and
the ratio of every pair.
"""

from __future__ import annotations

import argparse
import importlib
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]


def load(rev: str | None, name: str, where: Path):
    """The QuadVectorEnv class of commit `rev` (None: this working tree), as package `name`
    under `where`, compiled afresh in this process."""
    if rev is None:
        shutil.copytree(ROOT / "quad_env", where / name,
                        ignore=shutil.ignore_patterns("__pycache__"))
    else:
        archive = subprocess.run(["git", "-C", str(ROOT), "archive", rev, "quad_env"],
                                 check=True, capture_output=True).stdout
        subprocess.run(["tar", "-x", "-C", str(where)], input=archive, check=True)
        (where / "quad_env").rename(where / name)
    if str(where) not in sys.path:
        sys.path.insert(0, str(where))
    return importlib.import_module(f"{name}.envs.quad_env").QuadVectorEnv


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--rev", required=True, help="the other commit (B), e.g. HEAD~1")
    ap.add_argument("--num-envs", type=int, default=4096)
    ap.add_argument("--task", default="hover", choices=["hover", "circle", "maneuver"])
    ap.add_argument("--profile", default="nominal", choices=["nominal", "perturbed"])
    ap.add_argument("--pairs", type=int, default=8)
    args = ap.parse_args(argv)
    if args.num_envs < 1 or args.pairs < 1:
        ap.error(f"--num-envs and --pairs must be >= 1, got {args.num_envs}, {args.pairs}")
    n = args.num_envs
    actions = np.random.default_rng(0).uniform(-0.05, 0.05, (64, n, 4)).astype(np.float32)
    with tempfile.TemporaryDirectory() as tmp:
        # Both are copies compiled in this process: against the installed package, loaded from
        # numba's cache, the same code (--rev HEAD on a clean tree) measured 3 % to 5 % apart.
        classes = {"A (this checkout)": load(None, "quad_env_a", Path(tmp)),
                   f"B ({args.rev})": load(args.rev, "quad_env_b", Path(tmp))}
        envs = {}
        for name in classes:
            env = classes[name](task=args.task, num_envs=n, max_episode_steps=500,
                                profile=args.profile)
            env.reset(seed=0)
            for k in range(60):  # compiles, and leaves the start behind
                env.step(actions[k % 64])
            envs[name] = env
        steps = max(20, 200_000 // n)
        rates = {name: [] for name in envs}
        for p in range(args.pairs):
            for name in (list(envs) if p % 2 == 0 else list(envs)[::-1]):
                env, t0 = envs[name], time.perf_counter()
                for k in range(steps):
                    env.step(actions[k % 64])
                rates[name].append(n * steps / (time.perf_counter() - t0))
    (a, ra), (b, rb) = rates.items()
    print(f"# {args.task}, {args.profile}, N = {n}, {args.pairs} pairs of {steps} steps; "
          f"`python benchmarks/ab_envs.py --rev {args.rev} --num-envs {n} --task {args.task} "
          f"--profile {args.profile}`")
    print(f"{a}: {np.median(ra):,.0f} env-steps/s; {b}: {np.median(rb):,.0f}; "
          f"A / B per pair: {' '.join(f'{x:.3f}' for x in np.array(ra) / np.array(rb))}")


if __name__ == "__main__":
    main()
