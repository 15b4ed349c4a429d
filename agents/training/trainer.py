"""The training loop behind `train.py`: a run folder (`agents.runs`) from a config block, trained
with SB3 on the natively batched env through the SB3 adapter, resumable."""

from __future__ import annotations

import shlex
import sys
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from agents import interrupts, runs
from quad_env.files import WriteError

from . import config as cfg
from .build import build_policy, hyperparameters, make_env
from .callbacks import ActorAverage, Checkpoint, Curriculum, Progress, SuccessEval
from .provenance import env_record, git_commit, versions


@dataclass
class Run:
    """A run being trained: its folder, what it trains, and the records it keeps."""

    run_dir: Path
    algo: str
    env_id: str
    seed: int
    block: dict
    conf_data: dict | None  # config.yaml of a new run (None when resuming)
    meta: dict
    save_replay_buffer: bool

    @property
    def resumed(self) -> bool:
        return self.conf_data is None


def _resumed_run(resume, n_timesteps: int | None, save_replay_buffer: bool) -> Run:
    run_dir = Path(resume)
    saved, meta = runs.read_run(run_dir)
    block = saved["block"]
    if n_timesteps is not None:  # the new target, kept for the next resume
        block["n_timesteps"] = int(n_timesteps)
        conf_data = runs.read_config(run_dir)
        conf_data["config"]["n_timesteps"] = int(n_timesteps)
        runs.write_config(run_dir, conf_data)
    return Run(run_dir, saved["algo"], saved["env_id"], saved["seed"], block, None, meta,
               save_replay_buffer or meta.get("save_replay_buffer", False))


def _new_block(algo, env_id, seed, n_timesteps, conf, overrides, run_dir) -> tuple:
    """The checked config block and run folder of a new run (nothing written yet)."""
    if algo is None or env_id is None:
        raise ValueError("algo and env_id are required unless resuming")
    block = cfg.load(algo, env_id, conf, overrides)
    if n_timesteps is not None:
        block["n_timesteps"] = int(n_timesteps)
    run_dir = Path(run_dir) if run_dir is not None else runs.default_run_dir(algo, env_id, seed)
    return block, run_dir


def _new_run(algo, env_id, seed, block, conf, overrides, run_dir, threads,
             save_replay_buffer) -> Run:
    """A new run's records, config.yaml written (the caller holds the folder)."""
    if (run_dir / runs.MODEL).exists():
        raise FileExistsError(f"{run_dir} already holds a run; use --resume {run_dir} or "
                              f"another --run-dir")
    conf_name = Path(conf).name if conf is not None else None
    conf_data = {"algo": algo, "env_id": env_id, "seed": seed,
                 "conf_file": conf_name or f"configs/{algo}.yaml",
                 "overrides": overrides or {}, "config": block}
    runs.write_config(run_dir, conf_data)
    meta = {"algo": algo, "env_id": env_id, "seed": seed, "commands": [],
            "git_commit": git_commit(exclude=run_dir), "versions": versions(),
            "wall_clock_s": 0.0, "timesteps": 0, "save_replay_buffer": save_replay_buffer,
            "torch_threads": threads}
    return Run(run_dir, algo, env_id, seed, block, conf_data, meta, save_replay_buffer)


def _smoothness(block: dict, env) -> dict | None:
    """The smoothness term's arguments (`smooth.smooth_class`): with inputs "sensors", the
    env's `sensor_entries` as its mask."""
    spec = dict(block.get("smoothness") or {})
    if spec.pop("inputs", "all") == "sensors":
        spec["mask"] = np.asarray(env.get_attr("sensor_entries")[0], dtype=bool)
    return spec or None


def _build_model(run: Run, env):
    klass = cfg.algo_class(run.algo, cfg.backend_of(run.block), _smoothness(run.block, env))
    if run.resumed:
        from stable_baselines3.common.vec_env import VecNormalize

        if isinstance(env, VecNormalize) and (run.run_dir / runs.NORM).is_file():
            env = VecNormalize.load(str(run.run_dir / runs.NORM), env.venv)
        model = klass.load(run.run_dir / runs.MODEL, env=env, device="cpu")
        buffer = run.run_dir / runs.REPLAY_BUFFER
        if buffer.is_file() and hasattr(model, "load_replay_buffer"):
            model.load_replay_buffer(buffer)
        return model, env
    policy, policy_kwargs = build_policy(run.algo, run.block, env)
    model = klass(policy, env, seed=run.seed, device="cpu", verbose=0,
                  tensorboard_log=str(run.run_dir / runs.TENSORBOARD),
                  policy_kwargs=policy_kwargs, **hyperparameters(run.algo, run.block))
    return model, env


