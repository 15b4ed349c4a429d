"""The smoothing parts: the moving average of the actor's weights (`ActorAverage`, SB3 and
sbx), CAPS's spatial term in sbx's actor losses (`smooth_class`) and in SB3's PPO loss
(`smooth_ppo_class`).
(Both through train.py, resumed: the tiny SAC run of test_training.py.)"""

from __future__ import annotations

import numpy as np
import pytest
from stable_baselines3.common.callbacks import BaseCallback

from agents import runs
from agents.training.callbacks import ActorAverage
from quad_env.envs.sb3 import SB3VecEnv

HOVER = "quad_env/Hover-v1"


class Record(BaseCallback):
    """The actor's raw weights after every vector step (after the average's own update)."""

    def __init__(self, average: ActorAverage):
        super().__init__()
        self.average, self.seen = average, []

    def _on_step(self) -> bool:
        self.seen.append(self.average._weights())
        return True


def tiny_model(algo: str, backend: str):
    from agents.training.backends import algo_class

    env = SB3VecEnv.make(HOVER, 2)
    return algo_class(algo, backend)("MlpPolicy", env, seed=3, learning_starts=8, batch_size=16,
                                     policy_kwargs={"net_arch": [8, 8]})


SBX = pytest.mark.extra("sbx")


# (sbx's SAC and TD3 share the jax path: its TD3 here, its SAC in the tiny SAC run)
@pytest.mark.parametrize("algo,backend", [("sac", "sb3"), ("td3", "sb3"),
                                          pytest.param("td3", "sbx", marks=SBX)])
def test_the_average_is_the_moving_average_of_the_weights_and_is_applied_only_inside(
        algo, backend, tmp_path):
    model = tiny_model(algo, backend)
    avg = ActorAverage(10, tmp_path)
    model.learn(60, callback=avg)
    raw = avg._weights()
    assert any(not np.allclose(a, r) for a, r in zip(avg.avg, raw, strict=True))  # it lags
    x = np.random.default_rng(0).normal(size=(5, 30)).astype(np.float32)
    before, _ = model.predict(x, deterministic=True)
    with avg.applied():
        inside = avg._weights()
        averaged, _ = model.predict(x, deterministic=True)
    after = avg._weights()
    for a, i, r, f in zip(avg.avg, inside, raw, after, strict=True):
        np.testing.assert_allclose(i, a, rtol=1e-6, atol=1e-7)  # the average, applied
        np.testing.assert_array_equal(f, r)  # the raw weights back, bit for bit
    assert not np.allclose(averaged, before)
    np.testing.assert_array_equal(model.predict(x, deterministic=True)[0], before)


def test_the_average_follows_its_formula_step_by_step(tmp_path):
    model = tiny_model("sac", "sb3")
    avg = ActorAverage(10, tmp_path)
    rec = Record(avg)
    model.learn(8, callback=[avg, rec])  # learning_starts 8: the weights never change...
    for w in rec.seen:
        for a, x in zip(avg.avg, w, strict=True):
            np.testing.assert_allclose(a, x, rtol=1e-6)  # ... and the average stays on them
    avg2 = ActorAverage(10, tmp_path)
    weights = [w.copy() for w in avg.avg]
    avg2.init_callback(model)
    avg2.on_training_start(locals(), globals())
    shifted = [w + 1.0 for w in weights]
    avg2._set(shifted)
    avg2.on_step()
    for a, w in zip(avg2.avg, weights, strict=True):
        np.testing.assert_allclose(a, w + 0.2, rtol=1e-6)  # beta = 2 envs / 10 steps


def test_a_resumed_run_reads_the_saved_average(tmp_path):
    model = tiny_model("td3", "sb3")
    avg = ActorAverage(50, tmp_path)
    model.learn(40, callback=avg)
    avg.save()
    assert (tmp_path / runs.AVERAGE).is_file()
    again = ActorAverage(50, tmp_path)
    model.learn(2, callback=again, reset_num_timesteps=False)
    # read back at the start, then one step of the average on the (unchanged) weights
    for a, b, w in zip(again.avg, avg.avg, again._weights(), strict=True):
        np.testing.assert_allclose(a, b + (2 / 50) * (w - b), rtol=1e-5, atol=1e-6)


