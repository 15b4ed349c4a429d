"""Train an SB3 PPO or SAC policy on a quad_env task from the YAML configs.

    python train.py --algo ppo --env quad_env/Hover-v1 [--seed N] [--n-timesteps N]
        [--conf FILE] [--set key=value ...] [--run-dir DIR] [--resume RUN_DIR]

Run folder layout: `agents/runs.py`. Ctrl-C, SIGTERM and SIGHUP save the model and statistics,
mark meta.json "interrupted" and print the resume command; the exit status is then 130 (Ctrl-C),
143 (SIGTERM) or 129 (SIGHUP). A folder another process is training into is refused (exit 2),
as are bad flags and configs; a write that fails (full disk) exits 1 with the path and the free
space, the last checkpoint kept.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from quad_env.extras import require

try:
    require("train", "train.py")
except ImportError as exc:
    sys.exit(f"error: {exc}")

from agents import interrupts  # noqa: E402
from agents.runs import RunFolderError, check_free  # noqa: E402
from agents.training import config as cfg  # noqa: E402


def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0],
                                formatter_class=argparse.ArgumentDefaultsHelpFormatter)
    p.add_argument("--algo", choices=cfg.ALGOS, help="algorithm (required unless --resume)")
    p.add_argument("--env", help="env id, e.g. quad_env/Hover-v1 (required unless --resume)")
    p.add_argument("--seed", type=int, default=0, help="seed of the run (env, policy, SB3)")
    p.add_argument("--n-timesteps", type=int,
                   help="total env steps (default: the config's n_timesteps)")
    p.add_argument("--conf", help="YAML config file (default: configs/<algo>.yaml)")
    p.add_argument("--set", nargs="*", action="extend", default=[], metavar="KEY=VALUE",
                   help="override config keys (dotted for nested, values as YAML); repeatable")
    p.add_argument("--run-dir", help="run folder (default: runs/<algo>_<env>_s<seed>_<time>)")
    p.add_argument("--resume", metavar="RUN_DIR", help="continue an earlier run from its folder")
    p.add_argument("--backend", choices=("sb3", "sbx"),
                   help="learner library: sb3 (torch) or sbx (JAX, the sbx extra; sac, td3); "
                        "the same as --set backend=... (default: the config's, else sb3)")
    p.add_argument("--threads", type=int, default=1,
                   help="torch threads (1 is fastest for small MLPs)")
    p.add_argument("--save-replay-buffer", action="store_true",
                   help="SAC: save the replay buffer with each checkpoint (for --resume)")
    p.add_argument("--no-progress", action="store_true", help="no progress bar")
    return p


def parse(argv):
    p = build_parser()
    a = p.parse_args(argv)
    if a.resume is None and (a.algo is None or a.env is None):
        p.error("--algo and --env are required (or --resume RUN_DIR)")
    if a.resume is not None:  # a run goes on with its own config
        given = [f for f, v in (("--algo", a.algo), ("--env", a.env), ("--conf", a.conf),
                                ("--set", a.set), ("--backend", a.backend)) if v]
        if given:
            p.error(f"--resume continues the run's own config; {', '.join(given)} "
                    f"{'is' if len(given) == 1 else 'are'} for a new run")
    if a.threads < 1:
        p.error(f"--threads must be >= 1, got {a.threads}")
    return a


def overrides(a) -> dict:
    out = cfg.parse_set(a.set)
    if a.backend is not None:
        out["backend"] = a.backend
    return out


def main(argv=None) -> int:
    argv = sys.argv[1:] if argv is None else argv
    a = parse(argv)
    interrupts.handle_signals()
    try:
        for folder in (a.resume, a.run_dir):  # a folder in use: refused before torch loads
            if folder is not None:
                check_free(Path(folder))
        from agents.training.trainer import train  # (torch and SB3: after the flags)

        run = train(a.algo, a.env, seed=a.seed, n_timesteps=a.n_timesteps, conf=a.conf,
                    overrides=overrides(a), run_dir=a.run_dir, resume=a.resume,
                    threads=a.threads, progress=not a.no_progress,
                    save_replay_buffer=a.save_replay_buffer, argv=["train.py", *argv])
    except (cfg.ConfigError, RunFolderError, FileExistsError, FileNotFoundError) as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt as exc:  # Ctrl-C, SIGTERM, SIGHUP: saved, resumable
        return interrupts.exit_code(exc)
    except OSError as exc:  # a write that failed (quad_env.files.WriteError and SB3's own)
        print(f"error: {exc}", file=sys.stderr)
        return 1
    print(f"run folder: {run}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
