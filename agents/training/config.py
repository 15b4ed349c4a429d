"""Training configs: YAML per algorithm keyed by env id (rl-zoo style), validated.

A file maps env ids to blocks; top-level keys that start with "_" only hold shared blocks for
YAML anchors (`_base: &base {...}` then `<<: *base`). A block has the keys in `BLOCK_KEYS`
plus the algorithm's own hyperparameters (the keyword arguments of its SB3 class). Everything
is a plain value or mapping: nothing is eval'd. Unknown keys, wrong types and unknown env ids
raise `ConfigError` naming the key and the file.
"""

from __future__ import annotations

import copy
import inspect
from pathlib import Path

import yaml

from quad_env.registration import unknown_id
from agents.learned.activations import ACTIVATIONS

from . import backends

ALGOS = ("ppo", "sac", "td3")

# key -> (expected types, meaning); the SB3 hyperparameters are checked against the class
BLOCK_KEYS = {
    "n_envs": ((int,), "vehicles simulated side by side in the training env"),
    "n_timesteps": ((int, float), "total environment steps"),
    "policy": ((str,), "SB3 policy name, e.g. MlpPolicy"),
    "normalize": ((bool, dict), "VecNormalize: true/false or its keyword arguments"),
    "max_episode_steps": ((int,), "training episode length [control steps]"),
    "env_kwargs": ((dict,), "keyword arguments of the env (profile, start_spread, ...)"),
    "policy_kwargs": ((dict,), "net_arch, activation_fn (name), log_std_init, ..."),
    "eval": ((dict,), "evaluation during training, keys in EVAL_KEYS"),
    "checkpoint_freq": ((int, float), "environment steps between checkpoints"),
    "pretrain": ((dict,), "behaviour-cloning warm start, keys in "
                          "agents.training.pretrain.PRETRAIN_KEYS"),
    "frame_stack": ((int,), "the policy sees the last k observations (agents/learned/history.py)"),
    "curriculum": ((dict,), "reward weights that grow in training, keys in CURRICULUM_KEYS"),
    "noise_type": ((str,), "exploration noise of TD3 / SAC actions (rl-zoo's): normal, "
                           "ornstein-uhlenbeck"),
    "noise_std": ((int, float), "std of that noise, in action units"),
    "actor_average": ((int, float), "env steps the actor's weights are averaged over "
                                    "(evaluations and best/ use the average; sac, td3)"),
    "smoothness": ((dict,), "CAPS's spatial term in the actor loss, keys in SMOOTHNESS_KEYS "
                            "(agents/training/smooth.py; sbx's sac, td3, sb3's ppo)"),
    "backend": ((str,), "the learner library: sb3 (default) or sbx (JAX; sac, td3)"),
}
NOISE_TYPES = ("normal", "ornstein-uhlenbeck")  # (agents.training.build.action_noise)
CURRICULUM_KEYS = {
    "every": ((int, float), "env steps between two growths of the weights"),
    "factors": ((dict,), "reward weight name -> factor per growth"),
    "caps": ((dict,), "reward weight name -> the largest value it grows to"),
    "relabel": ((bool,), "recompute the replay buffer's rewards at each growth (SAC, TD3)"),
}
SMOOTHNESS_KEYS = {
    "weight": ((int, float), "weight of the mean squared action gap in the actor loss"),
    "sigma": ((int, float), "std of the observation noise, in normalized observation units"),
    "inputs": ((str,), "which entries the noise moves: all (default) or sensors (the env's "
                       "sensor_entries: where the sensors' noise enters)"),
}
SMOOTHNESS_REQUIRED = ("weight", "sigma")
SMOOTHNESS_INPUTS = ("all", "sensors")
EVAL_KEYS = {
    "freq": ((int, float), "environment steps between evaluations"),
    "n_episodes": ((int,), "episodes per random profile (run side by side; nominal: one)"),
    "profiles": ((list,), "profiles evaluated, e.g. [nominal, perturbed]"),
}
NORMALIZE_KEYS = {"norm_obs": (bool,), "norm_reward": (bool,), "clip_obs": (int, float),
                  "clip_reward": (int, float), "gamma": (float,), "epsilon": (float,)}
