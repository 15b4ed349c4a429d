"""The cost of one gradient step (SAC, TD3) by backend (SB3 on torch, sbx on JAX), network
size, batch, optimiser and the recipes' options (layer-normalised critics, the smoothness term,
an actor updated every second step).

Usage: python benchmarks/profiling/profile_gradient_step.py [--steps 400] [--per-call 4]

Each row: `model.train(gradient_steps=k)` called steps / k times, as training calls it once
per vector step (k: `--per-call`, the recipes' `gradient_steps`), on a replay buffer of random
transitions of the Hover observation's size (30 values, 4 actions); one torch / XLA thread;
what the learner pays per update whatever the env. sbx rows (the `sbx` extra) are timed after
a first call compiles them. Prints a Markdown table with the command.
"""

from __future__ import annotations

import argparse
import time

import gymnasium as gym
import numpy as np

SMOOTH = {"weight": 100.0, "sigma": 0.05}  # the shipped SAC Hover recipe's
CASES = [  # (backend, algo, net_arch, batch, options: fused, layer_norm, smoothness, policy_delay)
    ("sb3", "sac", [256, 256], 256, {}),
    ("sb3", "sac", [64, 64], 256, {}),
    ("sb3", "sac", [64, 64], 256, {"fused": True}),
    ("sb3", "sac", [32, 32], 64, {"fused": True}),
    ("sb3", "td3", [64, 64], 256, {}),
    ("sb3", "td3", [64, 64], 256, {"fused": True}),
    ("sbx", "sac", [256, 256], 256, {}),
    ("sbx", "sac", [64, 64], 256, {}),
    ("sbx", "sac", [32, 32], 64, {}),
    ("sbx", "sac", [64, 64], 256, {"layer_norm": True}),
    ("sbx", "sac", [64, 64], 256, {"layer_norm": True, "smoothness": SMOOTH}),
    ("sbx", "sac", [64, 64], 256, {"layer_norm": True, "smoothness": SMOOTH,
                                   "policy_delay": 2}),
    ("sbx", "td3", [64, 64], 256, {}),
    ("sbx", "td3", [64, 64], 256, {"layer_norm": True, "smoothness": SMOOTH}),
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
    ap.add_argument("--steps", type=int, default=400, help="gradient steps per row")
    ap.add_argument("--per-call", type=int, default=4, help="gradient steps per train() call")
    a = ap.parse_args()
    import torch
    from stable_baselines3.common.logger import configure
    from stable_baselines3.common.vec_env import DummyVecEnv

    from agents.training.backends import algo_class
    from quad_env.extras import installed

    torch.set_num_threads(1)
    print(f"# one gradient step, one torch / XLA thread; `python "
          f"benchmarks/profiling/profile_gradient_step.py --steps {a.steps} --per-call "
          f"{a.per_call}`")
    print("| backend | algo | net | batch | options | ms per gradient step |\n"
          "|---|---|---|---:|---|---:|")
    for backend, algo, arch, batch, opt in CASES:
        if backend == "sbx" and not installed("sbx"):
            continue
        pk = {"net_arch": arch}
        if opt.get("fused"):
            pk["optimizer_kwargs"] = {"fused": True}
        if opt.get("layer_norm"):
            pk["layer_norm"] = True
        klass = algo_class(algo, backend, opt.get("smoothness"))
        extra = {"policy_delay": opt["policy_delay"]} if "policy_delay" in opt else {}
        model = klass("MlpPolicy", DummyVecEnv([RandomEnv]), batch_size=batch,
                      learning_starts=0, device="cpu", policy_kwargs=pk, **extra)
        model.set_logger(configure(None, []))
        model.learn(1000)
        model.train(gradient_steps=a.per_call, batch_size=batch)  # (sbx: compiles)
        calls = max(a.steps // a.per_call, 1)
        t0 = time.perf_counter()
        for _ in range(calls):
            model.train(gradient_steps=a.per_call, batch_size=batch)
        ms = (time.perf_counter() - t0) / (calls * a.per_call) * 1e3
        names = ", ".join(k if k != "policy_delay" else f"actor every {v}"
                          for k, v in opt.items()) or "-"
        print(f"| {backend} | {algo} | {arch} | {batch} | {names} | {ms:.2f} |", flush=True)


if __name__ == "__main__":
    main()