@pytest.mark.extra("sbx")
@pytest.mark.parametrize("algo", ["sac", "td3"])
def test_the_spatial_term_makes_the_actor_answer_noise_less(algo):
    """The same updates on the same batch, with and without the term: with it, the
    deterministic action moves less under observation noise of the term's sigma."""
    import jax
    import jax.numpy as jnp

    from agents.training.smooth import smooth_class

    sigma = 0.3
    model = smooth_class(algo, 0.0, sigma)("MlpPolicy", SB3VecEnv.make(HOVER, 2), seed=1,
                                           learning_rate=1e-3,
                                           policy_kwargs={"net_arch": [32, 32]})
    obs = jnp.asarray(np.random.default_rng(1).normal(size=(256, 30)), dtype=jnp.float32)
    probe = obs + sigma * jnp.asarray(np.random.default_rng(2).normal(size=obs.shape),
                                      dtype=jnp.float32)
    pol = model.policy

    def mode(state, x):
        out = state.apply_fn(state.params, x)
        return out.mode() if algo == "sac" else out

    gaps = {}
    for weight in (0.0, 100.0):
        update = smooth_class(algo, weight, sigma).update_actor
        state, key = pol.actor_state, jax.random.PRNGKey(0)
        for _ in range(150):
            if algo == "sac":
                state, _, _, key, _ = update(state, pol.qf_state, model.ent_coef_state, obs, key)
            else:
                state, _, _, key = update(state, pol.qf_state, obs, key)
        gaps[weight] = float(jnp.mean(jnp.sum((mode(state, obs) - mode(state, probe)) ** 2, -1)))
    assert gaps[100.0] < 0.5 * gaps[0.0], gaps


@pytest.mark.extra("sbx")
def test_a_masked_term_moves_the_masked_entries_only():
    """The term's noise moves the entries its mask marks, by sigma, and no others: with
    nothing marked the term is zero and the updates are those without it."""
    import jax
    import jax.numpy as jnp

    from agents.training.smooth import perturbed, smooth_class

    sigma, mask = 0.3, np.arange(30) < 15
    obs = jnp.asarray(np.random.default_rng(1).normal(size=(4096, 30)), dtype=jnp.float32)
    moved = np.asarray(perturbed(obs, jax.random.PRNGKey(0), sigma * jnp.asarray(mask)) - obs)
    assert np.all(moved[:, ~mask] == 0.0)
    np.testing.assert_allclose(moved[:, mask].std(), sigma, rtol=0.03)
    model = smooth_class("td3", 0.0, sigma)("MlpPolicy", SB3VecEnv.make(HOVER, 2), seed=1,
                                            learning_rate=1e-3,
                                            policy_kwargs={"net_arch": [32, 32]})
    pol = model.policy

    def trained(weight, m):
        update = smooth_class("td3", weight, sigma, m).update_actor
        state, key = pol.actor_state, jax.random.PRNGKey(0)
        for _ in range(20):
            state, _, _, key = update(state, pol.qf_state, obs[:256], key)
        return jax.tree_util.tree_leaves(state.params)

    plain, none_marked, half = (trained(0.0, None), trained(100.0, np.zeros(30, bool)),
                                trained(100.0, mask))
    for a, b in zip(plain, none_marked, strict=True):
        np.testing.assert_allclose(a, b, rtol=1e-5, atol=1e-7)
    assert any(not np.allclose(a, b) for a, b in zip(plain, half, strict=True))


