# TD3 hyperparameters per env id (rl-zoo style). Keys: agents/training/config.py. From scratch:
# no warm start, no demonstrations; after Learning to Fly (Eschmann et al. 2023): 64x64 tanh
# networks, Adam at 1e-3, batch 256, exploration noise 0.1 from the first step, 15,000 steps
# before the first update. What each setting measured: docs/training.md.
quad_env/Hover-v1:
  policy: MlpPolicy
  n_envs: 16
  normalize: {norm_obs: true, norm_reward: false, clip_obs: 10.0}
  n_timesteps: !!float 6e5
  learning_rate: !!float 1e-3
  buffer_size: 600000
  learning_starts: 15000
  batch_size: 256
  tau: 0.005
  gamma: 0.99
  train_freq: 1           # every vector step (16 env steps) ...
  gradient_steps: 2       # ... two critic updates; the actor every second (policy_delay)
  policy_delay: 2
  target_policy_noise: 0.2
  target_noise_clip: 0.5
  noise_type: normal
  noise_std: 0.1
  policy_kwargs: {net_arch: [64, 64], activation_fn: tanh, optimizer_kwargs: {fused: true}}
  max_episode_steps: 500  # 10 s episodes; evaluated over the full 120 s
  # ended 1 m from the set point (a training option: the evaluated task is the full one)
  env_kwargs: {profile: perturbed, max_pos_err: 1.0}
  # precision and heading pay more as training goes on (seed 0: 100 % / 69 % at 200 k steps,
  # 0 % / 0 % without it; TD3 then does not settle: docs/training.md)
  curriculum:
    every: 100000
    factors: {position_weight: 1.2, heading_weight: 1.3}
    caps: {position_weight: 3.0, heading_weight: 2.0}
  eval: {freq: 50000, n_episodes: 16, profiles: [nominal, perturbed]}
  checkpoint_freq: 100000
