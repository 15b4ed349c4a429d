# SAC Maneuver from scratch (no warm start, no demonstrations): the SAC Circle recipe's parts
# (configs/sac.yaml) with the pad's takeoff slope. Half the 20 s episodes start at t = 0 on the
# pad, the rest at random times of the 37 s reference (half of those on it); ended 1 m off.
# Without `takeoff_weight` the policy never left the pad; at heading weight 0.4 it crashed in
# the yaw turn; what it reaches: docs/training.md, "SAC Maneuver from scratch: the pad".
#   python train.py --algo sac --env quad_env/Maneuver-v1 --conf configs/experiments/sac_maneuver_scratch.yaml
quad_env/Maneuver-v1:
  policy: MlpPolicy
  backend: sbx
  n_envs: 16
  normalize: {norm_obs: true, norm_reward: false, clip_obs: 10.0}
  n_timesteps: !!float 1.2e6
  learning_rate: !!float 3e-4
  buffer_size: 1000000
  learning_starts: 10000
  batch_size: 256
  tau: 0.005
  gamma: 0.99
  train_freq: 1
  gradient_steps: 8
  policy_delay: 2
  ent_coef: auto_0.05
  target_entropy: -6.0
  policy_kwargs: {net_arch: [64, 64], activation_fn: tanh, layer_norm: true}
  smoothness: {weight: 100.0, sigma: 0.05}
  actor_average: 10000
  max_episode_steps: 1000
  env_kwargs: {profile: perturbed, random_start_time: 0.5, max_pos_err: 1.0,
               guided_start_fraction: 0.5, takeoff_weight: 3.0, heading_weight: 1.0,
               filtered_obs: true}
  eval: {freq: 100000, n_episodes: 20, profiles: [nominal, perturbed]}
  checkpoint_freq: 100000
