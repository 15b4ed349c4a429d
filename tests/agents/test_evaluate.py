"""evaluate.py outputs agree with direct rollouts; rerun recordings read back; clear errors."""

import csv
import json
import pickle
import subprocess
import sys
from pathlib import Path

import gymnasium as gym
import numpy as np
import pytest

from agents.baselines import FeedForwardAgent, FeedbackAgent
from agents.evaluation.episodes import run_episodes
from agents.loading import POLICY_DIR
from quad_env.envs.recording import RerunRecorder, write_rrd

ROOT = Path(__file__).resolve().parents[2]
IDS = ["quad_env/Hover-v1", "quad_env/Circle-v1", "quad_env/Maneuver-v1"]


def evaluate(*args, timeout=600):
    return subprocess.run([sys.executable, str(ROOT / "evaluate.py"), "--no-progress", *args],
                          capture_output=True, text=True, timeout=timeout, cwd=ROOT)


def direct_rollout(agent, env_id, seed, profile="nominal"):
    """One episode on the single env (gymnasium.make: PassiveEnvChecker, TimeLimit), with the
    observation options the agent was trained on."""
    env = gym.make(env_id, profile=profile, **getattr(agent, "obs_kwargs", {}))
    obs, _ = env.reset(seed=seed)
    state, start, ret = None, True, 0.0
    while True:
        action, state = agent.predict(obs, state=state, episode_start=np.array([start]))
        start = False
        obs, r, term, trunc, info = env.step(action)
        ret += r
        if term or trunc:
            return info, ret


def read_rrd(path):
    from rerun.chunk import RrdReader

    chunks = RrdReader(str(path)).stream().to_chunks()
    out = {}
    for c in chunks:
        out.setdefault(c.entity_path, []).append(c)
    return out


def column(chunks, name):
    vals, steps = [], []
    for c in chunks:
        if c.is_static:
            continue
        batch = c.to_record_batch()
        steps += batch.column("step").to_pylist()
        vals += batch.column(name).to_pylist()
    order = np.argsort(steps)
    return np.array(steps)[order], [vals[i] for i in order]


SHIPPED_PPO = (POLICY_DIR / "ppo" / "Hover-v1" / "config.yaml").is_file()


def test_the_main_job_flies_every_shipped_policy_of_each_task():
    from agents.evaluation.main_job import default_agents

    assert default_agents(IDS[0]) == ("ppo", "sac", "td3", "feedforward", "feedback")
    for env_id in IDS[1:]:
        assert default_agents(env_id) == ("ppo", "sac", "feedforward", "feedback")
    for env_id in IDS:  # each one named is in policies/
        for algo in default_agents(env_id)[:-2]:
            assert (POLICY_DIR / algo / env_id.split("/")[-1] / "config.yaml").is_file()


