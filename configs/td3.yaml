# TD3 hyperparameters per env id (rl-zoo style). Keys: agents/training/config.py. From scratch:
# no warm start, no demonstrations; after Learning to Fly (Eschmann et al. 2023): 64x64 tanh
# networks, Adam at 1e-3, batch 256, exploration noise 0.1 from the first step, the actor
# updated every second critic update. What each setting measured: docs/training.md.
quad_env/Hover-v1:
  # the SAC Hover recipe's parts (configs/sac.yaml): sbx, layer-normalised critics, 8 updates
  # per 16 env steps, half the episodes from the set point, CAPS's spatial term, the actor's
  # weights averaged for evaluation. On SB3 at 2 updates per 16 steps, with a curriculum of
  # the reward's weights and without these, 600 k steps reached 100 % / 69 % at best
  policy: MlpPolicy
  backend: sbx
  n_envs: 16
  normalize: {norm_obs: true, norm_reward: false, clip_obs: 10.0}
  n_timesteps: !!float 1e5
  learning_rate: !!float 1e-3
  buffer_size: 100000
  learning_starts: 10000
  batch_size: 256
  tau: 0.005
  gamma: 0.99
  train_freq: 1           # every vector step (16 env steps) ...
  gradient_steps: 8       # ... eight critic updates; the actor every second (policy_delay)
  policy_delay: 2
  target_policy_noise: 0.2
  target_noise_clip: 0.5
  noise_type: normal
  noise_std: 0.1
  policy_kwargs: {net_arch: [64, 64], activation_fn: tanh, layer_norm: true}
  smoothness: {weight: 100.0, sigma: 0.05}
  actor_average: 10000
  max_episode_steps: 500  # 10 s episodes; evaluated over the full 120 s
  # ended 1 m from the set point (a training option: the evaluated task is the full one)
  env_kwargs: {profile: perturbed, max_pos_err: 1.0, guided_start_fraction: 0.5}
  eval: {freq: 12500, n_episodes: 50, profiles: [nominal, perturbed]}
  checkpoint_freq: 50000
