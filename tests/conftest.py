"""Shared test setup.

- One thread per BLAS and torch pool, as `.ci/run` sets it, so that tests running side by side
  (pytest-xdist) do not oversubscribe the cores with small MLPs.
- Tests marked `long` run first, handed one at a time to whichever worker is free.
- A test marked `extra("train")` (any extra of `quad_env.extras.EXTRAS`) is skipped where that
  extra is not installed: the core's tests run on a core install (`tests/other_pythons.sh`).
- With pytest-xdist, the controller compiles the env step and the dynamics once before the
  workers start, so that the workers and the scripts the tests run load them from numba's
  cache instead of each compiling them on a fresh clone.
"""

import importlib.util
import os

import pytest

os.environ.setdefault("OMP_NUM_THREADS", "1")


def pytest_collection_modifyitems(config, items):
    # the longest first, one at a time to whichever worker is free (--dist load
    # --maxschedchunk 1): the suite ends when its last long test does
    items.sort(key=lambda item: item.get_closest_marker("long") is None)
    from quad_env.extras import EXTRAS

    for item in items:
        for mark in item.iter_markers("extra"):
            missing = [m for m in EXTRAS[mark.args[0]] if importlib.util.find_spec(m) is None]
            if missing:
                item.add_marker(pytest.mark.skip(
                    reason=f"needs {', '.join(missing)}: the [{mark.args[0]}] extra"))


def _compile_kernels() -> None:
    import gymnasium as gym
    import numpy as np

    import quad_env
    from quad_env import dynamics, vehicles

    for env_id in quad_env.ENVS:
        env = gym.make(env_id, profile="perturbed")
        env.reset(seed=0)
        for dtype in (np.float32, np.float64):
            env.step(np.zeros(4, dtype))
        for n in (1, dynamics.PARALLEL_MIN_VEHICLES):
            venv = gym.make_vec(env_id, num_envs=n, vectorization_mode="vector_entry_point")
            venv.reset(seed=0)
            venv.step(np.zeros((n, 4), np.float32))
    p = vehicles.get("ae352")
    dynamics.rollout(p, dynamics.hover_state(p), np.full((2, 1, 4), p.hover_rotor_speed), 0.01)


def pytest_configure(config):
    if getattr(config.option, "numprocesses", None) and not hasattr(config, "workerinput"):
        _compile_kernels()