def _attach_buffer(model, env) -> None:
    """A relabelling replay buffer reads the reward terms of this env (`relabel`)."""
    if hasattr(getattr(model, "replay_buffer", None), "attach"):
        model.replay_buffer.attach(env)


def _warm_start(run: Run, model, env) -> None:
    """The config's behaviour-cloning warm start, once per run (again if it was interrupted)."""
    if run.block.get("pretrain") and "pretrain" not in run.meta:
        from .pretrain import warm_start

        run.meta["pretrain"] = warm_start(model, env, run.env_id, run.block["pretrain"],
                                          run.seed, run.block.get("env_kwargs", {}),
                                          run.block.get("max_episode_steps"),
                                          frame_stack=run.block.get("frame_stack", 1))
        runs.write_meta(run.run_dir, run.meta)


def _callbacks(run: Run, steps0: int, progress: bool,
               on_eval) -> tuple[list, SuccessEval | None, ActorAverage | None]:
    block, total = run.block, run.block["n_timesteps"]
    ev = block.get("eval", {})
    evaluator = None
    average = (ActorAverage(block["actor_average"], run.run_dir) if block.get("actor_average")
               else None)
    if ev.get("n_episodes", 0) > 0:
        evaluator = SuccessEval(run.env_id, run.run_dir, ev.get("freq", max(total // 10, 1)),
                                ev["n_episodes"], ev.get("profiles", ["nominal"]),
                                block.get("env_kwargs", {}),
                                at_start=steps0 == 0 and bool(block.get("pretrain")),
                                frame_stack=block.get("frame_stack", 1), on_eval=on_eval,
                                average=average)
    callbacks = [] if average is None else [average]
    callbacks += [] if evaluator is None else [evaluator]
    if block.get("curriculum"):
        from quad_env.envs.reward import DEFAULT_WEIGHTS

        c = block["curriculum"]
        start = {**DEFAULT_WEIGHTS, **{k: v for k, v in block.get("env_kwargs", {}).items()
                                       if k in DEFAULT_WEIGHTS}}
        callbacks.append(Curriculum(c["every"], c["factors"], c.get("caps"), start,
                                    relabel=bool(c.get("relabel"))))
    callbacks.append(Checkpoint(run.run_dir, block.get("checkpoint_freq", max(total // 10, 1)),
                                run.save_replay_buffer, average))
    callbacks.append(Progress(total, evaluator, progress))
    return callbacks, evaluator, average


def _finish(run: Run, model, env, evaluator, average, status: str, reason: str | None,
            t0: float, steps0: int) -> None:
    """Save the model, record the outcome in meta.json, close the env; say how to resume."""
    meta = run.meta
    save_error, problems = None, []
    if model is not None:
        try:
            runs.save_run_state(model, run.run_dir, run.save_replay_buffer)
            if average is not None:
                average.save()
        except OSError as exc:  # a full disk: the last checkpoint stands
            save_error = exc
            status = "failed" if status == "done" else status
            reason = "; ".join(filter(None, (reason, f"the final save failed: {exc}")))
            problems.append(f"{exc.strerror or exc}; {run.run_dir} keeps its last checkpoint")
        meta["timesteps"] = int(model.num_timesteps)
        wall = time.time() - t0
        meta["wall_clock_s"] = round(meta["wall_clock_s"] + wall, 1)
        meta["steps_per_s_last_part"] = round((model.num_timesteps - steps0) / max(wall, 1e-9))
    meta["status"] = status
    if reason is not None:
        meta["reason"] = reason
    if evaluator is not None and np.isfinite(evaluator.best[0]):
        meta["best_eval"] = {"success": evaluator.best[0], "return": evaluator.best[1]}
    try:
        runs.write_meta(run.run_dir, meta)
    except OSError as exc:
        save_error = save_error or exc
        problems.append(f"{exc.strerror or exc}: it still says \"status\": \"running\"")
    if env is not None:
        env.close()
    if status == "interrupted":
        for problem in problems:
            print(f"error: {problem}", file=sys.stderr)
        steps = model.num_timesteps if model is not None else 0
        print(f"\ninterrupted ({reason}) at {steps} steps; saved to {run.run_dir}\n"
              f"resume with: python train.py --resume {run.run_dir} --n-timesteps "
              f"{run.block['n_timesteps']}", file=sys.stderr)
    elif save_error is not None:  # (an interrupted run exits as interrupted, saved or not)
        raise WriteError(save_error.errno, "; ".join(problems)) from save_error


def train(algo: str | None = None, env_id: str | None = None, *, seed: int = 0,
          n_timesteps: int | None = None, conf: str | None = None,
          overrides: dict | None = None, run_dir: str | Path | None = None,
          resume: str | Path | None = None, threads: int = 1, progress: bool = True,
          save_replay_buffer: bool = False, argv: list[str] | None = None,
          on_eval=None, ray_node: str | None = None) -> Path:
    """Train (or resume) one run; returns the run folder. Ctrl-C saves and re-raises; any
    failure marks meta.json `failed` with the reason. `on_eval(row)` is called after each
    evaluation (success, episode_return, pos_rmse, timesteps, wall_s and the per-profile
    columns); a SystemExit raised from it (Ray Tune's scheduler stopping the trial) ends the
    run as `stopped`. `ray_node`: the Ray node running it (a sweep trial), recorded in
    meta.json's `ray_nodes`, one per command."""
    import torch

    torch.set_num_threads(int(threads))  # small MLPs: 1 thread is fastest
    command = shlex.join(argv if argv is not None else sys.argv)
    if n_timesteps is not None and n_timesteps < 1:
        raise cfg.ConfigError(f"--n-timesteps must be >= 1, got {n_timesteps}")
    if resume is not None:
        folder = Path(resume)
        if not folder.is_dir():
            raise FileNotFoundError(f"--resume {str(folder)!r}: no such run folder")
    else:
        block, folder = _new_block(algo, env_id, seed, n_timesteps, conf, overrides, run_dir)
    with runs.owned(folder):  # one process writes a run folder at a time
        if resume is not None:
            run = _resumed_run(resume, n_timesteps, save_replay_buffer)
        else:
            run = _new_run(algo, env_id, seed, block, conf, overrides, folder, threads,
                           save_replay_buffer)
        if ray_node is not None:
            run.meta.setdefault("ray_nodes", []).append(ray_node)
        return _train(run, command, progress, on_eval)


def _train(run: Run, command: str, progress: bool, on_eval) -> Path:
    """The training of a run whose folder this process holds."""
    run.meta["commands"].append(command)
    run.meta["status"] = "running"
    run.meta.pop("reason", None)
    runs.write_meta(run.run_dir, run.meta)

    total = run.block["n_timesteps"]
    model, env, evaluator, average, t0, steps0 = None, None, None, None, time.time(), 0
    status, reason = "failed", None
    try:
        env = make_env(run.env_id, run.block, run.seed)
        if not run.resumed:  # the env it trains on, for the check of a shipped policy
            runs.write_config(run.run_dir, {**run.conf_data,
                                            "env": env_record(run.env_id, run.block)})
        model, env = _build_model(run, env)
        _attach_buffer(model, env)
        steps0 = model.num_timesteps
        _warm_start(run, model, env)
        remaining = total - model.num_timesteps
        if remaining <= 0:
            print(f"{run.run_dir} already has {model.num_timesteps} steps (its target is "
                  f"{total}); pass --n-timesteps with a larger total to train on",
                  file=sys.stderr)
            status = "done"
            return run.run_dir
        callbacks, evaluator, average = _callbacks(run, steps0, progress, on_eval)
        t0 = time.time()
        model.learn(remaining, callback=callbacks, reset_num_timesteps=steps0 == 0,
                    tb_log_name=runs.TENSORBOARD, progress_bar=False)
        if evaluator is not None:
            evaluator.evaluate()  # the final policy competes for best/ too
        status = "done"
    except KeyboardInterrupt as exc:  # Ctrl-C, or SIGTERM / SIGHUP (agents.interrupts)
        status, reason = "interrupted", interrupts.describe(exc)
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
        _finish(run, model, env, evaluator, average, status, reason, t0, steps0)
    return run.run_dir
