"""Long work that survives its environment: real signals to real subprocesses (SIGTERM and
SIGHUP as Ctrl-C), one process per folder (an advisory lock, dropped with its process), full
disks that fail loudly and never hang (a 3 MB tmpfs, or where this user cannot mount one, a
file-size limit in the child), and folders that load or resume after a kill at any instant."""

import csv
import json
import os
import resource
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest
import yaml

from agents import runs
from agents.learned import LearnedAgent

ROOT = Path(__file__).resolve().parents[2]
pytestmark = pytest.mark.slow  # scripts in subprocesses, some killed
TINY = ["n_envs=4", "n_steps=64", "batch_size=128", "n_epochs=1", "max_episode_steps=100"]
ENV = {**os.environ, "OMP_NUM_THREADS": "1"}


def _child_defaults():
    """SIGINT and SIGTERM at their defaults in the child (a background shell ignores SIGINT)."""
    signal.signal(signal.SIGINT, signal.SIG_DFL)


def script(name, *args, file_limit=None, **kw):
    def pre():
        _child_defaults()
        if file_limit is not None:  # writes past it fail with EFBIG, as on a full disk
            signal.signal(signal.SIGXFSZ, signal.SIG_IGN)
            resource.setrlimit(resource.RLIMIT_FSIZE, (file_limit, file_limit))

    return subprocess.Popen([sys.executable, str(ROOT / name), "--no-progress", *args],
                            cwd=ROOT, env=ENV, stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                            text=True, preexec_fn=pre, **kw)


def wait_for(predicate, timeout=120.0):
    deadline = time.time() + timeout
    while time.time() < deadline:
        if predicate():
            return True
        time.sleep(0.2)
    return False


def training(run, steps="10000000", *extra, file_limit=None):
    return script("train.py", "--algo", "ppo", "--env", "quad_env/Hover-v1", "--n-timesteps",
                  steps, "--run-dir", str(run), "--set", *TINY, *extra, file_limit=file_limit)


def test_sigterm_saves_marks_and_says_how_to_resume_as_ctrl_c_does(tmp_path):
    sig, code = signal.SIGTERM, 143
    run = tmp_path / "run"
    proc = training(run, "10000000", "eval.n_episodes=0", "checkpoint_freq=100000000")
    assert wait_for(lambda: list((run / "tb").rglob("events.out.tfevents*")))
    time.sleep(2.0)  # inside model.learn, no checkpoint yet
    proc.send_signal(sig)
    out, err = proc.communicate(timeout=120)
    assert proc.returncode == code, err
    assert f"python train.py --resume {run}" in err and signal.Signals(sig).name in err
    meta = json.loads((run / "meta.json").read_text())
    assert meta["status"] == "interrupted" and meta["reason"] == signal.Signals(sig).name
    assert 0 < meta["timesteps"] < 10_000_000  # saved at the signal, not at a checkpoint
    agent = LearnedAgent.load(run, "quad_env/Hover-v1", prefer_best=False)
    assert agent.model.num_timesteps == meta["timesteps"]


def test_evaluate_keeps_the_finished_groups_on_sighup(tmp_path):
    """(SIGHUP, where a terminal closes; the same handler as SIGTERM's, tested on train.py)"""
    sig, code = signal.SIGHUP, 129
    out = tmp_path / "ev"
    proc = script("evaluate.py", "--agent", "feedback", "feedforward", "--profile", "perturbed",
                  "--episodes", "2", "--record", "none", "--no-plots", "--out", str(out))
    assert wait_for(lambda: (out / "results.json").is_file(), 300)
    proc.send_signal(sig)
    _, err = proc.communicate(timeout=120)
    assert proc.returncode == code, err
    data = json.loads((out / "results.json").read_text())
    assert data["meta"]["status"] == "interrupted" and 2 <= len(data["episodes"]) < 12


