# SAC Circle from the feedback baseline's behaviour clone over whole 65 s episodes: the shipped
# recipe until 2026-12-23 (configs/sac.yaml now learns the Circle from scratch). SAC crashed the
# clone within 10,000 steps at lr 1e-4 and at 1e-5: best/ keeps the clone (evaluated before the
# first update).
#   python train.py --algo sac --env quad_env/Circle-v1 --conf configs/experiments/sac_circle_warm_start.yaml
quad_env/Circle-v1:
  policy: MlpPolicy
  n_envs: 16
  normalize: {norm_obs: true, norm_reward: false, clip_obs: 10.0}
  n_timesteps: 30000
  learning_rate: 1.0e-05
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
  max_episode_steps: 3250
  env_kwargs: {profile: perturbed, random_start_time: false}
  pretrain: {agent: feedback, timesteps: 1000000.0, epochs: 20, action_noise: 0.03}
  eval:
    freq: 10000
    n_episodes: 16
    profiles: [nominal, perturbed]
  checkpoint_freq: 10000
