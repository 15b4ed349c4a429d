"""The heading reward of each id version (v1: linear in |e_yaw|; v0: the cosine), the former ids
still registered with their reward, and scripts that name the current id."""

from __future__ import annotations

import math
import subprocess
import sys
import warnings
from pathlib import Path

import gymnasium as gym
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import quad_env  # noqa: F401  (registers the ids)
from quad_env.envs.layout import E_DIM, E_HEAD_COSINE, RW_HEAD
from quad_env.envs.reward import SCALE_YAW, flight_terms
from quad_env.registration import ENVS, FORMER, VERSION, current, unknown_id

ROOT = Path(__file__).resolve().parents[2]
W_HEAD = 0.4


def heading_v1(e):
    return W_HEAD * (0.5 * math.exp(-abs(e) / SCALE_YAW) + 0.5 * (1.0 - abs(e) / math.pi))


def heading_v0(e):
    return W_HEAD * (0.5 * math.exp(-abs(e) / SCALE_YAW) + 0.25 * (1.0 + math.cos(e)))


def heading_term(e: float, cosine: bool) -> float:
    ec = np.zeros(E_DIM)
    ec[RW_HEAD], ec[E_HEAD_COSINE] = W_HEAD, float(cosine)
    return flight_terms(0.0, 0.0, math.cos(e), e, 0.0, 0.0, ec)[2]


@settings(max_examples=200, deadline=None)
@given(st.floats(-math.pi + 1e-3, math.pi - 1e-3), st.floats(1e-3, 0.5))
def test_the_v1_heading_term_pays_less_for_every_larger_error_even_near_180_deg(e, step):
    worse = min(abs(e) + step, math.pi)
    assert heading_term(e, False) == pytest.approx(heading_v1(e), abs=1e-12)
    assert heading_term(worse, False) < heading_term(e, False)  # a gradient everywhere
    assert heading_term(e, True) == pytest.approx(heading_v0(e), abs=1e-12)


def test_the_v1_term_keeps_v0s_values_at_0_and_180_deg_and_only_v0_is_flat_at_180():
    for e in (0.0, math.pi):
        assert heading_term(e, False) == pytest.approx(heading_term(e, True), abs=1e-15)
    # the slope over the last degree before 180: v1's is 0.2 / pi per rad, v0's nearly zero
    d = math.radians(1.0)
    slope = lambda cos: (heading_term(math.pi - d, cos) - heading_term(math.pi, cos)) / d  # noqa: E731
    assert slope(False) == pytest.approx(0.5 * W_HEAD / math.pi, rel=1e-3)
    assert slope(True) < 0.02 * slope(False)  # 0.1 (1 - cos d) / d, about 0.05 d


@pytest.mark.parametrize("version", [0, 1])
def test_each_ids_steps_pay_its_heading_formula_of_the_reported_yaw_error(version):
    formula = heading_v1 if version == 1 else heading_v0
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", DeprecationWarning)  # gymnasium: v0 is out of date
        env = gym.make(f"quad_env/Circle-v{version}", profile="perturbed",
                       start_ranges={"yaw_deg": 180.0})
    rng = np.random.default_rng(0)
    seen = []
    for seed in range(4):
        env.reset(seed=seed)
        for _ in range(60):
            _, _, term, trunc, info = env.step(rng.uniform(-0.1, 0.1, 4).astype(np.float32))
            assert info["reward_heading"] == pytest.approx(formula(float(info["yaw_err"])),
                                                           abs=1e-9)
            seen.append(abs(float(info["yaw_err"])))
            if term or trunc:
                break
    assert max(seen) > math.radians(90)  # the starts drew large heading errors


def test_the_former_ids_are_registered_with_their_reward_and_the_scripts_name_the_current():
    assert VERSION == 1 and set(map(current, FORMER)) == set(ENVS)
    for old, kwargs in FORMER.items():
        assert gym.spec(old).kwargs == {**gym.spec(current(old)).kwargs, **kwargs}
        assert unknown_id(old) and current(old) in unknown_id(old)
        assert unknown_id(current(old)) is None
    r = subprocess.run([sys.executable, "train.py", "--algo", "ppo", "--env",
                        "quad_env/Hover-v0", "--n-timesteps", "10"],
                       cwd=ROOT, capture_output=True, text=True, timeout=120)
    assert r.returncode == 2 and "quad_env/Hover-v1" in r.stderr and "former" in r.stderr
