"""The env's training options: action history, the phase's progress, the filtered and
privileged blocks, start ranges and guided starts, the termination sphere and heading bound,
reward weights (and changing them), each against what its docstring states; every option off
is the default env, bit for bit."""

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

import quad_env
from agents.baselines import FeedbackAgent
from quad_env.envs import estimate
from quad_env.envs import layout as L
from quad_env.envs.reward import DEFAULT_WEIGHTS

HOVER = "quad_env/Hover-v1"


def rollout(env_id, steps=60, seed=3, n=None, **kwargs):
    rng = np.random.default_rng(0)
    if n is None:
        env = gym.make(env_id, **kwargs)
        obs, _ = env.reset(seed=seed)
        out = [(obs, None, None)]
        for _ in range(steps):
            a = (0.2 * rng.standard_normal(4)).astype(np.float32)
            obs, r, te, tr, info = env.step(a)
            out.append((obs, r, info, a))
            if te:
                break
        return env, out
    env = gym.make_vec(env_id, num_envs=n, vectorization_mode="vector_entry_point", **kwargs)
    obs, _ = env.reset(seed=seed)
    return env, obs


def test_every_option_at_its_default_is_the_default_env():
    _, a = rollout(HOVER, profile="perturbed")
    _, b = rollout(HOVER, profile="perturbed", action_history=0, privileged_obs=False,
                   filtered_obs=False, progress_obs=False, landing_window_s=0.0,
                   landing_sharpness=1.0,
                   max_pos_err=None, max_yaw_err_deg=None, guided_start_fraction=0.0,
                   start_ranges={},
                   **DEFAULT_WEIGHTS)
    assert len(a) == len(b)
    for (oa, ra, ia, *_), (ob, rb, ib, *_) in zip(a, b, strict=True):
        assert np.array_equal(oa, ob) and ra == rb and (ia is None or ia == ib)


def test_action_history_is_the_last_clipped_actions_newest_first():
    k = 3
    env, steps = rollout(HOVER, action_history=k)
    base = 30
    assert env.observation_space.shape == (base + 4 * k,)
    obs0 = steps[0][0]
    assert np.all(obs0[base:] == 0.0)  # nothing applied yet: hover
    actions = [np.clip(s[3], -1, 1) for s in steps[1:]]
    for t in range(1, len(steps)):
        want = [actions[t - 1 - j] if t - 1 - j >= 0 else np.zeros(4) for j in range(k)]
        np.testing.assert_allclose(steps[t][0][base:], np.concatenate(want), atol=1e-7)
    # the actor's part is the plain env's observation, step by step
    _, plain = rollout(HOVER)
    for (o, *_), (p, *_) in zip(steps, plain, strict=True):
        assert np.array_equal(o[:base], p)


def test_privileged_block_is_the_true_state_disturbance_and_mismatch():
    n = 300
    env, obs = rollout(HOVER, n=n, profile="perturbed", privileged_obs=True)
    core = env.unwrapped.core
    assert env.unwrapped.privileged_dim == L.PRIVILEGED_DIM == 19
    for _ in range(5):
        obs, *_ = env.step(np.zeros((n, 4), np.float32))
    p = obs[:, -L.PRIVILEGED_DIM:].astype(np.float64)
    s = core.state
    np.testing.assert_allclose(p[:, L.PRIV_POS_ERR:L.PRIV_POS_ERR + 3], s[:, 0:3] - [0, 0, 1],
                               atol=1e-6)  # noise-free, unlike the observed error
    assert not np.allclose(obs[:, 0:3], p[:, 0:3], atol=1e-4)
    np.testing.assert_allclose(p[:, L.PRIV_VEL_ERR:L.PRIV_VEL_ERR + 3], s[:, 3:6], atol=1e-6)
    np.testing.assert_allclose(p[:, L.PRIV_RATES:L.PRIV_RATES + 3], s[:, 10:13], atol=1e-6)
    ep = core.episode
    force = ep[:, L.EP_WIND:L.EP_WIND + 3] + ep[:, L.EP_GUST:L.EP_GUST + 3]
    np.testing.assert_allclose(p[:, L.PRIV_FORCE:L.PRIV_FORCE + 3], force, atol=1e-6)
    mismatch = p[:, L.PRIV_MISMATCH:]
    for j, col in enumerate((0, 1, 2, 3, 5, 6, 8)):  # mass, Ixx..Izz, k_t, k_m, tau
        ratio = core.packed_all[:, col] / core.packed[0, col]
        np.testing.assert_allclose(mismatch[:, j], ratio - 1.0, atol=1e-6)
    assert env.single_observation_space.contains(obs[0])
    # nominal: no mismatch, no disturbance
    env, obs = rollout(HOVER, n=4, privileged_obs=True)
    assert np.all(obs[:, -L.PRIVILEGED_DIM + L.PRIV_FORCE:] == 0.0)


