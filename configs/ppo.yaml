# PPO hyperparameters per env id (rl-zoo style). Keys: agents/training/config.py. Blocks starting with
# "_" only hold shared settings for the YAML anchors.
_base: &base
  policy: MlpPolicy
  n_envs: 64
  normalize: {norm_obs: true, norm_reward: false, clip_obs: 10.0}
  n_steps: 128            # 64 x 128 = 8192 steps per update
  batch_size: 2048
  n_epochs: 5
  learning_rate: !!float 5e-4
  gamma: 0.99
  gae_lambda: 0.95
  clip_range: 0.2
  ent_coef: 0.0
  max_grad_norm: 0.5
  policy_kwargs:
    net_arch: {pi: [64, 64], vf: [128, 128]}
    activation_fn: tanh
    log_std_init: -2.0    # rotor-speed actions: std 1 flips the vehicle at once
  env_kwargs: {profile: perturbed}   # train under the perturbations (domain randomisation)
  eval: {n_episodes: 16, profiles: [nominal, perturbed]}

quad_env/Hover-v1:
  <<: *base
  # -v0, 0.6 M steps: 100 % / 100 % on seeds 0-2; -v1, 0.6 M: seed 2 94 % perturbed (three
  # episodes 0.11 to 0.33 m off); lr 2e-3: seed 2 at 0.7 M; 1e-3: 0.8 to 1.0 M (docs/training.md)
  n_timesteps: !!float 8e5
  learning_rate: !!float 3e-3
  max_episode_steps: 500  # 10 s episodes from random starts; evaluated over the full 120 s
  eval: {freq: 200000, n_episodes: 16, profiles: [nominal, perturbed]}
  checkpoint_freq: 200000

quad_env/Circle-v1:
  <<: *base
  # measured (seed 1): 100 % / 100 % from 2.5 M steps at 2e-3 (5e-4: 10 M steps); 3e-3 (seed 0)
  # reached 100 % / 88 % at 2 M, then collapsed twice
  n_timesteps: !!float 4e6
  # decaying linearly to 0: at a constant 2e-3 the evaluations swung (seed 2: 53 to 100 %
  # perturbed from 1.5 M on, 88 % on the benchmark); decaying, every seed 0-4 passes
  learning_rate: lin_2e-3
  # whole episodes from t = 0, as evaluated: with 15 s episodes from random start times, seeds
  # 1 and 2 crashed 4 and 5 of 50 perturbed episodes in the first 4 s (the start from rest is
  # rare in that curriculum); from t = 0 (3 M steps) seed 2 crashed 1 of 50, seed 0 9 of 50,
  # also in the first seconds (4 M: 94 % of 50). Training on starts 1.5x as far off as the
  # evaluated ones fixed that: seed 0, 100 % / 100 % on the benchmark's 50. Heading pays 2.5x
  # the env's default: on -v1 at the default, seed 0 let its heading slip a full turn twice a
  # lap (0 % / 0 %); starts at any heading cured that but slowed the others (seeds 1-3: 84, 4,
  # 46 % perturbed at 4 M; docs/training.md). Even so seed 2 slipped its heading a turn and
  # seed 3 let its altitude drift 0.65 m: training episodes end as a crash 1 m or 60 deg off
  # (the evaluated task is the full one; 0.5 m lost seed 0's recoveries from bad starts)
  max_episode_steps: 3250
  env_kwargs: {profile: perturbed, random_start_time: false, start_spread: 1.5,
               heading_weight: 1.0, max_pos_err: 1.0, max_yaw_err_deg: 60}
  eval: {freq: 500000, n_episodes: 32, profiles: [nominal, perturbed]}
  checkpoint_freq: 500000

quad_env/Maneuver-v1:
  <<: *base
  # 2.5 M steps and a warm start of 1 M samples x 20 epochs took 27.6 min; the best evaluation
  # of that run came at 1.875 M steps, most of the time went to the warm start's regression
  # 1 M steps (seed 0): 61 % perturbed on the benchmark's 100 episodes (feedback: 68 %); the
  # 2.5 M-step run of 2026-12-17 was best at 1.875 M
  n_timesteps: !!float 2e6
  # fine-tuning the warm start gently: with 16 frames, 1e-4 fell from 69 % to 50 % perturbed
  # (16 episodes) by 1.25 M steps and stayed there; 3e-5 held 59 to 78 % (32 episodes), best at
  # 1.875 M. (With 8 frames and the 4 mm/s flare, 3e-4 lost the warm start within 2.5 M.)
  learning_rate: !!float 3e-5
  max_episode_steps: 2000  # 40 s: an episode from t = 0 reaches the 37 s touchdown
  # memory (agents/learned/history.py): the last 16 observations (320 ms). The touchdown bound
  # (1 cm/s) is the size of the velocity noise; averaging is what a filter does. Warm start
  # alone, 100 perturbed episodes (seeds 0-99): 67 % with 16 frames; with 8, PPO's best was 65 %
  frame_stack: 16
  policy_kwargs:
    net_arch: {pi: [64, 64], vf: [128, 128]}
    activation_fn: tanh
    log_std_init: -3.0    # around a warm-started mean, less noise than from scratch
  # PPO from scratch: 0 % success in three runs of 25-30 M steps (takeoff and landing are rare
  # events); so the policy first imitates the feedback baseline (agents/training/pretrain.py)
  pretrain: {agent: feedback, timesteps: !!float 5e5, epochs: 10, action_noise: 0.03}
  # from the ground at t = 0, as evaluated: the warm start knows these states (measured: with
  # random start times and updating normalisation statistics PPO lost the warm start, RMSE
  # 2 m after 2.5 M steps; with t = 0 starts and frozen statistics, 0.05 m)
  env_kwargs: {profile: perturbed, random_start_time: false}
  # 50 episodes per profile: the evaluation picks best/, and fewer leave it to luck (a
  # checkpoint at 66 % on 32 episodes scored 52 % on 50 others; 78 % on 32, 61 % on 100)
  eval: {freq: 250000, n_episodes: 50, profiles: [nominal, perturbed]}
  checkpoint_freq: 250000
