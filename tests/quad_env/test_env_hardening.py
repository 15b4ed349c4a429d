"""Bad input and misuse of the envs: every input works (and equals its clipped or converted
equivalent) or raises a ValueError/TypeError that names it, before any state changes; memory is
bounded by N and the episode length; the same seed gives the same bits on every path."""

import os
import subprocess
import sys
import textwrap
import time
from pathlib import Path

import gymnasium as gym
import numpy as np
import pytest
from hypothesis import example, HealthCheck, given, settings
from hypothesis import strategies as st

import quad_env
from quad_env import dynamics, vehicles
from quad_env.envs.profiles import PROFILES, Profile

ROOT = Path(__file__).resolve().parents[2]
SETTINGS = settings(max_examples=60, deadline=None,
                    suppress_health_check=[HealthCheck.function_scoped_fixture])


# ---- actions ---------------------------------------------------------------------------------
finite = st.floats(-1e6, 1e6, allow_nan=False, width=32)
any_float = st.floats(allow_nan=True, allow_infinity=True, width=32)


@SETTINGS
@given(st.lists(finite, min_size=4, max_size=4))
def test_any_finite_action_equals_its_clipped_action(values):
    a = np.array(values, np.float32)
    e1, e2 = gym.make("quad_env/Circle-v1"), gym.make("quad_env/Circle-v1")
    e1.reset(seed=0), e2.reset(seed=0)
    r1, r2 = e1.step(a), e2.step(np.clip(a, -1, 1))
    np.testing.assert_array_equal(r1[0], r2[0])
    assert r1[1:4] == r2[1:4]
    assert e1.observation_space.contains(r1[0])


@SETTINGS
@given(st.lists(any_float, min_size=4, max_size=4).filter(
    lambda v: not np.all(np.isfinite(v))))
def test_any_non_finite_action_raises_naming_it_and_changes_nothing(values):
    env, ref = gym.make("quad_env/Hover-v1"), gym.make("quad_env/Hover-v1")
    env.reset(seed=1), ref.reset(seed=1)
    with pytest.raises(ValueError, match=r"action must be finite, got action\[0, \d\]"):
        env.step(np.array(values, np.float32))
    np.testing.assert_array_equal(env.step(np.zeros(4, np.float32))[0],
                                  ref.step(np.zeros(4, np.float32))[0])


@pytest.mark.parametrize("shape", [(1, 4), (3,), (4, 1), (), (2, 4)])
def test_single_env_refuses_other_action_shapes(shape):
    env = gym.make("quad_env/Hover-v1").unwrapped
    env.reset(seed=0)
    with pytest.raises(ValueError, match=r"action must have shape \(4,\)"):
        env.step(np.zeros(shape, np.float32))


# ---- constructor keywords and profile overrides ----------------------------------------------
KEYWORDS = {
    "control_hz": st.one_of(st.floats(allow_nan=True, allow_infinity=True), st.text(max_size=3),
                            st.none(), st.integers(-5, 400)),
    "substeps": st.one_of(st.integers(-3, 6), st.floats(0, 4), st.just("2")),
    "start_spread": st.one_of(st.floats(allow_nan=True, allow_infinity=True), st.just("x")),
    "random_start_time": st.one_of(st.booleans(), st.integers(0, 1), st.just("yes")),
    "start_time_min": st.one_of(st.floats(allow_nan=True, allow_infinity=True), st.just("x")),
    "integrator": st.sampled_from(["rk4", "report", "euler", "rk45", 3]),
    "action_type": st.sampled_from(["normalized", "rotor_speed", "torque", None]),
    "filtered_obs": st.one_of(st.booleans(), st.integers(0, 1), st.just("yes")),
    "progress_obs": st.one_of(st.booleans(), st.integers(0, 1), st.just("yes")),
    "landing_window_s": st.one_of(st.floats(allow_nan=True, allow_infinity=True), st.just("x")),
    "landing_sharpness": st.one_of(st.floats(allow_nan=True, allow_infinity=True), st.just("x")),
}


