"""Behaviour-cloning warm start: a policy imitates an analytic agent before RL training.

For tasks where RL alone did not find the task in the measured budgets (docs/training.md). The
analytic agent flies the training env's own vehicles (same profile, starts and time limit); the
executed action gets Gaussian noise so that the data covers recoveries from small errors (DART,
Laskey et al. 2017), while the label is the agent's own action. Then:

1. the VecNormalize observation statistics are fitted to the collected observations, and then
   frozen for the rest of the run (the imitated mapping holds only through these statistics);
2. the policy's mean action is regressed on them (MSE);
3. the value estimate is regressed on the discounted returns of the collected episodes (only
   where the episode's remaining horizon is known), so that it starts consistent with the
   policy and the first updates do not undo step 2: PPO's value head on the return from the
   state, SAC's twin critics (and their targets) on the return after the executed, noisy
   action; for SAC the collected transitions also go into the replay buffer (`fill_buffer`).

The RL algorithm then trains from there as usual; the run folder records that it did this.
"""

from __future__ import annotations

import time

import numpy as np

PRETRAIN_KEYS = {
    "agent": ((str,), "analytic agent imitated: feedforward or feedback"),
    "timesteps": ((int, float), "environment steps collected"),
    "epochs": ((int,), "passes over the data"),
    "action_noise": ((int, float), "std of the Gaussian noise on the executed action"),
    "learning_rate": ((int, float), "Adam learning rate of the regression"),
    "batch_size": ((int,), "regression minibatch"),
    "fill_buffer": ((bool,), "SAC: put the collected transitions into the replay buffer"),
}
DEFAULTS = {"agent": "feedback", "timesteps": 500_000, "epochs": 10, "action_noise": 0.03,
            "learning_rate": 1e-3, "batch_size": 2048, "fill_buffer": True}


