"""Sweeps on Ray Tune: seeds and search spaces checked before Ray starts; a 2-trial sweep on a
local Ray where one trial crashes and the sweep goes on and reports it."""

import csv
import json
import os
import signal
import subprocess
import sys
import threading
import time
from pathlib import Path

import pytest
import yaml

from agents.training import config as cfg
from agents.training.sweep import SweepError, load_space, nest, parse_seeds
from in_process import in_process

pytestmark = pytest.mark.slow  # Ray and training runs

ROOT = Path(__file__).resolve().parents[2]
TINY = {"n_envs": 4, "n_steps": 64, "batch_size": 128, "n_epochs": 1, "max_episode_steps": 100,
        "checkpoint_freq": 256, "eval.n_episodes": 2, "eval.freq": 256}


def test_seeds_as_a_range_a_list_or_one():
    assert parse_seeds("0-4") == [0, 1, 2, 3, 4]
    assert parse_seeds("0,3,7") == [0, 3, 7]
    assert parse_seeds("5") == [5]
    assert parse_seeds("0-1,9") == [0, 1, 9]
    for bad in ("a", "3-1", "-1", "1,1", "1.5"):
        with pytest.raises(SweepError, match="--seeds"):
            parse_seeds(bad)


def write(tmp_path, space) -> Path:
    p = tmp_path / "space.yaml"
    p.write_text(yaml.safe_dump(space))
    return p


def test_a_search_space_of_every_kind_parses(tmp_path):
    space = {"learning_rate": {"loguniform": [1e-4, 1e-3]}, "gamma": {"uniform": [0.98, 0.99]},
             "n_steps": {"choice": [64, 128]}, "n_epochs": {"grid": [3, 5]},
             "batch_size": {"randint": [64, 256]}, "policy_kwargs.log_std_init": -1.5}
    assert load_space(write(tmp_path, space), "ppo", "quad_env/Hover-v1") == space
    assert nest({"policy_kwargs.log_std_init": -1.5, "gamma": 0.9}) == {
        "policy_kwargs": {"log_std_init": -1.5}, "gamma": 0.9}
    from agents.training.sweep import to_tune

    tuned = to_tune(space)
    assert tuned["policy_kwargs.log_std_init"] == -1.5 and "grid_search" in tuned["n_epochs"]


@pytest.mark.parametrize("space, match", [
    ({"no_such_key": {"choice": [1]}}, "no_such_key"),
    ({"n_steps": {"choice": ["many"]}}, "'n_steps' = 'many'"),
    ({"gamma": {"uniform": [0.99, 0.9]}}, "'gamma': uniform needs .*low < high"),
    ({"learning_rate": {"loguniform": [0.0, 1e-3]}}, "loguniform needs low > 0"),
    ({"n_steps": {"sample": [1, 2]}}, "'n_steps' must be a value or one of"),
    ({"n_steps": {"choice": []}}, "choice needs a non-empty list"),
    ({"batch_size": {"choice": [0]}}, "'batch_size' = 0"),
    ({"seed": {"choice": [1, 2]}}, "'seed' is set by the flags"),
])
def test_a_bad_search_space_names_the_key(tmp_path, space, match):
    with pytest.raises(SweepError, match=match):
        load_space(write(tmp_path, space), "ppo", "quad_env/Hover-v1")


def refused(*args):
    """sweep.py's main in this process (`in_process`: without a subprocess's imports), for
    flags it must refuse before it starts Ray."""
    r = in_process("sweep.py", *args, progress_flag=False)
    ray = sys.modules.get("ray")
    assert ray is None or not ray.is_initialized(), "Ray started"
    assert "Ray instance" not in r.stderr
    return r


def test_bad_flags_fail_before_ray_starts(tmp_path):
    r = refused("--algo", "ppo", "--env", "quad_env/Hover-v1", "--seeds", "x", "--out",
                str(tmp_path / "s"))
    assert r.returncode == 2 and "--seeds" in r.stderr
    r = refused("--algo", "ppo", "--env", "quad_env/Nope-v0", "--out", str(tmp_path / "s"))
    assert r.returncode == 2 and "Nope-v0" in r.stderr
    r = refused("--algo", "ppo", "--env", "quad_env/Hover-v1", "--space",
                str(write(tmp_path, {"gamma": {"uniform": [1, 0]}})), "--out", str(tmp_path / "s"))
    assert r.returncode == 2 and "'gamma'" in r.stderr
    assert not (tmp_path / "s").exists()