def _fly_feedback(env_id, n, steps, seed, **kwargs):
    """The feedback baseline flying n vehicles on the plain part of the observation; yields
    each step's full observation (actor part, filtered block, privileged block)."""
    env = gym.make_vec(env_id, num_envs=n, vectorization_mode="vector_entry_point",
                       filtered_obs=True, privileged_obs=True, **kwargs)
    agent = FeedbackAgent.for_env(env)
    obs, _ = env.reset(seed=seed)
    plain = obs.shape[1] - L.FILTERED_DIM - L.PRIVILEGED_DIM
    yield env, obs
    state, start = None, np.ones(n, bool)
    for _ in range(steps):
        a, state = agent.predict(obs[:, :plain], state, start, deterministic=True)
        start[:] = False
        obs, _, term, trunc, _ = env.step(a)
        assert not (term | trunc).any()
        yield env, obs


def test_filtered_block_estimates_the_true_errors_and_the_disturbance():
    n, g = 64, 9.81
    j, pv = -L.FILTERED_DIM - L.PRIVILEGED_DIM, -L.PRIVILEGED_DIM
    flight = _fly_feedback(HOVER, n, 250, 5, profile="perturbed")
    env, obs = next(flight)
    assert env.single_observation_space.shape == (30 + L.FILTERED_DIM + L.PRIVILEGED_DIM,)
    # the first estimate is the observation itself, with no disturbance
    np.testing.assert_array_equal(obs[:, j:j + 3], obs[:, 0:3])
    np.testing.assert_allclose(obs[:, j + 3:j + 6], obs[:, 6:9], atol=1e-6)
    assert np.all(obs[:, j + 6:j + 9] == 0.0)
    raw, est, dist, truth = [], [], [], []
    for t, (_, obs) in enumerate(flight):
        assert env.single_observation_space.contains(obs[0])
        if t >= 50:  # the filter has settled
            true = obs[:, pv:pv + 6]
            raw.append(obs[:, np.r_[0:3, 6:9]] - true)
            est.append(obs[:, j:j + 6] - true)
            dist.append(obs[:, j + 6:j + 9])
            truth.append(obs[:, pv:])
    rms = lambda x: np.sqrt(np.mean(np.square(x), axis=(0, 1)))  # noqa: E731
    r, e = rms(np.array(raw)), rms(np.array(est))
    np.testing.assert_allclose(r, [0.005] * 3 + [0.01] * 3, rtol=0.05)  # the profile's noise
    assert np.all(e[:3] < 0.3 * r[:3]) and np.all(e[3:] < 0.6 * r[3:]), (e, r)
    # the disturbance it settles on: what the nominal model lacks, the wind and gust force over
    # the mass, and (at hover) the mass and thrust mismatch vertically, g (1 - (1 + dm) / (1 + dk))
    d, priv = np.mean(dist[-100:], axis=0), np.mean(truth[-100:], axis=0)
    mm = priv[:, L.PRIV_MISMATCH:]
    force = priv[:, L.PRIV_FORCE:L.PRIV_FORCE + 3] / (
        env.unwrapped.core.params.mass * (1.0 + mm[:, :1]))
    want = force + np.c_[0 * force[:, :2], g * (1.0 - (1.0 + mm[:, 0]) / (1.0 + mm[:, 4]))]
    assert np.abs(want).max(axis=0).min() > 0.1  # a disturbance to estimate on every axis
    np.testing.assert_allclose(d, want, atol=0.05)