def collect(agent_name: str, env_id: str, n_envs: int, timesteps: int, noise: float,
            seed: int, gamma: float, env_kwargs: dict, max_episode_steps: int | None,
            transitions: bool = False, frame_stack: int = 1):
    """Fly `agent_name` on `n_envs` vehicles: (raw obs, agent actions, executed actions,
    discounted returns, mask of the samples whose return is known to within 1 %), flattened;
    with `transitions`, also the per-step arrays (steps, n_envs, ...) of a replay buffer: obs,
    next obs (the final one where an episode ended), executed action, reward, terminated,
    truncated. With `frame_stack` k, the observations are the policy's: the last k side by
    side (`agents.learned.history`); the analytic agent flies on the current one."""
    import gymnasium as gym

    from agents.baselines import AGENTS
    from agents.learned.history import FrameStack

    venv = gym.make_vec(env_id, num_envs=n_envs, vectorization_mode="vector_entry_point",
                        autoreset_mode="same_step", max_episode_steps=max_episode_steps,
                        **env_kwargs)
    agent = AGENTS[agent_name].for_env(venv)
    agent.bind(venv)
    rng = np.random.default_rng(seed)
    steps = max(1, int(timesteps) // n_envs)
    obs_dim = venv.single_observation_space.shape[0] * frame_stack
    obs_all = np.empty((steps, n_envs, obs_dim), np.float32)
    act_all = np.empty((steps, n_envs, 4), np.float32)
    exec_all = np.empty((steps, n_envs, 4), np.float32)
    rew = np.empty((steps, n_envs))
    ended = np.empty((steps, n_envs), dtype=bool)
    terminal = np.empty((steps, n_envs), dtype=bool)
    next_all = np.empty_like(obs_all) if transitions else None
    obs, _ = venv.reset(seed=seed)
    history = FrameStack(frame_stack)
    seen = history.reset(obs)  # what the policy sees
    state, starts = None, np.ones(n_envs, dtype=bool)
    lo, hi = venv.single_action_space.low, venv.single_action_space.high
    for t in range(steps):
        action, state = agent.predict(obs, state=state, episode_start=starts, deterministic=True)
        action = np.clip(action, lo, hi)
        obs_all[t], act_all[t] = seen, action
        executed = np.clip(action + noise * rng.standard_normal(action.shape), lo, hi)
        exec_all[t] = executed
        obs, r, te, tr, info = venv.step(executed.astype(np.float32))
        rew[t], terminal[t], ended[t] = r, te, te | tr
        starts = te | tr
        final = None
        if starts.any():
            final = np.zeros_like(obs)
            for i in np.flatnonzero(starts):
                final[i] = info["final_obs"][i]
        seen, last = history.push(obs, starts, final)
        if transitions:
            next_all[t] = seen if last is None else np.where(starts[:, None], last, seen)
    venv.close()
    # discounted returns, backwards; a segment cut by a time limit or by the end of collection
    # has an unknown tail: its samples count only once gamma^k has made the tail negligible
    returns = np.zeros((steps, n_envs))
    horizon = np.zeros((steps, n_envs))  # steps to the segment's end
    known = np.zeros((steps, n_envs), dtype=bool)
    g, h, k = np.zeros(n_envs), np.zeros(n_envs), np.zeros(n_envs, dtype=bool)
    for t in range(steps - 1, -1, -1):
        cut = ended[t]
        g = np.where(cut, 0.0, g)
        h = np.where(cut, 0.0, h)
        k = np.where(cut, terminal[t], k)  # a terminated segment's return is complete
        g = rew[t] + gamma * g
        h = h + 1
        returns[t], horizon[t], known[t] = g, h, k
    known |= gamma ** horizon < 0.01
    def flat(a):
        return a.reshape(steps * n_envs, *a.shape[2:])

    out = (flat(obs_all), flat(act_all), flat(exec_all), flat(returns), flat(known))
    if transitions:
        out += ((obs_all, next_all, exec_all, rew, terminal, ended & ~terminal),)
    return out


#: Rows per pass over the collected samples. The full-size float64 temporaries of one pass took
#: 20 GB for a million 16-frame Maneuver observations (a 4 GB float32 array): out of memory.
CHUNK = 1 << 16


def fit_and_normalize(norm, obs: np.ndarray) -> None:
    """Set the VecNormalize `norm`'s observation statistics to the mean and variance of the rows
    of `obs` (float64 sums), freeze them and normalise `obs` in place, a chunk at a time."""
    total, sq = np.zeros(obs.shape[1]), np.zeros(obs.shape[1])
    for s in range(0, len(obs), CHUNK):
        total += obs[s:s + CHUNK].sum(axis=0, dtype=np.float64)
    mean = total / len(obs)
    for s in range(0, len(obs), CHUNK):
        sq += np.square(obs[s:s + CHUNK] - mean).sum(axis=0)
    norm.obs_rms.mean, norm.obs_rms.var, norm.obs_rms.count = mean, sq / len(obs), float(len(obs))
    norm.training = False  # frozen from here on (module docstring)
    for s in range(0, len(obs), CHUNK):  # normalize_obs computes in float64
        obs[s:s + CHUNK] = norm.normalize_obs(obs[s:s + CHUNK])


def _say(message: str) -> None:
    print(message, flush=True)  # as it happens, also into a pipe


def warm_start(model, env, env_id: str, spec: dict, seed: int, env_kwargs: dict,
               max_episode_steps: int | None, log=_say, frame_stack: int = 1) -> dict:
    """Behaviour-clone `spec["agent"]` into `model` (SB3 PPO or SAC) in place; returns stats."""
    import torch
    from stable_baselines3.common.vec_env import VecNormalize

    opts = {**DEFAULTS, **spec}
    t0 = time.time()
    gamma = float(getattr(model, "gamma", 0.99))
    # from the reference's start: the analytic agents count time from the episode start
    kwargs = {**env_kwargs, "random_start_time": False}
    fill = hasattr(model, "replay_buffer") and bool(opts["fill_buffer"])
    log(f"warm start: collecting {int(opts['timesteps'])} samples from {opts['agent']}")
    obs, act, executed, returns, known, *demo = collect(
        opts["agent"], env_id, env.num_envs, opts["timesteps"], float(opts["action_noise"]),
        seed, gamma, kwargs, max_episode_steps, transitions=fill, frame_stack=frame_stack)
    if fill:  # SAC learns from the demonstrations as from its own experience
        for o, o2, a, r, te, tr in zip(*demo[0], strict=True):
            model.replay_buffer.add(o, o2, a, r, te | tr,
                                    [{"TimeLimit.truncated": bool(x)} for x in tr])
        del demo
    norm = env if isinstance(env, VecNormalize) else None
    if norm is not None and norm.norm_obs:
        fit_and_normalize(norm, obs)
    policy = model.policy
    policy.set_training_mode(True)
    xt = torch.as_tensor(obs, dtype=torch.float32)  # normalised in place, if configured
    yt = torch.as_tensor(act, dtype=torch.float32)
    et = torch.as_tensor(executed, dtype=torch.float32)
    rt = torch.as_tensor(returns, dtype=torch.float32)
    kt = torch.as_tensor(known)
    has_value = hasattr(policy, "predict_values") or hasattr(policy, "critic")
    params = list(policy.parameters())
    optim = torch.optim.Adam(params, lr=float(opts["learning_rate"]))
    gen = torch.Generator().manual_seed(seed)
    n, bs = len(xt), int(opts["batch_size"])
    ret_scale = float(rt[kt].abs().mean().clamp(min=1.0)) if has_value else 1.0

    def mean_action(batch):
        if hasattr(policy, "actor"):  # SAC: the squashed mean of the actor
            return policy.actor(batch, deterministic=True)
        return policy.get_distribution(batch).distribution.mean

    def losses(idx):
        bx = xt[idx]
        la = torch.mean((mean_action(bx) - yt[idx]) ** 2)
        lv = torch.zeros(())
        if has_value:
            m = kt[idx]
            if m.any():
                target = rt[idx][m]
                if hasattr(policy, "critic"):  # SAC: each critic's Q(s, executed action)
                    qs = policy.critic(bx[m], et[idx][m])
                    lv = sum(torch.mean(((q.squeeze(-1) - target) / ret_scale) ** 2)
                             for q in qs) / len(qs)
                else:
                    v = policy.predict_values(bx[m]).squeeze(-1)
                    lv = torch.mean(((v - target) / ret_scale) ** 2)
        return la, lv

    with torch.no_grad():
        probe = torch.randperm(n, generator=gen)[:min(n, 20000)]
        before = [float(v) for v in losses(probe)]
    for _ in range(int(opts["epochs"])):
        perm = torch.randperm(n, generator=gen)
        for s in range(0, n, bs):
            la, lv = losses(perm[s:s + bs])
            optim.zero_grad()
            (la + lv).backward()
            torch.nn.utils.clip_grad_norm_(params, 1.0)
            optim.step()
    with torch.no_grad():
        after = [float(v) for v in losses(probe)]
    if hasattr(policy, "critic_target"):
        policy.critic_target.load_state_dict(policy.critic.state_dict())
    policy.set_training_mode(False)
    stats = {"agent": opts["agent"], "samples": int(n), "action_mse_before": before[0],
             "action_mse_after": after[0], "value_loss_before": before[1],
             "value_loss_after": after[1], "wall_clock_s": round(time.time() - t0, 1)}
    log(f"warm start from {opts['agent']}: {n} samples, action MSE {before[0]:.4f} -> "
        f"{after[0]:.4f}, value loss {before[1]:.3f} -> {after[1]:.3f}, "
        f"{stats['wall_clock_s']} s")
    return stats
