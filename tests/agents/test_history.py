"""Observation history (`frame_stack`): what a policy sees, in training and in evaluation."""

import numpy as np
import pytest

from agents.evaluation.episodes import run_episodes
from agents.learned.history import FrameStack
from agents.training.vec_history import VecHistory
from agents.learned import LearnedAgent
from quad_env.envs import SB3VecEnv


def test_frame_stack_keeps_the_last_k_oldest_first_and_restarts_at_episode_starts():
    h = FrameStack(3)
    obs = lambda t: np.array([[t, 10 * t], [-t, -10 * t]], np.float32)  # noqa: E731
    np.testing.assert_array_equal(h.reset(obs(1)), np.tile(obs(1), 3))  # filled with the first
    h.push(obs(2))
    s, final = h.push(obs(3))
    assert final is None
    np.testing.assert_array_equal(s[0], [1, 10, 2, 20, 3, 30])
    # stream 1 ends with final observation 9 and restarts at 4; stream 0 goes on
    starts = np.array([False, True])
    s, final = h.push(obs(4), starts, final_obs=obs(9))
    np.testing.assert_array_equal(s[0], [2, 20, 3, 30, 4, 40])
    np.testing.assert_array_equal(s[1], [-4, -40] * 3)
    np.testing.assert_array_equal(final[1], [-2, -20, -3, -30, -9, -90])
    np.testing.assert_array_equal(final[0], s[0])
    with pytest.raises(ValueError, match="frame_stack.*0"):
        FrameStack(0)


class Recorder:
    """A model that records what it is shown and commands hover."""

    def __init__(self):
        self.seen = []

    def predict(self, obs, state=None, episode_start=None, deterministic=True):
        self.seen.append(np.array(obs, copy=True))
        return np.zeros((len(obs), 4), np.float32), None


def test_a_policy_sees_the_same_history_in_evaluation_as_in_training():
    """LearnedAgent (evaluation) and VecHistory (training) stack the same seeded episodes
    identically, noise included; across an autoreset the terminal observation is the old
    episode's last stack and the new episode starts from its own first observation."""
    k, steps, env_id = 3, 12, "quad_env/Hover-v1"
    rec = Recorder()
    run_episodes(LearnedAgent(rec, frame_stack=k), env_id, 2, profile="perturbed", seed=5,
                 max_episode_steps=steps)
    assert len(rec.seen) == steps
    inner = SB3VecEnv.make(env_id, 2, profile="perturbed", max_episode_steps=steps)
    env = VecHistory(inner, k)
    env.seed(5)
    obs = env.reset()
    d = inner.observation_space.shape[0]
    assert obs.shape == (2, k * d) and env.observation_space.shape == (k * d,)
    zero = np.zeros((2, 4), np.float32)
    history = []
    for t in range(steps):
        np.testing.assert_array_equal(obs, rec.seen[t], err_msg=f"step {t}")
        history.append(obs[:, -d:].copy())
        env.step_async(zero)
        obs, _, done, infos = env.step_wait()
    assert done.all()
    for i in range(2):
        term = infos[i]["terminal_observation"]
        np.testing.assert_array_equal(term[:-d], np.concatenate(history[-(k - 1):], axis=1)[i])
        assert not np.array_equal(term[-d:], obs[i, -d:])  # the last one, not the new start
        np.testing.assert_array_equal(obs[i], np.tile(obs[i, -d:], k))
