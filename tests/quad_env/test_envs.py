"""Gymnasium and SB3 contracts of the three environments, and their physics."""

import pickle
import subprocess
import sys
import warnings

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

import quad_env
from quad_env.dynamics.layout import L_CMD, LANES
from quad_env.envs import QuadCore, QuadEnv
from quad_env.envs.core import R_MAX
from quad_env.envs.layout import ENV_LANE_ROWS

IDS = list(quad_env.ENVS)


def make(env_id, **kw):
    return gym.make(env_id, **kw)


HEADLESS = "render_mode='human': no display"  # the one warning of a machine without a screen


@pytest.mark.extra("rerun")  # the checker renders render_mode="human" too
@pytest.mark.parametrize("env_id", IDS)
def test_gymnasium_check_env_without_warnings(env_id):
    """The checker also renders every declared mode: frames in rgb_array; in human, on this
    machine without a display, only the documented warning."""
    with warnings.catch_warnings(record=True) as rec:
        warnings.simplefilter("always")
        check_env(make(env_id).unwrapped)
    assert [str(w.message) for w in rec if not str(w.message).startswith(HEADLESS)] == []


@pytest.mark.extra("train")
@pytest.mark.parametrize("env_id", IDS)
def test_sb3_check_env_without_warnings(env_id):
    from stable_baselines3.common.env_checker import check_env as sb3_check

    with warnings.catch_warnings(record=True) as rec:
        warnings.simplefilter("always")
        sb3_check(make(env_id).unwrapped, warn=True)
    assert [str(w.message) for w in rec] == []


def test_reimport_registers_without_override_warning():
    import importlib

    with warnings.catch_warnings(record=True) as rec:
        warnings.simplefilter("always")
        importlib.reload(quad_env)
        quad_env.register_all()
    assert not [w for w in rec if "Overrid" in str(w.message)]
    env = gym.make("quad_env:quad_env/Hover-v1")
    assert isinstance(env.unwrapped, QuadEnv)


def rollout(env, seed, steps, actions):
    obs, _ = env.reset(seed=seed)
    out = [obs]
    for k in range(steps):
        obs, r, te, tr, info = env.step(actions[k])
        out += [obs, r]
        if te or tr:
            obs, _ = env.reset()
            out.append(obs)
    return out


@pytest.mark.parametrize("env_id", IDS)
def test_same_seed_same_rollout(env_id):
    acts = np.random.default_rng(0).uniform(-0.2, 0.2, (300, 4)).astype(np.float32)
    a = rollout(make(env_id, profile="perturbed"), 3, 300, acts)
    b = rollout(make(env_id, profile="perturbed"), 3, 300, acts)
    assert all(np.array_equal(x, y) for x, y in zip(a, b, strict=True))


@pytest.mark.parametrize("env_id", IDS)
def test_pickle_round_trip(env_id):
    env = make(env_id, profile="perturbed")
    env.reset(seed=5)
    env.step(np.zeros(4, np.float32))
    clone = pickle.loads(pickle.dumps(env))
    a = np.full(4, 0.05, np.float32)
    for _ in range(300):  # past the end of the buffered noise block (256 steps) and resets
        o1 = env.step(a)
        o2 = clone.step(a)
        assert np.array_equal(o1[0], o2[0]) and o1[1:4] == o2[1:4]
        if o1[2] or o1[3]:
            assert np.array_equal(env.reset()[0], clone.reset()[0])


@pytest.mark.parametrize("action_type", ["normalized", "rotor_speed"])
def test_compiled_action_map_equals_action_to_rotor_speed(action_type):
    """The commands the compiled step hands the motors are the documented map's (clipped too)."""
    n = 70  # a full lane block and part of another
    core = QuadCore("hover", n, action_type=action_type)
    core.restart(np.ones(n, dtype=bool))
    lo, hi = core.action_bounds()
    rng = np.random.default_rng(0)
    a = rng.uniform(lo - 0.5 * (hi - lo), hi + 0.5 * (hi - lo), (n, 4)).astype(np.float32)
    a[0], a[1], a[2] = lo, hi + 1.0, 0.5 * (lo + hi)  # lower bound, past the upper one, middle
    core.step(a)
    lanes = core._lanes.reshape(len(core._lanes), ENV_LANE_ROWS, LANES)
    cmd = lanes[:, L_CMD:L_CMD + 4].transpose(0, 2, 1).reshape(-1, 4)[:n]
    want = core.action_to_rotor_speed(a)
    np.testing.assert_allclose(cmd, want, rtol=1e-15, atol=1e-12)
    assert np.all((cmd >= 0.0) & (cmd <= core.w_max))
    assert np.all(cmd[0] == 0.0) and np.allclose(cmd[1], core.w_max, rtol=1e-15)


