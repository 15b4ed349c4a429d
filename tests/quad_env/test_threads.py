"""The thread count: its default, the setting and its checks; the pool's error handling."""

import os

import numpy as np
import pytest

from quad_env import threads


def test_default_respects_the_environment_variable_and_the_affinity(monkeypatch):
    monkeypatch.setenv("QUAD_ENV_THREADS", "3")
    assert threads.default_threads() == 3
    monkeypatch.setenv("QUAD_ENV_THREADS", "zero")
    with pytest.raises(ValueError, match="QUAD_ENV_THREADS.*'zero'"):
        threads.default_threads()
    monkeypatch.delenv("QUAD_ENV_THREADS")
    assert threads.default_threads() == threads.available_cpus()
    if hasattr(os, "sched_setaffinity"):
        cpus = os.sched_getaffinity(0)
        try:
            os.sched_setaffinity(0, {min(cpus)})
            assert threads.available_cpus() == 1
        finally:
            os.sched_setaffinity(0, cpus)


@pytest.mark.parametrize("bad", [0, -1, 1.5, "2", True])
def test_bad_thread_counts_name_the_argument(bad):
    import gymnasium as gym

    with pytest.raises((TypeError, ValueError), match="num_threads"):
        gym.make_vec("quad_env/Hover-v1", num_envs=300, num_threads=bad)


def test_run_claimed_reraises_and_the_pool_goes_on():
    def boom(counter):
        raise RuntimeError("kernel failed")

    with pytest.raises(RuntimeError, match="kernel failed"):
        threads.run_claimed(boom, 4, 2)
    # the pool still works afterwards: the dynamics on two threads equal one thread
    from quad_env import dynamics, vehicles

    p = vehicles.get("ae352")
    s0 = dynamics.hover_state(p, 600)
    cmds = np.full((5, 600, 4), p.hover_rotor_speed)
    cmds[:, ::2, 0] *= 1.01
    a = dynamics.rollout(p, s0, cmds, 0.02, num_threads=2)
    b = dynamics.rollout(p, s0, cmds, 0.02, num_threads=1)
    np.testing.assert_array_equal(a, b)
