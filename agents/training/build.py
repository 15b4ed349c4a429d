"""What a config block builds: the training env (SB3 VecEnv) and the model's arguments."""

from __future__ import annotations

from . import config as cfg
from .backends import activation


def make_env(env_id: str, block: dict, seed: int):
    """SB3 VecEnv of `n_envs` vehicles (VecMonitor, VecNormalize where configured)."""
    from stable_baselines3.common.vec_env import VecMonitor, VecNormalize

    from quad_env.envs.sb3 import SB3VecEnv

    kwargs = dict(block.get("env_kwargs", {}))
    if "max_episode_steps" in block:
        kwargs["max_episode_steps"] = block["max_episode_steps"]
    try:
        venv = SB3VecEnv.make(env_id, block["n_envs"], **kwargs)
    except (TypeError, ValueError, MemoryError) as exc:
        raise cfg.ConfigError(f"env_kwargs {kwargs} not accepted by {env_id}: {exc}") from exc
    venv.seed(seed)
    k = block.get("frame_stack", 1)
    if k > 1:
        from .vec_history import VecHistory

        venv = VecHistory(venv, k)
    venv = VecMonitor(venv)
    norm = block.get("normalize", False)
    if norm:
        opts = {"norm_obs": True, "norm_reward": False}
        opts.update(norm if isinstance(norm, dict) else {})
        venv = VecNormalize(venv, **opts)
    return venv


def build_policy_kwargs(block: dict) -> dict:
    pk = dict(block.get("policy_kwargs", {}))
    if "activation_fn" in pk:
        pk["activation_fn"] = activation(pk["activation_fn"], cfg.backend_of(block))
    return pk


def build_policy(algo: str, block: dict, env) -> tuple:
    """(policy, policy_kwargs) for the SB3 class: the block's policy name, or the asymmetric
    policy (`agents.learned.policies`) with the actor's part of the env's observation."""
    kwargs = build_policy_kwargs(block)
    if block["policy"] != "AsymmetricMlpPolicy":
        return block["policy"], kwargs
    if cfg.backend_of(block) == "sbx":
        from agents.learned.sbx_policies import POLICIES
    else:
        from agents.learned.policies import POLICIES
    if algo not in POLICIES:
        raise cfg.ConfigError(f"policy AsymmetricMlpPolicy is for {sorted(POLICIES)}, not "
                              f"{algo!r}")
    if block.get("frame_stack", 1) > 1:
        raise cfg.ConfigError("policy AsymmetricMlpPolicy does not take frame_stack (use the "
                              "env's action_history)")
    privileged = env.get_attr("privileged_dim")[0]
    if not privileged:
        raise cfg.ConfigError("policy AsymmetricMlpPolicy needs env_kwargs privileged_obs: true")
    kwargs["actor_obs_dim"] = env.observation_space.shape[0] - privileged
    return POLICIES[algo], kwargs


class LinearSchedule:
    """SB3's learning-rate schedule from `start` down to 0 at the end of the run (a class, so
    that a saved model's schedule pickles by reference)."""

    def __init__(self, start: float):
        self.start = float(start)

    def __call__(self, progress_remaining: float) -> float:
        return progress_remaining * self.start


def action_noise(block: dict):
    """The block's exploration noise (`noise_type`, `noise_std`, as rl-zoo spells them)."""
    if "noise_type" not in block:
        return None
    import numpy as np
    from stable_baselines3.common.noise import NormalActionNoise, OrnsteinUhlenbeckActionNoise

    klass = dict(zip(cfg.NOISE_TYPES, (NormalActionNoise, OrnsteinUhlenbeckActionNoise),
                     strict=True))[block["noise_type"]]
    return klass(np.zeros(4), np.full(4, float(block.get("noise_std", 0.1))))


def hyperparameters(algo: str, block: dict) -> dict:
    names = cfg.hyperparameter_names(algo, cfg.backend_of(block))
    hp = {k: v for k, v in block.items() if k in names}
    noise = action_noise(block)
    if noise is not None:
        hp["action_noise"] = noise
    if isinstance(hp.get("learning_rate"), str):  # "lin_<start>": to 0 over the run
        start = cfg.linear_schedule_start(hp["learning_rate"])
        hp["learning_rate"] = LinearSchedule(start)
    if isinstance(hp.get("train_freq"), list):
        hp["train_freq"] = tuple(hp["train_freq"])
    if (block.get("curriculum") or {}).get("relabel"):
        from .relabel import TermReplayBuffer

        hp["replay_buffer_class"] = TermReplayBuffer
    return hp
