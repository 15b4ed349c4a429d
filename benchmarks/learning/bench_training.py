"""Training benchmark: the README's training command per algorithm x task x seed, against the
targets of the training issue.

Usage: python benchmarks/learning/bench_training.py [--algos ppo sac td3]
       [--tasks Hover Circle Maneuver]
           [--seeds 0 1 2] [--train] [--runs runs/bench] [--episodes 50] [--no-records]

Seed 0 is the shipped policy (`policies/<algo>/<env>`, trained by exactly that command; TD3
ships Hover only). Other seeds are run folders `<runs>/<algo>_<task>_s<seed>`; with `--train` a
missing one is trained first with the README's command (`python train.py --algo A --env E --seed
S --run-dir F`), one at a time. Every run is then evaluated on seeded episodes (the envs' own
success definition): 50 per profile, 100 for the Maneuver (the issue's numbers), seeds 1000 on;
the feedback baseline flies the same episodes. It prints one row per run, then the medians and
worst seeds against the targets, and copies each run's small files (config.yaml, meta.json,
evaluations.csv) to docs/training_runs/ for the learning curves
(`benchmarks/learning/plot_training.py`); `--no-records` leaves them (runs that are not the
recipes').
Wall-clock is what train.py recorded: RL training plus a warm start's, without process start.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import shutil
import subprocess
import sys
import time
from pathlib import Path

import numpy as np

from agents.evaluation.episodes import run_episodes
from agents.learned import LearnedAgent
from agents.loading import SHIPPED, load_agent
from quad_env.registration import VERSION

ROOT = Path(__file__).resolve().parents[2]
CURVES = ROOT / "docs" / "training_runs"
POLICY_DIR = ROOT / "policies"  # this checkout's (the import may resolve to another)
TASKS = ("Hover", "Circle", "Maneuver")
FEEDBACK = "feedback"  # a bound: at least the feedback baseline's rate on the same episodes
# (algo, task) -> (median wall-clock bound [min], nominal bound, perturbed bound); None: none
# (the off-policy issue's: SAC and TD3 from scratch, Hover in 3 min, SAC Circle in 15; the
# Maneuver from scratch: 30 min, every nominal episode, the baseline's perturbed rate)
TARGETS = {("ppo", "Hover"): (0.75, 0.95, 0.95), ("ppo", "Circle"): (4, 0.95, 0.95),
           ("ppo", "Maneuver"): (30, 1.0, FEEDBACK), ("sac", "Hover"): (3, 0.95, 0.95),
           ("sac", "Circle"): (15, 0.95, 0.95), ("sac", "Maneuver"): (30, 1.0, FEEDBACK),
           ("td3", "Hover"): (3, 0.95, 0.95)}


def run_folder(algo: str, task: str, seed: int, runs: Path) -> Path:
    """Seed 0 is the shipped policy where the algorithm ships one for the task."""
    if seed == 0 and f"quad_env/{task}-v{VERSION}" in SHIPPED[algo]:
        return POLICY_DIR / algo / f"{task}-v{VERSION}"
    return runs / f"{algo}_{task}_s{seed}"


def train(algo: str, task: str, seed: int, folder: Path) -> None:
    cmd = [sys.executable, "train.py", "--algo", algo, "--env", f"quad_env/{task}-v{VERSION}",
           "--seed", str(seed), "--run-dir", os.path.relpath(folder, ROOT), "--no-progress"]
    print(f"training: {' '.join(cmd[1:])}", file=sys.stderr, flush=True)
    subprocess.run(cmd, cwd=ROOT, check=True, stdout=sys.stderr,  # the tables stay on stdout
                   env={**os.environ, "OMP_NUM_THREADS": "1"})


def rates(agent, env_id: str, episodes: int, seed: int) -> list[float]:
    return [run_episodes(agent, env_id, episodes, profile=p, seed=seed).rate()
            for p in ("nominal", "perturbed")]


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--algos", nargs="+", default=["ppo", "sac"], choices=["ppo", "sac", "td3"])
    ap.add_argument("--tasks", nargs="+", default=list(TASKS), choices=TASKS)
    ap.add_argument("--seeds", nargs="+", type=int, default=[0, 1, 2])
    ap.add_argument("--runs", type=Path, default=ROOT / "runs" / "bench",
                    help="folder of the runs of seeds other than 0")
    ap.add_argument("--train", action="store_true", help="train the runs that are missing")
    ap.add_argument("--episodes", type=int, default=50, help="per profile (Maneuver: 2x)")
    ap.add_argument("--seed", type=int, default=1000, help="first evaluation seed")
    ap.add_argument("--no-records", dest="records", action="store_false",
                    help="do not copy the runs' records to docs/training_runs (for runs that "
                         "are not the recipes')")
    a = ap.parse_args()
    print(f"# bench_training: {time.strftime('%Y-%m-%d %H:%M')}, {platform.machine()}, "
          f"{os.cpu_count()} CPUs; `python benchmarks/learning/bench_training.py "
          f"{' '.join(sys.argv[1:])}`")
    print("\n| algo | task | seed | env steps | wall-clock [min] | success nominal | success "
          "perturbed | feedback perturbed | commit |")
    print("|---|---|---:|---:|---:|---:|---:|---:|---|")
    feedback: dict[str, list[float]] = {}
    summary = {}
    for algo in a.algos:
        for task in a.tasks:
            env_id = f"quad_env/{task}-v{VERSION}"
            n = a.episodes * (2 if task == "Maneuver" else 1)
            if task not in feedback:
                feedback[task] = rates(load_agent("feedback", env_id), env_id, n, a.seed)
            rows = []
            for seed in a.seeds:
                folder = run_folder(algo, task, seed, a.runs)
                if not (folder / "meta.json").is_file():
                    if not a.train:
                        print(f"| {algo} | {task} | {seed} | (no run: --train) |||||")
                        continue
                    train(algo, task, seed, folder)
                meta = json.loads((folder / "meta.json").read_text())
                wall = (meta["wall_clock_s"] + meta.get("pretrain", {}).get("wall_clock_s", 0.0))
                nom, per = rates(LearnedAgent.load(folder, env_id), env_id, n, a.seed)
                rows.append((wall / 60, nom, per))
                print(f"| {algo} | {task} | {seed} | {meta['timesteps']:,} | {wall / 60:.2f} | "
                      f"{nom:.0%} | {per:.0%} | {feedback[task][1]:.0%} | "
                      f"{(meta.get('git_commit') or '?')[:10]} |", flush=True)
                if a.records:
                    dest = CURVES / f"{algo}_{task}_s{seed}"
                    dest.mkdir(parents=True, exist_ok=True)
                    for name in ("config.yaml", "meta.json", "evaluations.csv"):
                        if (folder / name).is_file():
                            shutil.copy(folder / name, dest / name)
            if rows:
                summary[(algo, task)] = np.array(rows)
    print("\n| algo | task | seeds | median wall-clock [min] | target | worst nominal | worst "
          "perturbed | target (nominal / perturbed) | met |")
    print("|---|---|---:|---:|---:|---:|---:|---:|---|")
    for (algo, task), r in summary.items():
        minutes, s_nom, s_per = TARGETS.get((algo, task), (None, None, None))
        s_per_v = feedback[task][1] if s_per == FEEDBACK else s_per
        ok = ((minutes is None or np.median(r[:, 0]) <= minutes)
              and (s_nom is None or r[:, 1].min() >= s_nom)
              and (s_per_v is None or r[:, 2].min() >= s_per_v))
        target = " / ".join("-" if b is None else f"{b:.0%}" for b in (s_nom, s_per_v)) + (
            " (feedback)" if s_per == FEEDBACK else "")
        print(f"| {algo} | {task} | {len(r)} | {np.median(r[:, 0]):.2f} | "
              f"{'<= ' + str(minutes) if minutes else '-'} | {r[:, 1].min():.0%} | "
              f"{r[:, 2].min():.0%} | {target} | {'yes' if ok else 'no'} |")


if __name__ == "__main__":
    main()