@pytest.mark.long
def test_a_folder_in_use_is_refused_naming_its_process_and_a_dead_ones_lock_blocks_nothing(
        tmp_path):
    run = tmp_path / "run"
    a = training(run, "10000000", "eval.n_episodes=0", "checkpoint_freq=2048")
    assert wait_for(lambda: (run / runs.MODEL).is_file())
    for args in (["--resume", str(run)],
                 ["--algo", "ppo", "--env", "quad_env/Hover-v1", "--run-dir", str(run)]):
        r = subprocess.run([sys.executable, str(ROOT / "train.py"), *args], cwd=ROOT, env=ENV,
                           capture_output=True, text=True, timeout=120)
        assert r.returncode == 2 and "in use" in r.stderr and str(a.pid) in r.stderr, r.stderr
    meta = json.loads((run / "meta.json").read_text())
    assert len(meta["commands"]) == 1  # the refused ones wrote nothing
    a.kill()  # SIGKILL: no handler runs, the lock goes with the process
    a.communicate(timeout=60)
    r = subprocess.run([sys.executable, str(ROOT / "train.py"), "--no-progress", "--resume",
                        str(run), "--n-timesteps", "2500"], cwd=ROOT, env=ENV,
                       capture_output=True, text=True, timeout=300)
    assert r.returncode == 0, r.stderr
    assert json.loads((run / "meta.json").read_text())["status"] == "done"


def test_two_trainings_racing_for_one_folder_leave_one_run(tmp_path):
    run = tmp_path / "run"
    procs = [training(run, "1024", "eval.n_episodes=0") for _ in range(2)]
    results = [p.communicate(timeout=300) + (p.returncode,) for p in procs]
    codes = sorted(code for _, _, code in results)
    assert codes == [0, 2], results
    loser = next(err for _, err, code in results if code == 2)
    assert "in use" in loser or "already holds a run" in loser
    meta = json.loads((run / "meta.json").read_text())
    assert meta["status"] == "done" and len(meta["commands"]) == 1


def test_two_evaluations_into_one_folder_refuse_the_second(tmp_path):
    out = tmp_path / "ev"
    with runs.owned(out, "evaluation output"):  # as a running evaluate.py holds it
        r = subprocess.run([sys.executable, str(ROOT / "evaluate.py"), "--no-progress",
                            "--agent", "feedforward", "--env", "quad_env/Hover-v1",
                            "--profile", "nominal", "--record", "none", "--out", str(out)],
                           cwd=ROOT, env=ENV, capture_output=True, text=True, timeout=120)
    assert r.returncode == 2 and "in use" in r.stderr and str(os.getpid()) in r.stderr
    assert not (out / "results.json").exists()


class FullDisk:
    """A disk with little room: a real 3 MB tmpfs where this process may mount one (root),
    else a file-size limit in the child, under which writes fail with EFBIG as on a full disk."""

    SIZE = 3 * 2**20

    def __init__(self, path: Path):
        self.path, self.file_limit = path, None
        self.real = shutil.which("mount") is not None and subprocess.run(
            ["mount", "-t", "tmpfs", "-o", f"size={self.SIZE}", "tmpfs", str(path)],
            capture_output=True).returncode == 0

    def leave(self, room: int) -> None:
        """About `room` bytes left to write."""
        if self.real:
            (self.path / "filler").write_bytes(b"\0" * (self.SIZE - room))
        else:
            self.file_limit = room


@pytest.fixture
def full_disk(tmp_path):
    (tmp_path / "disk").mkdir()
    disk = FullDisk(tmp_path / "disk")
    yield disk
    if disk.real:
        subprocess.run(["umount", "-l", str(disk.path)], capture_output=True)


def test_a_full_disk_during_recording_fails_within_seconds_naming_the_file(full_disk):
    """The recording of a 120 s episode does not fit: the error names it and the free space,
    no half-written .rrd is left, the results written are valid, and nothing hangs (rerun's own
    file sink blocked for over 600 s on a full 3 MB tmpfs)."""
    full_disk.leave(1_000_000)
    out = full_disk.path / "ev"
    t0 = time.time()
    proc = script("evaluate.py", "--agent", "feedback", "--env", "quad_env/Hover-v1",
                  "--profile", "nominal", "--record", "all", "--no-plots", "--out", str(out),
                  file_limit=full_disk.file_limit)
    _, err = proc.communicate(timeout=120)
    assert proc.returncode == 1, err
    assert time.time() - t0 < 60
    assert "could not write" in err and "feedback_nominal_seed0.rrd" in err and "free" in err
    assert "Traceback" not in err
    if full_disk.real:
        assert "No space left on device" in err and "may not fit" in err  # warned at the start
    assert not list(out.rglob("*.rrd")) and not list(out.rglob("*.tmp"))
    data = json.loads((out / "results.json").read_text())
    assert data["meta"]["status"] == "failed"