POLICY_KEYS = {"sb3": ("net_arch", "activation_fn", "log_std_init", "ortho_init", "squash_output",
                       "use_expln", "full_std", "share_features_extractor", "n_critics",
                       "optimizer_kwargs", "normalize_images"),
               "sbx": ("net_arch", "activation_fn", "log_std_init", "n_critics", "layer_norm",
                       "dropout_rate")}
REQUIRED = ("n_envs", "n_timesteps", "policy")
# ranges of the SB3 hyperparameters a config sets most: (low, high, low excluded); the type of
# every hyperparameter is that of its default in the SB3 class (a float also takes an int)
RANGES = {"learning_rate": (0.0, None, True), "gamma": (0.0, 1.0, False),
          "gae_lambda": (0.0, 1.0, False), "clip_range": (0.0, None, True),
          "ent_coef": (0.0, None, False), "vf_coef": (0.0, None, False),
          "max_grad_norm": (0.0, None, True), "batch_size": (1, None, False),
          "n_steps": (1, None, False), "n_epochs": (1, None, False), "tau": (0.0, 1.0, True),
          "buffer_size": (1, None, False), "learning_starts": (0, None, False),
          "gradient_steps": (-1, None, False), "target_kl": (0.0, None, True)}
DEFAULT_CONF_DIR = Path(__file__).resolve().parents[2] / "configs"


class ConfigError(ValueError):
    """A config file or override that is not valid; the message names the key and the file."""


def algo_class(algo: str, backend: str = "sb3", smoothness: dict | None = None):
    """The class for an algorithm name (SB3's, or sbx's with backend "sbx", with the smoothness
    term when given)."""
    if algo not in ALGOS:
        raise ConfigError(f"unknown algorithm {algo!r}; expected one of {list(ALGOS)}")
    try:
        return backends.algo_class(algo, backend, smoothness)
    except ValueError as exc:
        raise ConfigError(str(exc)) from exc


def backend_of(block: dict) -> str:
    return block.get("backend", "sb3")


def hyperparameter_names(algo: str, backend: str = "sb3") -> set[str]:
    """Keyword arguments of the algorithm's class a config may set (not the ones train.py
    owns)."""
    owned = {"policy", "env", "policy_kwargs", "tensorboard_log", "verbose", "seed", "device",
             "action_noise",
             "_init_setup_model", "replay_buffer_class", "replay_buffer_kwargs",
             "rollout_buffer_class", "rollout_buffer_kwargs", "stats_window_size"}
    params = inspect.signature(algo_class(algo, backend).__init__).parameters
    return set(params) - owned - {"self"}


def default_conf(algo: str) -> Path:
    return DEFAULT_CONF_DIR / f"{algo}.yaml"


def load_file(path: str | Path) -> dict:
    path = Path(path)
    if not path.is_file():
        raise ConfigError(f"config file {str(path)!r} does not exist")
    try:
        data = yaml.safe_load(path.read_text())
    except yaml.YAMLError as exc:
        raise ConfigError(f"{path}: not valid YAML: {exc}") from exc
    if not isinstance(data, dict):
        raise ConfigError(f"{path}: expected a mapping of env ids to blocks, got "
                          f"{type(data).__name__}")
    return data


def _check_type(value, types, key, where):
    if isinstance(value, bool) and bool not in types:
        ok = False
    else:
        ok = isinstance(value, types)
    if not ok:
        names = " or ".join(t.__name__ for t in types)
        raise ConfigError(f"{where}: key {key!r} must be {names}, got {value!r} "
                          f"({type(value).__name__})")


