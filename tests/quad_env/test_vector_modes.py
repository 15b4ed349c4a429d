"""The native vector env against gymnasium's SyncVectorEnv of single envs, in every autoreset
mode, step by step: observations, rewards, flags, infos and their masks, final_obs, final_info,
reset masks; and the vector env's own contracts (modes by name, reset options, order)."""

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.error import ResetNeeded
from gymnasium.vector import AutoresetMode

import quad_env
from quad_env.dynamics.layout import LANES
from quad_env.envs import QuadVectorEnv
from quad_env.envs.layout import BOOL_KEYS, INFO_KEYS, INT_KEYS

MODES = list(AutoresetMode)
EXTRA = {"final_state", "_final_state"}  # the native env's own addition (SAME_STEP)


def make_pair(env_id, n, mode, limit, **kwargs):
    native = gym.make_vec(env_id, num_envs=n, vectorization_mode="vector_entry_point",
                          max_episode_steps=limit, autoreset_mode=mode, **kwargs)
    sync = gym.make_vec(env_id, num_envs=n, vectorization_mode="sync",
                        vector_kwargs={"autoreset_mode": mode}, max_episode_steps=limit, **kwargs)
    assert isinstance(native, QuadVectorEnv) and native.autoreset_mode == mode
    assert native.metadata["autoreset_mode"] == mode
    return native, sync


def assert_infos_equal(mine: dict, theirs: dict, where: str) -> None:
    """Same keys (but EXTRA), same masks, same values where masked in, same dtypes (bool
    where Sync has objects)."""
    assert set(mine) - EXTRA == set(theirs), (where, set(mine) ^ set(theirs))
    for key, value in theirs.items():
        if key.startswith("_"):
            np.testing.assert_array_equal(mine[key], value, err_msg=f"{where}: {key}")
            continue
        mask = theirs["_" + key]
        if key == "final_info":
            assert_infos_equal(mine[key], value, where + " final_info")
        elif key == "final_obs":
            for i in np.flatnonzero(mask):
                np.testing.assert_array_equal(mine[key][i], value[i], err_msg=f"{where}: {key}")
        else:
            if value.dtype == object:  # Sync batches np.bool_ infos as objects (not np.number)
                assert mine[key].dtype == np.dtype(bool), (where, key)
                value = value.astype(bool)
            assert mine[key].dtype == value.dtype, (where, key, mine[key].dtype, value.dtype)
            np.testing.assert_array_equal(mine[key][mask], value[mask], err_msg=f"{where}: {key}")


def run_both(native, sync, actions, seed):
    """Step both on the same actions; with DISABLED, reset the finished ones as a user must."""
    out_n, out_s = native.reset(seed=seed), sync.reset(seed=seed)
    np.testing.assert_array_equal(out_n[0], out_s[0])
    assert_infos_equal(out_n[1], out_s[1], "reset")
    ends = 0
    for k, a in enumerate(actions):
        on, os_ = native.step(a), sync.step(a)
        for j, name in enumerate(("obs", "reward", "terminated", "truncated")):
            np.testing.assert_array_equal(on[j], os_[j], err_msg=f"step {k}: {name}")
        assert_infos_equal(on[4], os_[4], f"step {k}")
        done = on[2] | on[3]
        ends += int(done.sum())
        if native.autoreset_mode == AutoresetMode.DISABLED and done.any():
            rn = native.reset(options={"reset_mask": done.copy()})
            rs = sync.reset(options={"reset_mask": done.copy()})
            np.testing.assert_array_equal(rn[0], rs[0])
            assert_infos_equal(rn[1], rs[1], f"reset_mask at {k}")
    return ends


@pytest.mark.parametrize("mode", MODES, ids=lambda m: m.name)
@pytest.mark.parametrize("env_id", list(quad_env.ENVS))
def test_native_equals_sync_vector_env_in_every_mode(env_id, mode):
    # 6 sub-envs: four in one 4-wide SIMD step of the dynamics, two in the scalar loop;
    # crashes (random actions) and time limits (60 steps) both end episodes
    native, sync = make_pair(env_id, 6, mode, 60, profile="perturbed")
    acts = np.random.default_rng(2).uniform(-0.3, 0.3, (150, 6, 4)).astype(np.float32)
    assert run_both(native, sync, acts, seed=11) >= 6


