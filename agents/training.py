"""Train SB3 PPO or SAC on a quad_env task: the natively batched env through the SB3 adapter.

`train(...)` is what `train.py` calls. A run folder is self-describing:

    config.yaml        algo, env id, seed, the resolved config block and the env it trained
                       on (`agents.provenance.env_record`: defaults, spaces, a probe rollout)
    meta.json          command lines, git commit, versions, seeds, steps, wall-clock, steps/s,
                       status; "pretrain": a warm start's statistics and its own wall-clock
                       (not in wall_clock_s, which is the RL training's)
    model.zip          latest model (checkpoints, Ctrl-C, the end); vecnormalize.pkl beside it
    replay_buffer.pkl  SAC, with --save-replay-buffer
    best/              model and stats of the best evaluation (the shipped policy)
    evaluations.csv    evaluation history (success rate, RMSE, return per profile)
    tb/                TensorBoard logs
"""

from __future__ import annotations

import json
import shlex
import sys
import time
import zipfile
from pathlib import Path

import numpy as np
import yaml

from . import config as cfg
from .callbacks import Checkpoint, Progress, SuccessEval, save_run_state
from .learned import CONFIG, META, MODEL, NORM
from .provenance import env_record, git_commit, versions

ACTIVATION_CLASSES = {"tanh": "Tanh", "relu": "ReLU", "elu": "ELU", "leaky_relu": "LeakyReLU",
                      "silu": "SiLU"}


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
        from .history import VecHistory

        venv = VecHistory(venv, k)
    venv = VecMonitor(venv)
    norm = block.get("normalize", False)
    if norm:
        opts = {"norm_obs": True, "norm_reward": False}
        opts.update(norm if isinstance(norm, dict) else {})
        venv = VecNormalize(venv, **opts)
    return venv


def build_policy_kwargs(block: dict) -> dict:
    import torch

    pk = dict(block.get("policy_kwargs", {}))
    if "activation_fn" in pk:
        pk["activation_fn"] = getattr(torch.nn, ACTIVATION_CLASSES[pk["activation_fn"]])
    return pk


def hyperparameters(algo: str, block: dict) -> dict:
    names = cfg.hyperparameter_names(algo)
    hp = {k: v for k, v in block.items() if k in names}
    if isinstance(hp.get("train_freq"), list):
        hp["train_freq"] = tuple(hp["train_freq"])
    return hp


def default_run_dir(algo: str, env_id: str, seed: int) -> Path:
    stamp = time.strftime("%Y%m%d-%H%M%S")
    return Path("runs") / f"{algo}_{env_id.split('/')[-1]}_s{seed}_{stamp}"


def _write_meta(run_dir: Path, meta: dict) -> None:
    tmp = run_dir / (META + ".tmp")
    tmp.write_text(json.dumps(meta, indent=2, default=str))
    tmp.replace(run_dir / META)


def _write_config(run_dir: Path, conf_data: dict) -> None:
    (run_dir / CONFIG).write_text(yaml.safe_dump(conf_data, sort_keys=False))


def _read_run(run_dir: Path) -> tuple[dict, dict]:
    """config.yaml and meta.json of a run folder to resume, with clear errors."""
    if not (run_dir / CONFIG).is_file() or not (run_dir / MODEL).is_file():
        raise FileNotFoundError(f"--resume {str(run_dir)!r}: not a run folder with {CONFIG} "
                                f"and {MODEL}")
    try:
        saved = yaml.safe_load((run_dir / CONFIG).read_text())
        algo, env_id, seed, block = (saved["algo"], saved["env_id"], saved["seed"],
                                     saved["config"])
    except (yaml.YAMLError, KeyError, TypeError) as exc:
        raise cfg.ConfigError(f"--resume: {run_dir / CONFIG} is corrupt or not a run's config "
                              f"({type(exc).__name__}: {exc})") from exc
    try:
        meta = json.loads((run_dir / META).read_text())
        meta["commands"]
    except (OSError, ValueError, KeyError, TypeError) as exc:
        raise cfg.ConfigError(f"--resume: {run_dir / META} is missing or corrupt "
                              f"({type(exc).__name__}: {exc})") from exc
    if not zipfile.is_zipfile(run_dir / MODEL):
        raise cfg.ConfigError(f"--resume: {run_dir / MODEL} is not a valid SB3 model (not a zip)")
    if block.get("normalize") and not (run_dir / NORM).is_file():
        raise cfg.ConfigError(f"--resume: the run normalises observations but {run_dir / NORM} "
                              f"is missing; without its statistics the policy would see other "
                              f"inputs than it was trained on")
    return {"algo": algo, "env_id": env_id, "seed": seed, "block": block}, meta