@pytest.mark.long
def test_evaluate_writes_everything_and_agrees_with_direct_rollouts(tmp_path):
    """(The Circle and the Maneuver: the Hover's 6000-step episodes would double the time and
    test the same code.)"""
    agents = ["feedforward", "feedback"] + (["ppo"] if SHIPPED_PPO else [])
    envs = IDS[1:]
    out = tmp_path / "ev"
    r = evaluate("--agent", *agents, "--env", *envs, "--episodes", "1", "--profile",
                 "perturbed", "--seed", "7", "--out", str(out))
    assert r.returncode == 0, r.stderr
    assert "| env | profile | agent |" in r.stdout and str(out) in r.stdout
    data = json.loads((out / "results.json").read_text())
    rows = list(csv.DictReader(open(out / "results.csv")))
    assert len(rows) == len(data["episodes"]) == len(envs) * len(agents)
    for col in ("agent", "env_id", "profile", "seed", "success", "pos_rmse", "max_pos_err",
                "touchdown_speed", "energy_wh", "return", "steps"):
        assert col in rows[0]
    for env_id in envs:
        name = env_id.split("/")[-1]
        assert (out / "plots" / f"{name}_perturbed.png").stat().st_size > 10_000
        for agent in agents:
            assert (out / "recordings" / name / f"{agent}_perturbed_seed7.rrd").is_file()
    assert (out / "summary.md").read_text().count("| perturbed |") == len(envs) * len(agents)
    # the JSON's metrics are those of a direct rollout of the env with the same seed
    from agents.loading import load_agent

    for ep in data["episodes"]:
        agent = load_agent(ep["agent"], ep["env_id"])
        info, ret = direct_rollout(agent, ep["env_id"], ep["seed"], "perturbed")
        assert ep["success"] == info["is_success"]
        assert ep["steps"] == info["episode_steps"]
        for key, direct in (("pos_rmse", info["pos_rmse"]), ("max_pos_err", info["max_pos_err"]),
                            ("energy_wh", info["energy_wh"]), ("return", ret)):
            assert ep[key] == pytest.approx(direct, rel=1e-6, abs=1e-9), (ep["agent"], key)
        if ep["env_id"].endswith("Maneuver-v1") and info["has_touchdown"]:
            assert ep["touchdown_speed"] == pytest.approx(info["touchdown_speed_final"])
        else:
            assert ep["touchdown_speed"] is None or ep["env_id"].endswith("Maneuver-v1")


def test_evaluate_errors_are_clear(tmp_path):
    r = evaluate("--agent", "nobody", "--env", IDS[0], "--episodes", "1")
    assert r.returncode == 2 and "nobody" in r.stderr and "feedforward" in r.stderr
    corrupt = tmp_path / "model.zip"
    corrupt.write_bytes(b"not a zip")
    r = evaluate("--agent", str(corrupt), "--env", IDS[0], "--episodes", "1")
    assert r.returncode == 2 and "not a valid SB3 model" in r.stderr
    r = evaluate("--env", "quad_env/Nope-v0")
    assert r.returncode == 2 and "Nope-v0" in r.stderr
    r = evaluate("--episodes", "0")
    assert r.returncode == 2 and "--episodes" in r.stderr


@pytest.mark.skipif(not SHIPPED_PPO, reason="no shipped PPO hover policy")
def test_a_model_for_another_env_is_refused():
    r = evaluate("--agent", str(POLICY_DIR / "ppo" / "Hover-v1"), "--env", IDS[2],
                 "--episodes", "1")
    assert r.returncode == 2 and "trained for 'quad_env/Hover-v1'" in r.stderr


def test_recording_reads_back_with_the_episode_log(tmp_path):
    env = gym.make(IDS[2])
    res = run_episodes(FeedbackAgent.for_env(env), IDS[2], 1, profile="perturbed", log=True)
    log = res.logs[0].arrays()
    steps = res.episodes[0]["episode_steps"]
    assert len(log["t"]) == steps + 1
    core = env.unwrapped.core
    path = write_rrd(log, tmp_path / "ep.rrd", params=core.params,
                     reference=core.task.reference, task_name="maneuver")
    ents = read_rrd(path)
    for e in ("/world/vehicle", "/world/vehicle/rotors", "/world/vehicle/arms",
              "/world/vehicle/heading", "/world/trail", "/world/reference", "/world/waypoints",
              "/world/pad", "/errors/position", "/errors/yaw_deg", "/rotors/commanded",
              "/rotors/actual", "/thrust", "/energy_wh", "/phase", "/attitude/roll_deg",
              "/reward/position", "/reward/terminal"):
        assert e in ents, e
    for e in ("/world/vehicle", "/errors/position", "/rotors/actual"):
        s, _ = column(ents[e], "step")
        assert len(s) == steps + 1 and s[0] == 0 and s[-1] == steps  # start + every step
    s, vals = column(ents["/errors/position"], "Scalars:scalars")
    np.testing.assert_array_equal(np.array(vals)[:, 0], log["pos_err"])
    s, vals = column(ents["/rotors/commanded"], "Scalars:scalars")
    assert len(s) == steps
    np.testing.assert_array_equal(np.array(vals), log["rotor_cmd"][1:])
    s, vals = column(ents["/reward/position"], "Scalars:scalars")
    np.testing.assert_array_equal(np.array(vals)[:, 0], log["reward_position"][1:])
    s, vals = column(ents["/world/vehicle"], "Transform3D:translation")
    # rerun stores positions as float32
    np.testing.assert_array_equal(np.array(vals)[:, 0], log["pos_w"].astype(np.float32))
    assert sum(c.num_rows for c in ents["/phase"]) == len(np.unique(log["phase"]))


