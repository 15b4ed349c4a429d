"""SB3 callbacks of train.py: evaluation on the task's success metric, checkpoints, progress."""

from __future__ import annotations

import time
from contextlib import contextmanager, nullcontext
from pathlib import Path

import numpy as np
from stable_baselines3.common.callbacks import BaseCallback

from agents import runs
from agents.evaluation.episodes import episodes_needed, run_episodes
from agents.learned import LearnedAgent
from quad_env.files import replace_via
from quad_env.envs.core import TRAINING_OPTIONS


class ActorAverage(BaseCallback):
    """An exponential moving average of the actor's weights over about the last `horizon` env
    steps (SAC, TD3; SB3 or sbx), updated every vector step. `applied()` puts it in the model
    for a while: the evaluations (and so best/) use it, training goes on with the raw weights.
    It is saved beside each checkpoint (`runs.AVERAGE`) and read back when a run resumes."""

    def __init__(self, horizon: int, run_dir: Path):
        super().__init__()
        self.horizon, self.run_dir = int(horizon), Path(run_dir)
        self.avg = None

    def _jax(self) -> bool:
        return hasattr(self.model.policy, "actor_state")  # sbx: a flax TrainState

    def _weights(self) -> list[np.ndarray]:
        if self._jax():
            import jax

            return [np.array(x) for x in jax.tree_util.tree_leaves(
                self.model.policy.actor_state.params)]
        return [p.detach().numpy().copy() for p in self.model.actor.parameters()]

    def _set(self, weights: list[np.ndarray]) -> None:
        if self._jax():
            import jax
            import jax.numpy as jnp

            state = self.model.policy.actor_state
            tree = jax.tree_util.tree_structure(state.params)
            params = jax.tree_util.tree_unflatten(tree, [jnp.asarray(w) for w in weights])
            self.model.policy.actor_state = state.replace(params=params)
            return
        import torch

        with torch.no_grad():
            for p, w in zip(self.model.actor.parameters(), weights, strict=True):
                p.copy_(torch.as_tensor(w))

    def _on_training_start(self):
        self.beta = min(1.0, self.training_env.num_envs / self.horizon)
        saved = self.run_dir / runs.AVERAGE
        if saved.is_file():  # resumed
            with np.load(saved) as f:
                self.avg = [f[f"w{k}"] for k in range(len(f.files))]
        else:
            self.avg = self._weights()

    def _on_step(self) -> bool:
        for a, w in zip(self.avg, self._weights(), strict=True):
            a += self.beta * (w - a)
        return True

    def save(self) -> None:
        if self.avg is not None:
            def write(tmp):
                with open(tmp, "wb") as f:
                    np.savez(f, **{f"w{k}": a for k, a in enumerate(self.avg)})

            replace_via(self.run_dir / runs.AVERAGE, write)

    @contextmanager
    def applied(self):
        if self.avg is None:
            yield
            return
        raw = self._weights()
        self._set(self.avg)
        try:
            yield
        finally:
            self._set(raw)


class SuccessEval(BaseCallback):
    """Every `freq` env steps: deterministic episodes of the full registered length, side by
    side, on each profile; keeps the best model by (mean success rate, mean return). (The
    tie-break was -mean RMSE until a SAC Maneuver policy whose episodes all crashed after
    1.2 s, with 7 mm RMSE over that second, replaced one that flew the course at 9 cm.)
    `at_start`: evaluate before the first update too (a warm-started policy competes for best/,
    so RL that only degrades it cannot lose it)."""

    def __init__(self, env_id: str, run_dir: Path, freq: int, n_episodes: int,
                 profiles: list[str], env_kwargs: dict, seed: int = 10_000,
                 at_start: bool = False, frame_stack: int = 1, on_eval=None,
                 average: ActorAverage | None = None):
        super().__init__()
        self.average = average  # evaluate (and keep in best/) the averaged actor
        self.on_eval = on_eval  # called with each evaluation's row (a sweep reports it)
        self.frame_stack = frame_stack
        self.at_start = at_start
        self.env_id, self.run_dir, self.freq = env_id, Path(run_dir), int(freq)
        self.n_episodes, self.profiles, self.seed = int(n_episodes), list(profiles), seed
        # the evaluated episodes are the task's own: only what the policy observes is kept
        self.env_kwargs = {k: v for k, v in env_kwargs.items()
                           if k not in ("profile", "profile_overrides", *TRAINING_OPTIONS)}
        self.best = (-np.inf, -np.inf)
        self.last_eval = 0
        self.last_success = float("nan")

    def _on_training_start(self):
        self.t0 = time.time()
        self.last_eval = self.num_timesteps
        best = runs.read_best_score(self.run_dir)
        if best is not None:  # resumed: keep the best of the earlier part
            self.best = best
        elif self.at_start:
            self.evaluate()

    def _on_step(self) -> bool:
        if self.num_timesteps - self.last_eval >= self.freq:
            self.last_eval = self.num_timesteps
            self.evaluate()
        return True

    def evaluate(self) -> dict:
        with self.average.applied() if self.average is not None else nullcontext():
            return self._evaluate()

    def _evaluate(self) -> dict:
        norm = self.model.get_vec_normalize_env()
        agent = LearnedAgent(self.model, norm if norm is not None and norm.norm_obs else None,
                             frame_stack=self.frame_stack)
        row = {"timesteps": self.num_timesteps, "wall_s": round(time.time() - self.t0, 1)}
        rates, rmses, returns = [], [], []
        for prof in self.profiles:
            n = episodes_needed(prof, self.n_episodes)
            res = run_episodes(agent, self.env_id, n, profile=prof, seed=self.seed,
                               **self.env_kwargs)
            rates.append(res.rate())
            rmses.append(res.mean("pos_rmse"))
            returns.append(res.mean("episode_return"))
            row[f"success_{prof}"] = rates[-1]
            row[f"pos_rmse_{prof}"] = round(rmses[-1], 4)
            row[f"return_{prof}"] = round(returns[-1], 1)
        self.last_success = float(np.mean(rates))
        score = (self.last_success, float(np.mean(returns)))
        for k, v in row.items():
            if k not in ("timesteps", "wall_s"):
                self.logger.record(f"eval/{k}", v)
        runs.append_evaluation(self.run_dir, row)
        if score > self.best:
            self.best = score
            runs.save_run_state(self.model, self.run_dir / runs.BEST)
            runs.write_best_score(self.run_dir, score)
        if self.verbose:
            print(row)
        if self.on_eval is not None:
            self.on_eval(dict(row, success=self.last_success, episode_return=score[1],
                              pos_rmse=float(np.mean(rmses))))
        return row


