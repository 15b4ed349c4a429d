"""How much a policy's rotor commands swing: the mean absolute change of each rotor's command
from one control step to the next, and its standard deviation, after the first 5 s.

Usage: python benchmarks/learning/command_smoothness.py [AGENT ...] [--env quad_env/Hover-v1]
       [--episodes 8] [--seed 1000]

AGENT: a name (`ppo`, `sac`, `td3`, `feedback`, ...: the shipped policies and the baselines) or
a run folder. Episodes seed .. seed + n - 1 per profile, as the benchmarks fly them. Prints a
Markdown table with the command.
"""

from __future__ import annotations

import argparse
import shlex
import sys

import numpy as np

from agents.evaluation.episodes import run_episodes
from agents.loading import load_agent

SETTLE_S = 5.0


def swing(agent, env_id: str, profile: str, episodes: int, seed: int) -> tuple[float, float]:
    """(mean |command change| per step, mean std of the command) [rad/s] after SETTLE_S."""
    res = run_episodes(agent, env_id, episodes, profile=profile, seed=seed, log=True)
    steps, stds = [], []
    for lg in res.logs.values():
        t, cmd = np.asarray(lg.t), np.asarray(lg.rotor_cmd)
        cmd = cmd[(t >= SETTLE_S) & np.isfinite(cmd).all(axis=1)]
        if len(cmd) > 1:
            steps.append(np.abs(np.diff(cmd, axis=0)).mean())
            stds.append(cmd.std(axis=0).mean())
    return float(np.mean(steps)), float(np.mean(stds))


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("agents", nargs="*", default=["ppo", "sac", "td3", "feedback"])
    ap.add_argument("--env", default="quad_env/Hover-v1")
    ap.add_argument("--episodes", type=int, default=8)
    ap.add_argument("--seed", type=int, default=1000)
    a = ap.parse_args(argv)
    import torch

    torch.set_num_threads(1)
    print(f"# `python benchmarks/learning/command_smoothness.py "
          f"{shlex.join(sys.argv[1:] if argv is None else argv)}`")
    print("| agent | profile | mean command change per step [rad/s] | command std [rad/s] |\n"
          "|---|---|---:|---:|")
    for spec in a.agents:
        agent = load_agent(spec, a.env)
        for profile in ("nominal", "perturbed"):
            step, std = swing(agent, a.env, profile, a.episodes, a.seed)
            print(f"| {spec} | {profile} | {step:.1f} | {std:.1f} |", flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