def test_filtered_block_follows_a_noise_free_observation_and_stays_above_the_ground():
    j = -L.FILTERED_DIM - L.PRIVILEGED_DIM
    for _, obs in _fly_feedback(HOVER, 4, 30, 2):  # nominal: no noise to filter
        np.testing.assert_allclose(obs[:, j:j + 3], obs[:, 0:3], atol=1e-4)
        np.testing.assert_allclose(obs[:, j + 3:j + 6], obs[:, 6:9], atol=1e-3)
    # on the pad with the rotors stopped the model predicts a fall the ground holds
    env = gym.make_vec("quad_env/Maneuver-v1", num_envs=8, vectorization_mode="vector_entry_point",
                       profile="perturbed", filtered_obs=True)
    env.reset(seed=0)
    for _ in range(40):
        obs, *_ = env.step(-np.ones((8, 4), np.float32))
        assert np.all(obs[:, -L.FILTERED_DIM + 2] > -0.01)  # height error, 1 m noise-free 0
        assert np.all(np.abs(obs[:, -L.FILTERED_DIM + 5]) < 0.01)  # vertical speed [m/s]
        assert np.all(np.abs(obs[:, -L.FILTERED_DIM + 6:]) <= estimate.D_MAX)


def test_progress_obs_is_the_elapsed_share_of_the_phase_and_changes_nothing_else():
    """Maneuver vehicles started at random times: the one added value (after the action history,
    before the filtered block) is the reference's elapsed share of the current phase at each
    vehicle's time, 1 past the reference's end; everything else is the env without it; refused
    by a task without phases, naming it."""
    kw = dict(num_envs=8, vectorization_mode="vector_entry_point", random_start_time=True,
              profile="perturbed", action_history=1, filtered_obs=True)
    env = gym.make_vec("quad_env/Maneuver-v1", progress_obs=True, **kw)
    plain = gym.make_vec("quad_env/Maneuver-v1", **kw)
    core = env.unwrapped.core
    ref = core.task.reference
    j = 62 + 4  # the base observation and one action
    assert env.single_observation_space.shape == (plain.single_observation_space.shape[0] + 1,)
    assert not env.unwrapped.sensor_entries[j]
    o, _ = env.reset(seed=5)
    p, _ = plain.reset(seed=5)
    rng = np.random.default_rng(0)
    seen = set()
    for _ in range(150):
        np.testing.assert_array_equal(np.delete(o, j, axis=1), p)
        t = core.t
        np.testing.assert_allclose(o[:, j], ref.progress(t), atol=1e-6)
        assert np.all((0.0 <= o[:, j]) & (o[:, j] <= 1.0))
        seen.update(ref.phase_of(t).tolist())
        a = (0.05 * rng.standard_normal((8, 4))).astype(np.float32)
        o, *_ = env.step(a)
        p, *_ = plain.step(a)
    assert len(seen) >= 5  # the vehicles' times cover several phases
    np.testing.assert_allclose(ref.progress([0.0, 0.5, 37.0, 50.0]), [0.0, 0.5, 1.0, 1.0])
    assert ref.progress(27.0 + 2.5)[0] == pytest.approx(0.25)  # 2.5 s into the 10 s flare
    with pytest.raises(ValueError, match="progress_obs"):
        gym.make(HOVER, progress_obs=True)