def train(algo: str | None = None, env_id: str | None = None, *, seed: int = 0,
          n_timesteps: int | None = None, conf: str | None = None,
          overrides: dict | None = None, run_dir: str | Path | None = None,
          resume: str | Path | None = None, threads: int = 1, progress: bool = True,
          save_replay_buffer: bool = False, argv: list[str] | None = None,
          on_eval=None) -> Path:
    """Train (or resume) one run; returns the run folder. Ctrl-C saves and re-raises; any
    failure marks meta.json `failed` with the reason. `on_eval(row)` is called after each
    evaluation (success, ret, pos_rmse, timesteps, wall_s and the per-profile columns); a
    SystemExit raised from it (Ray Tune's scheduler stopping the trial) ends the run as
    `stopped`."""
    import torch

    torch.set_num_threads(int(threads))  # small MLPs: 1 thread is fastest (38 s vs 1 s measured)
    command = shlex.join(argv if argv is not None else sys.argv)
    if n_timesteps is not None and n_timesteps < 1:
        raise cfg.ConfigError(f"--n-timesteps must be >= 1, got {n_timesteps}")
    if resume is not None:
        run_dir = Path(resume)
        saved, meta = _read_run(run_dir)
        algo, env_id, seed, block = saved["algo"], saved["env_id"], saved["seed"], saved["block"]
        if n_timesteps is not None:  # the new target, kept for the next resume
            block["n_timesteps"] = int(n_timesteps)
            conf_data = yaml.safe_load((run_dir / CONFIG).read_text())
            conf_data["config"]["n_timesteps"] = int(n_timesteps)
            _write_config(run_dir, conf_data)
        save_replay_buffer = save_replay_buffer or meta.get("save_replay_buffer", False)
    else:
        if algo is None or env_id is None:
            raise ValueError("algo and env_id are required unless resuming")
        block = cfg.load(algo, env_id, conf, overrides)
        if n_timesteps is not None:
            block["n_timesteps"] = int(n_timesteps)
        run_dir = Path(run_dir) if run_dir is not None else default_run_dir(algo, env_id, seed)
        if (run_dir / MODEL).exists():
            raise FileExistsError(f"{run_dir} already holds a run; use --resume {run_dir} or "
                                  f"another --run-dir")
        run_dir.mkdir(parents=True, exist_ok=True)
        conf_name = Path(conf).name if conf is not None else None
        conf_data = {"algo": algo, "env_id": env_id, "seed": seed,
                     "conf_file": conf_name or f"configs/{algo}.yaml",
                     "overrides": overrides or {}, "config": block}
        _write_config(run_dir, conf_data)
        meta = {"algo": algo, "env_id": env_id, "seed": seed, "commands": [],
                "git_commit": git_commit(exclude=run_dir), "versions": versions(),
                "wall_clock_s": 0.0, "timesteps": 0, "save_replay_buffer": save_replay_buffer,
                "torch_threads": threads}
    meta["commands"].append(command)
    meta["status"] = "running"
    meta.pop("reason", None)
    _write_meta(run_dir, meta)

    total = block["n_timesteps"]
    model, env, evaluator, t0, steps0 = None, None, None, time.time(), 0
    status, reason = "failed", None
    try:
        env = make_env(env_id, block, seed)
        if resume is None:  # the env it trains on, for the check of a shipped policy
            _write_config(run_dir, {**conf_data, "env": env_record(env_id, block)})
        klass = cfg.algo_class(algo)
        if resume is not None:
            from stable_baselines3.common.vec_env import VecNormalize

            if isinstance(env, VecNormalize) and (run_dir / NORM).is_file():
                env = VecNormalize.load(str(run_dir / NORM), env.venv)
            model = klass.load(run_dir / MODEL, env=env, device="cpu")
            if (run_dir / "replay_buffer.pkl").is_file() and hasattr(model, "load_replay_buffer"):
                model.load_replay_buffer(run_dir / "replay_buffer.pkl")
        else:
            model = klass(block["policy"], env, seed=seed, device="cpu", verbose=0,
                          tensorboard_log=str(run_dir / "tb"),
                          policy_kwargs=build_policy_kwargs(block),
                          **hyperparameters(algo, block))
        steps0 = model.num_timesteps
        if block.get("pretrain") and "pretrain" not in meta:  # (again if it was interrupted)
            from .pretrain import warm_start

            meta["pretrain"] = warm_start(model, env, env_id, block["pretrain"], seed,
                                          block.get("env_kwargs", {}),
                                          block.get("max_episode_steps"),
                                          frame_stack=block.get("frame_stack", 1))
            _write_meta(run_dir, meta)
        remaining = total - model.num_timesteps
        if remaining <= 0:
            print(f"{run_dir} already has {model.num_timesteps} steps (its target is {total}); "
                  f"pass --n-timesteps with a larger total to train on", file=sys.stderr)
            status = "done"
            return run_dir
        ev = block.get("eval", {})
        callbacks = []
        if ev.get("n_episodes", 0) > 0:
            evaluator = SuccessEval(env_id, run_dir, ev.get("freq", max(total // 10, 1)),
                                    ev["n_episodes"], ev.get("profiles", ["nominal"]),
                                    block.get("env_kwargs", {}),
                                    at_start=steps0 == 0 and bool(block.get("pretrain")),
                                    frame_stack=block.get("frame_stack", 1), on_eval=on_eval)
            callbacks.append(evaluator)
        callbacks.append(Checkpoint(run_dir, block.get("checkpoint_freq", max(total // 10, 1)),
                                    save_replay_buffer))
        callbacks.append(Progress(total, evaluator, progress))
        t0 = time.time()
        model.learn(remaining, callback=callbacks, reset_num_timesteps=steps0 == 0,
                    tb_log_name="tb", progress_bar=False)
        if evaluator is not None:
            evaluator.evaluate()  # the final policy competes for best/ too
        status = "done"
    except KeyboardInterrupt:
        status, reason = "interrupted", "KeyboardInterrupt (Ctrl-C)"
        raise
    except SystemExit:  # Ray Tune ends a trial by raising it from its report
        done = model is not None and model.num_timesteps >= total
        status, reason = ("done", None) if done else (
            "stopped", "stopped by Ray Tune (its scheduler, or the sweep was interrupted)")
        raise
    except BaseException as exc:
        reason = f"{type(exc).__name__}: {exc}"
        raise
    finally:
        if model is not None:
            save_run_state(model, run_dir, save_replay_buffer)
            meta["timesteps"] = int(model.num_timesteps)
            wall = time.time() - t0
            meta["wall_clock_s"] = round(meta["wall_clock_s"] + wall, 1)
            meta["steps_per_s_last_part"] = round((model.num_timesteps - steps0) / max(wall, 1e-9))
        meta["status"] = status
        if reason is not None:
            meta["reason"] = reason
        if evaluator is not None and np.isfinite(evaluator.best[0]):
            meta["best_eval"] = {"success": evaluator.best[0], "return": evaluator.best[1]}
        _write_meta(run_dir, meta)
        if env is not None:
            env.close()
        if status == "interrupted":
            steps = model.num_timesteps if model is not None else 0
            print(f"\ninterrupted at {steps} steps; saved to {run_dir}\n"
                  f"resume with: python train.py --resume {run_dir} --n-timesteps {total}",
                  file=sys.stderr)
    return run_dir
