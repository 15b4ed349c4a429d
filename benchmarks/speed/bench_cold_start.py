"""Cold and warm start: from `python` to the first env step, with an empty and a filled cache.

Usage: python benchmarks/speed/bench_cold_start.py [--runs 2] [--num-envs 4096]

Each run is a fresh Python process. Cold: numba's cache is an empty temporary folder
(NUMBA_CACHE_DIR), as on a user's first import after installing; warm: the same folder again,
filled by the cold run. Printed: seconds from the process start to `import quad_env`, to
`gymnasium.make("quad_env/Hover-v1")`, to its reset and first step, and then to the first step
of a native vector env of --num-envs vehicles (its own reset included).
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import subprocess
import sys
import tempfile

CHILD = r"""
import json, sys, time
t0 = float(sys.argv[1])
marks = {}
import numpy as np
import gymnasium as gym
import quad_env
marks["import"] = time.time() - t0
env = gym.make("quad_env/Hover-v1")
marks["make"] = time.time() - t0
env.reset(seed=0)
marks["reset"] = time.time() - t0
env.step(np.zeros(4, np.float32))
marks["first step"] = time.time() - t0
n = int(sys.argv[2])
venv = gym.make_vec("quad_env/Hover-v1", num_envs=n, vectorization_mode="vector_entry_point")
venv.reset(seed=0)
venv.step(np.zeros((n, 4), np.float32))
marks["first vector step"] = time.time() - t0
print(json.dumps(marks))
"""


def run_once(cache: str, n: int) -> dict:
    import time

    env = dict(os.environ, NUMBA_CACHE_DIR=cache)
    t0 = time.time()
    out = subprocess.run([sys.executable, "-c", CHILD, repr(t0), str(n)], env=env,
                         capture_output=True, text=True, check=True)
    return json.loads(out.stdout.strip().splitlines()[-1])


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--runs", type=int, default=2, help="cold/warm pairs")
    ap.add_argument("--num-envs", type=int, default=4096)
    args = ap.parse_args(argv)
    if args.runs < 1 or args.num_envs < 1:
        ap.error("--runs and --num-envs must be >= 1")
    rows = []
    for _ in range(args.runs):
        with tempfile.TemporaryDirectory() as cache:
            rows.append(("cold", run_once(cache, args.num_envs)))
            rows.append(("warm", run_once(cache, args.num_envs)))
    keys = list(rows[0][1])
    print(f"# {platform.machine()}, {os.cpu_count()} CPUs, Python {platform.python_version()}; "
          f"seconds since the process started; `python benchmarks/speed/bench_cold_start.py`")
    print("| cache | " + " | ".join(k.replace("first vector step",
                                                f"first vector step (N = {args.num_envs})")
                                      for k in keys) + " |")
    print("|---|" + "---:|" * len(keys))
    for kind, marks in rows:
        print(f"| {kind} | " + " | ".join(f"{marks[k]:.1f}" for k in keys) + " |")


if __name__ == "__main__":
    main()
