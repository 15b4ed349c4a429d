"""Evaluate agents on the quad_env tasks: comparison table, results.json/csv, plots, .rrd files.

    python evaluate.py [--agent NAME_OR_PATH ...] [--env ID ...] [--episodes N]
        [--profile nominal perturbed] [--seed S] [--out DIR] [--record {none,first,all}]

With no arguments: every task, the shipped PPO and SAC policies and both analytic baselines,
both profiles. Episodes of one agent, task and profile (a group) run side by side on the native
vector env, seeded seed, seed + 1, ... (episode i equals a single env reset with seed + i). A
profile without randomness (nominal) gives the same episode for every seed: it runs once per
agent and task. Results are written as each group finishes; Ctrl-C, SIGTERM and SIGHUP keep
what finished (exit 130, 143, 129); a folder another evaluation writes into is refused (exit 2);
a write that fails (full disk) exits 1 with the path and the free space, earlier groups kept.
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import quad_env
from quad_env.extras import require
from quad_env.registration import unknown_id

try:
    require("train", "evaluate.py", ("yaml", "tqdm"))
except ImportError as exc:
    sys.exit(f"error: {exc}")

from agents import interrupts  # noqa: E402
from agents.baselines import AGENTS  # noqa: E402
from agents.evaluation.main_job import (  # noqa: E402
    MainJob, check_out, default_agents, make_groups)
from agents.learned import AgentLoadError  # noqa: E402
from agents.loading import NAMES  # noqa: E402
from agents.runs import FolderBusy  # noqa: E402
from quad_env import vehicles  # noqa: E402
from quad_env.envs.profiles import PROFILES  # noqa: E402


def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0],
                                formatter_class=argparse.ArgumentDefaultsHelpFormatter)
    p.add_argument("--agent", nargs="+", metavar="AGENT",
                   help=f"agents to evaluate: {', '.join(NAMES)} (ppo, sac, td3: the shipped "
                        "policies) or a run folder / model file; several allowed (default: "
                        "every shipped policy of each task (ppo, sac, and td3 on Hover), "
                        "feedforward, feedback; shipped policies that are missing are skipped)")
    p.add_argument("--env", nargs="+", default=list(quad_env.ENVS), metavar="ID",
                   help=f"env ids, any of {', '.join(quad_env.ENVS)}")
    # ("%(default).0s" prints nothing: it stops argparse from appending "(default: None)")
    p.add_argument("--episodes", type=int, default=None,
                   help="episodes per agent, env and profile (default: 10, and 50 on the "
                        "Maneuver, whose agents land at close rates; a profile without "
                        "randomness, such as nominal, runs one: every seed gives the same "
                        "episode)%(default).0s")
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
    if a.episodes is not None and a.episodes < 1:
        p.error(f"--episodes must be >= 1, got {a.episodes}")
    if a.seed < 0:
        p.error(f"--seed must be >= 0, got {a.seed}")
    if a.threads < 1:
        p.error(f"--threads must be >= 1, got {a.threads}")
    for env_id in a.env:
        if unknown_id(env_id):
            p.error(unknown_id(env_id))
    for prof in a.profile:
        if prof not in PROFILES:
            p.error(f"unknown profile {prof!r}; expected some of {sorted(PROFILES)}")
    if a.vehicle not in vehicles.names():
        p.error(f"unknown vehicle {a.vehicle!r}; expected one of {vehicles.names()}")
    if a.out is not None and Path(a.out).exists() and not Path(a.out).is_dir():
        p.error(f"--out {a.out!r} is an existing file; expected a folder (new or existing)")
    try:  # the extras the chosen features need
        defaults = [x for env_id in a.env for x in default_agents(env_id)]
        if any(agent not in AGENTS for agent in a.agent or defaults):
            require("train", "a learned agent (--agent feedback feedforward need none)")
        if not a.no_plots:
            require("plots", "evaluate.py's plots (--no-plots skips them)")
        if a.record != "none":
            require("rerun", "evaluate.py's recordings (--record none skips them)")
    except ImportError as exc:
        p.error(str(exc))
    return a


def main(argv=None) -> int:
    argv = sys.argv[1:] if argv is None else argv
    a = parse(argv)
    interrupts.handle_signals()
    out = Path(a.out or Path("eval_out") / time.strftime("%Y%m%d-%H%M%S"))
    try:
        check_out(out)
    except OSError as exc:
        print(f"error: --out {str(out)!r} is not a writable folder: {exc}", file=sys.stderr)
        return 2
    try:
        groups, skipped = make_groups(a.agent, a.env, a.profile, a.episodes, a.vehicle)
    except (AgentLoadError, ValueError) as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    if "torch" in sys.modules:  # (a learned agent: the analytic ones need no torch)
        sys.modules["torch"].set_num_threads(a.threads)  # small MLPs: one thread is fastest
    job = MainJob(groups, out, seed=a.seed, vehicle=a.vehicle,
                  record=a.record, plots=not a.no_plots, progress=not a.no_progress,
                  argv=argv, skipped=skipped)
    try:
        return job.run()
    except FolderBusy as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    sys.exit(main())
