"""Agents by name: the analytic baselines, the shipped policies, or a run folder / model file.

Shipped policies live in `policies/<algo>/<env name>/` (e.g. `policies/ppo/Hover-v1/`), each a
run folder written by `train.py` (`agents.runs`).
"""

from __future__ import annotations

from pathlib import Path

import gymnasium as gym

import quad_env
from quad_env.registration import unknown_id

from .baselines import AGENTS
from .learned import AgentLoadError, LearnedAgent
from .training.config import ALGOS

POLICY_DIR = Path(__file__).resolve().parent.parent / "policies"
LEARNED = ALGOS  # a name of an algorithm: its shipped policy
NAMES = tuple(AGENTS) + LEARNED
# the shipped policies: every task for PPO and SAC; TD3 Hover (TD3 has no recipe for the others)
SHIPPED = {"ppo": tuple(quad_env.ENVS), "sac": tuple(quad_env.ENVS),
           "td3": ("quad_env/Hover-v1",)}


def shipped_policy(algo: str, env_id: str) -> Path:
    return POLICY_DIR / algo / env_id.split("/")[-1]


def check_env_id(env_id: str) -> None:
    if unknown_id(env_id):
        raise ValueError(unknown_id(env_id))


def load_agent(spec: str, env_id: str, vehicle: str = "ae352"):
    """An agent with SB3's predict for `env_id`: a name in NAMES or a path."""
    check_env_id(env_id)
    if spec in AGENTS:
        env = gym.make(env_id, vehicle=vehicle)
        agent = AGENTS[spec].for_env(env)
        env.close()
        return agent
    if spec in LEARNED:
        path = shipped_policy(spec, env_id)
        if not path.exists():
            raise AgentLoadError(f"no shipped {spec} policy for {env_id} (expected {path}); "
                                 f"train one with: python train.py --algo {spec} --env {env_id} "
                                 f"--run-dir {path.relative_to(POLICY_DIR.parent)}")
        return LearnedAgent.load(path, env_id, name=spec)
    path = Path(spec)
    if not path.exists():
        raise AgentLoadError(f"unknown agent {spec!r}: expected one of {list(NAMES)} or an "
                             f"existing run folder or model file")
    return LearnedAgent.load(path, env_id, name=path.name if path.is_dir() else path.stem)
