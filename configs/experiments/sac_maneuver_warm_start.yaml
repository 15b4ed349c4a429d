# SAC Maneuver from the feedback baseline's behaviour clone: the shipped recipe until
# 2026-12-23 (configs/sac.yaml now learns the Maneuver from scratch). SAC did not improve on
# the clone in any variant tried; best/ keeps it (evaluated before the first update).
#   python train.py --algo sac --env quad_env/Maneuver-v1 --conf configs/experiments/sac_maneuver_warm_start.yaml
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

# after a warm start (every block below): learning from the first step, the replay buffer
# filled with the demonstrations; about std 0.05 per rotor (the default -4 doubles it); the
# temperature starts low (at 1 its entropy bonus swamps the reward)
_warm: &warm
  learning_starts: 0
  target_entropy: -6.0
  ent_coef: auto_0.01

quad_env/Maneuver-v1:
  <<: [*warm, *base]
  # SAC did not improve on its warm start in any variant tried, here or on the Circle (above):
  # a fresh critic took the RMSE from 0.09 m to 3.9 m; critics fitted to the returns plus the
  # demonstrations in the replay buffer crashed every episode at 1.2 s; with 16 frames and lr
  # 3e-5 no evaluation after 25,000 SAC steps landed any (100,000 steps: 30 min). best/ keeps
  # the warm start (evaluated before the first update); 10,000 steps show what SAC does to it
  n_timesteps: !!float 1e4
  max_episode_steps: 2000  # 40 s: an episode from t = 0 reaches the 37 s touchdown
  # memory, as the PPO Maneuver (configs/ppo.yaml): the last 16 observations. Without it the
  # warm start touched down at 2.8 cm/s, nominal
  frame_stack: 16
  learning_rate: !!float 3e-5  # gentle, as the PPO Maneuver's fine-tuning
  buffer_size: 400000      # 16 frames: 4 KB per observation, stored twice per transition
  # as the PPO Maneuver: first imitate the feedback baseline (agents/training/pretrain.py), from t = 0;
  # 600,000 samples x 20 epochs took 20 min, most of it the regression
  pretrain: {agent: feedback, timesteps: !!float 3e5, epochs: 10, action_noise: 0.03}
  env_kwargs: {profile: perturbed, random_start_time: false}
  eval: {freq: 5000, n_episodes: 50, profiles: [nominal, perturbed]}
  checkpoint_freq: 5000
