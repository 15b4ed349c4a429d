# SAC hyperparameters per env id (rl-zoo style). Keys: agents/config.py.
_base: &base
  policy: MlpPolicy
  n_envs: 8
  normalize: {norm_obs: true, norm_reward: false, clip_obs: 10.0}
  learning_rate: !!float 3e-4
  buffer_size: 1000000
  learning_starts: 10000
  batch_size: 256
  tau: 0.005
  gamma: 0.99
  train_freq: 1           # every vector step (8 env steps) ...
  gradient_steps: 2       # ... two gradient steps: one update per 4 transitions
  ent_coef: auto
  policy_kwargs:
    net_arch: [128, 128]
    activation_fn: relu
    log_std_init: -3.0
  env_kwargs: {profile: perturbed}
  eval: {n_episodes: 16, profiles: [nominal, perturbed]}

quad_env/Hover-v0:
  <<: *base
  n_timesteps: !!float 2e5
  max_episode_steps: 500
  eval: {freq: 40000, n_episodes: 16, profiles: [nominal, perturbed]}
  checkpoint_freq: 40000

quad_env/Circle-v0:
  <<: *base
  n_timesteps: !!float 3e5
  max_episode_steps: 750
  env_kwargs: {profile: perturbed, random_start_time: true}
  eval: {freq: 60000, n_episodes: 16, profiles: [nominal, perturbed]}
  checkpoint_freq: 60000

quad_env/Maneuver-v0:
  <<: *base
  n_timesteps: !!float 1e6
  max_episode_steps: 1500
  env_kwargs: {profile: perturbed, random_start_time: true}
  eval: {freq: 200000, n_episodes: 16, profiles: [nominal, perturbed]}
  checkpoint_freq: 200000
