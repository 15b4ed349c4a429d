# SAC hyperparameters per env id (rl-zoo style). Keys: agents/training/config.py.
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

quad_env/Hover-v1:
  # from scratch: no warm start, no demonstrations, nothing of the baseline. On sbx (JAX):
  # its gradient steps cost a fifth of SB3's here, so 8 per 16 env steps (one per 2
  # transitions) fit the time, the actor updated every second one (Learning to Fly's ratio);
  # layer-normalised critics; lr 3e-4. With SB3's critics (no layer norm), at 4 per 16 steps,
  # or at lr 1e-3 the runs peaked near 100 k steps and fell apart (docs/training.md). The warm
  # start this block had: configs/experiments/
  policy: MlpPolicy
  backend: sbx
  n_envs: 16
  normalize: {norm_obs: true, norm_reward: false, clip_obs: 10.0}
  n_timesteps: !!float 1e5
  learning_rate: !!float 3e-4
  buffer_size: 100000
  learning_starts: 10000
  batch_size: 256
  tau: 0.005
  gamma: 0.99
  train_freq: 1
  gradient_steps: 8
  policy_delay: 2
  ent_coef: auto_0.05     # the temperature starts low: at 1 its entropy bonus swamps the reward
  target_entropy: -6.0
  policy_kwargs: {net_arch: [64, 64], activation_fn: tanh, layer_norm: true}
  # the actor's action at an observation and at one 0.05 std away should agree (CAPS's
  # spatial term): without it the policies answered the sensors' noise with rotor commands
  # swinging 90 to 120 rad/s from step to step (PPO's: 18) and lost 4 to 26 % of the
  # perturbed episodes, to offsets, slow settling and oscillations that grew
  smoothness: {weight: 100.0, sigma: 0.05}
  # evaluations and best/ use the actor's weights averaged over the last 10 k steps
  actor_average: 10000
  max_episode_steps: 500  # 10 s episodes; evaluated over the full 120 s
  # ended 1 m from the set point (a training option: the evaluated task is the full one).
  # Half the episodes start on the set point at rest (Learning to Fly starts 10 %): the critic
  # learns what holding it is worth. Without them seeds 1-3 settled 5 to 9 cm off
  env_kwargs: {profile: perturbed, max_pos_err: 1.0, guided_start_fraction: 0.5}
  eval: {freq: 12500, n_episodes: 50, profiles: [nominal, perturbed]}
  checkpoint_freq: 50000

quad_env/Circle-v1:
  # from scratch, the Hover recipe's parts (above): sbx, smoothness term, actor average, half
  # the episodes on the reference. 10 s episodes from random times of the lap, ended 1 m or
  # 60 deg off, starts 1.5x as far off as evaluated, heading weight 1.0 (PPO Circle's). The
  # same without the smoothness term and the guided starts: 0 % / 0 % to 900 k steps. The
  # warm start this block had: configs/experiments/
  policy: MlpPolicy
  backend: sbx
  n_envs: 16
  normalize: {norm_obs: true, norm_reward: false, clip_obs: 10.0}
  n_timesteps: !!float 4e5
  learning_rate: !!float 3e-4
  buffer_size: 400000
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
  max_episode_steps: 500  # evaluated over the full 65 s from t = 0
  env_kwargs: {profile: perturbed, random_start_time: true, start_spread: 1.5,
               heading_weight: 1.0, max_pos_err: 1.0, max_yaw_err_deg: 60,
               guided_start_fraction: 0.5}
  eval: {freq: 25000, n_episodes: 32, profiles: [nominal, perturbed]}
  checkpoint_freq: 50000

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
