algo: sac
env_id: quad_env/Maneuver-v0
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
  learning_rate: 3.0e-05
  buffer_size: 600000
  learning_starts: 0
  batch_size: 256
  tau: 0.005
  gamma: 0.99
  train_freq: 1
  gradient_steps: 2
  ent_coef: auto_0.01
  policy_kwargs:
    net_arch:
    - 128
    - 128
    activation_fn: relu
    log_std_init: -3.0
  env_kwargs:
    profile: perturbed
    random_start_time: false
  eval:
    freq: 25000
    n_episodes: 16
    profiles:
    - nominal
    - perturbed
  n_timesteps: 100000
  max_episode_steps: 2000
  frame_stack: 16
  target_entropy: -6.0
  pretrain:
    agent: feedback
    timesteps: 600000.0
    epochs: 20
    action_noise: 0.03
  checkpoint_freq: 25000