def test_the_injected_term_adds_its_gradient_to_whatever_reaches_the_values():
    """`_WithGradient`: values unchanged; one backward of a loss of them gives the gradient of
    loss + term, exactly, whatever the loss."""
    import torch

    from agents.training.smooth import _WithGradient

    torch.manual_seed(0)
    net, x = torch.nn.Linear(5, 3), torch.randn(7, 5)
    for loss_of in (lambda v: (v ** 2).mean(), lambda v: 0.0 * v.sum(), lambda v: v[0, 0]):
        term = 3.0 * (net(x) - net(x + 0.1)).pow(2).sum()
        values = net(x) * 2.0
        net.zero_grad()
        out = _WithGradient.apply(values, term)
        assert torch.equal(out, values)
        loss_of(out).backward()
        injected = [p.grad.clone() for p in net.parameters()]
        net.zero_grad()
        (loss_of(net(x) * 2.0) + 3.0 * (net(x) - net(x + 0.1)).pow(2).sum()).backward()
        for a, p in zip(injected, net.parameters(), strict=True):
            torch.testing.assert_close(a, p.grad, rtol=1e-6, atol=1e-7)


@pytest.mark.parametrize("masked", [False, True])
def test_ppo_with_the_term_answers_sensor_noise_less(masked):
    """SB3's PPO with the term (`smooth_ppo_class`) on the same rollouts as without it: its
    deterministic action moves less under noise of sigma on the entries the mask marks, and
    with nothing marked it trains to the same weights as PPO."""
    import torch

    from agents.training.smooth import ppo_mean, smooth_ppo_class

    sigma = 0.3
    mask = np.arange(30) < 15 if masked else None
    probe_rng = np.random.default_rng(2)
    obs = torch.as_tensor(np.random.default_rng(1).normal(size=(512, 30)), dtype=torch.float32)
    noise = sigma * probe_rng.normal(size=obs.shape) * (mask if masked else 1.0)
    probe = obs + torch.as_tensor(noise, dtype=torch.float32)

    def trained(weight, m):
        model = smooth_ppo_class(weight, sigma, m)(
            "MlpPolicy", SB3VecEnv.make(HOVER, 4), seed=1, n_steps=64, batch_size=64,
            n_epochs=4, learning_rate=1e-3, device="cpu", policy_kwargs={"net_arch": [32, 32]})
        model.learn(512)
        return model.policy

    def gap(policy):
        with torch.no_grad():
            return float(((ppo_mean(policy, obs) - ppo_mean(policy, probe)) ** 2).sum(-1).mean())

    plain, smooth = trained(0.0, mask), trained(1000.0, mask)
    assert gap(smooth) < 0.5 * gap(plain), (gap(smooth), gap(plain))
    if masked:
        none_marked = trained(1000.0, np.zeros(30, bool))
        for a, b in zip(plain.parameters(), none_marked.parameters(), strict=True):
            torch.testing.assert_close(a, b)


def test_a_saved_smooth_ppo_loads_with_its_term(tmp_path):
    """A resumed run (`klass.load`) trains with the term again: through the values, which the
    actor's head does not compute, its gradient reaches that head; for PPO's plain load it
    does not."""
    import torch
    from stable_baselines3 import PPO

    from agents.training.smooth import smooth_ppo_class

    klass = smooth_ppo_class(10.0, 0.3)
    klass("MlpPolicy", SB3VecEnv.make(HOVER, 2), seed=1, n_steps=8, batch_size=8,
          device="cpu").save(tmp_path / "model.zip")
    obs = torch.as_tensor(np.random.default_rng(1).normal(size=(16, 30)), dtype=torch.float32)
    for cls, reaches in ((klass, True), (PPO, False)):
        policy = cls.load(tmp_path / "model.zip", env=SB3VecEnv.make(HOVER, 2),
                          device="cpu").policy
        values, _, _ = policy.evaluate_actions(obs, torch.zeros(16, 4))
        values.sum().backward()
        grad = policy.action_net.weight.grad
        assert (grad is not None and bool(grad.abs().sum() > 0)) == reaches, cls
