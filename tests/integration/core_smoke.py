"""What a core install (`pip install quad_env`, no extras) must do, run by path in its venv:
every registered id made single and vector, reset, stepped and rendered to rgb_array, with none
of the extras imported; features of an extra name it; last line: a digest of seeded rollouts (the same bits for the same install; numpy 2.5 rounds
the last bits of some start states otherwise than numpy 2.4).

    python core_smoke.py
"""

import hashlib
import importlib.util
import sys

import gymnasium as gym
import numpy as np

import quad_env

h = hashlib.sha256()
for env_id in sorted(quad_env.ENVS):
    env = gym.make(env_id, render_mode="rgb_array")
    obs, _ = env.reset(seed=0)
    assert env.observation_space.contains(obs), env_id
    actions = np.random.default_rng(0).uniform(-0.2, 0.2, (50, 4)).astype(np.float32)
    for a in actions:
        obs, reward, terminated, truncated, info = env.step(a)
        h.update(obs.tobytes() + np.float64(reward).tobytes())
        if terminated or truncated:
            break
    frame = env.render()
    assert frame.shape == (480, 640, 3) and frame.dtype == np.uint8 and frame.std() > 0
    venv = gym.make_vec(env_id, num_envs=8, profile="perturbed")
    obs, _ = venv.reset(seed=1)
    for a in actions:
        obs, reward, terminated, truncated, info = venv.step(np.tile(a, (8, 1)))
        h.update(obs.tobytes() + reward.tobytes())
    assert np.isfinite(obs).all()

extras = {"torch", "stable_baselines3", "rerun", "ray", "matplotlib", "moviepy", "tensorboard"}
assert not extras & set(sys.modules), extras & set(sys.modules)
missing = [m for m in ("rerun", "stable_baselines3") if importlib.util.find_spec(m) is None]
for module, make in (("rerun", lambda: gym.make("quad_env/Hover-v1", render_mode="human")),
                     ("stable_baselines3",
                      lambda: __import__("quad_env.envs", fromlist=["SB3VecEnv"]).SB3VecEnv)):
    if module in missing:
        try:
            make()
        except ImportError as exc:
            assert 'pip install "quad_env[' in str(exc), exc
        else:
            raise AssertionError(f"a feature that needs {module} did not name its extra")
print("missing extras named:", missing)
print("quad_env from", quad_env.__file__)
print(h.hexdigest())