@pytest.fixture
def parallel_n(monkeypatch):
    """A vehicle count that runs the parallel step: the threshold lowered to 16 (the sync
    reference env makes one Python env per vehicle, 10 s for 259), then LANES + 3 vehicles:
    two lane blocks over two threads, the second partial."""
    monkeypatch.setattr(quad_env.dynamics, "PARALLEL_MIN_VEHICLES", 16)
    monkeypatch.setattr(quad_env.dynamics.core, "PARALLEL_MIN_VEHICLES", 16)
    return LANES + 3


@pytest.mark.parametrize("mode", MODES, ids=lambda m: m.name)
def test_native_equals_sync_with_substeps_another_integrator_and_many_threads(mode, parallel_n):
    """The dynamics' other loops (two substeps of the report's scheme), and the parallel step
    (more vehicles than PARALLEL_MIN_VEHICLES on two threads, a partial lane block)."""
    n = parallel_n
    native, sync = make_pair("quad_env/Hover-v1", n, mode, 30, profile="perturbed",
                             substeps=2, integrator="report", num_threads=2)
    assert native.unwrapped.core._threads == 2  # the parallel step
    acts = np.random.default_rng(3).uniform(-0.3, 0.3, (70, n, 4)).astype(np.float32)
    assert run_both(native, sync, acts, seed=3) >= n


@pytest.mark.parametrize("mode", MODES, ids=lambda m: m.name)
def test_native_equals_sync_when_buffered_draws_run_out(monkeypatch, mode, parallel_n):
    """Blocks of 2 resets and 5 noise rows: restarts inside the compiled step alternate with
    restarts that wait for Python to refill a block, on the parallel path too."""
    monkeypatch.setattr(quad_env.envs.core, "RESET_BLOCK", 2)
    monkeypatch.setattr(quad_env.envs.core, "NOISE_BLOCK", 5)
    n = parallel_n
    native, sync = make_pair("quad_env/Maneuver-v1", n, mode, 20, profile="perturbed",
                             random_start_time=True, num_threads=2)
    assert native.unwrapped.core._threads == 2  # the parallel step
    acts = np.random.default_rng(5).uniform(-0.3, 0.3, (70, n, 4)).astype(np.float32)
    assert run_both(native, sync, acts, seed=5) >= n


def test_info_dtypes_are_numpy_and_typed():
    venv = gym.make_vec("quad_env/Hover-v1", num_envs=3)
    venv.reset(seed=0)
    _, _, _, _, infos = venv.step(np.zeros((3, 4), np.float32))
    assert all(infos[k].dtype == np.dtype(bool) for k in BOOL_KEYS)
    assert all(infos[k].dtype == np.dtype(np.int64) for k in INT_KEYS)
    assert all(infos[k].dtype == np.dtype(np.float64) for k in INFO_KEYS
               if k not in BOOL_KEYS + INT_KEYS)
    env = gym.make("quad_env/Hover-v1")
    _, info0 = env.reset(seed=0)
    info = env.step(np.zeros(4, np.float32))[4]
    assert isinstance(info0["t"], np.float64)
    assert {type(v) for v in info.values()} == {np.float64, np.int64, np.bool_}


@pytest.mark.parametrize("name", ["next_step", "SAME_STEP", "Disabled", AutoresetMode.DISABLED])
def test_autoreset_mode_by_name_or_member(name):
    venv = gym.make_vec("quad_env/Hover-v1", num_envs=2, autoreset_mode=name)
    want = name if isinstance(name, AutoresetMode) else {
        "next_step": AutoresetMode.NEXT_STEP, "SAME_STEP": AutoresetMode.SAME_STEP,
        "Disabled": AutoresetMode.DISABLED}[name]
    assert venv.autoreset_mode == want and venv.metadata["autoreset_mode"] == want


def test_default_mode_is_gymnasiums_next_step():
    assert gym.make_vec("quad_env/Hover-v1", num_envs=2).autoreset_mode == AutoresetMode.NEXT_STEP