def test_action_map_hover_bounds_and_clipping():
    env = make("quad_env/Hover-v1").unwrapped
    core = env.core
    p = core.params
    np.testing.assert_allclose(core.action_to_rotor_speed(np.zeros(4)), p.hover_rotor_speed)
    np.testing.assert_allclose(core.action_to_rotor_speed(-np.ones(4)), 0.0)
    np.testing.assert_allclose(core.action_to_rotor_speed(np.ones(4)), p.omega_max)
    np.testing.assert_allclose(core.action_to_rotor_speed(np.full(4, 7.0)), p.omega_max)
    a = np.linspace(-1, 1, 401)
    w = core.action_to_rotor_speed(a)
    assert np.all(np.diff(w) > 0)
    np.testing.assert_allclose(core.rotor_speed_to_action(w), a, atol=1e-6)
    # out of range behaves like the bound, in the physics too
    e1, e2 = make("quad_env/Hover-v1"), make("quad_env/Hover-v1")
    e1.reset(seed=0)
    e2.reset(seed=0)
    big = np.array([5.0, -3.0, 1.0, 0.2], np.float32)
    assert np.array_equal(e1.step(big)[0], e2.step(np.clip(big, -1, 1))[0])


@pytest.mark.parametrize("bad", [np.full(4, np.nan), np.array([0, 0, np.inf, 0]), np.zeros(3),
                                 np.zeros((2, 4))])
def test_bad_actions_raise_with_the_value(bad):
    env = make("quad_env/Hover-v1").unwrapped
    env.reset(seed=0)
    with pytest.raises(ValueError, match="action"):
        env.step(bad.astype(np.float32))


@pytest.mark.parametrize("dtype", [np.float32, np.float64])
@pytest.mark.parametrize("bad", [np.nan, np.inf, -np.inf])
def test_non_finite_vector_action_raises_naming_where_and_what_and_changes_nothing(dtype, bad):
    venv, ref = (gym.make_vec("quad_env/Hover-v1", num_envs=70) for _ in range(2))
    venv.reset(seed=0), ref.reset(seed=0)
    a = np.zeros((70, 4), dtype)
    a[66, 2] = bad  # in the second block of lanes
    with pytest.raises(ValueError, match=rf"action\[66, 2\] = {bad}"):
        venv.step(a)
    a[66, 2] = 0.0
    ints = np.zeros((70, 4), np.int64)  # integer actions are converted, not refused
    for x in (a, ints):
        np.testing.assert_array_equal(venv.step(x)[0], ref.step(x)[0])


@pytest.mark.parametrize("dtype", [bool, complex, object])
def test_non_real_actions_raise_with_the_dtype(dtype):
    env = make("quad_env/Hover-v1").unwrapped
    env.reset(seed=0)
    with pytest.raises(ValueError, match=f"dtype {np.dtype(dtype)}"):
        env.step(np.zeros(4, dtype))


def test_rotor_speed_action_type():
    env = make("quad_env/Hover-v1", action_type="rotor_speed").unwrapped
    p = env.core.params
    assert env.action_space.high[0] == pytest.approx(p.omega_max)
    env.reset(seed=0)
    obs, r, te, *_ = env.step(np.full(4, p.hover_rotor_speed, np.float32))
    assert not te