@pytest.mark.parametrize("env_id", ["quad_env/Circle-v1", "quad_env/Maneuver-v1"])
def test_sensor_entries_are_where_the_sensors_noise_enters(env_id):
    """The same flight observed with and without sensor noise: the observations differ in
    the env's `sensor_entries` and in the moving average (by a fraction of the noise), nowhere
    else; the single and vector envs mark the same entries."""
    noise = {"obs_noise_pos": 0.005, "obs_noise_vel": 0.01, "obs_noise_rate": 0.01}
    kw = dict(filtered_obs=True, action_history=1, privileged_obs=True, random_start_time=True)
    quiet, noisy = gym.make(env_id, **kw), gym.make(env_id, profile_overrides=noise, **kw)
    mask = noisy.unwrapped.sensor_entries
    vec = gym.make_vec(env_id, num_envs=2, vectorization_mode="vector_entry_point", **kw)
    np.testing.assert_array_equal(vec.unwrapped.sensor_entries, mask)
    assert mask.shape == noisy.observation_space.shape and 0 < mask.sum() < mask.size
    avg = np.zeros(mask.size, bool)
    avg[L.OBS_ERR_AVG:L.OBS_ERR_AVG + 3] = True
    a, _ = quiet.reset(seed=4)
    b, _ = noisy.reset(seed=4)
    assert quiet.unwrapped.core.t[0] == noisy.unwrapped.core.t[0] > 2.1  # airborne, the same
    for _ in range(5):  # (at the reset the disturbance estimate starts at zero in both)
        a, *_ = quiet.step(np.zeros(4, np.float32))
        b, *_ = noisy.step(np.zeros(4, np.float32))
        differs = a != b
        assert differs[mask].all() and not differs[~mask & ~avg].any()
        assert np.abs(a - b)[avg].max() < 0.005


def test_start_ranges_replace_the_tasks_spreads_and_guided_starts_sit_on_the_reference():
    n = 2000
    env, _ = rollout(HOVER, n=n, profile="perturbed",
                     start_ranges={"pos_m": 0.05, "tilt_deg": 60.0, "vel_mps": 1.0})
    s = env.unwrapped.core.state
    off = np.abs(s[:, 0:3] - [0, 0, 1])
    assert off.max() <= 0.05 and off.max() > 0.049
    assert np.abs(s[:, 3:6]).max() <= 1.0 and np.abs(s[:, 3:6]).max() > 0.98
    tilt = np.degrees(np.arccos(1 - 2 * (s[:, 7] ** 2 + s[:, 8] ** 2)))
    assert tilt.max() > 55.0 and tilt.max() <= 85.0  # roll and pitch each up to 60 deg
    env, _ = rollout(HOVER, n=n, profile="perturbed", guided_start_fraction=0.25)
    s = env.unwrapped.core.state
    guided = np.all(s[:, 0:3] == [0, 0, 1], axis=1)
    assert 0.2 < guided.mean() < 0.3
    assert np.all(s[guided, 3:6] == 0) and np.all(s[guided, 10:13] == 0)
    np.testing.assert_allclose(s[guided, 6:10], [[1, 0, 0, 0]] * guided.sum(), atol=1e-15)
    for bad, match in (({"spin": 1}, "unknown start_ranges"), ({"pos_m": -1}, "pos_m"),
                       ({"tilt_deg": 120}, "tilt_deg")):
        with pytest.raises(ValueError, match=match):
            gym.make(HOVER, start_ranges=bad)
    with pytest.raises(ValueError, match="guided_start_fraction"):
        gym.make(HOVER, guided_start_fraction=1.5)


def test_random_start_time_as_a_share_starts_the_rest_at_t0():
    """True and 1.0, False and 0.0 are the same env bit for bit; a share f starts about f of
    the episodes at random times over the whole span, the others at t = 0."""
    maneuver, n = "quad_env/Maneuver-v1", 2000
    for flag, share in ((True, 1.0), (False, 0.0)):
        _, a = rollout(maneuver, profile="perturbed", random_start_time=flag)
        _, b = rollout(maneuver, profile="perturbed", random_start_time=share)
        assert len(a) == len(b)
        for (oa, ra, *_), (ob, rb, *_) in zip(a, b, strict=True):
            assert np.array_equal(oa, ob) and ra == rb
    env, _ = rollout(maneuver, n=n, profile="perturbed", random_start_time=0.3)
    t = env.unwrapped.core.t
    span = env.unwrapped.core.task.reference.start_span
    assert 0.65 < np.mean(t == 0) < 0.75
    assert t.max() > 0.95 * span and t.max() < span
    for bad, kind in (("yes", TypeError), (1.5, ValueError), (-0.1, ValueError)):
        with pytest.raises(kind, match="random_start_time"):
            gym.make(maneuver, random_start_time=bad)