@pytest.mark.long
def test_a_two_trial_sweep_stopped_by_sigterm_reports_the_crashing_trial_and_can_resume(
        tmp_path):
    """On local Ray: SIGTERM (a scheduler's stop) ends the sweep as Ctrl-C does: Tune saves its
    state, the trial's run folder keeps its checkpoint, exit 130 and the resume command; the
    trial whose env refuses its value is reported (and the sweep went on with the other)."""
    # the second value passes the config's checks but the env refuses it when the trial runs
    space = dict(TINY, **{"env_kwargs.control_hz": {"grid": [50, 1.0e7]}})
    out = tmp_path / "sweep"
    args = ["--algo", "ppo", "--env", "quad_env/Hover-v1", "--seeds", "0", "--space",
            str(write(tmp_path, space)), "--out", str(out)]
    env = {**os.environ, "OMP_NUM_THREADS": "1"}
    proc = subprocess.Popen([sys.executable, str(ROOT / "sweep.py"), *args, "--n-timesteps",
                             "10000000"], cwd=ROOT, env=env, stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True,
                            preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL))
    lines: list[str] = []  # Tune's progress, read as it comes
    reader = threading.Thread(target=lambda: lines.extend(iter(proc.stdout.readline, "")))
    reader.start()

    def evaluations():
        files = list(out.glob("runs/*/evaluations.csv"))
        return len(files[0].read_text().splitlines()) - 1 if files else 0

    deadline = time.time() + 300
    while time.time() < deadline and (  # the failing trial failed twice (retried once) ...
            sum("errored after" in line for line in lines) < 2 or evaluations() < 2):
        time.sleep(0.2)  # ... and the healthy one has reported
    proc.send_signal(signal.SIGTERM)
    _, err = proc.communicate(timeout=300)
    reader.join()
    assert proc.returncode == 130, err[-3000:]
    assert "continue it with: python sweep.py" in err and "--resume" in err
    assert "trial failed" in err and "control_hz" in err
    run = next(out.glob("runs/*/model.zip")).parent
    stopped = json.loads((run / "meta.json").read_text())
    # "stopped" where the trial saved at Tune's stop; "running" where Tune killed it first (a
    # loaded machine): either way its last checkpoint loads, and --resume goes on from it
    assert stopped["status"] in ("stopped", "running")
    from agents.learned import LearnedAgent

    LearnedAgent.load(run, "quad_env/Hover-v1", prefer_best=False)
    trials = list(csv.DictReader(open(out / "trials.csv")))
    assert sorted(t["status"] for t in trials) == ["error", "unfinished"]
    from ray import tune

    assert tune.Tuner.can_restore(str(out / "sweep"))  # what --resume continues
    assert "env_kwargs.control_hz=50" in (out / "results.md").read_text()
    best = yaml.safe_load((out / "best.yaml").read_text())["quad_env/Hover-v1"]
    assert best["env_kwargs"]["control_hz"] == 50
    cfg.validate(best, "ppo", "quad_env/Hover-v1", "best.yaml")  # ready for configs/
    again = refused(*args, "--n-timesteps", "512")
    assert again.returncode == 2 and "--resume" in again.stderr  # not over the old one


def test_a_resumed_sweep_still_reports_the_trial_that_errored_before_it_stopped(tmp_path):
    """Tune's ResultGrid after a restore has no config for a trial that had errored: the
    config comes from the experiment's own record."""
    from types import SimpleNamespace

    from agents.training.sweep import _final

    config = {"seed": 3, "params": {"gamma": 0.9}}
    result = SimpleNamespace(config=None, metrics={"trial_id": "ab_00001"}, error="Boom\nValueError: x",
                             path=str(tmp_path / "_trial_ab_00001_1_seed=3"))
    row = _final(result, tmp_path, {"ab_00001": ("ERROR", config, 1)})
    assert row["seed"] == 3 and row["status"] == "error" and row["error"] == "ValueError: x"
    assert row["failures"] == 1 and json.loads(row["params"]) == {"gamma": 0.9}
    assert _final(result, tmp_path, {}) is None  # a trial Tune never started


@pytest.mark.long
def test_a_sweep_across_two_ray_nodes_survives_losing_one(tmp_path):
    """`sweep.py --address` on a two-node cluster on this machine (Ray's own `Cluster`, one CPU
    per node): one trial on each node; the worker node is removed mid-sweep, its trial is
    retried on the head from its checkpoint, and every result lands under --out."""
    from ray.cluster_utils import Cluster

    cluster = Cluster(initialize_head=True,
                      head_node_args={"num_cpus": 1, "include_dashboard": False})
    try:
        worker = cluster.add_node(num_cpus=1)
        cluster.wait_for_nodes()
        out = tmp_path / "sweep"
        space = dict(TINY, **{"eval.freq": 1024})
        proc = subprocess.Popen(
            [sys.executable, str(ROOT / "sweep.py"), "--algo", "ppo", "--env",
             "quad_env/Hover-v1", "--seeds", "0-1", "--space", str(write(tmp_path, space)),
             "--n-timesteps", "4096", "--address", cluster.address, "--out", str(out)],
            cwd=ROOT, env={**os.environ, "OMP_NUM_THREADS": "1"}, stdout=subprocess.PIPE,
            stderr=subprocess.PIPE, text=True)
        def on_worker():  # the run folder of the trial on the worker node, once checkpointed
            for meta in out.glob("runs/*/meta.json"):  # (written atomically: whole or old)
                nodes = json.loads(meta.read_text()).get("ray_nodes", [])
                if nodes == [worker.node_id] and (meta.parent / "model.zip").is_file():
                    return meta.parent
            return None

        deadline = time.time() + 300
        while on_worker() is None and time.time() < deadline:
            time.sleep(0.05)
        cluster.remove_node(worker)  # its raylet and its trial's process: gone
        _, err = proc.communicate(timeout=300)
        assert proc.returncode == 0, err[-3000:]
    finally:
        cluster.shutdown()
    trials = list(csv.DictReader(open(out / "trials.csv")))
    assert [t["status"] for t in trials] == ["done", "done"]
    assert all(float(t["timesteps"]) == 4096 for t in trials)
    nodes = [json.loads((Path(t["run_dir"]) / "meta.json").read_text())["ray_nodes"]
             for t in trials]
    assert len({n[0] for n in nodes}) == 2  # one trial started on each node
    retried = next(t for t, n in zip(trials, nodes, strict=True) if len(n) == 2)
    assert retried["failures"] == "1" and "trial failed 1x, retried from its checkpoint" in err
    meta = json.loads((Path(retried["run_dir"]) / "meta.json").read_text())
    assert "--resume" in meta["commands"][1] and meta["status"] == "done"
    assert len(list((out / "sweep").glob("*/result.json"))) == 2  # Tune's own, under --out