@pytest.mark.parametrize("env_id", IDS)
def test_random_actions_keep_obs_finite_inside_the_space_and_varying(env_id):
    # short episodes from random reference times visit every Maneuver phase
    env = make(env_id, random_start_time=True, profile="perturbed", max_episode_steps=10)
    space = env.observation_space
    rng = np.random.default_rng(0)
    env.reset(seed=0)
    env.action_space.seed(0)
    seen = []
    for _ in range(2000):
        a = rng.uniform(-0.15, 0.15, 4).astype(np.float32)
        obs, r, te, tr, info = env.step(a)
        assert np.all(np.isfinite(obs)) and space.contains(obs)
        total = sum(v for k, v in info.items() if k.startswith("reward_"))
        assert r == pytest.approx(total, abs=1e-9)
        seen.append(obs)
        if te or tr:
            env.reset()
    assert np.all(np.ptp(np.array(seen), axis=0) > 0)


def test_hover_command_flies_the_full_120_s():
    env = make("quad_env/Hover-v1")
    env.reset(seed=0)
    steps, te, tr = 0, False, False
    while not (te or tr):
        obs, r, te, tr, info = env.step(np.zeros(4, np.float32))
        steps += 1
    assert tr and not te and steps == 6000
    assert info["is_success"] and info["max_pos_err"] < 1e-9


def test_doing_nothing_on_the_maneuver_start_stays_on_the_ground():
    env = make("quad_env/Maneuver-v1")
    env.reset(seed=0)
    for _ in range(500):
        obs, r, te, tr, info = env.step(-np.ones(4, np.float32))  # rotors off
        assert not te and r > 0
    assert env.unwrapped.core.state[0, 2] == 0.0


@pytest.mark.parametrize("env_id", ["quad_env/Hover-v1", "quad_env/Circle-v1"])
def test_crashing_never_pays(env_id):
    """Flying on always beats crashing: every non-terminal step is worth > 0, a crash costs."""
    crash, fly = make(env_id), make(env_id)
    crash.reset(seed=0)
    fly.reset(seed=0)
    worst, ret_crash, ret_fly, te = np.inf, 0.0, 0.0, False
    rng = np.random.default_rng(0)
    while not te:
        _, r, te, _, info = crash.step(np.full(4, -0.6, np.float32))  # sinks and hits the ground
        ret_crash += r
        _, r2, te2, _, info2 = fly.step(rng.uniform(-1, 1, 4).astype(np.float32) * 0.02)
        ret_fly += r2
        if not te2:
            worst = min(worst, r2 - info2["reward_terminal"])
    assert info["crashed"] and ret_crash < ret_fly
    assert worst > 0.0


@pytest.mark.extra("train")
def test_sb3_adapter_ppo_and_sac_train():
    import torch
    from stable_baselines3 import PPO, SAC
    from stable_baselines3.common.vec_env import VecMonitor

    from quad_env.envs import SB3VecEnv

    torch.set_num_threads(1)
    env = VecMonitor(SB3VecEnv.make("quad_env/Hover-v1", 8, max_episode_steps=50))
    PPO("MlpPolicy", env, n_steps=32, batch_size=64, n_epochs=1, seed=0).learn(512)
    env = VecMonitor(SB3VecEnv.make("quad_env/Circle-v1", 2, max_episode_steps=50))
    SAC("MlpPolicy", env, learning_starts=20, seed=0).learn(200)


@pytest.mark.extra("train")
def test_sb3_adapter_reports_truncation_and_terminal_obs():
    from quad_env.envs import SB3VecEnv

    env = SB3VecEnv.make("quad_env/Hover-v1", 2, max_episode_steps=5)
    env.reset()
    for _ in range(5):
        obs, r, done, infos = env.step(np.zeros((2, 4), np.float32))
    assert done.all()
    assert all(i["TimeLimit.truncated"] and "terminal_observation" in i for i in infos)
    assert all(i["is_success"] in (True, False) for i in infos)


def test_unknown_arguments_are_clear_errors():
    with pytest.raises(ValueError, match="ae999"):
        gym.make("quad_env/Hover-v1", vehicle="ae999")
    with pytest.raises(ValueError, match="windy"):
        gym.make("quad_env/Hover-v1", profile="windy")
    with pytest.raises(ValueError, match="wind_speed"):
        gym.make("quad_env/Hover-v1", profile_overrides={"wind_speed": 1.0})


