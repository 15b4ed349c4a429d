"""Evaluate agents on the quad_env tasks: comparison table, results.json/csv, plots, .rrd files.

    python evaluate.py [--agent NAME_OR_PATH ...] [--env ID ...] [--episodes N]
        [--profile nominal perturbed] [--seed S] [--out DIR] [--record {none,first,all}]

With no arguments: every task, the shipped PPO and SAC policies and both analytic baselines,
both profiles. Episodes of one agent, task and profile (a group) run side by side on the native
vector env, seeded seed, seed + 1, ... (episode i equals a single env reset with seed + i). A
profile without randomness (nominal) gives the same episode for every seed: it runs once per
agent and task. Results are written as each group finishes; Ctrl-C keeps what finished.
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
from agents.provenance import git_commit
from quad_env import vehicles
from quad_env.envs.profiles import PROFILES
from quad_env.recording import write_rrd

DEFAULT_AGENTS = ("ppo", "sac", "feedforward", "feedback")
RRD_BYTES_PER_STEP = 600  # a recording per episode step: 600 bytes on average in the main job


def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0],
                                formatter_class=argparse.ArgumentDefaultsHelpFormatter)
    p.add_argument("--agent", nargs="+", metavar="AGENT",
                   help=f"agents to evaluate: {', '.join(NAMES)} (ppo and sac: the shipped "
                        "policies) or a run folder / model file; several allowed (default: "
                        "ppo, sac, feedforward, feedback; shipped policies that are missing are "
                        "skipped)")
    p.add_argument("--env", nargs="+", default=list(quad_env.ENVS), metavar="ID",
                   help=f"env ids, any of {', '.join(quad_env.ENVS)}")
    p.add_argument("--episodes", type=int, default=10,
                   help="episodes per agent, env and profile (a profile without randomness, "
                        "such as nominal, runs one: every seed gives the same episode)")
    p.add_argument("--profile", nargs="+", default=["nominal", "perturbed"], metavar="PROFILE",
                   help=f"robustness profiles, any of {', '.join(sorted(PROFILES))}")
    p.add_argument("--seed", type=int, default=0, help="seed of the first episode (>= 0)")
    p.add_argument("--out", help="output folder (default: eval_out/<date-time>)")
    p.add_argument("--record", choices=("none", "first", "all"), default="first",
                   help="rerun .rrd recordings: none, the first episode of each group, or all")
    p.add_argument("--vehicle", default="ae352", help=f"preset ({', '.join(vehicles.names())})")
    p.add_argument("--threads", type=int, default=1,
                   help="torch threads for the policies (1 is fastest for small MLPs)")
    p.add_argument("--no-plots", action="store_true", help="skip the per-task plots")
    p.add_argument("--no-progress", action="store_true", help="no progress bar")
    return p


def parse(argv):
    p = build_parser()
    a = p.parse_args(argv)
    if a.episodes < 1:
        p.error(f"--episodes must be >= 1, got {a.episodes}")
    if a.seed < 0:
        p.error(f"--seed must be >= 0, got {a.seed}")
    if a.threads < 1:
        p.error(f"--threads must be >= 1, got {a.threads}")
    for env_id in a.env:
        if env_id not in quad_env.ENVS:
            p.error(f"unknown env {env_id!r}; expected some of {sorted(quad_env.ENVS)}")
    for prof in a.profile:
        if prof not in PROFILES:
            p.error(f"unknown profile {prof!r}; expected some of {sorted(PROFILES)}")
    if a.vehicle not in vehicles.names():
        p.error(f"unknown vehicle {a.vehicle!r}; expected one of {vehicles.names()}")
    if a.out is not None and Path(a.out).exists() and not Path(a.out).is_dir():
        p.error(f"--out {a.out!r} is an existing file; expected a folder (new or existing)")
    return a


def episodes_for(profile: str, asked: int) -> int:
    return 1 if PROFILES[profile].is_deterministic else asked


def main(argv=None) -> int:
    argv = sys.argv[1:] if argv is None else argv
    a = parse(argv)
    import torch

    torch.set_num_threads(a.threads)  # small MLPs: threads beyond one wait on each other
    out = Path(a.out or Path("eval_out") / time.strftime("%Y%m%d-%H%M%S"))
    try:
        out.mkdir(parents=True, exist_ok=True)
        (out / ".write_test").touch()
        (out / ".write_test").unlink()
    except OSError as exc:
        print(f"error: --out {str(out)!r} is not a writable folder: {exc}", file=sys.stderr)
        return 2
    explicit = a.agent is not None
    jobs, skipped = [], []
    for env_id in a.env:
        for spec in a.agent or DEFAULT_AGENTS:
            try:
                agent = load_agent(spec, env_id, a.vehicle)
            except (AgentLoadError, ValueError) as exc:
                if explicit:
                    print(f"error: {exc}", file=sys.stderr)
                    return 2
                skipped.append(f"{spec} on {env_id}: {exc}")
                continue
            jobs.append((env_id, Path(spec).name if spec not in NAMES else spec, agent))
    groups = [(env_id, name, agent, prof, episodes_for(prof, a.episodes))
              for env_id, name, agent in jobs for prof in a.profile]
    limits = {env_id: gym.spec(env_id).max_episode_steps for env_id in a.env}
    total = sum(n * limits[env_id] for env_id, _, _, _, n in groups)
    if a.record == "all" and sum(n for *_, n in groups) > 20:
        print(f"--record all: up to {total * RRD_BYTES_PER_STEP / 1e6:,.0f} MB of .rrd files "
              f"in {out / 'recordings'}", file=sys.stderr)
    bar = None
    if not a.no_progress:
        from tqdm import tqdm

        bar = tqdm(total=total, unit=" episode-steps", unit_scale=True, dynamic_ncols=True,
                   disable=None)  # (None: off when not a terminal)
    rows, logs_by_task, t0 = [], {}, time.time()
    record = {"none": (), "first": (0,), "all": True}[a.record]
    cores = {env_id: env_core(env_id, a.vehicle) for env_id in a.env}
    meta = {"date": time.strftime("%Y-%m-%d %H:%M:%S %Z"),
            "machine": f"{platform.machine()}, {platform.system()}, {os.cpu_count()} CPUs, "
                       f"Python {platform.python_version()}",
            "command": shlex.join(["python", "evaluate.py", *argv]), "git_commit": git_commit(),
            "episodes": a.episodes, "seed": a.seed, "vehicle": a.vehicle, "skipped": skipped}
    status, done_groups = "done", 0
    try:
        for env_id, name, agent, prof, n in groups:
            if bar is not None:
                bar.set_description(f"{name} {env_id.split('/')[-1]} {prof}")
            want = record or ((0,) if not a.no_plots else ())
            res = run_episodes(agent, env_id, n, profile=prof, seed=a.seed, vehicle=a.vehicle,
                               log=want, progress=bar.update if bar is not None else None)
            rows += [episode_row(name, env_id, prof, a.vehicle, ep) for ep in res.episodes]
            if 0 in res.logs:
                logs_by_task.setdefault((env_id, prof), {})[name] = res.logs[0].arrays()
            core = cores[env_id]
            if a.record != "none":
                for i, lg in res.logs.items():
                    write_rrd(lg.arrays(), out / "recordings" / env_id.split("/")[-1] /
                              f"{name}_{prof}_seed{a.seed + i}.rrd", params=core.params,
                              reference=core.task.reference, task_name=core.task.name)
            done_groups += 1
            meta["wall_clock_s"] = round(time.time() - t0, 1)
            write_results(out, rows, summarize(rows), meta | {"status": "running"})
    except KeyboardInterrupt:
        status = "interrupted"
    if bar is not None:
        bar.close()
    meta["wall_clock_s"] = round(time.time() - t0, 1)
    summary = summarize(rows)
    write_results(out, rows, summary, meta | {"status": status})
    if not a.no_plots:
        for (env_id, prof), logs in logs_by_task.items():
            core = cores[env_id]
            plot_task(out / "plots" / f"{env_id.split('/')[-1]}_{prof}.png", env_id, prof, logs,
                      core.task.reference, core.task.name, core.params)
    print(markdown_table(summary))
    for s in skipped:
        print(f"skipped: {s}")
    print(f"{len(rows)} episodes in {meta['wall_clock_s']} s; results in {out}/ (results.json, "
          f"results.csv, summary.md, plots/, recordings/)")
    if status == "interrupted":
        print(f"interrupted: {done_groups} of {len(groups)} groups finished; their results are "
              f"in {out}/", file=sys.stderr)
        return 130
    return 0


def env_core(env_id: str, vehicle: str):
    """The env's simulation core (task reference, vehicle params) for recordings and plots."""
    return gym.make(env_id, vehicle=vehicle).unwrapped.core


if __name__ == "__main__":
    sys.exit(main())
