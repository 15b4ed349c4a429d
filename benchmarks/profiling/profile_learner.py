"""Where a training run's seconds go: rollout (env step, policy forward, the rest of SB3's
loop), GAE, minibatch passes (forward, backward, optimizer), replay sampling, evaluation.

Usage: python benchmarks/profiling/profile_learner.py --algo ppo --env quad_env/Hover-v1 [--steps N]
           [--set key=value ...]

It builds the run exactly as train.py does (configs/<algo>.yaml, the same env stack and
callbacks, torch on one thread), wraps the phases with timers and prints a table of seconds and
shares of the wall-clock. Run it on an otherwise idle machine.
"""

from __future__ import annotations

import argparse
import functools
import tempfile
import time
from collections import defaultdict

import torch

from agents.training import config as cfg
from agents.training.callbacks import SuccessEval
from agents.training.build import build_policy, hyperparameters, make_env

SPENT: dict[str, float] = defaultdict(float)
CALLS: dict[str, int] = defaultdict(int)


def timed(obj, name: str, label: str) -> None:
    """Replace obj.name by a wrapper adding its seconds to SPENT[label]."""
    fn = getattr(obj, name)

    @functools.wraps(fn)
    def wrapper(*args, **kwargs):
        t = time.perf_counter()
        try:
            return fn(*args, **kwargs)
        finally:
            SPENT[label] += time.perf_counter() - t
            CALLS[label] += 1

    setattr(obj, name, wrapper)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--algo", choices=cfg.ALGOS, default="ppo")
    ap.add_argument("--env", default="quad_env/Hover-v1")
    ap.add_argument("--steps", type=int, default=None, help="env steps (default: the config's)")
    ap.add_argument("--set", nargs="*", default=[], metavar="KEY=VALUE")
    a = ap.parse_args()
    torch.set_num_threads(1)
    block = cfg.load(a.algo, a.env, None, cfg.parse_set(a.set))
    steps = a.steps or int(block["n_timesteps"])
    env = make_env(a.env, block, 0)
    policy, policy_kwargs = build_policy(a.algo, block, env)
    model = cfg.algo_class(a.algo)(policy, env, seed=0, device="cpu", verbose=0,
                                   policy_kwargs=policy_kwargs, **hyperparameters(a.algo, block))
    # the wrappers below VecNormalize (which pickles itself without them)
    timed(env.venv if hasattr(env, "venv") else env, "step_wait",
          "rollout: env step (native env + SB3 wrappers)")
    timed(model.policy, "forward", "rollout: policy forward")
    timed(model.policy, "_predict", "rollout: policy forward")  # SAC's actor
    timed(torch.optim.Adam, "step", "update: optimizer step")
    timed(torch.Tensor, "backward", "update: backward")
    timed(model, "train", "update: total")
    timed(model, "collect_rollouts", "rollout: total")
    if a.algo == "ppo":
        timed(model.policy, "evaluate_actions", "update: forward (minibatches)")
        timed(model.rollout_buffer, "compute_returns_and_advantage", "rollout: GAE")
        timed(model.rollout_buffer, "get", "update: minibatch sampling")
    else:
        import stable_baselines3.sac.sac as sac_module

        for net, name in ((model.actor, "action_log_prob"), (model.critic, "forward"),
                          (model.critic_target, "forward")):
            timed(net, name, "update: forward (minibatches)")
        timed(sac_module, "polyak_update", "update: target networks (polyak)")
        timed(model.replay_buffer, "sample", "update: replay sampling")
        timed(model.replay_buffer, "add", "rollout: replay add")
    ev = block.get("eval", {})
    callbacks = []
    with tempfile.TemporaryDirectory() as tmp:
        if ev.get("n_episodes", 0) > 0:
            evaluator = SuccessEval(a.env, tmp, ev.get("freq", max(steps // 10, 1)),
                                    ev["n_episodes"], ev.get("profiles", ["nominal"]),
                                    block.get("env_kwargs", {}),
                                    frame_stack=block.get("frame_stack", 1))
            timed(evaluator, "evaluate", "evaluation")
            callbacks.append(evaluator)
        t0 = time.perf_counter()
        model.learn(steps, callback=callbacks)
        wall = time.perf_counter() - t0
    rows = [("rollout: total", None), ("rollout: env step (native env + SB3 wrappers)", 1),
            ("rollout: policy forward", 1), ("rollout: GAE", 1), ("rollout: replay add", 1),
            ("evaluation", 1), ("update: total", None), ("update: forward (minibatches)", 1),
            ("update: backward", 1), ("update: optimizer step", 1),
            ("update: minibatch sampling", 1), ("update: replay sampling", 1),
            ("update: target networks (polyak)", 1)]
    print(f"# {a.algo} {a.env}: {model.num_timesteps:,} env steps in {wall:.1f} s "
          f"({model.num_timesteps / wall:,.0f} steps/s); "
          f"`python benchmarks/profiling/profile_learner.py "
          f"--algo {a.algo} --env {a.env} --steps {steps}"
          + (f" --set {' '.join(a.set)}" if a.set else "") + "`\n")
    print("| phase | seconds | share of wall-clock | calls |")
    print("|---|---:|---:|---:|")
    for label, indent in rows:
        if label in SPENT:
            name = ("&nbsp;&nbsp;" if indent else "") + label
            print(f"| {name} | {SPENT[label]:.2f} | {SPENT[label] / wall:.0%} | {CALLS[label]} |")
    rest = wall - SPENT["rollout: total"] - SPENT["update: total"]
    print(f"| other (callbacks incl. evaluation, logging) | {rest:.2f} | {rest / wall:.0%} | |")


if __name__ == "__main__":
    main()