def test_perturbed_profile_pushes_the_hover_command_off_the_set_point():
    env = make("quad_env/Hover-v1", profile="perturbed", start_spread=0.0)
    env.reset(seed=4)
    for _ in range(250):  # 5 s of the nominal hover command under wind and model mismatch
        obs, r, te, tr, info = env.step(np.zeros(4, np.float32))
        if te:
            break
    assert info["max_pos_err"] > 0.05
    core = env.unwrapped.core
    assert np.linalg.norm(core.wind[0]) > 0 and core.packed_all[0, 0] != core.packed[0, 0]


def test_perturbed_resets_fill_the_stated_ranges_and_no_more():
    """The compiled reset: start offsets, parameter mismatch and wind uniform in the profile's
    stated ranges (each filled to near its bounds), derived inverse columns consistent."""
    n = 4000
    venv = gym.make_vec("quad_env/Hover-v1", num_envs=n, vectorization_mode="vector_entry_point",
                        profile="perturbed")
    venv.reset(seed=1)
    core = venv.unwrapped.core
    task, prof, s = core.task, core.profile, core.state
    off = s[:, 0:3] - np.array([0.0, 0.0, 1.0])
    assert np.all(np.abs(off) <= task.start_pos_spread)
    assert np.all(np.abs(off).max(axis=0) > 0.98 * task.start_pos_spread)
    assert np.all(np.abs(s[:, 3:6]) <= task.start_vel_spread)
    assert np.allclose(np.linalg.norm(s[:, 6:10], axis=1), 1.0)
    assert np.all(np.abs(s[:, 10:13]) <= task.start_rate_spread)
    assert np.allclose(s[:, 13:17], core.w_hover)
    for col, rel in ((0, prof.mass), (1, prof.inertia), (2, prof.inertia), (3, prof.inertia),
                     (5, prof.k_thrust), (6, prof.k_moment), (8, prof.motor_tau)):
        ratio = core.packed_all[:, col] / core.packed[0, col]
        assert ratio.min() >= 1 - rel - 1e-12 and ratio.max() <= 1 + rel + 1e-12
        assert ratio.min() < 1 - 0.98 * rel and ratio.max() > 1 + 0.98 * rel
    assert np.corrcoef(core.packed_all[:, 1], core.packed_all[:, 2])[0, 1] < 0.1  # own draws
    derived = quad_env.dynamics.pack_params(core.packed_all)
    assert np.array_equal(derived, core.packed_all)
    wind = np.linalg.norm(core.wind, axis=1)
    assert wind.max() <= prof.wind_mean_n and wind.max() > 0.98 * prof.wind_mean_n
    assert np.all(core.wind[:, 2] == 0.0)
    # the Maneuver starts on the ground with the rotors stopped, whatever the spread
    venv = gym.make_vec("quad_env/Maneuver-v1", num_envs=64,
                        vectorization_mode="vector_entry_point", profile="perturbed")
    venv.reset(seed=2)
    s = venv.unwrapped.core.state
    assert np.all(s[:, 0:6] == 0.0) and np.all(s[:, 10:17] == 0.0)


def test_random_start_time_covers_the_whole_circle_lap():
    venv = gym.make_vec("quad_env/Circle-v1", num_envs=256, vectorization_mode="vector_entry_point",
                        random_start_time=True)
    _, info = venv.reset(seed=0)
    ref = venv.unwrapped.core.task.reference
    t0 = info["t"]
    assert t0.min() >= 0.0 and t0.max() < ref.start_span
    assert t0.max() > 0.9 * ref.start_span and t0.min() < 0.1 * ref.start_span
    angles = np.arctan2(venv.unwrapped.core.state[:, 1], venv.unwrapped.core.state[:, 0])
    assert np.histogram(angles, bins=8, range=(-np.pi, np.pi))[0].min() > 10  # all around