def test_start_time_min_draws_the_random_starts_from_the_late_phases_only():
    """The random share starts in [start_time_min, span) on the control grid, the rest at
    t = 0; 0 is the same env bit for bit; a value outside the span, or without random
    starts, is refused naming it."""
    maneuver, n = "quad_env/Maneuver-v1", 2000
    _, a = rollout(maneuver, profile="perturbed", random_start_time=0.5)
    _, b = rollout(maneuver, profile="perturbed", random_start_time=0.5, start_time_min=0.0)
    for (oa, ra, *_), (ob, rb, *_) in zip(a, b, strict=True):
        assert np.array_equal(oa, ob) and ra == rb
    env, _ = rollout(maneuver, n=n, profile="perturbed", random_start_time=0.5,
                     start_time_min=20.0)
    core = env.unwrapped.core
    t, span = core.t, core.task.reference.start_span
    late = t[t > 0]
    assert 0.45 < np.mean(t == 0) < 0.55
    assert late.min() >= 20.0 and late.min() < 20.1 and late.max() > 0.98 * span
    assert late.max() < span and np.allclose(late / core.dt, np.rint(late / core.dt))
    assert abs(np.mean(late < 28.5) - 0.5) < 0.05  # uniform over [20, 37)
    for kw in ({"random_start_time": 0.5, "start_time_min": span},
               {"random_start_time": False, "start_time_min": 5.0},
               {"random_start_time": 0.5, "start_time_min": -1.0}):
        with pytest.raises(ValueError, match="start_time_min"):
            gym.make(maneuver, **kw)


def test_max_pos_err_ends_the_episode_as_a_crash_beyond_the_sphere():
    env = gym.make(HOVER, max_pos_err=0.3)
    env.reset(seed=0)
    up = np.full(4, 0.3, np.float32)  # climbs away from the set point
    for _ in range(500):
        obs, r, te, tr, info = env.step(up)
        if te:
            break
    assert te and info["crashed"] and 0.3 < info["pos_err"] < 0.35
    assert info["reward_terminal"] == -DEFAULT_WEIGHTS["crash_penalty"]
    assert not info["is_success"]


def test_max_yaw_err_deg_ends_the_episode_as_a_crash_beyond_the_bound():
    spin = np.array([0.1, -0.1, 0.1, -0.1], np.float32)  # rotors 1 and 3 faster: a yaw torque
    ends = {}
    for bound in (20.0, 40.0, None):
        env = gym.make(HOVER, max_yaw_err_deg=bound)
        env.reset(seed=0)
        for k in range(1000):
            obs, r, te, tr, info = env.step(spin)
            ends[bound] = (k, te, info)
            if te:
                break
            assert bound is None or abs(np.degrees(info["yaw_err"])) <= bound
    for bound in (20.0, 40.0):
        k, te, info = ends[bound]
        assert te and info["crashed"] and bound < abs(np.degrees(info["yaw_err"])) < bound + 5
        assert info["reward_terminal"] == -DEFAULT_WEIGHTS["crash_penalty"]
    assert ends[20.0][0] < ends[40.0][0]
    # without the bound the same spin goes on past 40 deg: the bound, not the flight, ended it
    assert ends[None][0] > ends[40.0][0]
    for bad in (0.0, -5.0, 181.0, float("nan")):
        with pytest.raises(ValueError, match="max_yaw_err_deg"):
            gym.make(HOVER, max_yaw_err_deg=bad)