def test_bad_mode_and_options_are_clear_errors():
    with pytest.raises(ValueError, match="autoreset_mode.*'sometimes'"):
        gym.make_vec("quad_env/Hover-v1", num_envs=2, autoreset_mode="sometimes")
    venv = gym.make_vec("quad_env/Hover-v1", num_envs=3, autoreset_mode="disabled")
    with pytest.raises(ValueError, match="unknown reset option.*'anything'"):
        venv.reset(options={"anything": 1})
    with pytest.raises(ValueError, match="unknown reset option.*'anything'"):
        gym.make("quad_env/Hover-v1").reset(options={"anything": 1})
    venv.reset(seed=0)
    with pytest.raises(TypeError, match="reset_mask"):
        venv.reset(options={"reset_mask": [True, False, True]})
    with pytest.raises(ValueError, match=r"shape \(3,\)"):
        venv.reset(options={"reset_mask": np.ones(2, bool)})
    with pytest.raises(ValueError, match="at least one"):
        venv.reset(options={"reset_mask": np.zeros(3, bool)})
    with pytest.raises(TypeError, match="seed"):
        venv.reset(seed=1.5)


def test_reset_mask_resets_only_the_masked_sub_envs():
    venv = gym.make_vec("quad_env/Hover-v1", num_envs=3, autoreset_mode="disabled",
                        profile="perturbed")
    obs0, _ = venv.reset(seed=0)
    for _ in range(5):
        obs, *_ = venv.step(np.full((3, 4), 0.05, np.float32))
    state_before = venv.unwrapped.core.state.copy()
    mask = np.array([False, True, False])
    obs1, info = venv.reset(seed=7, options={"reset_mask": mask})
    np.testing.assert_array_equal(obs1[[0, 2]], obs[[0, 2]])  # the others as they were
    np.testing.assert_array_equal(venv.unwrapped.core.state[[0, 2]], state_before[[0, 2]])
    assert info["_t"].tolist() == mask.tolist()
    single = gym.make("quad_env/Hover-v1", profile="perturbed")
    np.testing.assert_array_equal(obs1[1], single.reset(seed=8)[0])  # seed + i, as Sync


def test_stepping_before_reset_or_a_finished_sub_env_raises():
    venv = gym.make_vec("quad_env/Hover-v1", num_envs=2, autoreset_mode="disabled",
                        max_episode_steps=3)
    with pytest.raises(ResetNeeded, match="reset"):
        venv.step(np.zeros((2, 4), np.float32))
    venv.reset(seed=0)
    for _ in range(3):
        venv.step(np.zeros((2, 4), np.float32))
    with pytest.raises(ResetNeeded, match=r"sub-env\(s\) \[0, 1\]"):
        venv.step(np.zeros((2, 4), np.float32))
    env = gym.make("quad_env/Hover-v1").unwrapped
    env.reset(seed=0)
    while not env.step(np.full(4, -1.0, np.float32))[2]:  # rotors off: falls and crashes
        pass
    with pytest.raises(ResetNeeded, match="terminated"):
        env.step(np.zeros(4, np.float32))


@pytest.mark.parametrize("wrapper", ["NormalizeObservation", "FlattenObservation",
                                     "DtypeObservation", "TransformObservation",
                                     "RecordEpisodeStatistics", "ClipAction",
                                     "RescaleAction", "NormalizeReward"])
def test_gymnasium_vector_wrappers_accept_the_default_mode(wrapper):
    from gymnasium.wrappers import vector as vw

    venv = gym.make_vec("quad_env/Circle-v1", num_envs=4, max_episode_steps=20)
    extra = {"DtypeObservation": (np.float64,), "TransformObservation": (lambda o: 2 * o, None),
             "RescaleAction": (np.float32(-2.0), np.float32(2.0))}.get(wrapper, ())
    env = getattr(vw, wrapper)(venv, *extra)
    obs, _ = env.reset(seed=0)
    for _ in range(25):  # past the time limit: episodes end and reset
        obs, r, te, tr, info = env.step(env.action_space.sample())
    assert obs.shape[0] == 4 and np.all(np.isfinite(obs))
    if wrapper == "RecordEpisodeStatistics":
        assert "episode" in info or len(env.return_queue) > 0