def validate(block: dict, algo: str, env_id: str, where: str) -> dict:
    """Check one env block; returns a deep copy with n_timesteps as int."""
    if not isinstance(block, dict):
        raise ConfigError(f"{where}: block for {env_id!r} must be a mapping")
    block = copy.deepcopy(block)
    backend = _check_backend(block, algo, where)
    hyper = hyperparameter_names(algo, backend)
    for key, value in block.items():
        if key in BLOCK_KEYS:
            _check_type(value, BLOCK_KEYS[key][0], key, where)
        elif key in hyper:
            block[key] = _check_hyperparameter(algo, key, value, where, backend)
        else:
            raise ConfigError(f"{where}: unknown key {key!r} for {env_id!r}; expected one of "
                              f"{sorted(BLOCK_KEYS)} or a {algo.upper()} hyperparameter "
                              f"({sorted(hyper)})")
    for key in REQUIRED:
        if key not in block:
            raise ConfigError(f"{where}: {env_id!r} is missing the required key {key!r}")
    for key in ("n_envs", "n_timesteps", "frame_stack"):
        if key not in block:
            continue
        if block[key] < 1:
            raise ConfigError(f"{where}: key {key!r} must be >= 1, got {block[key]!r}")
    block["n_timesteps"] = int(block["n_timesteps"])
    if "noise_type" in block and block["noise_type"] not in NOISE_TYPES:
        raise ConfigError(f"{where}: noise_type must be one of {list(NOISE_TYPES)}, got "
                          f"{block['noise_type']!r}")
    if "noise_std" in block and not block["noise_std"] >= 0:
        raise ConfigError(f"{where}: key 'noise_std' must be >= 0, got {block['noise_std']!r}")
    for key, value in block.get("eval", {}).items():
        if key not in EVAL_KEYS:
            raise ConfigError(f"{where}: unknown key 'eval.{key}'; expected one of "
                              f"{sorted(EVAL_KEYS)}")
        _check_type(value, EVAL_KEYS[key][0], f"eval.{key}", where)
    _check_pretrain(block.get("pretrain"), where)
    _check_smoothing(block, algo, backend, where)
    _check_curriculum(block.get("curriculum"), algo, bool(block.get("pretrain")), where)
    norm = block.get("normalize", False)
    if isinstance(norm, dict):
        for key, value in norm.items():
            if key not in NORMALIZE_KEYS:
                raise ConfigError(f"{where}: unknown key 'normalize.{key}'; expected one of "
                                  f"{sorted(NORMALIZE_KEYS)}")
            _check_type(value, NORMALIZE_KEYS[key], f"normalize.{key}", where)
    for key in block.get("policy_kwargs", {}):
        if key not in POLICY_KEYS[backend]:
            raise ConfigError(f"{where}: unknown key 'policy_kwargs.{key}' (backend "
                              f"{backend}); expected one of {list(POLICY_KEYS[backend])}")
    act = block.get("policy_kwargs", {}).get("activation_fn")
    if act is not None and act not in ACTIVATIONS:
        raise ConfigError(f"{where}: policy_kwargs.activation_fn must be one of "
                          f"{list(ACTIVATIONS)}, got {act!r}")
    return block


def _check_backend(block: dict, algo: str, where: str) -> str:
    """The block's backend, checked with what it does not offer (sbx: no warm start, no
    asymmetric policy, no TD3 schedule; torch's policy options by POLICY_KEYS)."""
    backend = backend_of(block)
    try:
        backends.check(algo, backend)
    except ValueError as exc:
        raise ConfigError(f"{where}: {exc}") from exc
    if backend == "sbx":
        if block.get("pretrain"):
            raise ConfigError(f"{where}: backend 'sbx' does not take 'pretrain': the "
                              f"behaviour-cloning warm start (a torch policy) needs backend "
                              f"'sb3'")
        lr = block.get("learning_rate")
        if algo == "td3" and isinstance(lr, str):  # sbx's TD3 keeps its first rate
            raise ConfigError(f"{where}: backend 'sbx' trains td3 at a constant learning_rate, "
                              f"got {lr!r}; a schedule needs backend 'sb3'")
        allowed = ("MlpPolicy", "AsymmetricMlpPolicy") if algo == "sac" else ("MlpPolicy",)
        if block.get("policy", "MlpPolicy") not in allowed:
            raise ConfigError(f"{where}: backend 'sbx' takes policy {' or '.join(allowed)} for "
                              f"{algo}, got {block.get('policy')!r}")
    return backend


