# A search space over the keys of the configs/ppo.yaml block for quad_env/Circle-v1
# (format: agents/training/sweep.py). python sweep.py --algo ppo --env quad_env/Circle-v1 --seeds 0-4 \
#   --space configs/sweeps/ppo_circle.yaml --num-samples 8 --scheduler asha --out sweeps/circle
learning_rate: {loguniform: [1.0e-4, 2.0e-3]}
n_steps: {choice: [64, 128, 256]}
batch_size: {choice: [1024, 2048, 4096]}
n_epochs: {choice: [3, 5, 10]}
gamma: {uniform: [0.98, 0.995]}
policy_kwargs.log_std_init: {choice: [-2.5, -2.0, -1.5]}
