# PPO Maneuver from the feedback baseline's behaviour clone: the shipped recipe until
# 2026-12-24 (configs/ppo.yaml now learns the Maneuver from scratch). 58 % perturbed on the
# training benchmark's 100 episodes (the baseline: 76 %).
#   python train.py --algo ppo --env quad_env/Maneuver-v1 --conf configs/experiments/ppo_maneuver_warm_start.yaml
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