def test_reward_weights_scale_their_terms_and_can_change_mid_training():
    w = {"position_weight": 2.0, "velocity_weight": 0.0, "heading_weight": 0.1,
         "alive_weight": 1.0, "rate_weight": 0.0, "effort_weight": 0.0, "crash_penalty": 3.0}
    _, a = rollout(HOVER, steps=20)
    _, b = rollout(HOVER, steps=20, **w)
    for (_, _, ia, *_), (_, rb, ib, *_) in zip(a[1:], b[1:], strict=True):
        assert ib["reward_position"] == pytest.approx(2.0 * ia["reward_position"])
        assert ib["reward_velocity"] == 0.0 and ib["reward_rates"] == 0.0
        assert ib["reward_heading"] == pytest.approx(0.25 * ia["reward_heading"])
        assert ib["reward_alive"] == 1.0
        assert rb == pytest.approx(sum(ib["reward_" + k] for k in L.REWARD_KEYS))
    env = gym.make_vec(HOVER, num_envs=2, vectorization_mode="vector_entry_point")
    env.reset(seed=0)
    env.unwrapped.set_reward_weights(alive_weight=0.5)
    _, _, _, _, info = env.step(np.zeros((2, 4), np.float32))
    assert np.all(info["reward_alive"] == 0.5)
    with pytest.raises(ValueError, match="unknown reward weight"):
        env.unwrapped.set_reward_weights(altitude_weight=1.0)
    with pytest.raises(ValueError, match="alive_weight"):
        env.unwrapped.set_reward_weights(alive_weight=-1.0)
    with pytest.raises(ValueError, match="position_weight"):
        gym.make(HOVER, position_weight=float("nan"))


@pytest.mark.parametrize("env_id", list(quad_env.ENVS))
def test_gymnasium_check_env_with_every_option(env_id):
    env = gym.make(env_id, profile="perturbed", action_history=4, privileged_obs=True,
                   filtered_obs=True, guided_start_fraction=0.1, max_pos_err=2.0, max_yaw_err_deg=90.0,
                   start_ranges={"tilt_deg": 30.0})
    check_env(env.unwrapped, skip_render_check=True)


def test_vector_env_with_options_equals_single_envs():
    kw = dict(profile="perturbed", action_history=2, privileged_obs=True, filtered_obs=True,
              guided_start_fraction=0.3, max_pos_err=0.6, max_yaw_err_deg=20.0,
              start_spread=2.0)
    n, steps = 5, 80
    venv = gym.make_vec(HOVER, num_envs=n, vectorization_mode="vector_entry_point",
                        max_episode_steps=40, **kw)
    sync = gym.make_vec(HOVER, num_envs=n, vectorization_mode="sync", max_episode_steps=40,
                        **kw)
    rng = np.random.default_rng(1)
    oa, _ = venv.reset(seed=7)
    ob, _ = sync.reset(seed=7)
    assert np.array_equal(oa, ob)
    for _ in range(steps):
        a = (0.3 * rng.standard_normal((n, 4))).astype(np.float32)
        oa, ra, ta, tra, _ = venv.step(a)
        ob, rb, tb, trb, _ = sync.step(a)
        assert np.array_equal(oa, ob) and np.array_equal(ra, rb)
        assert np.array_equal(ta, tb) and np.array_equal(tra, trb)


def _pad_takeoff_terms(actions, **kwargs):
    """reward_takeoff and height per step of a nominal Maneuver flown with `actions(k)`."""
    env = gym.make("quad_env/Maneuver-v1", **kwargs)
    env.reset(seed=0)
    out = []
    for k in range(600):
        _, r, te, _, info = env.step(np.broadcast_to(np.float32(actions(k)), (4,)))
        out.append((float(info["reward_takeoff"]), float(env.unwrapped.core.state[0, 2]),
                    r, info, env.unwrapped.core.state[0, 13:17].copy()))
        if te:
            break
    return out


