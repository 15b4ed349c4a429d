"""Training-quality benchmark: the shipped policies against the targets of the training issue.

Usage: python benchmarks/bench_training.py [--episodes 50]

For every run folder in policies/<algo>/<env>/ it reads the training wall-clock and steps from
meta.json and measures success over seeded episodes in the nominal and perturbed profiles (the
envs' own success definition), then prints a Markdown table with the targets, and below it the
analytic baselines on the same episodes (the comparison the targets ask for). Run it with the
machine otherwise idle; the wall-clock is what train.py recorded (it says if it ran beside
another training).
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import time

import numpy as np

from agents.analytic import AGENTS
from agents.evaluation import run_episodes
from agents.learned import LearnedAgent
from agents.loading import POLICY_DIR, load_agent

# (env name) -> (max training minutes, success nominal, success perturbed), from the issue
TARGETS = {"ppo": {"Hover-v0": (2, 0.95, 0.95), "Circle-v0": (10, 0.95, 0.95),
                   "Maneuver-v0": (60, 0.90, 0.80)},
           "sac": {"Hover-v0": (None, 0.95, 0.95), "Circle-v0": (None, 0.95, 0.95)}}


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--episodes", type=int, default=50)
    ap.add_argument("--seed", type=int, default=1000, help="first evaluation seed")
    a = ap.parse_args()
    print(f"# bench_training: {time.strftime('%Y-%m-%d %H:%M')}, {platform.machine()}, "
          f"{os.cpu_count()} CPUs; `python benchmarks/bench_training.py --episodes {a.episodes}`")
    print("\n| algo | env | steps | train wall-clock | target | success nominal | success "
          "perturbed | target | touchdown [m/s] mean / p90 / max (perturbed) |")
    print("|---|---|---:|---:|---:|---:|---:|---:|---|")
    env_ids = []
    for folder in sorted(POLICY_DIR.glob("*/*")):
        if not (folder / "meta.json").is_file():
            continue
        algo, env_name = folder.parent.name, folder.name
        meta = json.loads((folder / "meta.json").read_text())
        env_id = meta["env_id"]
        env_ids.append(env_id)
        rates, td = measure(LearnedAgent.load(folder, env_id), env_id, a.episodes, a.seed)
        minutes, s_nom, s_per = TARGETS.get(algo, {}).get(env_name, (None, None, None))
        # RL wall-clock plus a warm start's (collection and regression; recorded apart)
        wall = (meta["wall_clock_s"] + meta.get("pretrain", {}).get("wall_clock_s", 0.0)) / 60
        wall_target = f"<= {minutes} min" if minutes else "-"
        succ_target = f">= {s_nom:.0%} / {s_per:.0%}" if s_nom else "-"
        print(f"| {algo} | {env_name} | {meta['timesteps']:,} | {wall:.1f} min | {wall_target} "
              f"| {rates[0]:.0%} | {rates[1]:.0%} | {succ_target} | {td} |")
    print("\n| baseline | env | success nominal | success perturbed | touchdown [m/s] mean / p90 / "
          "max (perturbed) |")
    print("|---|---|---:|---:|---|")
    for env_id in sorted(set(env_ids)):
        for name in AGENTS:
            rates, td = measure(load_agent(name, env_id), env_id, a.episodes, a.seed)
            print(f"| {name} | {env_id.split('/')[-1]} | {rates[0]:.0%} | {rates[1]:.0%} | {td} |")


def measure(agent, env_id: str, episodes: int, seed: int) -> tuple[list[float], str]:
    """Success rates (nominal, perturbed) and, for the Maneuver, the perturbed touchdowns."""
    rates, td = [], "-"
    for prof in ("nominal", "perturbed"):
        res = run_episodes(agent, env_id, episodes, profile=prof, seed=seed)
        rates.append(res.rate())
        if env_id.endswith("Maneuver-v0") and prof == "perturbed":
            v = np.array([e["touchdown_speed_final"] for e in res.episodes if e["has_touchdown"]])
            td = (f"{v.mean():.4f} / {np.percentile(v, 90):.4f} / {v.max():.4f} "
                  f"({v.size} touchdowns)") if v.size else "no touchdown"
    return rates, td


if __name__ == "__main__":
    main()
