"""Scalar math for the compiled env step, where libm's version cost more than the rest around it.

`atan2`: the env step takes one per vehicle (the yaw error); glibc's took 9 % of the compiled step
in a perf profile (N = 4096, one core). This one is branch-free arithmetic that inlines into
the step. Accuracy: within 4.5e-16 rad of math.atan2 (tests/test_scalar_math.py), i.e. one
unit in the last place of pi.
"""

from __future__ import annotations

import math

from .compilation import inline

# tan(pi / 8): beyond it, atan(t) = pi/4 + atan((t - 1) / (t + 1)), which brings |u| below it
TAN_PI_8 = math.sqrt(2.0) - 1.0
# atan(u) = u + u z P(z), z = u^2, |u| <= tan(pi/8): P of degree 9, a least-squares fit at 50
# digits (mpmath) on 36 Chebyshev nodes of z in [0, tan(pi/8)^2]; degree 8 left 4e-15 relative,
# degree 9 is at the rounding of float64 (2.1e-16 relative).
ATAN_P = (-0.3333333333333325, 0.19999999999901275, -0.14285714266539506, 0.11111109662900268,
          -0.09090853344129342, 0.07691068361407245, -0.06649743882366685, 0.05737080629289906,
          -0.04485655846626989, 0.022780530526983894)


@inline
def atan2(y, x):
    """The angle of (x, y) in [-pi, pi], as math.atan2, for finite y, x (0 at the origin).

    Octant reduction (t = min/max of |x|, |y| in [0, 1]; past tan(pi/8) shifted by pi/4), then
    the polynomial, evaluated in Estrin's scheme (a dependency chain of 5 rather than 10), then
    the octant undone by selects. No branches.
    """
    ax, ay = abs(x), abs(y)
    lo, hi = min(ax, ay), max(ax, ay)
    big = lo > TAN_PI_8 * hi
    num = lo - hi if big else lo
    den = lo + hi if big else (hi if hi > 0.0 else 1.0)
    u = num / den
    z = u * u
    z2 = z * z
    z4 = z2 * z2
    c = ATAN_P
    p = ((c[0] + c[1] * z) + z2 * (c[2] + c[3] * z)
         + z4 * ((c[4] + c[5] * z) + z2 * (c[6] + c[7] * z)) + z4 * z4 * (c[8] + c[9] * z))
    r = (0.25 * math.pi if big else 0.0) + (u + u * z * p)
    r = 0.5 * math.pi - r if ay > ax else r
    r = math.pi - r if x < 0.0 else r
    return math.copysign(r, y)
