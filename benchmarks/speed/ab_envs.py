"""A/B speed of the envs: this checkout against another commit, in one process.

Usage: python benchmarks/speed/ab_envs.py --rev COMMIT [--num-envs 4096] [--task hover]
       [--profile nominal] [--pairs 8] [--single]

`--single`: the single env wrapped as `gymnasium.make` wraps it (PassiveEnvChecker,
OrderEnforcing, TimeLimit), one vehicle; otherwise the native vector env of `--num-envs`.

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

ROOT = Path(__file__).resolve().parents[2]


def load(rev: str | None, name: str, where: Path, single: bool = False):
    """The QuadVectorEnv (or QuadEnv) class of commit `rev` (None: this working tree), as
    package `name` under `where`, compiled afresh in this process."""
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
    module = importlib.import_module(f"{name}.envs.quad_env")
    return module.QuadEnv if single else module.QuadVectorEnv


def make_single(klass, task: str, profile: str):
    """A single env wrapped as gymnasium.make wraps a registered id."""
    from gymnasium.wrappers import OrderEnforcing, PassiveEnvChecker, TimeLimit

    return TimeLimit(OrderEnforcing(PassiveEnvChecker(klass(task=task, profile=profile))), 500)


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--rev", required=True, help="the other commit (B), e.g. HEAD~1")
    ap.add_argument("--num-envs", type=int, default=4096)
    ap.add_argument("--task", default="hover", choices=["hover", "circle", "maneuver"])
    ap.add_argument("--profile", default="nominal", choices=["nominal", "perturbed"])
    ap.add_argument("--pairs", type=int, default=8)
    ap.add_argument("--single", action="store_true",
                    help="the single env through gymnasium.make's wrappers (N = 1)")
    args = ap.parse_args(argv)
    if args.num_envs < 1 or args.pairs < 1:
        ap.error(f"--num-envs and --pairs must be >= 1, got {args.num_envs}, {args.pairs}")
    n = 1 if args.single else args.num_envs
    actions = np.random.default_rng(0).uniform(-0.05, 0.05, (64, n, 4)).astype(np.float32)
    if args.single:
        actions = actions[:, 0]
    with tempfile.TemporaryDirectory() as tmp:
        # Both are copies compiled in this process: against the installed package, loaded from
        # numba's cache, the same code (--rev HEAD on a clean tree) measured 3 % to 5 % apart.
        classes = {"A (this checkout)": load(None, "quad_env_a", Path(tmp), args.single),
                   f"B ({args.rev})": load(args.rev, "quad_env_b", Path(tmp), args.single)}
        envs = {}
        for name in classes:
            if args.single:
                env = make_single(classes[name], args.task, args.profile)
            else:
                env = classes[name](task=args.task, num_envs=n, max_episode_steps=500,
                                    profile=args.profile)
            env.reset(seed=0)
            for k in range(60):  # compiles, and leaves the start behind
                env.step(actions[k % 64])
            envs[name] = env
        steps = max(20, 200_000 // n) if not args.single else 60_000
        rates = {name: [] for name in envs}
        for p in range(args.pairs):
            for name in (list(envs) if p % 2 == 0 else list(envs)[::-1]):
                env, t0 = envs[name], time.perf_counter()
                for k in range(steps):
                    out = env.step(actions[k % 64])
                    if args.single and (out[2] or out[3]):
                        env.reset()
                rates[name].append(n * steps / (time.perf_counter() - t0))
    (a, ra), (b, rb) = rates.items()
    what = "single env through gymnasium.make's wrappers" if args.single else f"N = {n}"
    flags = "--single" if args.single else f"--num-envs {n}"
    print(f"# {args.task}, {args.profile}, {what}, {args.pairs} pairs of {steps} steps; "
          f"`python benchmarks/speed/ab_envs.py --rev {args.rev} {flags} --task {args.task} "
          f"--profile {args.profile}`")
    print(f"{a}: {np.median(ra):,.0f} env-steps/s; {b}: {np.median(rb):,.0f}; "
          f"A / B per pair: {' '.join(f'{x:.3f}' for x in np.array(ra) / np.array(rb))}")


if __name__ == "__main__":
    main()
