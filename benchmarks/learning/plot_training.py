"""Learning curves of the training benchmark's runs (docs/training_runs/, written by
benchmarks/learning/bench_training.py): one figure per task, and a small summary for the README.

Usage: python benchmarks/learning/plot_training.py [--runs docs/training_runs] [--out docs/images]

Per task: success rate (perturbed solid, nominal dotted) and perturbed position RMSE against
env steps and against wall-clock (any warm start's time included), PPO and SAC side by side, the
seeds overlaid, and the feedback baseline's level on the same evaluation episodes as a dashed
line. The evaluations are train.py's own (the config's `eval` episodes, seeds 10000 on).
"""

from __future__ import annotations

import argparse
import csv
import functools
import json
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
import yaml  # noqa: E402

from agents.evaluation.episodes import run_episodes  # noqa: E402
from agents.loading import load_agent  # noqa: E402
from quad_env.registration import VERSION  # noqa: E402

ROOT = Path(__file__).resolve().parents[2]
ALGOS = ("ppo", "sac")  # side by side per task; other folders (td3, variants): plot_variant
SUMMARY_COLOURS = {"ppo": "tab:blue", "sac": "tab:red", "td3": "tab:green"}
SEED_COLOURS = ("tab:blue", "tab:orange", "tab:green", "tab:red", "tab:purple")


def load_runs(folder: Path) -> dict:
    """(algo, task) -> list of (seed, columns of evaluations.csv, warm-start seconds, eval)."""
    runs: dict = {}
    for run in sorted(folder.glob("*_s*")):
        if not (run / "evaluations.csv").is_file():
            continue
        algo, task, seed = run.name.split("_")
        with open(run / "evaluations.csv") as f:
            rows = list(csv.DictReader(f))
        cols = {k: np.array([float(r[k]) for r in rows]) for k in rows[0]}
        meta = json.loads((run / "meta.json").read_text())
        conf = yaml.safe_load((run / "config.yaml").read_text())["config"]
        warm = meta.get("pretrain", {}).get("wall_clock_s", 0.0)
        runs.setdefault((algo, task), []).append((int(seed[1:]), cols, warm, conf["eval"]))
    return runs


def feedback_level(task: str, ev: dict) -> dict:
    """The feedback baseline on train.py's evaluation episodes (SuccessEval: seeds 10000 on)."""
    return _feedback_level(task, ev["n_episodes"],
                           tuple(ev.get("profiles", ["nominal", "perturbed"])))


@functools.cache  # each figure asks again for the same episodes
def _feedback_level(task: str, n_episodes: int, profiles: tuple[str, ...]) -> dict:
    env_id = f"quad_env/{task}-v{VERSION}"
    agent = load_agent("feedback", env_id)
    out = {}
    for prof in profiles:
        res = run_episodes(agent, env_id, n_episodes, profile=prof, seed=10_000)
        out[prof] = (res.rate(), res.mean("pos_rmse"))
    return out


def plot_task(task: str, runs: dict, out: Path) -> Path:
    fig, axes = plt.subplots(2, 4, figsize=(16, 6.5), sharey="row")
    level = None
    for j, algo in enumerate(ALGOS):
        for k, xkey in enumerate(("timesteps", "wall_s")):
            col = 2 * j + k
            ax_s, ax_e = axes[0, col], axes[1, col]
            for seed, c, warm, ev in runs.get((algo, task), []):
                level = level or feedback_level(task, ev)
                x = c["timesteps"] / 1e6 if xkey == "timesteps" else (c["wall_s"] + warm) / 60
                colour = SEED_COLOURS[seed % len(SEED_COLOURS)]
                ax_s.plot(x, 100 * c["success_perturbed"], "-o", ms=3, color=colour,
                          label=f"seed {seed}")
                ax_s.plot(x, 100 * c["success_nominal"], ":", color=colour)
                ax_e.semilogy(x, np.maximum(c["pos_rmse_perturbed"], 1e-4), "-o", ms=3,
                              color=colour)
            if level:
                ax_s.axhline(100 * level["perturbed"][0], color="k", ls="--", lw=1,
                             label="feedback baseline")
                ax_e.axhline(level["perturbed"][1], color="k", ls="--", lw=1)
            ax_s.set_title(f"{algo.upper()} {task}")
            ax_e.set_xlabel("env steps [M]" if xkey == "timesteps"
                            else "wall-clock [min] (any warm start included)")
            ax_s.grid(alpha=0.3)
            ax_e.grid(alpha=0.3, which="both")
            if not runs.get((algo, task)):
                ax_s.text(0.5, 0.5, "no runs", transform=ax_s.transAxes, ha="center")
    axes[0, 0].set_ylabel("success [%] (perturbed solid,\nnominal dotted)")
    axes[1, 0].set_ylabel("position RMSE, perturbed [m]")
    axes[0, 0].set_ylim(-5, 105)
    handles, labels = [], []
    for ax in axes[0]:
        for h, lab in zip(*ax.get_legend_handles_labels(), strict=True):
            if lab not in labels:
                handles.append(h)
                labels.append(lab)
    fig.legend(handles, labels, loc="lower center", ncol=len(labels), frameon=False)
    fig.suptitle(f"{task}-v{VERSION}: train.py's evaluations during training (RL env steps; "
                 f"wall-clock includes any warm start)", fontsize=11)
    fig.tight_layout(rect=(0, 0.05, 1, 1))
    path = out / f"training_{task}.png"
    fig.savefig(path, dpi=80)
    plt.close(fig)
    return path