def test_observed_mean_error_is_the_moving_average_of_the_observed_error():
    env = gym.make("quad_env/Hover-v1", profile="perturbed")
    obs, _ = env.reset(seed=3)
    np.testing.assert_array_equal(obs[27:30], 0.0)
    decay = np.exp(-0.02 / 2.0)
    avg = np.zeros(3)
    for _ in range(200):
        obs, _, terminated, *_ = env.step(np.zeros(4, np.float32))
        avg = decay * avg + (1 - decay) * obs[0:3].astype(np.float64)
        np.testing.assert_allclose(obs[27:30], avg, atol=1e-5)
        if terminated:  # it drifts off and crashes
            break
    assert np.linalg.norm(avg) > 0.01  # the unpowered-correction drift shows up in it


def _land_from(t0: float, sink: float = 0.005, **kwargs) -> dict:
    """A touchdown on the pad, descending at `sink` [m/s] from 2 mm, starting at time t0."""
    env = make("quad_env/Maneuver-v1", **kwargs)
    env.reset(seed=0)
    core = env.unwrapped.core
    core.state[0, :3] = (5.0, 5.0, 0.002)
    core.state[0, 3:6] = (0.0, 0.0, -sink)
    core.state[0, 6:10] = (np.sqrt(0.5), 0.0, 0.0, np.sqrt(0.5))  # yaw 90 deg
    core.state[0, 13:] = core.w_hover
    core.set_time(0, t0, airborne=True)
    a = core.rotor_speed_to_action(np.full(4, core.w_hover))  # holds the sink rate
    for _ in range(50):
        _, _, te, _, info = env.step(a)
        if te:
            return info
    raise AssertionError("no touchdown within 1 s")


def test_landing_ahead_of_the_reference_does_not_pay():
    """The landing bonus counts from the reference's touchdown (37 s) and fades out for
    earlier touchdowns: nothing 4 s early, half 1 s early, all of it on time. (Each vehicle
    touches down 0.4 s after its start, at 5 mm/s.)"""
    t_ref = make("quad_env/Maneuver-v1").unwrapped.core.task.reference.starts[-1]
    early, late, on_time = _land_from(t_ref - 4.4), _land_from(t_ref - 1.4), _land_from(t_ref)
    assert early["landed"] and late["landed"] and on_time["landed"]
    assert 0.0051 > early["touchdown_speed"] > 0.0049
    full = R_MAX * (60.0 - t_ref - 0.4) * 50  # soft, on the pad: quality 1
    assert on_time["reward_terminal"] == pytest.approx(full, rel=1e-6)
    assert late["reward_terminal"] == pytest.approx(0.5 * R_MAX * (60.0 - t_ref) * 50, rel=1e-6)
    assert early["reward_terminal"] == 0.0


def test_a_landing_window_pays_the_full_bonus_that_long_before_the_reference():
    """`landing_window_s` w moves where the bonus is full from the reference's touchdown to w
    earlier (the best step for every step left from the touchdown on) and its 2 s fade-out
    with it; the same touchdowns without it pay nothing. Beyond the flare it is refused."""
    t_ref = make("quad_env/Maneuver-v1").unwrapped.core.task.reference.starts[-1]
    w = 8.0
    t_full = t_ref - w
    inside = _land_from(t_full + 3.0, landing_window_s=w)  # touchdowns 0.4 s after the start
    fading = _land_from(t_full - 1.4, landing_window_s=w)
    before = _land_from(t_full - 2.4, landing_window_s=w)
    assert inside["landed"] and fading["landed"] and before["landed"]
    assert inside["reward_terminal"] == pytest.approx(R_MAX * (60.0 - t_full - 3.4) * 50,
                                                      rel=1e-6)
    assert fading["reward_terminal"] == pytest.approx(0.5 * R_MAX * (60.0 - t_full) * 50,
                                                      rel=1e-6)
    assert before["reward_terminal"] == 0.0
    assert _land_from(t_full + 3.0)["reward_terminal"] == 0.0  # the default: w = 0
    with pytest.raises(ValueError, match="landing_window_s"):
        make("quad_env/Maneuver-v1", landing_window_s=10.5)  # the flare is 10 s
    with pytest.raises(ValueError, match="landing_window_s"):
        make("quad_env/Hover-v1", landing_window_s=1.0)


