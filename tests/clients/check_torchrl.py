"""torchrl on the native vector env: GymWrapper, check_env_specs, a rollout (run_clients.sh)."""

import gymnasium as gym
import numpy as np
import torch
from torchrl.envs import GymWrapper
from torchrl.envs.utils import check_env_specs

import quad_env  # noqa: F401

torch.set_num_threads(1)
for mode in ("disabled", "same_step"):  # what torchrl accepts (DISABLED preferred)
    venv = gym.make_vec("quad_env/Circle-v1", num_envs=8, max_episode_steps=50,
                        autoreset_mode=mode)
    env = GymWrapper(venv)
    if not env.info_dict_reader:  # (SAME_STEP: GymWrapper registers its own)
        env.auto_register_info_dict()
    check_env_specs(env)
    td = env.rollout(120, break_when_any_done=False)  # past the time limit: resets inside
    assert td.batch_size == torch.Size([8, 120]), td.batch_size
    assert td["next", "done"].any()
    obs = td["observation"].numpy()
    assert np.all(np.isfinite(obs)) and obs.shape[-1] == venv.single_observation_space.shape[0]
    print(f"torchrl GymWrapper, autoreset {mode}: check_env_specs passed; rollout "
          f"{tuple(td.batch_size)}, {int(td['next', 'done'].sum())} episode ends, info keys "
          f"{sorted(k for k in td['next'].keys() if k in ('is_success', 'pos_err'))}")
