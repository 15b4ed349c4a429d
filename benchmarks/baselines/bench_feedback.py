"""The feedback baseline against issue 31's target (perturbed Maneuver >= 78 %; Hover and Circle
no worse), beside its former design (the reference's 1 mm/s flare, vertical 16 s^-2 / 8 s^-1,
horizontal 2.5 rad/s everywhere).

Usage: python benchmarks/baselines/bench_feedback.py [--sets 1000 0 5000 6000 7000 8000 9000]
       [--episodes 100]

Each set is `--episodes` perturbed episodes from its seed (1000: the training benchmark's
Maneuver episodes). It prints one row per agent x task: the rate on each set, the pooled rate
with its 95 % Wilson interval, the mean position RMSE and, for the Maneuver, the median
touchdown time and the share of touchdowns within 1 cm/s.
"""

from __future__ import annotations

import argparse
import platform
import time

import gymnasium as gym
import numpy as np

from agents.baselines import FeedbackAgent
from agents.evaluation.episodes import run_episodes
from agents.evaluation.results import wilson_interval
from quad_env.registration import VERSION

TASKS = ("Hover", "Circle", "Maneuver")
# the design before 2026-12-24 (agents/baselines/feedback.py has the current one)
FORMER = {"w_pos": 2.5, "landing_speed": 0.001, "w_land": 4.0, "zeta_land": 1.0}


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--sets", type=int, nargs="+", default=[1000, 0, 5000, 6000, 7000, 8000,
                                                            9000])
    ap.add_argument("--episodes", type=int, default=100)
    ap.add_argument("--tasks", nargs="+", choices=TASKS, default=list(TASKS))
    args = ap.parse_args(argv)
    print(f"# {time.strftime('%Y-%m-%d %H:%M')} {platform.machine()} {platform.processor()}; "
          f"sets of {args.episodes} perturbed episodes from seeds {args.sets}")
    head = ("agent", "task", "per set", "pooled", "95 % CI", "pos RMSE [m]", "touchdown [s]",
            "td <= 1 cm/s")
    print("| " + " | ".join(head) + " |\n|" + "---|" * len(head))
    for task in args.tasks:
        env_id = f"quad_env/{task}-v{VERSION}"
        for name, kwargs in (("feedback", {}), ("former", FORMER)):
            agent = FeedbackAgent.for_env(gym.make(env_id), **kwargs)
            episodes, rates = [], []
            for seed in args.sets:
                r = run_episodes(agent, env_id, args.episodes, profile="perturbed", seed=seed)
                episodes += r.episodes
                rates.append(f"{r.rate():.0%}")
            ok = sum(bool(e["is_success"]) for e in episodes)
            lo, hi = wilson_interval(ok, len(episodes))
            rmse = np.mean([e["pos_rmse"] for e in episodes])
            land = ["-", "-"]
            if task == "Maneuver":
                td = np.array([e["touchdown_speed_final"] for e in episodes])
                steps = np.array([e["episode_steps"] for e in episodes])
                soft = np.mean((td > 0) & (td <= 0.01))
                land = [f"{np.median(steps) * agent.dt:.1f}", f"{soft:.0%}"]
            print(f"| {name} | {task} | {' / '.join(rates)} | {ok / len(episodes):.1%} | "
                  f"{lo:.1%}-{hi:.1%} | {rmse:.4f} | {land[0]} | {land[1]} |", flush=True)


if __name__ == "__main__":
    main()
