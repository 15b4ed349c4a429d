"""The shipped policies are what the README says: each trained by the README's command at a clean
commit, on the config block and the env the code has now, with no absolute path in its folder.
A change of a recipe in configs/, of an env default, or of the physics, reward or observation
(the probe rollout of `agents.training.provenance`) fails here until the policy is retrained."""

import json
import re
import zipfile
from pathlib import Path

import numpy as np
import pytest
import yaml

from agents.training import config as cfg
from agents.evaluation.episodes import run_episodes
from agents.loading import POLICY_DIR, SHIPPED as SHIPS, load_agent
from agents.training.provenance import stale_reasons

ROOT = Path(__file__).resolve().parents[2]
SHIPPED = sorted(p for p in POLICY_DIR.glob("*/*") if (p / "config.yaml").is_file())
IDS = [f"{p.parent.name}-{p.name}" for p in SHIPPED]
ABSOLUTE = re.compile(r"(?<![\w.])/(?:tmp|home|work|root|Users|var|opt|mnt)/")


def test_every_algorithm_and_task_ships_a_policy():
    found = {(p.parent.name, yaml.safe_load((p / "config.yaml").read_text())["env_id"])
             for p in SHIPPED}
    assert set(SHIPS) == set(cfg.ALGOS)
    assert found == {(a, e) for a, envs in SHIPS.items() for e in envs}


@pytest.mark.parametrize("folder", SHIPPED, ids=IDS)
def test_shipped_policy_matches_its_recipe_and_the_env(folder):
    saved = yaml.safe_load((folder / "config.yaml").read_text())
    algo, env_id = saved["algo"], saved["env_id"]
    assert saved["overrides"] == {} and saved["conf_file"] == f"configs/{algo}.yaml"
    block = cfg.load(algo, env_id)
    changed = sorted(k for k in set(block) | set(saved["config"])
                     if block.get(k) != saved["config"].get(k))
    assert not changed, (f"configs/{algo}.yaml's {env_id} block differs from the one "
                         f"{folder} was trained with in {changed}: retrain it")
    assert "env" in saved, f"{folder} does not record its env: retrain it"
    reasons = stale_reasons(saved["env"], env_id, block)
    assert not reasons, f"{folder} was trained on another env: {reasons}; retrain it"


@pytest.mark.parametrize("folder", SHIPPED, ids=IDS)
def test_shipped_policy_was_trained_by_the_readme_command_at_a_clean_commit(folder):
    meta = json.loads((folder / "meta.json").read_text())
    saved = yaml.safe_load((folder / "config.yaml").read_text())
    rel = folder.relative_to(ROOT).as_posix()
    command = (f"train.py --algo {meta['algo']} --env {meta['env_id']} --seed {saved['seed']} "
               f"--run-dir {rel}")
    assert meta["commands"][0] in (command, command + " --no-progress"), meta["commands"]
    assert all(c.startswith(f"train.py --resume {rel}") for c in meta["commands"][1:])
    assert re.fullmatch(r"[0-9a-f]{40}", meta["git_commit"] or ""), meta["git_commit"]
    assert meta["status"] == "done" and meta["timesteps"] >= saved["config"]["n_timesteps"]


@pytest.mark.parametrize("folder", SHIPPED, ids=IDS)
def test_no_absolute_path_in_a_shipped_run_folder(folder):
    for f in sorted(folder.rglob("*")):
        if f.suffix in (".json", ".yaml", ".csv", ".txt"):
            texts = [f.read_text()]
        elif f.suffix == ".zip":
            with zipfile.ZipFile(f) as z:
                texts = [z.read("data").decode()]
        else:
            continue
        for text in texts:
            hit = ABSOLUTE.search(text)
            assert hit is None, f"{f}: {text[max(hit.start() - 40, 0):hit.end() + 40]!r}"


@pytest.mark.parametrize("folder", SHIPPED, ids=IDS)
def test_shipped_policy_loads_and_flies_one_deterministic_episode(folder):
    conf = yaml.safe_load((folder / "config.yaml").read_text())
    env_id = conf["env_id"]
    ep = run_episodes(load_agent(conf["algo"], env_id), env_id, 1, seed=0).episodes[0]
    meta = json.loads((folder / "meta.json").read_text())
    assert np.isfinite(ep["pos_rmse"]) and ep["episode_steps"] > 0
    if meta.get("best_eval", {}).get("success", 0) >= 0.9:
        assert ep["is_success"], ep  # a policy shipped as successful flies seed 0