def plot_variant(algo: str, task: str, runs: dict, out: Path) -> Path:
    """A run of another recipe (a folder named <name>_<task>_s<seed>, e.g. ppo-scratch):
    success and RMSE against wall-clock, with the feedback baseline's level."""
    fig, (ax_s, ax_e) = plt.subplots(1, 2, figsize=(10, 3.2))
    for seed, c, warm, ev in runs[(algo, task)]:
        level = feedback_level(task, ev)
        x = (c["wall_s"] + warm) / 60
        ax_s.plot(x, 100 * c["success_perturbed"], "-o", ms=3, label=f"perturbed, seed {seed}")
        ax_s.plot(x, 100 * c["success_nominal"], ":o", ms=3, label=f"nominal, seed {seed}")
        ax_e.semilogy(x, np.maximum(c["pos_rmse_perturbed"], 1e-4), "-o", ms=3)
    ax_s.axhline(100 * level["perturbed"][0], color="k", ls="--", lw=1, label="feedback")
    ax_e.axhline(level["perturbed"][1], color="k", ls="--", lw=1)
    ax_s.set_ylabel("success [%]")
    ax_e.set_ylabel("position RMSE, perturbed [m]")
    for ax in (ax_s, ax_e):
        ax.set_xlabel("wall-clock [min]")
        ax.grid(alpha=0.3)
    ax_s.set_ylim(-5, 105)
    ax_s.legend(fontsize=8)
    fig.suptitle(f"{task}-v{VERSION}, {algo}", fontsize=10)
    fig.tight_layout()
    path = out / f"training_{task}_{algo}.png"
    fig.savefig(path, dpi=80)
    plt.close(fig)
    return path


def plot_summary(runs: dict, out: Path) -> Path:
    """README: perturbed success against wall-clock, one panel per task, PPO, SAC and TD3."""
    tasks = [t for t in ("Hover", "Circle", "Maneuver")
             if any(k[1] == t and k[0] in ALGOS for k in runs)]
    fig, axes = plt.subplots(1, len(tasks), figsize=(4 * len(tasks), 2.8), squeeze=False)
    for ax, task in zip(axes[0], tasks, strict=True):
        level = None
        for algo, colour in SUMMARY_COLOURS.items():
            for i, (_, c, warm, ev) in enumerate(runs.get((algo, task), [])):
                level = level or feedback_level(task, ev)
                ax.plot((c["wall_s"] + warm) / 60, 100 * c["success_perturbed"], "-", lw=1.2,
                        color=colour, alpha=0.8, label=algo.upper() if i == 0 else None)
        if level:
            ax.axhline(100 * level["perturbed"][0], color="k", ls="--", lw=1, label="feedback")
        ax.set_title(f"{task}-v{VERSION}", fontsize=10)
        ax.set_xlabel("wall-clock [min]")
        ax.set_ylim(-5, 105)
        ax.grid(alpha=0.3)
    axes[0, 0].set_ylabel("success, perturbed [%]")
    axes[0, -1].legend(fontsize=8, loc="lower right")
    fig.tight_layout()
    path = out / "training_summary.png"
    fig.savefig(path, dpi=80)
    plt.close(fig)
    return path


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--runs", type=Path, default=ROOT / "docs" / "training_runs")
    ap.add_argument("--out", type=Path, default=ROOT / "docs" / "images")
    a = ap.parse_args()
    runs = load_runs(a.runs)
    a.out.mkdir(parents=True, exist_ok=True)
    for task in sorted({t for a_, t in runs if a_ in ALGOS}):
        print(plot_task(task, runs, a.out))
    for algo, task in sorted(k for k in runs if k[0] not in ALGOS):
        print(plot_variant(algo, task, runs, a.out))
    print(plot_summary(runs, a.out))


if __name__ == "__main__":
    main()
