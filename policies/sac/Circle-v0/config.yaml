algo: sac
env_id: quad_env/Circle-v0
seed: 0
conf_file: /work/main/configs/sac.yaml
overrides: {}
config:
  policy: MlpPolicy
  n_envs: 8
  normalize:
    norm_obs: true
    norm_reward: false
    clip_obs: 10.0
  learning_rate: 0.0003
  buffer_size: 1000000
  learning_starts: 10000
  batch_size: 256
  tau: 0.005
  gamma: 0.99
  train_freq: 1
  gradient_steps: 2
  ent_coef: auto
  policy_kwargs:
    net_arch:
    - 128
    - 128
    activation_fn: relu
    log_std_init: -3.0
  env_kwargs:
    profile: perturbed
    random_start_time: true
  eval:
    freq: 150000
    n_episodes: 16
    profiles:
    - nominal
    - perturbed
  n_timesteps: 1500000
  max_episode_steps: 750
  checkpoint_freq: 150000
