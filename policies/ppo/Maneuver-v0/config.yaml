algo: ppo
env_id: quad_env/Maneuver-v0
seed: 0
conf_file: /work/main/configs/ppo.yaml
overrides:
  frame_stack: 16
  learning_rate: 3.0e-05
  eval:
    freq: 625000
    n_episodes: 32
config:
  policy: MlpPolicy
  n_envs: 64
  normalize:
    norm_obs: true
    norm_reward: false
    clip_obs: 10.0
  n_steps: 128
  batch_size: 2048
  n_epochs: 5
  learning_rate: 3.0e-05
  gamma: 0.99
  gae_lambda: 0.95
  clip_range: 0.2
  ent_coef: 0.0
  max_grad_norm: 0.5
  policy_kwargs:
    net_arch:
      pi:
      - 64
      - 64
      vf:
      - 128
      - 128
    activation_fn: tanh
    log_std_init: -3.0
  env_kwargs:
    profile: perturbed
    random_start_time: false
  eval:
    freq: 625000
    n_episodes: 32
    profiles:
    - nominal
    - perturbed
  n_timesteps: 2500000
  max_episode_steps: 2000
  frame_stack: 16
  pretrain:
    agent: feedback
    timesteps: 1000000.0
    epochs: 20
    action_noise: 0.03
  checkpoint_freq: 500000
