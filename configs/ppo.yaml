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
  # from scratch: no warm start, no demonstrations, nothing of the baseline. Half the 20 s
  # episodes start at t = 0 on the pad, the rest at random times of the 37 s reference (half
  # of those on it), ended 1 m off; the pad's takeoff slope, heading weight 1, the flare term
  # and the filtered estimate as in the SAC recipe. What made it land: the landing window (a
  # soft touchdown anywhere in the flare's last 10 s earns the full bonus; without it PPO held
  # 3 cm above the pad to the episode's end), a quality 8x as sharp in the touchdown speed
  # (at 1 it touched down at 1.7 cm/s as soon as the window opened) and a discount of 0.995
  # (0.99: 73 % perturbed against 83 %, more episodes never touched down); the learning rate
  # decays (at a constant 1e-3 the evaluations swung between 0 % and 100 %). Training episodes
  # end 30 deg off the reference's heading: seed 1 flew line 2 nose 53 deg short of the turn.
  # 15 M steps: seed 1 lands 68 % (59 % at 10 M). The warm start this block had:
  # configs/experiments/ppo_maneuver_warm_start.yaml
  n_timesteps: !!float 1.5e7
  learning_rate: lin_1e-3
  gamma: 0.995
  max_episode_steps: 1000  # evaluated over the full 60 s from t = 0
  env_kwargs: {profile: perturbed, random_start_time: 0.5, max_pos_err: 1.0,
               guided_start_fraction: 0.5, takeoff_weight: 3.0, heading_weight: 1.0,
               flare_weight: 1.0, filtered_obs: true, landing_window_s: 10.0,
               landing_sharpness: 8.0, max_yaw_err_deg: 30}
  # the evaluation picks best/: 150 perturbed episodes (nominal is flown once, being
  # deterministic); with 50, the picked policies landed 53 to 74 % on the benchmark's 100 after
  # 60 to 88 % on the evaluation's 50 (docs/training.md)
  eval: {freq: 1000000, n_episodes: 150, profiles: [nominal, perturbed]}
  checkpoint_freq: 1000000