def test_a_full_disk_during_a_checkpoint_keeps_the_last_one_and_exits_1(full_disk):
    full_disk.leave(240_000)  # the config, meta and one model fit, not two models' worth
    run = full_disk.path / "run"
    proc = training(run, "100000", "eval.n_episodes=0", "checkpoint_freq=256",
                    file_limit=full_disk.file_limit and 20_000)  # (per file: no model fits)
    _, err = proc.communicate(timeout=300)
    assert proc.returncode == 1, err
    assert "could not write" in err and "model.zip" in err and "free" in err
    assert "Traceback" not in err and len(err.strip().splitlines()) == 1  # said once
    if full_disk.real:
        assert "keeps its last checkpoint" in err and 'still says "status": "running"' in err
        LearnedAgent.load(run, "quad_env/Hover-v1", prefer_best=False)  # the last one, whole
    else:
        meta = json.loads((run / "meta.json").read_text())
        assert meta["status"] == "failed" and "model.zip" in meta["reason"]
    assert not list(run.glob("tmp_*"))


@pytest.mark.long
def test_twenty_folders_killed_at_random_instants_each_load_or_resume(tmp_path):
    """SIGKILL at random instants of tiny runs that checkpoint and evaluate at every update
    (forked from one process that imported torch once): every file parses, a model present
    loads, and each folder resumes or, killed before its first model, is refused clearly."""
    kills = 20
    r = subprocess.run([sys.executable, str(ROOT / "tests/agents/kill_harness.py"),
                        str(tmp_path), str(kills), "0"], cwd=ROOT, env=ENV,
                       capture_output=True, text=True, timeout=600)
    assert r.returncode == 0, r.stderr[-3000:]
    results = [json.loads(line) for line in r.stdout.splitlines()]
    assert len(results) == kills
    with_model = 0
    for res in results:
        run = Path(res["run"])
        check_killed_folder(run)
        if (run / runs.MODEL).exists():
            with_model += 1
            assert res["resume_code"] == 0 and "already has" in res["resume_err"], res
        else:
            assert res["resume_code"] == 2 and "not a run folder" in res["resume_err"], res
        assert "Traceback" not in res["resume_err"], res
    assert with_model >= sum(not res["early"] for res in results)


def check_killed_folder(run):
    if (run / runs.META).exists():
        json.loads((run / runs.META).read_text())
    if (run / runs.CONFIG).exists():
        assert "config" in yaml.safe_load((run / runs.CONFIG).read_text())
    if (run / runs.EVALUATIONS).exists():
        rows = list(csv.reader(open(run / runs.EVALUATIONS)))
        assert len({len(r) for r in rows}) == 1  # no half row
    if (run / runs.MODEL).exists():
        LearnedAgent.load(run, "quad_env/Hover-v1", prefer_best=False)
    if (run / runs.BEST / runs.MODEL).exists():
        LearnedAgent.load(run, "quad_env/Hover-v1")


def test_record_all_warns_before_it_starts_when_the_disk_has_less_than_its_estimate(
        tmp_path, monkeypatch, capsys):
    from agents.evaluation import main_job

    groups, _ = main_job.make_groups(["feedforward"], ["quad_env/Hover-v1"], ["perturbed"], 2,
                                     "ae352")
    job = main_job.MainJob(groups, tmp_path, seed=0, vehicle="ae352", record="all",
                           plots=False, progress=False, argv=[])
    monkeypatch.setattr(main_job, "free_space", lambda path: 10**12)
    job.warn_size()
    assert capsys.readouterr().err == ""  # two episodes, room enough: nothing to say
    monkeypatch.setattr(main_job, "free_space", lambda path: 1_000_000)
    job.warn_size()
    err = capsys.readouterr().err
    assert "--record all: up to 7 MB" in err and "may not fit" in err
