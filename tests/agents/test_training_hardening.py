"""Misuse and interruption of training and learned agents: a run without its statistics, bad
hyperparameters, resumes, failures and Ctrl-C give clear messages and loadable folders."""

import json
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest
from in_process import in_process

from agents.learned import AgentLoadError, LearnedAgent
from agents.loading import POLICY_DIR

pytestmark = pytest.mark.slow  # train.py in subprocesses

ROOT = Path(__file__).resolve().parents[2]


# ---- learned agents and train.py -----------------------------------------------------------------
SHIPPED = POLICY_DIR / "ppo" / "Hover-v1"


@pytest.mark.skipif(not (SHIPPED / "config.yaml").is_file(), reason="no shipped PPO Hover")
def test_a_run_without_its_normalisation_statistics_is_refused(tmp_path):
    run = tmp_path / "run"
    shutil.copytree(SHIPPED, run)
    for f in run.rglob("vecnormalize.pkl"):
        f.unlink()
    with pytest.raises(AgentLoadError, match="vecnormalize.pkl is missing"):
        LearnedAgent.load(run, "quad_env/Hover-v1")
    r = subprocess.run([sys.executable, str(ROOT / "train.py"), "--resume", str(run)],
                       capture_output=True, text=True, timeout=300, cwd=ROOT)
    assert r.returncode == 2 and "vecnormalize.pkl" in r.stderr and "missing" in r.stderr


def _train(*args):
    return in_process("train.py", *args)


def test_train_refuses_bad_hyperparameters_before_building_anything(tmp_path):
    from agents.training import config as cfg

    run = tmp_path / "gamma"
    r = _train("--algo", "ppo", "--env", "quad_env/Hover-v1", "--run-dir", str(run),
               "--set", "gamma=abc")
    assert r.returncode == 2 and "'gamma' must be int or float, got 'abc'" in r.stderr
    assert not run.exists()  # nothing built, no model.zip
    for item, match in ((("learning_rate", "abc"), "'learning_rate' must be int or float"),
                        (("batch_size", 0), r"'batch_size' must be in \[1, inf\)"),
                        (("gamma", 1.5), r"'gamma' must be in \[0.0, 1.0\]"),
                        (("n_epochs", 2.5), "'n_epochs' must be int")):
        with pytest.raises(cfg.ConfigError, match=match):
            cfg.load("ppo", "quad_env/Hover-v1", None, dict([item]))


@pytest.mark.long
def test_train_resume_gives_clear_messages(tmp_path):
    run = tmp_path / "run"
    r = _train("--algo", "ppo", "--env", "quad_env/Hover-v1", "--n-timesteps", "256",
               "--run-dir", str(run), "--set", "n_envs=4", "n_steps=64", "batch_size=128",
               "n_epochs=1", "eval.n_episodes=0", "checkpoint_freq=1000000")
    assert r.returncode == 0, r.stderr
    done = _train("--resume", str(run))  # finished: says so, trains nothing
    assert done.returncode == 0 and "already has" in done.stderr and "--n-timesteps" in done.stderr
    assert json.loads((run / "meta.json").read_text())["status"] == "done"
    (run / "model.zip").write_bytes(b"garbage")
    r = _train("--resume", str(run))
    assert r.returncode == 2 and "not a valid SB3 model" in r.stderr
    (run / "config.yaml").write_text("algo: [unclosed")
    r = _train("--resume", str(run))
    assert r.returncode == 2 and "config.yaml is corrupt" in r.stderr


def test_a_failing_run_is_marked_failed_with_the_reason(tmp_path):
    run = tmp_path / "run"
    r = _train("--algo", "ppo", "--env", "quad_env/Hover-v1", "--run-dir", str(run),
               "--set", "env_kwargs.control_hz=1e7")
    assert r.returncode == 2 and "control_hz" in r.stderr
    meta = json.loads((run / "meta.json").read_text())
    assert meta["status"] == "failed" and "control_hz" in meta["reason"]


def test_ctrl_c_during_the_warm_start_saves_and_says_how_to_resume(tmp_path):
    run = tmp_path / "run"
    proc = subprocess.Popen([sys.executable, str(ROOT / "train.py"), "--no-progress", "--algo",
                             "ppo", "--env", "quad_env/Hover-v1", "--n-timesteps", "512",
                             "--run-dir", str(run), "--set", "n_envs=4", "n_steps=64",
                             "batch_size=128", "pretrain.timesteps=4000000",
                             "pretrain.epochs=1"], cwd=ROOT, stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True,
                            preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL))
    for line in proc.stdout:  # the warm start says when it begins collecting
        if line.startswith("warm start: collecting"):
            break
    time.sleep(0.5)  # inside its data collection (4 M samples: minutes)
    proc.send_signal(signal.SIGINT)
    _, err = proc.communicate(timeout=120)
    assert proc.returncode == 130, err[-2000:]
    meta = json.loads((run / "meta.json").read_text())
    assert meta["status"] == "interrupted" and "pretrain" not in meta
    assert (run / "model.zip").is_file() and (run / "vecnormalize.pkl").is_file()
    assert f"python train.py --resume {run} --n-timesteps 512" in err
