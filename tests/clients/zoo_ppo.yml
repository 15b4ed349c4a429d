# rl-zoo hyperparameters for the client check (run_clients.sh): a tiny PPO run, not a recipe
quad_env/Hover-v1:
  n_envs: 2
  n_timesteps: !!float 512
  policy: MlpPolicy
  normalize: true
  n_steps: 64
  batch_size: 64
  n_epochs: 1
  env_kwargs:
    max_episode_steps: 200
