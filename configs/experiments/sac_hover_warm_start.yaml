# SAC Hover from the feedback baseline's behaviour clone: the shipped recipe until 2026-12-22
# (configs/sac.yaml now learns Hover from scratch). best/ keeps the clone where SAC does not
# improve on it.
#   python train.py --algo sac --env quad_env/Hover-v1 --conf configs/experiments/sac_hover_warm_start.yaml
quad_env/Hover-v1:
  policy: MlpPolicy
  n_envs: 16
  normalize: {norm_obs: true, norm_reward: false, clip_obs: 10.0}
  n_timesteps: !!float 2e4
  learning_rate: !!float 1e-5
  buffer_size: 1000000
  learning_starts: 0
  batch_size: 256
  tau: 0.005
  gamma: 0.99
  train_freq: 1
  gradient_steps: 2
  ent_coef: auto_0.01
  target_entropy: -6.0
  policy_kwargs:
    net_arch: [128, 128]
    activation_fn: relu
    log_std_init: -3.0
  max_episode_steps: 500
  env_kwargs: {profile: perturbed}
  pretrain: {agent: feedback, timesteps: !!float 3e5, epochs: 10, action_noise: 0.03}
  eval: {freq: 10000, n_episodes: 16, profiles: [nominal, perturbed]}
  checkpoint_freq: 10000