def test_takeoff_term_slopes_the_pad_until_the_vehicle_has_climbed_or_the_line_begins():
    w = 2.0
    stay = _pad_takeoff_terms(lambda k: -1.0 if k < 100 else 0.0, takeoff_weight=w)
    # rotors stopped: the full penalty; at the hover command (thrust = weight, the ground
    # holds it): the share of 1.2 weights missing, once the 50 ms motors have settled
    assert stay[50][0] == -w and stay[50][1] == 0.0
    assert stay[200][0] == pytest.approx(-w * (1 - 1 / 1.2), rel=1e-6) and stay[200][1] == 0.0
    # from the first line on (t = 5 s) the term is off, though still on the pad
    assert stay[248][0] < 0.0 and all(term == 0.0 for term, *_ in stay[250:])
    # the weakest rotor counts: two at 1.19 x hover thrust, two at 0.64 (less than the weight
    # in all, so it stays on the pad), no more than those two give
    uneven = _pad_takeoff_terms(lambda k: [-0.2, 0.1, 0.1, -0.2], takeoff_weight=w)
    term, z, _, _, rotors = uneven[200]
    w_hover = gym.make("quad_env/Maneuver-v1").unwrapped.core.w_hover
    assert z == 0.0 and term == pytest.approx(-w * (1 - (rotors.min() / w_hover) ** 2 / 1.2))
    for _, _, r, info, _ in stay:  # the step reward is the sum of its terms, this one too
        assert r == pytest.approx(sum(info["reward_" + k] for k in L.REWARD_KEYS))
    # climbing: zero once the thrust reaches 1.2 weights, and zero from then on even when the
    # vehicle comes back down onto the pad
    climb = _pad_takeoff_terms(lambda k: 0.3 if k < 60 else -0.3, takeoff_weight=w)
    lifted = next(k for k, (_, z, *_) in enumerate(climb) if z > 0.0)
    assert all(term == 0.0 for term, *_ in climb[lifted:])
    assert max(z for _, z, *_ in climb) > 0.2
    # off by default, and in tasks that start in the air
    assert all(term == 0.0 for term, *_ in _pad_takeoff_terms(lambda k: -1.0))
    _, hover = rollout(HOVER, steps=30, takeoff_weight=w)
    assert all(info["reward_takeoff"] == 0.0 for _, _, info, *_ in hover[1:])


def test_maneuver_starts_after_the_takeoff_have_climbed_and_none_aloft_starts_on_the_ground():
    n = 512
    env, _ = rollout("quad_env/Maneuver-v1", n=n, profile="perturbed", random_start_time=True,
                     start_spread=2.0)
    core = env.unwrapped.core
    ref = core.task.reference
    row = core.start_consts[L.S_AIRBORNE_ROW]
    # the first control step at which the reference is above the airborne height (0.2 m)
    assert ref.sample((row - 1) * core.dt).pos[0, 2] <= 0.2 < ref.sample(row * core.dt).pos[0, 2]
    k = core.episode[:, L.EP_K]
    late, early = k >= row, k < row
    assert late.sum() > 0.8 * n and early.sum() > 0
    assert np.all(core.episode[late, L.EP_AIRBORNE] == 1.0)
    # aloft starts (the reference above the ground) begin above it, even where the spread
    # reaches below: the flare's reference is under 1 cm
    aloft = ref.sample(k * core.dt).pos[:, 2] > 1e-9
    assert np.sum(aloft & (ref.sample(k * core.dt).pos[:, 2] < 0.05)) > 20
    assert np.all(core.state[aloft, 2] > 0.0)
    # on the pad at the start: not climbed, the rotors stopped
    ground = ~aloft
    assert np.all(core.episode[ground & early, L.EP_AIRBORNE] == 0.0)
    assert np.all(core.state[ground, 13:17] == 0.0)
    # late starts low over the pad, sinking: each one's episode ends, most at their touchdown
    # (a landing, or a crash when too fast or tilted; a few tip over first), where they had
    # sat on the pad through the flare
    low = late & (ref.sample(k * core.dt).pos[:, 2] < 0.05)
    first_end = np.zeros(n, bool)
    at_touchdown = np.zeros(n, bool)
    for _ in range(150):
        _, _, te, _, info = env.step(np.full((n, 4), -0.1, np.float32))
        at_touchdown |= te & info["touchdown"] & ~first_end
        first_end |= te
    assert low.sum() > 20 and np.all(first_end[low]) and at_touchdown[low].mean() > 0.8
    assert gym.make("quad_env/Hover-v1").unwrapped.core.start_consts[L.S_AIRBORNE_ROW] == np.inf