def _check_hyperparameter(algo: str, key: str, value, where: str, backend: str = "sb3"):
    """One hyperparameter checked, its type (that of the SB3 default) and range (RANGES);
    returns it (an integral float as an int where an int is expected)."""
    if key == "train_freq":  # an int, or [n, "step" | "episode"]
        ok = (isinstance(value, int) and not isinstance(value, bool) and value >= 1) or (
            isinstance(value, list) and len(value) == 2 and isinstance(value[0], int)
            and value[0] >= 1 and value[1] in ("step", "episode"))
        if not ok:
            raise ConfigError(f"{where}: key 'train_freq' must be an int >= 1 or [n, 'step' | "
                              f"'episode'], got {value!r}")
        return value
    if key == "learning_rate" and isinstance(value, str) and value.startswith("lin_"):
        rate = linear_schedule_start(value)  # rl-zoo's linear schedule
        if rate is None or not rate > 0:
            raise ConfigError(f"{where}: key 'learning_rate' must be a number > 0 or "
                              f"'lin_<start>' (decaying linearly to 0), got {value!r}")
        return value
    if isinstance(value, dict | list):
        raise ConfigError(f"{where}: hyperparameter {key!r} must be a plain value, got "
                          f"{value!r}")
    default = inspect.signature(algo_class(algo, backend).__init__).parameters[key].default
    # a str default ("auto") also takes a number (SAC's ent_coef, target_entropy)
    kinds = {bool: (bool,), int: (int,), float: (int, float), str: (str, int, float)}
    want = kinds.get(type(default))
    if key in RANGES and want is None:
        want = (int,) if isinstance(RANGES[key][0], int) else (int, float)
    if want == (int,) and isinstance(value, float) and value.is_integer():
        value = int(value)  # YAML's 1e6 is a float
    if want is not None and value is not None:
        _check_type(value, want, key, where)
    if key in RANGES and isinstance(value, int | float) and not isinstance(value, bool):
        low, high, open_low = RANGES[key]
        if value < low or (open_low and value == low) or (high is not None and value > high):
            rng = f"{'(' if open_low else '['}{low}, {'inf)' if high is None else f'{high}]'}"
            raise ConfigError(f"{where}: key {key!r} must be in {rng}, got {value!r}")
    return value


def linear_schedule_start(value: str) -> float | None:
    """The start of an rl-zoo linear schedule "lin_<start>" (None if `value` is not one)."""
    if not value.startswith("lin_"):
        return None
    try:
        return float(value[4:])
    except ValueError:
        return None


def _check_pretrain(spec: dict | None, where: str) -> None:
    from agents.baselines import AGENTS
    from .pretrain import PRETRAIN_KEYS

    for key, value in (spec or {}).items():
        if key not in PRETRAIN_KEYS:
            raise ConfigError(f"{where}: unknown key 'pretrain.{key}'; expected one of "
                              f"{sorted(PRETRAIN_KEYS)}")
        _check_type(value, PRETRAIN_KEYS[key][0], f"pretrain.{key}", where)
    if spec and spec.get("agent", "feedback") not in AGENTS:
        raise ConfigError(f"{where}: pretrain.agent must be one of {sorted(AGENTS)}, got "
                          f"{spec['agent']!r}")


def _check_smoothing(block: dict, algo: str, backend: str, where: str) -> None:
    """actor_average (sac, td3) and smoothness (sbx's sac, td3 or sb3's ppo: weight,
    sigma >= 0)."""
    if "actor_average" in block:
        if algo == "ppo":
            raise ConfigError(f"{where}: actor_average averages an off-policy actor (sac, "
                              f"td3), not {algo!r}")
        if not block["actor_average"] >= 1:
            raise ConfigError(f"{where}: key 'actor_average' must be >= 1 env steps, got "
                              f"{block['actor_average']!r}")
    spec = block.get("smoothness")
    if spec is None:
        return
    if (backend == "sbx") == (algo == "ppo"):
        raise ConfigError(f"{where}: smoothness needs backend 'sbx' with sac or td3, or "
                          f"backend 'sb3' with ppo, got backend {backend!r}, algo {algo!r}")
    if not set(SMOOTHNESS_REQUIRED) <= set(spec) <= set(SMOOTHNESS_KEYS):
        optional = sorted(set(SMOOTHNESS_KEYS) - set(SMOOTHNESS_REQUIRED))
        raise ConfigError(f"{where}: smoothness takes the keys {sorted(SMOOTHNESS_REQUIRED)} "
                          f"and optionally {', '.join(map(repr, optional))}, got {sorted(spec)}")
    for key, value in spec.items():
        _check_type(value, SMOOTHNESS_KEYS[key][0], f"smoothness.{key}", where)
        if key == "inputs":
            if value not in SMOOTHNESS_INPUTS:
                raise ConfigError(f"{where}: smoothness.inputs must be one of "
                                  f"{list(SMOOTHNESS_INPUTS)}, got {value!r}")
        elif not value >= 0:
            raise ConfigError(f"{where}: smoothness.{key} must be >= 0, got {value!r}")


