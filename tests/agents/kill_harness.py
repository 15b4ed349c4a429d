"""Kill tiny trainings at random instants, many times, paying for the imports once.

    python tests/agents/kill_harness.py OUT KILLS SEED

This process imports train.py's code and trains once, then forks one child per run: the child runs
`train.main` (checkpoint and evaluation at every update) and is sent SIGKILL at a random
instant, most after their first checkpoint; a second child per folder then tries `train.py --resume`. It prints one JSON line per run
(`{"run", "early", "delay", "resume_code", "resume_err"}`) for the test to check.
"""

import contextlib
import json
import os
import random
import signal
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(ROOT))

import torch  # noqa: E402

import train  # noqa: E402
from agents.training import trainer  # noqa: E402, F401  (torch and SB3 loaded before forking)

TINY = ["n_envs=4", "n_steps=64", "batch_size=128", "n_epochs=1", "max_episode_steps=100",
        "eval.n_episodes=1", "eval.freq=256", "checkpoint_freq=256"]


def in_child(argv, err_path) -> int:
    """Fork; the child runs train.main(argv) with stdout/stderr to err_path, then exits."""
    pid = os.fork()
    if pid == 0:
        signal.signal(signal.SIGINT, signal.SIG_DFL)
        fd = os.open(err_path, os.O_WRONLY | os.O_CREAT | os.O_TRUNC)
        os.dup2(fd, 1)
        os.dup2(fd, 2)
        code = 1
        try:
            code = train.main(argv)
        finally:
            sys.stdout.flush()
            sys.stderr.flush()
            os._exit(code)
    return pid


def main(out, kills, seed):
    torch.set_num_threads(1)
    rng = random.Random(seed)
    out = Path(out)
    logs = Path(tempfile.mkdtemp())
    # one whole run first, so that every child starts with the lazy imports and compiled
    # kernels loaded (a first run in a process takes ~2.5 s to its first checkpoint, then 0.4 s)
    with open(os.devnull, "w") as quiet, contextlib.redirect_stdout(quiet):
        train.main(["--algo", "ppo", "--env", "quad_env/Hover-v1", "--n-timesteps", "256",
                    "--run-dir", str(logs / "warm"), "--no-progress", "--set", *TINY])
    for k in range(kills):
        run = out / f"run{k:02d}"
        # every fifth run while it starts; the others after their first checkpoint, while
        # they train, evaluate and checkpoint (an update and its checkpoint: ~0.1 s)
        early = k % 5 == 4
        delay = rng.uniform(0.0, 0.5)
        pid = in_child(["--algo", "ppo", "--env", "quad_env/Hover-v1", "--seed", str(k),
                        "--n-timesteps", "10000000", "--run-dir", str(run), "--no-progress",
                        "--set", *TINY], logs / f"train{k}.txt")
        deadline = time.time() + 120
        while not early and not (run / "model.zip").exists() and time.time() < deadline:
            time.sleep(0.01)
        time.sleep(delay)
        os.kill(pid, signal.SIGKILL)
        os.waitpid(pid, 0)
        err = logs / f"resume{k}.txt"
        pid = in_child(["--resume", str(run), "--n-timesteps", "1", "--no-progress"], err)
        _, status = os.waitpid(pid, 0)
        print(json.dumps({"run": str(run), "early": early, "delay": delay,
                          "resume_code": os.waitstatus_to_exitcode(status),
                          "resume_err": err.read_text()[-2000:]}), flush=True)


if __name__ == "__main__":
    main(sys.argv[1], int(sys.argv[2]), int(sys.argv[3]))