@SETTINGS
@given(st.sampled_from(sorted(KEYWORDS)).flatmap(lambda k: st.tuples(st.just(k), KEYWORDS[k])))
@example(("control_hz", 2.225073858507e-311))  # denormal: 1 / control_hz overflows to inf
def test_constructor_keywords_work_or_raise_naming_the_argument(item):
    key, value = item
    try:
        env = gym.make("quad_env/Hover-v1", **{key: value})
    except (TypeError, ValueError, MemoryError) as exc:
        assert key in str(exc) or repr(value) in str(exc), (key, value, exc)
        return
    obs, _ = env.reset(seed=0)
    obs, r, *_ = env.step(np.zeros(4, np.float32) if env.unwrapped.core.action_type ==
                          "normalized" else np.full(4, 380.0, np.float32))
    assert np.all(np.isfinite(obs)) and np.isfinite(r)


@settings(SETTINGS, max_examples=10)
@given(st.floats(1.0, 1000.0), st.floats(0.0, 1.0), st.floats(0.0, 1.0))
def test_filtered_block_is_finite_and_bounded_at_any_rate_and_noise(hz, noise_pos, noise_vel):
    env = gym.make("quad_env/Maneuver-v1", control_hz=hz, filtered_obs=True,
                   profile_overrides={"obs_noise_pos": noise_pos, "obs_noise_vel": noise_vel})
    obs, _ = env.reset(seed=0)
    for a in (1.0, -1.0, 0.5):  # full thrust, off, between
        obs, _, terminated, *_ = env.step(np.full(4, a, np.float32))
        assert np.all(np.isfinite(obs)) and env.observation_space.contains(obs)
        if terminated:
            obs, _ = env.reset()


FIELDS = {f: st.one_of(st.floats(allow_nan=True, allow_infinity=True), st.none(),
                       st.booleans(), st.integers(-2, 3), st.just("yes"), st.just([0.1]))
          for f in Profile.__dataclass_fields__}


@SETTINGS
@given(st.dictionaries(st.sampled_from(sorted(FIELDS)), st.none(), min_size=1, max_size=3)
       .flatmap(lambda d: st.fixed_dictionaries({k: FIELDS[k] for k in d})))
def test_profile_overrides_work_or_raise_naming_the_field(overrides):
    try:
        venv = gym.make_vec("quad_env/Hover-v1", num_envs=8, profile="perturbed",
                            profile_overrides=overrides)
    except (TypeError, ValueError) as exc:
        assert any(f"profile field {k}" in str(exc) for k in overrides), (overrides, exc)
        return
    venv.reset(seed=0)
    core = venv.unwrapped.core
    assert np.all(core.packed_all[:, 0] > 0) and np.all(core.packed_all[:, 1:4] > 0)
    obs, r, *_ = venv.step(np.zeros((8, 4), np.float32))
    assert np.all(np.isfinite(obs)) and np.all(np.isfinite(r))


def test_named_profile_override_errors():
    for overrides, match in (({"mass": 1.5}, "mass is a relative mismatch.*< 1"),
                             ({"gust_tau_s": 0}, "gust_tau_s is a correlation time"),
                             ({"drag": "yes"}, "drag must be True or False"),
                             ({"obs_noise_pos": [0.1]}, "obs_noise_pos must be a number"),
                             ({"wind_mean_n": float("nan")}, "wind_mean_n must be finite"),
                             ({"mass": None}, "mass must be a number")):
        with pytest.raises((TypeError, ValueError), match=match):
            gym.make("quad_env/Hover-v1", profile_overrides=overrides)


# ---- memory --------------------------------------------------------------------------------
@pytest.mark.parametrize("kwargs", [{"control_hz": 1e6}, {"num_envs": 10_000_000}])
def test_buffers_that_would_not_fit_are_refused_at_once_with_their_size(kwargs):
    t0 = time.perf_counter()
    with pytest.raises(MemoryError, match=r"would need [\d,.]+ GB"):
        if "num_envs" in kwargs:
            gym.make_vec("quad_env/Hover-v1", profile="perturbed", **kwargs)
        else:
            gym.make("quad_env/Hover-v1", **kwargs)
    assert time.perf_counter() - t0 < 1.0