def _check_curriculum(spec: dict | None, algo: str, pretrain: bool, where: str) -> None:
    from quad_env.envs.layout import REWARD_WEIGHTS

    if spec is None:
        return
    for key, value in spec.items():
        if key not in CURRICULUM_KEYS:
            raise ConfigError(f"{where}: unknown key 'curriculum.{key}'; expected one of "
                              f"{sorted(CURRICULUM_KEYS)}")
        _check_type(value, CURRICULUM_KEYS[key][0], f"curriculum.{key}", where)
    if not spec.get("every", 0) >= 1 or not spec.get("factors"):
        raise ConfigError(f"{where}: curriculum needs every >= 1 and factors, got {spec!r}")
    for part in ("factors", "caps"):
        for name, value in spec.get(part, {}).items():
            if name not in REWARD_WEIGHTS:
                raise ConfigError(f"{where}: curriculum.{part}.{name} is not a reward weight; "
                                  f"expected one of {list(REWARD_WEIGHTS)}")
            if isinstance(value, bool) or not isinstance(value, int | float) or value <= 0:
                raise ConfigError(f"{where}: curriculum.{part}.{name} must be a number > 0, "
                                  f"got {value!r}")
    if spec.get("relabel"):
        from .relabel import LINEAR_TERMS

        if algo == "ppo":
            raise ConfigError(f"{where}: curriculum.relabel needs a replay buffer (sac, td3); "
                              f"ppo learns from fresh rollouts")
        if pretrain:
            raise ConfigError(f"{where}: curriculum.relabel and pretrain do not go together "
                              f"(the demonstrations in the replay buffer carry no reward terms)")
        other = sorted(set(spec["factors"]) - set(LINEAR_TERMS))
        if other:
            raise ConfigError(f"{where}: curriculum.relabel rescales only the linear terms' "
                              f"weights {sorted(LINEAR_TERMS)}; the factors name {other}")


def parse_set(items: list[str]) -> dict:
    """`--set key=value` items (dotted keys into nested mappings; values parsed as YAML)."""
    out: dict = {}
    for item in items or []:
        if "=" not in item:
            raise ConfigError(f"--set expects key=value, got {item!r}")
        key, raw = item.split("=", 1)
        try:
            value = yaml.safe_load(raw)
        except yaml.YAMLError as exc:
            raise ConfigError(f"--set {item!r}: value is not valid YAML: {exc}") from exc
        if isinstance(value, str):  # YAML 1.1 reads 8e6 as a string; a number is meant
            try:
                value = int(value) if value.lstrip("+-").isdigit() else float(value)
            except ValueError:
                pass
        node = out
        parts = key.strip().split(".")
        if not all(parts):
            raise ConfigError(f"--set {item!r}: empty key part")
        for p in parts[:-1]:
            node = node.setdefault(p, {})
        node[parts[-1]] = value
    return out


def merge(base: dict, over: dict) -> dict:
    out = copy.deepcopy(base)
    for k, v in over.items():
        if isinstance(v, dict) and isinstance(out.get(k), dict):
            out[k] = merge(out[k], v)
        else:
            out[k] = v
    return out


def load(algo: str, env_id: str, conf: str | Path | None = None,
         overrides: dict | None = None) -> dict:
    """The validated block for `env_id` from `conf` (default configs/<algo>.yaml)."""
    algo_class(algo)
    path = Path(conf) if conf is not None else default_conf(algo)
    data = load_file(path)
    for key in data:
        if not isinstance(key, str):
            raise ConfigError(f"{path}: top-level key {key!r} must be a string")
        if not key.startswith("_") and unknown_id(key):
            raise ConfigError(f"{path}: {unknown_id(key)} (or a '_'-prefixed anchor block)")
    if unknown_id(env_id):
        raise ConfigError(unknown_id(env_id))
    if env_id not in data:
        raise ConfigError(f"{path}: no block for {env_id!r}; it has "
                          f"{sorted(k for k in data if not k.startswith('_'))}")
    block = merge(data[env_id], overrides or {})
    where = str(path) + (" (with --set overrides)" if overrides else "")
    return validate(block, algo, env_id, where)