def test_recording_wrapper_records_every_episode_and_survives_pickling(tmp_path):
    env = RerunRecorder(gym.make(IDS[0], max_episode_steps=20), tmp_path / "rec")
    agent = FeedForwardAgent.for_env(env)

    def episode(e, seed=None):
        obs, _ = e.reset(seed=seed)
        state, k = None, 0
        while True:
            a, state = agent.predict(obs, state)
            obs, r, term, trunc, info = e.step(a)
            k += 1
            if term or trunc:
                return k

    assert episode(env, 0) == 20
    clone = pickle.loads(pickle.dumps(env))
    assert episode(clone, 1) == 20
    clone.close()
    env.close()
    assert [p.name for p in env.paths] == ["episode_0000.rrd"]
    assert [p.name for p in clone.paths] == ["episode_0000.rrd", "episode_0001.rrd"]
    ents = read_rrd(clone.paths[1])
    s, _ = column(ents["/errors/position"], "Scalars:scalars")
    assert len(s) == 21


def test_evaluate_is_deterministic_for_a_seed(tmp_path):
    args = ["--agent", "feedback", "--env", IDS[2], "--episodes", "2", "--profile", "perturbed",
            "--record", "none", "--no-plots", "--seed", "11"]
    for name in ("a", "b"):
        assert evaluate(*args, "--out", str(tmp_path / name)).returncode == 0
    a = (tmp_path / "a" / "results.csv").read_text()
    assert a == (tmp_path / "b" / "results.csv").read_text()
    assert [r["seed"] for r in csv.DictReader(open(tmp_path / "a" / "results.csv"))] == ["11", "12"]


def test_nominal_is_deterministic_so_evaluate_runs_it_once(tmp_path):
    """Every seed gives the same nominal episode (no draw changes it): evaluate.py runs one."""
    env = gym.make(IDS[1])
    res = run_episodes(FeedbackAgent.for_env(env), IDS[1], 3, profile="nominal")
    first = {k: v for k, v in res.episodes[0].items() if k != "seed"}
    assert all({k: v for k, v in e.items() if k != "seed"} == first for e in res.episodes)
    r = evaluate("--agent", "feedforward", "--env", IDS[0], "--episodes", "3", "--profile",
                 "nominal", "perturbed", "--record", "none", "--no-plots", "--out",
                 str(tmp_path / "ev"))
    assert r.returncode == 0, r.stderr
    rows = list(csv.DictReader(open(tmp_path / "ev" / "results.csv")))
    assert [r["profile"] for r in rows].count("nominal") == 1
    assert [r["profile"] for r in rows].count("perturbed") == 3
    assert "| 1 (deterministic) |" in r.stdout


def test_bad_output_and_seed_are_refused_before_any_episode(tmp_path):
    f = tmp_path / "a_file"
    f.write_text("x")
    r = evaluate("--out", str(f))
    assert r.returncode == 2 and "is an existing file" in r.stderr and "results" not in r.stdout
    r = evaluate("--seed", "-1")
    assert r.returncode == 2 and "--seed must be >= 0" in r.stderr
    r = evaluate("--help")
    episodes = " ".join(r.stdout.split("--episodes EPISODES")[-1].split("--profile")[0].split())
    assert r.returncode == 0 and "(default: 10, and 50 on the Maneuver" in episodes
    assert "None" not in episodes


