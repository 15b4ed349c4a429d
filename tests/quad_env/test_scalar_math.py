"""The compiled step's own scalar math against libm."""

import math

import numpy as np
from numba import njit

from quad_env.scalar_math import atan2


@njit  # compiled as the env step calls it
def _atan2_all(y, x, out):
    for i in range(y.shape[0]):
        out[i] = atan2(y[i], x[i])


def _ours(y, x):
    out = np.empty(len(y))
    _atan2_all(np.asarray(y, float), np.asarray(x, float), out)
    return out


def test_atan2_equals_libm_to_the_last_bits():
    rng = np.random.default_rng(0)
    ang = rng.uniform(-np.pi, np.pi, 200_000)
    scale = 10.0 ** rng.uniform(-200, 200, ang.size)  # any magnitude, not only unit vectors
    y, x = scale * np.sin(ang), scale * np.cos(ang)
    # axes, diagonals and the octant seams (tan(pi/8), tan(3 pi/8)) from both sides
    special = np.array([0.0, np.pi / 8, np.pi / 4, 3 * np.pi / 8, np.pi / 2])
    special = np.concatenate([special + d for d in (-1e-12, 0.0, 1e-12)])
    special = np.concatenate([special, special + np.pi / 2, -special, -special - np.pi / 2])
    y = np.concatenate([y, np.sin(special), [0.0, -0.0, 0.0, -0.0, 1.0, -1.0]])
    x = np.concatenate([x, np.cos(special), [1.0, 1.0, -1.0, -1.0, 0.0, 0.0]])
    want = np.array([math.atan2(a, b) for a, b in zip(y, x, strict=True)])
    got = _ours(y, x)
    err = np.abs(got - want)
    assert err.max() <= 4.5e-16, (err.max(), y[err.argmax()], x[err.argmax()])
    # exact where libm is: the axes, and the sign of zero (atan2(-0.0, 1) = -0.0)
    np.testing.assert_array_equal(got[-6:], [0.0, -0.0, np.pi, -np.pi, np.pi / 2, -np.pi / 2])
    assert math.copysign(1.0, got[-5]) == -1.0


def test_atan2_of_zero_vector_is_zero():
    assert _ours([0.0], [0.0])[0] == 0.0