def _flown_maneuver(cut=None, **kwargs):
    """(reward_flare, height, vertical velocity error, reward, info, reference height) per step
    of the nominal Maneuver flown by the feedback baseline, the rotors stopped once it descends
    below `cut` (after 20 s)."""
    env = gym.make("quad_env/Maneuver-v1", **kwargs)
    agent, core = FeedbackAgent.for_env(env), env.unwrapped.core
    obs, _ = env.reset(seed=0)
    state, start, rows = None, True, []
    while True:
        action, state = agent.predict(obs, state=state, episode_start=np.array([start]))
        z = core.state[0, 2]
        if cut is not None and rows and core.t[0] > 20.0 and z < cut:
            action = np.full(4, -1.0, np.float32)
        start = False
        obs, r, te, tr, info = env.step(action)
        s = core.state[0]
        ref = core.task.reference.sample(float(info["t"]))
        rows.append((float(info["reward_flare"]), s[2], s[5] - ref.vel[0, 2], r, info,
                     ref.pos[0, 2]))
        if te or tr:
            return rows


def test_flare_term_pays_the_vertical_speed_error_near_the_ground_after_the_climb():
    w = 1.5
    rows = _flown_maneuver(flare_weight=w)
    assert rows[-1][4]["landed"]  # the feedback baseline lands the nominal Maneuver
    terms = np.array([row[0] for row in rows])
    z = np.array([row[1] for row in rows])
    z_ref = np.array([row[5] for row in rows])
    climbed = np.maximum.accumulate(z) > 0.2
    near = climbed & (z_ref < 0.05)
    # zero on the pad before the climb and wherever the reference is above 5 cm
    assert np.all(terms[~near] == 0.0) and np.any(~climbed & (z_ref < 0.05))
    # after the climb with the reference below 5 cm: the squared vertical speed error over the
    # touchdown bound (1 cm/s), capped at the weight (the touchdown step: at rest, tiny)
    e = np.array([row[2] for row in rows])
    expect = -w * np.minimum((e / 0.01) ** 2, 1.0)
    assert near.sum() > 300
    np.testing.assert_allclose(terms[near][:-1], expect[near][:-1], rtol=1e-9, atol=1e-12)
    assert np.all(terms[near] <= 0.0) and terms[near].min() < 0.0
    for *_, r, info, _ in rows:  # the step reward is the sum of its terms, this one too
        assert r == pytest.approx(sum(info["reward_" + k] for k in L.REWARD_KEYS))
    # the rotors stopped at 10 cm (the reference still above 5 cm: no term on the fall), or at
    # 6 cm (the reference below 5 cm: the fall pays the full weight)
    fall = _flown_maneuver(cut=0.1, flare_weight=w)
    assert fall[-1][4]["crashed"] and all(row[0] == 0.0 for row in fall)
    late = _flown_maneuver(cut=0.06, flare_weight=w)
    low = [row[0] for row in late if row[5] < 0.05 and row[1] > 0.0]
    assert late[-1][4]["crashed"] and low[-1] == -w
    # off by default and in Hover
    assert all(row[0] == 0.0 for row in _flown_maneuver(cut=0.1))
    _, hover = rollout(HOVER, steps=30, flare_weight=w)
    assert all(info["reward_flare"] == 0.0 for _, _, info, *_ in hover[1:])


def test_flare_height_term_pays_the_height_error_in_the_flares_zone():
    w = 2.0
    rows = _flown_maneuver(flare_height_weight=w)
    terms = np.array([row[4]["reward_flare_height"] for row in rows])
    z = np.array([row[1] for row in rows])
    z_ref = np.array([row[5] for row in rows])
    near = (np.maximum.accumulate(z) > 0.2) & (z_ref < 0.05)
    assert np.all(terms[~near] == 0.0) and near.sum() > 300
    expect = -w * np.minimum(((z - z_ref) / 0.01) ** 2, 1.0)
    np.testing.assert_allclose(terms[near][:-1], expect[near][:-1], rtol=1e-9, atol=1e-12)
    assert terms[near].min() < 0.0 and all(row[0] == 0.0 for row in rows)  # the flare's: off
    for *_, r, info, _ in rows:
        assert r == pytest.approx(sum(info["reward_" + k] for k in L.REWARD_KEYS))
    late = _flown_maneuver(cut=0.06, flare_height_weight=w)  # falling from 6 cm: capped
    assert min(row[4]["reward_flare_height"] for row in late) == -w
    assert all(row[4]["reward_flare_height"] == 0.0 for row in _flown_maneuver(cut=0.1))
