"""The outside clients a user reaches for first, used as they are documented: SB3 by id
(DummyVecEnv, SubprocVecEnv), sb3-contrib's RecurrentPPO, Gymnasium's single-env wrappers, and
SB3VecEnv under VecEnv's contract. (rl-zoo and torchrl: tests/clients/run_clients.sh.)"""

import subprocess
import sys

import gymnasium as gym
import numpy as np
import pytest
import torch
from stable_baselines3.common.env_util import make_vec_env
from stable_baselines3.common.vec_env import VecMonitor

import quad_env  # noqa: F401
from quad_env.envs import SB3VecEnv

pytestmark = pytest.mark.clients  # the RL libraries that use the envs
torch.set_num_threads(1)


SB3_BY_ID = """
import sys
import numpy as np, torch
import quad_env  # registers the ids (SubprocVecEnv's workers start from this script)
from stable_baselines3 import PPO
from stable_baselines3.common.env_util import make_vec_env
from stable_baselines3.common.vec_env import DummyVecEnv, SubprocVecEnv

if __name__ == "__main__":
    torch.set_num_threads(1)
    cls = {"DummyVecEnv": DummyVecEnv, "SubprocVecEnv": SubprocVecEnv}[sys.argv[1]]
    env = make_vec_env("quad_env/Hover-v1", n_envs=2, seed=0, vec_env_cls=cls,
                       env_kwargs={"max_episode_steps": 40})
    assert env.render_mode == "rgb_array"
    model = PPO("MlpPolicy", env, n_steps=32, batch_size=32, n_epochs=1, seed=0)
    model.learn(128)
    frames = env.get_images()
    assert len(frames) == 2 and frames[0].shape == (480, 640, 3)
    action, _ = model.predict(env.reset(), deterministic=True)
    assert action.shape == (2, 4) and np.all(np.abs(action) <= 1)
    env.close()
    print("trained")
"""


@pytest.mark.parametrize("vec_env_cls", ["DummyVecEnv", "SubprocVecEnv"])
def test_sb3_make_vec_env_by_id_trains_ppo(vec_env_cls, tmp_path):
    """The first line of most SB3 tutorials, in a user's script: SB3 asks for
    render_mode='rgb_array' for an id; SubprocVecEnv's workers get the ids from the script's
    `import quad_env`."""
    script = tmp_path / "train_by_id.py"
    script.write_text(SB3_BY_ID)
    out = subprocess.run([sys.executable, str(script), vec_env_cls], capture_output=True,
                         text=True, timeout=300)
    assert out.returncode == 0 and "trained" in out.stdout, out.stderr[-2000:]


ANY_PROCESS = """
import gymnasium as gym
from stable_baselines3.common.env_util import make_vec_env
from stable_baselines3.common.vec_env import DummyVecEnv, SubprocVecEnv
try:  # a plain id where quad_env was never imported: Gymnasium's own error
    make_vec_env("quad_env/Hover-v1", n_envs=1, vec_env_cls=DummyVecEnv)
except gym.error.NamespaceNotFound as exc:
    print("plain id:", exc)
env = make_vec_env("quad_env:quad_env/Hover-v1", n_envs=2, vec_env_cls=SubprocVecEnv,
                   env_kwargs={"max_episode_steps": 5})
obs = env.reset()
for _ in range(5):  # the fifth step truncates
    obs, reward, done, info = env.step(env.action_space.sample()[None].repeat(2, 0))
print("prefixed id:", obs.shape, done.tolist())
env.close()
"""


def test_the_module_prefix_makes_an_id_work_in_any_process():
    """From `python -c` (no `__main__` module for the forkserver to preload, no import of
    quad_env): `quad_env:quad_env/Hover-v1` imports the package wherever it is made."""
    out = subprocess.run([sys.executable, "-c", ANY_PROCESS], capture_output=True, text=True,
                         timeout=300)
    assert out.returncode == 0, out.stderr[-2000:]
    assert "plain id: Namespace quad_env not found" in out.stdout
    assert "prefixed id: (2, 30) [True, True]" in out.stdout


def test_sb3_contrib_recurrent_ppo_on_both_adapters():
    from sb3_contrib import RecurrentPPO

    for env in (VecMonitor(SB3VecEnv.make("quad_env/Circle-v1", 4, max_episode_steps=30)),
                make_vec_env("quad_env/Circle-v1", n_envs=2, env_kwargs={"max_episode_steps": 30})):
        model = RecurrentPPO("MlpLstmPolicy", env, n_steps=16, batch_size=32, n_epochs=1,
                             policy_kwargs={"lstm_hidden_size": 16}, seed=0)
        model.learn(64)
        obs = env.reset()
        action, state = model.predict(obs, episode_start=np.ones(env.num_envs, dtype=bool))
        assert action.shape == (env.num_envs, 4) and state is not None
        env.close()


@pytest.mark.parametrize("wrapper", ["FlattenObservation", "NormalizeObservation",
                                     "FrameStackObservation", "RecordEpisodeStatistics",
                                     "TimeAwareObservation", "ClipAction"])
def test_gymnasium_single_env_wrappers(wrapper):
    from gymnasium import wrappers

    extra = {"FrameStackObservation": (4,)}.get(wrapper, ())
    env = getattr(wrappers, wrapper)(gym.make("quad_env/Maneuver-v1", max_episode_steps=20),
                                     *extra)
    obs, _ = env.reset(seed=0)
    for _ in range(25):
        obs, r, te, tr, info = env.step(env.action_space.sample())
        assert env.observation_space.contains(obs) or wrapper == "NormalizeObservation"
        if te or tr:
            obs, _ = env.reset()


def test_sb3_vec_env_follows_vecenvs_contract():
    env = SB3VecEnv.make("quad_env/Hover-v1", 3, max_episode_steps=10)
    env.reset()
    assert env.get_attr("num_envs") == [3, 3, 3]
    assert env.get_attr("num_envs", indices=[1]) == [3]
    with pytest.raises(AttributeError, match="missing"):
        env.get_attr("missing")
    with pytest.raises(ValueError, match="indices must be None or all"):
        env.env_method("reset", indices=[0])
    with pytest.raises(ValueError, match="indices must be None or all"):
        env.set_attr("foo", 1, indices=[2])
    env.set_attr("foo", 1)
    assert env.get_attr("foo") == [1, 1, 1]
    results = env.env_method("reset", seed=0)
    assert len(results) == 3
    assert env.env_is_wrapped(gym.Wrapper) == [False, False, False]
    with pytest.raises(ValueError, match="SAME_STEP"):
        SB3VecEnv.make("quad_env/Hover-v1", 2, autoreset_mode="next_step")
    with pytest.raises(ValueError, match="SAME_STEP"):
        SB3VecEnv(gym.make_vec("quad_env/Hover-v1", num_envs=2))
