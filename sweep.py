"""Seed and hyperparameter sweeps of train.py on Ray Tune, on this machine or a Ray cluster.

    python sweep.py --algo ppo --env quad_env/Circle-v1 --seeds 0-4 \
        --space configs/sweeps/ppo_circle.yaml --num-samples 8 --scheduler asha --out sweeps/circle

Without --space: the config's own block over the seeds (a seed-robustness study). Search-space
format and outputs: `agents/training/sweep.py`. Ctrl-C, SIGTERM and SIGHUP stop the sweep as
Ray Tune stops on Ctrl-C; `--resume` continues it from --out. A cluster: `ray start --head` on
one machine, `ray start --address=HEAD:6379` on the others, then this command with
`--address auto` on any of them.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from quad_env.extras import require

try:
    require("train", "sweep.py")
    require("sweep", "sweep.py")
except ImportError as exc:
    sys.exit(f"error: {exc}")

from agents import interrupts  # noqa: E402
from agents.training import config as cfg  # noqa: E402
from agents.training.sweep import SweepError, load_space, main_print, parse_seeds  # noqa: E402


def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0],
                                formatter_class=argparse.ArgumentDefaultsHelpFormatter)
    p.add_argument("--algo", choices=cfg.ALGOS, required=True, help="algorithm")
    p.add_argument("--env", required=True, help="env id, e.g. quad_env/Circle-v1")
    p.add_argument("--seeds", default="0", help="seeds: one, a range (0-4) or a list (0,3,7)")
    p.add_argument("--space", help="YAML search space over config keys (default: none, the "
                                   "config's block as it is)")
    p.add_argument("--num-samples", type=int, default=1,
                   help="samples drawn from the space (each run on every seed)")
    p.add_argument("--n-timesteps", type=int, help="env steps per trial (default: the config's)")
    p.add_argument("--scheduler", choices=("none", "asha"), default="none",
                   help="asha: stop trials whose success lags at each evaluation")
    p.add_argument("--cpus-per-trial", type=float, default=1.0,
                   help="CPUs Ray reserves for each trial (its env uses as many threads)")
    p.add_argument("--out", required=True, help="sweep folder (results, Tune's state, runs)")
    p.add_argument("--address", help="an existing Ray cluster: 'auto' or ray://host:port "
                                     "(default: start Ray on this machine)")
    p.add_argument("--resume", action="store_true",
                   help="continue an interrupted sweep from --out")
    return p


def main(argv=None) -> int:
    argv = sys.argv[1:] if argv is None else argv
    p = build_parser()
    a = p.parse_args(argv)
    interrupts.forward_to_sigint()  # SIGTERM, SIGHUP: Ray Tune's own graceful stop
    try:  # everything checked before Ray starts
        if a.num_samples < 1:
            raise SweepError(f"--num-samples must be >= 1, got {a.num_samples}")
        if a.n_timesteps is not None and a.n_timesteps < 1:
            raise SweepError(f"--n-timesteps must be >= 1, got {a.n_timesteps}")
        if a.cpus_per_trial <= 0:
            raise SweepError(f"--cpus-per-trial must be > 0, got {a.cpus_per_trial}")
        seeds = parse_seeds(a.seeds)
        cfg.load(a.algo, a.env)
        space = load_space(a.space, a.algo, a.env)
    except (SweepError, cfg.ConfigError) as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    from agents.training.sweep import run

    out = Path(a.out)
    try:
        summary = run(a.algo, a.env, seeds, space, out, num_samples=a.num_samples,
                      n_timesteps=a.n_timesteps, scheduler=a.scheduler,
                      cpus_per_trial=a.cpus_per_trial, address=a.address, resume=a.resume)
    except SweepError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print(f"\ninterrupted; continue with: python sweep.py {' '.join(argv)} --resume",
              file=sys.stderr)
        return 130
    main_print(summary, out)
    print(f"sweep wall-clock: {summary['wall_clock_s']} s")
    if summary["unfinished"]:
        again = argv if "--resume" in argv else [*argv, "--resume"]
        print(f"the sweep stopped with {summary['unfinished']} trial(s) unfinished; continue "
              f"it with: python sweep.py {' '.join(again)}", file=sys.stderr)
        return 130
    return 0


if __name__ == "__main__":
    sys.exit(main())