class Checkpoint(BaseCallback):
    """Model and stats (and the actor's average) into the run folder every `freq` env steps
    (the resume point)."""

    def __init__(self, run_dir: Path, freq: int, replay_buffer: bool,
                 average: ActorAverage | None = None):
        super().__init__()
        self.run_dir, self.freq, self.replay_buffer = Path(run_dir), int(freq), replay_buffer
        self.average = average  # saved beside the model
        self.last = 0

    def _on_training_start(self):
        self.last = self.num_timesteps

    def _on_step(self) -> bool:
        if self.num_timesteps - self.last >= self.freq:
            self.last = self.num_timesteps
            runs.save_run_state(self.model, self.run_dir, self.replay_buffer)
            if self.average is not None:
                self.average.save()
        return True


class Curriculum(BaseCallback):
    """Reward weights that grow as training goes on (Learning to Fly's curriculum): every
    `every` env steps each weight in `factors` is multiplied by its factor, up to its cap in
    `caps`; the weights in force are logged (curriculum/<name>) and set on the training env by
    `set_reward_weights`. A resumed run starts from the weights its step count implies. The
    replay buffer keeps the rewards its transitions earned, or, with `relabel` (a
    `agents.training.relabel.TermReplayBuffer`), has them recomputed at the new weights, as
    Learning to Fly does."""

    def __init__(self, every: int, factors: dict, caps: dict | None = None,
                 start: dict | None = None, relabel: bool = False):
        super().__init__()
        self.every, self.factors, self.caps = int(every), dict(factors), dict(caps or {})
        self.start = dict(start or {})  # the env's weights at step 0
        self.relabel = relabel
        self.level = -1

    def weights_at(self, timesteps: int) -> dict:
        level = timesteps // self.every
        out = {}
        for k, f in self.factors.items():
            w = self.start[k] * f ** level
            out[k] = min(w, self.caps[k]) if k in self.caps else w
        return out

    def _apply(self) -> None:
        level = self.num_timesteps // self.every
        if level == self.level:
            return
        self.level = level
        weights = self.weights_at(self.num_timesteps)
        self.training_env.env_method("set_reward_weights", **weights)
        if self.relabel:
            self.model.replay_buffer.relabel(weights)
        for k, v in weights.items():
            self.logger.record(f"curriculum/{k}", v)

    def _on_training_start(self):
        self._apply()

    def _on_step(self) -> bool:
        self._apply()
        return True


class Progress(BaseCallback):
    """A tqdm bar over env steps showing steps/s and the last evaluated success rate."""

    def __init__(self, total: int, evaluator: SuccessEval | None, enabled: bool = True):
        super().__init__()
        self.total, self.evaluator, self.enabled = total, evaluator, enabled
        self.bar = None

    def _on_training_start(self):
        if self.enabled:
            from tqdm import tqdm

            self.bar = tqdm(total=self.total, initial=self.num_timesteps, unit="step",
                            dynamic_ncols=True, mininterval=1.0)

    def _on_step(self) -> bool:
        if self.bar is not None:
            self.bar.update(self.num_timesteps - self.bar.n)
            if self.evaluator is not None and np.isfinite(self.evaluator.last_success):
                self.bar.set_postfix(success=f"{self.evaluator.last_success:.0%}", refresh=False)
        return True

    def _on_training_end(self):
        if self.bar is not None:
            self.bar.close()
