"""The cost of one SB3 gradient step (SAC, TD3) by network size, batch and optimiser.

Usage: python benchmarks/profiling/profile_gradient_step.py [--steps 300]

Each row: `model.train(gradient_steps=N)` on a replay buffer of random transitions of the
Hover observation's size (30 values, 4 actions), one torch thread, what the learner pays per
update whatever the env. Prints a Markdown table with the command.
"""

from __future__ import annotations

import argparse
import time

import gymnasium as gym
import numpy as np

CASES = [  # (algo, net_arch, batch, optimizer_kwargs)
    ("sac", [256, 256], 256, {}),
    ("sac", [64, 64], 256, {}),
    ("sac", [64, 64], 256, {"fused": True}),
    ("sac", [64, 64], 64, {"fused": True}),
    ("sac", [32, 32], 64, {"fused": True}),
    ("td3", [64, 64], 256, {}),
    ("td3", [64, 64], 256, {"fused": True}),
    ("td3", [64, 64], 128, {"fused": True}),
]


class RandomEnv(gym.Env):
    observation_space = gym.spaces.Box(-10, 10, (30,), np.float32)
    action_space = gym.spaces.Box(-1, 1, (4,), np.float32)

    def reset(self, *, seed=None, options=None):
        return np.zeros(30, np.float32), {}

    def step(self, action):
        return np.random.standard_normal(30).astype(np.float32), 1.0, False, False, {}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--steps", type=int, default=300, help="gradient steps per row")
    a = ap.parse_args()
    import torch
    from stable_baselines3 import SAC, TD3
    from stable_baselines3.common.logger import configure
    from stable_baselines3.common.vec_env import DummyVecEnv

    torch.set_num_threads(1)
    print(f"# one SB3 gradient step, one torch thread; `python "
          f"benchmarks/profiling/profile_gradient_step.py --steps {a.steps}`")
    print("| algo | net | batch | Adam | ms per gradient step |\n|---|---|---:|---|---:|")
    for algo, arch, batch, opt in CASES:
        klass = {"sac": SAC, "td3": TD3}[algo]
        model = klass("MlpPolicy", DummyVecEnv([RandomEnv]), batch_size=batch,
                      learning_starts=0, device="cpu",
                      policy_kwargs={"net_arch": arch, "optimizer_kwargs": opt})
        model.set_logger(configure(None, []))
        model.learn(1000)
        t0 = time.perf_counter()
        model.train(gradient_steps=a.steps, batch_size=batch)
        ms = (time.perf_counter() - t0) / a.steps * 1e3
        print(f"| {algo} | {arch} | {batch} | {'fused' if opt else 'default'} | {ms:.2f} |")


if __name__ == "__main__":
    main()
