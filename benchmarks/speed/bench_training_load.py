"""Training throughput on a busy machine: PPO through the SB3 adapter, idle and with another
process taking about one core (the load of `bench_contention.py`).

Usage: python benchmarks/speed/bench_training_load.py [--env quad_env/Hover-v1] [--updates 6]

The PPO block of `configs/ppo.yaml` for the env (its n_envs, n_steps, batch size, epochs,
network, VecNormalize; the perturbed training profile), torch on one thread as train.py sets
it. Each measurement is `--updates` PPO updates after one to warm up; printed: env-steps/s of
`model.learn`, idle and under load. It uses only APIs that older commits have too, so the same
script measures them (PYTHONPATH=<a checkout of the commit>).
"""

from __future__ import annotations

import argparse
import os
import platform
import sys
import time
from pathlib import Path

import numpy as np
import yaml

sys.path.insert(0, str(Path(__file__).resolve().parent))
from bench_contention import Load  # noqa: E402


def make_model(env_id: str):
    import torch
    from stable_baselines3 import PPO
    from stable_baselines3.common.vec_env import VecMonitor, VecNormalize

    import quad_env
    from quad_env.envs import SB3VecEnv

    torch.set_num_threads(1)
    root = Path(quad_env.__file__).resolve().parent.parent
    block = yaml.safe_load((root / "configs" / "ppo.yaml").read_text())[env_id]
    env = SB3VecEnv.make(env_id, block["n_envs"], max_episode_steps=block["max_episode_steps"],
                         **block.get("env_kwargs", {}))
    env = VecNormalize(VecMonitor(env), norm_obs=True, norm_reward=False, clip_obs=10.0)
    pk = dict(block["policy_kwargs"])
    pk["activation_fn"] = torch.nn.Tanh
    hyper = {k: block[k] for k in ("n_steps", "batch_size", "n_epochs", "learning_rate",
                                   "gamma", "gae_lambda", "clip_range", "ent_coef",
                                   "max_grad_norm")}
    return PPO("MlpPolicy", env, policy_kwargs=pk, seed=0, device="cpu", **hyper)


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--env", default="quad_env/Hover-v1")
    ap.add_argument("--updates", type=int, default=6, help="PPO updates per measurement")
    ap.add_argument("--rounds", type=int, default=2, help="measurements idle and under load")
    args = ap.parse_args(argv)
    model = make_model(args.env)
    per_update = model.n_steps * model.n_envs
    model.learn(per_update)  # compile, warm up
    rates = {"idle": [], "busy": []}

    def measure(kind):
        t0 = time.perf_counter()
        model.learn(per_update * args.updates, reset_num_timesteps=False)
        rates[kind].append(per_update * args.updates / (time.perf_counter() - t0))

    for _ in range(args.rounds):
        measure("idle")
    with Load(600.0):
        for _ in range(args.rounds):
            measure("busy")
    import quad_env

    print(f"# {args.env}, PPO ({per_update} steps per update, {args.updates} updates per "
          f"measurement), {platform.machine()}, {os.cpu_count()} CPUs, quad_env from "
          f"{Path(quad_env.__file__).parent.parent}; "
          f"`python benchmarks/speed/bench_training_load.py`")
    print("| idle, env-steps/s | one core busy elsewhere | busy / idle |")
    print("|---:|---:|---:|")
    i, b = np.median(rates["idle"]), np.median(rates["busy"])
    print(f"| {i:,.0f} | {b:,.0f} | {b / i:.2f} |")


if __name__ == "__main__":
    main()