def test_every_flag_of_both_scripts_has_help():
    sys.path.insert(0, str(ROOT))
    import evaluate as ev
    import train as tr

    for parser in (ev.build_parser(), tr.build_parser()):
        for action in parser._actions:
            assert action.help and len(action.help) > 8, (parser.prog, action.dest)


def test_ctrl_c_keeps_the_groups_that_finished(tmp_path):
    """(Started with SIGINT ignored, as a shell script's `cmd &` starts it: Python then installs
    no handler of its own, and evaluate.py must.)"""
    import signal
    import time

    out = tmp_path / "ev"
    proc = subprocess.Popen([sys.executable, str(ROOT / "evaluate.py"), "--no-progress",
                             "--agent", "feedback", "feedforward", "--profile", "perturbed",
                             "--episodes", "2", "--record", "none", "--no-plots", "--out",
                             str(out)], cwd=ROOT, stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                            text=True,
                            preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_IGN))
    deadline = time.time() + 300
    while not (out / "results.json").is_file() and time.time() < deadline:
        time.sleep(0.2)
    proc.send_signal(signal.SIGINT)
    stdout, stderr = proc.communicate(timeout=120)
    assert proc.returncode == 130, stderr
    data = json.loads((out / "results.json").read_text())
    assert data["meta"]["status"] == "interrupted"
    assert 2 <= len(data["episodes"]) < 12 and "interrupted:" in stderr


def test_the_success_interval_is_wilsons_and_the_table_shows_it_where_episodes_vary():
    from agents.evaluation.results import markdown_table, summarize, wilson_interval

    assert wilson_interval(8, 10) == pytest.approx((0.4902, 0.9433), abs=1e-4)
    assert wilson_interval(0, 10) == pytest.approx((0.0, 0.2775), abs=1e-4)
    assert wilson_interval(10, 10) == pytest.approx((0.7225, 1.0), abs=1e-4)
    lo, hi = wilson_interval(34, 50)
    assert lo < 0.68 < hi and hi - lo < wilson_interval(7, 10)[1] - wilson_interval(7, 10)[0]
    with pytest.raises(ValueError, match="n must be >= 1"):
        wilson_interval(0, 0)
    row = {"agent": "a", "env_id": "quad_env/Hover-v1", "pos_rmse": 0.1, "max_pos_err": 0.2,
           "max_heading_err_deg": 1.0, "touchdown_speed": None, "energy_wh": 1.0,
           "battery_fraction": 0.1, "return": 1.0, "steps": 10}
    rows = ([dict(row, profile="perturbed", success=k < 8) for k in range(10)]
            + [dict(row, profile="nominal", success=True)])
    table = markdown_table(summarize(rows))
    assert "| perturbed | a | 10 | 80 % (49-94) |" in table
    assert "| nominal | a | 1 (deterministic) | 100 % |" in table


def test_the_main_job_runs_50_perturbed_maneuver_episodes_unless_told_otherwise():
    from agents.evaluation.main_job import make_groups

    groups, _ = make_groups(["feedforward"], ["quad_env/Maneuver-v1", "quad_env/Hover-v1"],
                            ["nominal", "perturbed"], None, "ae352")
    assert [(g.env_id, g.profile, g.episodes) for g in groups] == [
        ("quad_env/Maneuver-v1", "nominal", 1), ("quad_env/Maneuver-v1", "perturbed", 50),
        ("quad_env/Hover-v1", "nominal", 1), ("quad_env/Hover-v1", "perturbed", 10)]
    groups, _ = make_groups(["feedforward"], ["quad_env/Maneuver-v1"], ["perturbed"], 3, "ae352")
    assert groups[0].episodes == 3