def test_landing_sharpness_scales_the_touchdown_speeds_exponent():
    """Quality exp(-k max(v - 5 mm/s, 0) / 1 cm/s): at 1.5 cm/s the bonus with k = 4 is
    exp(-3) of the one with k = 1 (the default); at 5 mm/s k changes nothing."""
    t_ref = make("quad_env/Maneuver-v1").unwrapped.core.task.reference.starts[-1]
    fast = {k: _land_from(t_ref, sink=0.015, landing_sharpness=k) for k in (1.0, 4.0)}
    assert fast[1.0]["touchdown_speed"] == pytest.approx(0.015, abs=2e-4)
    assert fast[1.0]["t"] == fast[4.0]["t"]
    v = float(fast[1.0]["touchdown_speed"])
    assert fast[1.0]["reward_terminal"] == pytest.approx(
        np.exp(-(v - 0.005) / 0.01) * R_MAX * (60.0 - float(fast[1.0]["t"])) * 50, rel=1e-6)
    assert fast[4.0]["reward_terminal"] == pytest.approx(
        np.exp(-3.0 * (v - 0.005) / 0.01) * fast[1.0]["reward_terminal"], rel=1e-9)
    soft = [_land_from(t_ref, landing_sharpness=k)["reward_terminal"] for k in (1.0, 4.0)]
    assert soft[0] == soft[1] > 0
    with pytest.raises(ValueError, match="landing_sharpness"):
        make("quad_env/Maneuver-v1", landing_sharpness=0.0)
    with pytest.raises(ValueError, match="landing_sharpness"):
        make("quad_env/Hover-v1", landing_sharpness=2.0)


@pytest.mark.extra("train")
def test_one_rk4_step_per_control_step_is_converged():
    """The default substeps = 1: the feedback baseline flies the same first 20 s of the Circle
    (spin-up from rest, then turning all the time) to within 1e-6 m with 8 substeps."""
    from agents.baselines import FeedbackAgent

    trajectories = []
    for substeps in (1, 8):
        venv = gym.make_vec("quad_env/Circle-v1", num_envs=4,
                            vectorization_mode="vector_entry_point", substeps=substeps)
        agent = FeedbackAgent.for_env(venv)
        obs, _ = venv.reset(seed=5)
        state, start, pos = None, np.ones(4, dtype=bool), []
        for _ in range(1000):  # 20 s
            action, state = agent.predict(obs, state=state, episode_start=start)
            obs, _, term, trunc, _ = venv.step(action)
            assert not (term | trunc).any()
            start = np.zeros(4, dtype=bool)
            pos.append(venv.unwrapped.core.state[:, 0:3].copy())
        trajectories.append(np.array(pos))
    diff = np.abs(trajectories[0] - trajectories[1]).max()
    assert 0 < diff < 1e-6


def test_making_envs_imports_none_of_the_extras():
    """The envs need only the core (gymnasium, numpy, numba, Pillow); the SB3 adapter imports
    SB3 and torch (2 s of imports here) when asked for, or names the extra that installs it."""
    code = ("import sys, gymnasium as gym, quad_env\n"
            "e = gym.make('quad_env/Hover-v1', render_mode='rgb_array'); e.reset(); e.render()\n"
            "gym.make_vec('quad_env/Circle-v1', num_envs=2)\n"
            "heavy = {'torch', 'stable_baselines3', 'rerun', 'ray', 'matplotlib', 'moviepy',\n"
            "         'tensorboard', 'tqdm', 'rich'}\n"
            "assert not heavy & set(sys.modules), heavy & set(sys.modules)\n"
            "try:\n"
            "    from quad_env.envs import SB3VecEnv\n"
            "except ImportError as exc:\n"
            "    assert 'quad_env[train]' in str(exc), exc\n"
            "else:\n"
            "    assert SB3VecEnv.__module__ == 'quad_env.envs.sb3' and 'torch' in sys.modules\n")
    subprocess.run([sys.executable, "-c", code], check=True)
