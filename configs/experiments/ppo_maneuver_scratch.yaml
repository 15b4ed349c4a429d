# PPO Maneuver without demonstrations, the attempt of 2026-12-18 (0 % to 27 M steps; the
# recipe in configs/ppo.yaml learns it from scratch since 2026-12-24). A curriculum over
# start times: each 15 s episode starts at a random time of the 37 s reference (on the ground,
# in the air, on the descent), so landings are practised from the first update, not only after
# a learner has found the takeoff and both legs. No memory (16 frames run 5x slower).
#   python train.py --algo ppo --env quad_env/Maneuver-v1 --conf configs/experiments/ppo_maneuver_scratch.yaml
quad_env/Maneuver-v1:
  policy: MlpPolicy
  n_envs: 64
  normalize: {norm_obs: true, norm_reward: false, clip_obs: 10.0}
  n_steps: 128
  batch_size: 2048
  n_epochs: 5
  learning_rate: !!float 1e-3   # Hover and Circle learned 2-3x faster at 2e-3 to 3e-3 than 5e-4
  gamma: 0.99
  gae_lambda: 0.95
  clip_range: 0.2
  ent_coef: 0.0
  max_grad_norm: 0.5
  policy_kwargs:
    net_arch: {pi: [64, 64], vf: [128, 128]}
    activation_fn: tanh
    log_std_init: -2.0
  n_timesteps: !!float 6e7
  max_episode_steps: 750
  env_kwargs: {profile: perturbed, random_start_time: true}
  eval: {freq: 2500000, n_episodes: 32, profiles: [nominal, perturbed]}
  checkpoint_freq: 2500000
