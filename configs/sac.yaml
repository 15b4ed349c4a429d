# SAC hyperparameters per env id (rl-zoo style). Keys: agents/training/config.py.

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
  # from scratch: no warm start, no demonstrations, nothing of the baseline. The Circle's
  # parts (above) with the pad's takeoff slope: on the pad no other term changes with the
  # rotors, and without it the policy never left it. Heading weight 1 (at 0.4 it crashed in
  # the yaw turn). Half the 20 s episodes start at t = 0 on the pad, the rest at random times
  # of the 37 s reference (half of those on it), ended 1 m off; the filtered estimate in the
  # observation; the flare term (the vertical speed error while the reference is under 5 cm:
  # the touchdown speed is what fails perturbed). The warm start this block had:
  # configs/experiments/sac_maneuver_warm_start.yaml
  policy: MlpPolicy
  backend: sbx
  n_envs: 16
  normalize: {norm_obs: true, norm_reward: false, clip_obs: 10.0}
  n_timesteps: !!float 1e6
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
  max_episode_steps: 1000  # evaluated over the full 60 s from t = 0
  env_kwargs: {profile: perturbed, random_start_time: 0.5, max_pos_err: 1.0,
               guided_start_fraction: 0.5, takeoff_weight: 3.0, heading_weight: 1.0,
               flare_weight: 1.0, filtered_obs: true}
  eval: {freq: 100000, n_episodes: 20, profiles: [nominal, perturbed]}
  checkpoint_freq: 100000