def test_nominal_profile_allocates_no_noise_blocks():
    core = gym.make_vec("quad_env/Hover-v1", num_envs=64).unwrapped.core
    assert core.noise.shape == (64, 1, 16)
    assert gym.make_vec("quad_env/Hover-v1", num_envs=64, profile="perturbed"
                        ).unwrapped.core.noise.shape == (64, 256, 16)


@pytest.mark.parametrize("vector", [False, True])
def test_memory_is_bounded_by_the_episode_length_not_the_lifetime(vector):
    """The reference table stops growing: 20,000 steps of 100-step Maneuver episodes."""
    if vector:
        env = gym.make_vec("quad_env/Maneuver-v1", num_envs=4, max_episode_steps=100,
                           random_start_time=True)
    else:
        env = gym.make("quad_env/Maneuver-v1", max_episode_steps=100, random_start_time=True)
    env.reset(seed=0)
    core = env.unwrapped.core
    act = np.zeros((4, 4) if vector else 4, np.float32)
    rows, initial = [], core.ref.shape[1]  # (the start span and two episode lengths)
    for k in range(20_000):
        _, _, te, tr, _ = env.step(act)
        if not vector and (te or tr):
            env.reset()
        if k % 5000 == 4999:
            rows.append(core.ref.shape[1])
    assert rows == [initial] * 4, (rows, initial)


# ---- the dynamics' own inputs ----------------------------------------------------------------
def test_stepper_refuses_arrays_that_do_not_match_it():
    p = vehicles.get("ae352")
    st2 = dynamics.Stepper(p, 2, 0.02, ground=True)
    with pytest.raises(ValueError, match=r"shape \(2, 17\)"):
        st2.step(dynamics.hover_state(p, 1000), np.full((2, 4), 380.0))
    st64 = dynamics.Stepper(p, 64, 0.02)
    s = dynamics.hover_state(p, 64)
    with pytest.raises(ValueError, match=r"shape \(N, 4\) with N = 64"):
        st64.step(s, np.full((1, 4), 380.0))
    with pytest.raises(ValueError, match="C-contiguous float64"):
        st64.step(np.asfortranarray(s), np.full((64, 4), 380.0))
    with pytest.raises(ValueError, match="C-contiguous float64"):
        st64.step(s.astype(np.float32), np.full((64, 4), 380.0))
    with pytest.raises(TypeError, match="real numbers"):
        dynamics.rollout(p, s, np.full((3, 64, 4), "380"), 0.02)
    before = s.copy()
    st64.step(s, np.full((64, 4), p.hover_rotor_speed))
    np.testing.assert_allclose(s, before, atol=1e-9)  # hover stays hover


# ---- determinism on every path -----------------------------------------------------------------
DIGEST = textwrap.dedent("""
    import hashlib, sys
    import numpy as np, gymnasium as gym, quad_env
    if sys.argv[1] == "small-first":
        v = gym.make_vec("quad_env/Hover-v1", num_envs=10, profile="perturbed")
        v.reset(seed=0); v.step(np.zeros((10, 4), np.float32))
    threads = int(sys.argv[2])
    venv = gym.make_vec("quad_env/Circle-v1", num_envs=300, profile="perturbed",
                        max_episode_steps=40, num_threads=threads)
    obs, _ = venv.reset(seed=3)
    acts = np.random.default_rng(0).uniform(-0.3, 0.3, (90, 300, 4)).astype(np.float32)
    h = hashlib.sha256(obs.tobytes())
    for a in acts:
        obs, r, te, tr, info = venv.step(a)
        for x in (obs, r, te, tr, info["pos_err"], info["episode_return"],
                  venv.unwrapped.core.state):
            h.update(np.ascontiguousarray(x).tobytes())
    print(h.hexdigest())
""")


