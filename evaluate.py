"""Evaluate agents on the quad_env tasks: comparison table, results.json/csv, plots, .rrd files.

    python evaluate.py [--agent NAME_OR_PATH ...] [--env ID ...] [--episodes N]
        [--profile nominal perturbed] [--seed S] [--out DIR] [--record {none,first,all}]
        [--vehicle PRESET]

With no arguments: every task, the shipped PPO and SAC policies and both analytic baselines,
both profiles. Episodes of one agent, task and profile run side by side on the native vector
env, seeded seed, seed + 1, ... (episode i equals a single env reset with seed + i).
"""

from __future__ import annotations

import argparse
import os
import platform
import shlex
import sys
import time
from pathlib import Path

import gymnasium as gym

import quad_env
from agents.evaluation import run_episodes
from agents.learned import AgentLoadError
from agents.loading import NAMES, load_agent
from agents.report import episode_row, markdown_table, plot_task, summarize, write_results
from agents.training import git_commit
from quad_env import vehicles
from quad_env.envs.profiles import PROFILES
from quad_env.recording import write_rrd

DEFAULT_AGENTS = ("ppo", "sac", "feedforward", "feedback")


def parse(argv):
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    p.add_argument("--agent", nargs="+", help=f"{', '.join(NAMES)} or a run folder / model file "
                   "(default: all four; shipped policies that are missing are skipped)")
    p.add_argument("--env", nargs="+", default=list(quad_env.ENVS), help="env ids")
    p.add_argument("--episodes", type=int, default=10, help="episodes per agent, env, profile")
    p.add_argument("--profile", nargs="+", default=["nominal", "perturbed"])
    p.add_argument("--seed", type=int, default=0, help="seed of the first episode")
    p.add_argument("--out", help="output folder (default eval_out/<date-time>)")
    p.add_argument("--record", choices=("none", "first", "all"), default="first",
                   help=".rrd recordings: none, the first episode of each group, or all")
    p.add_argument("--vehicle", default="ae352", help=f"preset ({', '.join(vehicles.names())})")
    p.add_argument("--no-plots", action="store_true")
    p.add_argument("--no-progress", action="store_true")
    a = p.parse_args(argv)
    if a.episodes < 1:
        p.error(f"--episodes must be >= 1, got {a.episodes}")
    for env_id in a.env:
        if env_id not in quad_env.ENVS:
            p.error(f"unknown env {env_id!r}; expected some of {sorted(quad_env.ENVS)}")
    for prof in a.profile:
        if prof not in PROFILES:
            p.error(f"unknown profile {prof!r}; expected some of {sorted(PROFILES)}")
    if a.vehicle not in vehicles.names():
        p.error(f"unknown vehicle {a.vehicle!r}; expected one of {vehicles.names()}")
    return a


def main(argv=None) -> int:
    argv = sys.argv[1:] if argv is None else argv
    a = parse(argv)
    explicit = a.agent is not None
    specs = a.agent or list(DEFAULT_AGENTS)
    out = Path(a.out or Path("eval_out") / time.strftime("%Y%m%d-%H%M%S"))
    jobs, skipped = [], []
    for env_id in a.env:
        for spec in specs:
            try:
                agent = load_agent(spec, env_id, a.vehicle)
            except (AgentLoadError, ValueError) as exc:
                if explicit:
                    print(f"error: {exc}", file=sys.stderr)
                    return 2
                skipped.append(f"{spec} on {env_id}: {exc}")
                continue
            jobs.append((env_id, spec, agent))
    total = len(jobs) * len(a.profile) * a.episodes
    bar = None
    if not a.no_progress:
        from tqdm import tqdm

        bar = tqdm(total=total, unit="episode", dynamic_ncols=True)
    rows, logs_by_task, t0 = [], {}, time.time()
    record = {"none": (), "first": (0,), "all": True}[a.record]
    for env_id, spec, agent in jobs:
        name = Path(spec).name if spec not in NAMES else spec
        core = env_core(env_id, a.vehicle)
        for prof in a.profile:
            progress = Progress(bar, f"{name} {env_id.split('/')[-1]} {prof}")
            want = record or ((0,) if not a.no_plots else ())
            res = run_episodes(agent, env_id, a.episodes, profile=prof, seed=a.seed,
                               vehicle=a.vehicle, log=want, progress=progress)
            rows += [episode_row(name, env_id, prof, a.vehicle, ep) for ep in res.episodes]
            if 0 in res.logs:
                logs_by_task.setdefault((env_id, prof), {})[name] = res.logs[0].arrays()
            if a.record != "none":
                for i, lg in res.logs.items():
                    write_rrd(lg.arrays(), out / "recordings" / env_id.split("/")[-1] /
                              f"{name}_{prof}_seed{a.seed + i}.rrd", params=core.params,
                              reference=core.task.reference, task_name=core.task.name)
    if bar is not None:
        bar.close()
    summary = summarize(rows)
    meta = {"date": time.strftime("%Y-%m-%d %H:%M:%S %Z"),
            "machine": f"{platform.machine()}, {platform.system()}, {os.cpu_count()} CPUs, "
                       f"Python {platform.python_version()}",
            "command": shlex.join(["python", "evaluate.py", *argv]), "git_commit": git_commit(),
            "episodes": a.episodes, "seed": a.seed, "vehicle": a.vehicle,
            "wall_clock_s": round(time.time() - t0, 1), "skipped": skipped}
    write_results(out, rows, summary, meta)
    if not a.no_plots:
        for (env_id, prof), logs in logs_by_task.items():
            core = env_core(env_id, a.vehicle)
            plot_task(out / "plots" / f"{env_id.split('/')[-1]}_{prof}.png", env_id, prof, logs,
                      core.task.reference, core.task.name, core.params.omega_max)
    print(markdown_table(summary))
    for s in skipped:
        print(f"skipped: {s}")
    print(f"{len(rows)} episodes in {meta['wall_clock_s']} s; results in {out}/ (results.json, "
          f"results.csv, summary.md, plots/, recordings/)")
    return 0


class Progress:
    """Advances the episode bar as run_episodes reports finished episodes."""

    def __init__(self, bar, label: str):
        self.bar, self.label, self.done = bar, label, 0

    def __call__(self, finished: int) -> None:
        if self.bar is not None:
            self.bar.update(finished - self.done)
            self.bar.set_postfix_str(self.label)
        self.done = finished


def env_core(env_id: str, vehicle: str):
    """The env's simulation core (task reference, vehicle params) for recordings and plots."""
    return gym.make(env_id, vehicle=vehicle).unwrapped.core


if __name__ == "__main__":
    sys.exit(main())