def test_same_seed_same_bits_whatever_ran_before_any_thread_count(tmp_path):
    """(A fresh compile against its cache: tests/integration/test_packaging.py, in a fresh
    install.)"""
    script = tmp_path / "digest.py"
    script.write_text(DIGEST)

    def digest(*args):
        out = subprocess.run([sys.executable, str(script), *args], capture_output=True,
                             text=True, timeout=600, check=True)
        return out.stdout.strip().splitlines()[-1]

    alone = digest("alone", "2")
    assert digest("small-first", "2") == alone  # after a small batch's step
    assert digest("alone", "1") == alone  # one thread
    assert digest("small-first", "3") == alone  # more threads than cores


# ---- installs without a writable cache ---------------------------------------------------------
READ_ONLY = textwrap.dedent("""
    import os, sys, tempfile
    blocked = [os.path.realpath(p) for p in sys.argv[1:]]
    real = tempfile.TemporaryFile

    def guarded(*args, dir=None, **kw):  # EACCES where the folder is "read-only"
        if dir is not None and any(os.path.realpath(dir).startswith(b) for b in blocked):
            raise PermissionError(13, "Permission denied", dir)
        return real(*args, dir=dir, **kw)

    tempfile.TemporaryFile = guarded
    import numpy as np, gymnasium as gym, quad_env
    from quad_env.envs import kernels
    env = gym.make("quad_env/Hover-v1")
    env.reset(seed=0)
    obs = env.step(np.zeros(4, np.float32))[0]
    assert np.all(np.isfinite(obs))
    print("hits", sum(kernels.step.stats.cache_hits.values()))
""")


@pytest.mark.compile
def test_a_read_only_install_still_imports_and_runs(tmp_path):
    """Package and user cache both read-only: a temporary cache, with a notice. Only the
    package read-only: its shipped (in-tree) cache is used, nothing compiles again."""
    script = tmp_path / "ro.py"
    script.write_text(READ_ONLY)
    pkg = Path(quad_env.__file__).parent
    home = tmp_path / "home"
    env = {k: v for k, v in os.environ.items() if k != "NUMBA_CACHE_DIR"}
    env |= {"HOME": str(home), "XDG_CACHE_HOME": str(home / ".cache")}
    subprocess.run([sys.executable, "-c", "import numpy as np, gymnasium as gym, quad_env;"
                    "e = gym.make('quad_env/Hover-v1'); e.reset(seed=0);"
                    "e.step(np.zeros(4, np.float32))"], check=True, timeout=600,
                   env={k: v for k, v in os.environ.items() if k != "NUMBA_CACHE_DIR"})
    both = subprocess.run([sys.executable, str(script), str(pkg), str(home)], env=env,
                          capture_output=True, text=True, timeout=600)
    assert both.returncode == 0, both.stderr[-3000:]
    assert "compiled kernels are cached in" in both.stderr
    only_pkg = subprocess.run([sys.executable, str(script), str(pkg)], env=env,
                              capture_output=True, text=True, timeout=600)
    assert only_pkg.returncode == 0, only_pkg.stderr[-3000:]
    assert int(only_pkg.stdout.split()[-1]) > 0  # loaded from the copy of the shipped cache
    assert "compiling" not in only_pkg.stderr


def test_info_values_carry_no_state_after_the_env_moves_on():
    """Each step's info arrays are the step's own (later steps leave them alone)."""
    venv = gym.make_vec("quad_env/Hover-v1", num_envs=3, autoreset_mode="same_step",
                        max_episode_steps=2)
    venv.reset(seed=0)
    kept = []
    for _ in range(5):
        _, _, _, _, info = venv.step(np.zeros((3, 4), np.float32))
        kept.append({k: np.copy(v) for k, v in info.items() if isinstance(v, np.ndarray)
                     and v.dtype != object} | {"_ref": info})
    for snap in kept:
        for k, v in snap.items():
            if k != "_ref":
                np.testing.assert_array_equal(snap["_ref"][k], v)


def test_profiles_named_nominal_is_deterministic_and_perturbed_is_not():
    assert PROFILES["nominal"].is_deterministic and not PROFILES["perturbed"].is_deterministic
