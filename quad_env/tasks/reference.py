"""Task references as functions of time with analytic derivatives (position to snap, yaw to its
second derivative). One definition serves the envs (errors, observations, success) and the
analytic baselines (feed-forward by differential flatness).
"""

from __future__ import annotations

from dataclasses import dataclass, fields

import numpy as np


@dataclass
class RefSample:
    """Reference at times t (N,): pos/vel/acc/jerk/snap (N, 3) world [m, m/s, ...], yaw (N,)
    [rad] with yaw_rate, yaw_acc, and the phase index (N,) int."""

    pos: np.ndarray
    vel: np.ndarray
    acc: np.ndarray
    jerk: np.ndarray
    snap: np.ndarray
    yaw: np.ndarray
    yaw_rate: np.ndarray
    yaw_acc: np.ndarray
    phase: np.ndarray

    def take(self, rows) -> RefSample:
        """The samples at `rows` (an index or slice over the leading axis)."""
        return RefSample(*(getattr(self, f.name)[rows] for f in fields(self)))


class Reference:
    """Base: `sample(t)` for an array of times [s]."""

    phase_names: tuple[str, ...] = ("track",)
    duration: float = np.inf  # time after which the reference is constant [s]

    @property
    def start_span(self) -> float:
        """Random start times are drawn from [0, start_span): every state the reference
        visits (its duration, or lead-in plus one period for a periodic one) [s]."""
        return self.duration

    def sample(self, t: np.ndarray) -> RefSample:
        raise NotImplementedError

    def progress(self, t) -> np.ndarray:
        """The elapsed share of the phase at times t [s]: zero for a reference of one phase."""
        return np.zeros_like(np.atleast_1d(np.asarray(t, dtype=np.float64)))

    def phase_start(self, name: str) -> float | None:
        """When the phase `name` begins [s]; None for a reference without it."""
        return None


class SetPoint(Reference):
    """A constant position and yaw."""

    phase_names = ("hover",)

    def __init__(self, pos=(0.0, 0.0, 1.0), yaw: float = 0.0):
        self.pos = np.asarray(pos, dtype=np.float64)
        self.yaw = float(yaw)
        self.duration = 0.0

    def sample(self, t):
        t = np.atleast_1d(np.asarray(t, dtype=np.float64))
        n = t.shape[0]
        z3 = np.zeros((n, 3))
        return RefSample(np.broadcast_to(self.pos, (n, 3)).copy(), z3, z3.copy(), z3.copy(),
                         z3.copy(), np.full(n, self.yaw), np.zeros(n), np.zeros(n),
                         np.zeros(n, dtype=np.int64))


def smoothstep7(tau: np.ndarray) -> tuple[np.ndarray, ...]:
    """Septic 35 tau^4 - 84 tau^5 + 70 tau^6 - 20 tau^7 on [0, 1] (0 before, 1 after) and its
    derivatives with respect to tau, orders 0..3 (orders 1..3 vanish at both ends)."""
    x = np.clip(tau, 0.0, 1.0)
    inside = (tau > 0.0) & (tau < 1.0)
    x2 = x * x
    x3 = x2 * x
    s0 = x2 * x2 * (35 - 84 * x + 70 * x2 - 20 * x3)
    s1 = x3 * (140 - 420 * x + 420 * x2 - 140 * x3)
    s2 = x2 * (420 - 1680 * x + 2100 * x2 - 840 * x3)
    s3 = x * (840 - 5040 * x + 8400 * x2 - 4200 * x3)
    return s0, np.where(inside, s1, 0.0), np.where(inside, s2, 0.0), np.where(inside, s3, 0.0)


class Circle(Reference):
    """Counter-clockwise circle seen from above, nose along the path (yaw = angle + 90 deg).

    Starts at rest at (centre + (R, 0), z) facing +y; the speed rises smoothly to `speed` over
    `lead_in` seconds (septic in time, so acceleration, jerk and snap are continuous: the
    rotor speeds that fly it are continuous too, which open-loop control needs).
    """

    phase_names = ("lead_in", "circle")

    def __init__(self, radius=2.0, speed=0.5, altitude=1.0, centre=(0.0, 0.0), lead_in=5.0):
        self.radius, self.speed, self.altitude = float(radius), float(speed), float(altitude)
        self.centre = np.asarray(centre, dtype=np.float64)
        self.lead_in = float(lead_in)
        self.duration = np.inf

    @property
    def start_span(self) -> float:
        return self.lead_in + 2.0 * np.pi * self.radius / self.speed

    def angle_derivs(self, t):
        """theta and its first four time derivatives."""
        v0, r, tl = self.speed, self.radius, self.lead_in
        tau = t / tl
        x = np.clip(tau, 0.0, 1.0)
        integral = 7 * x**5 - 14 * x**6 + 10 * x**7 - 2.5 * x**8  # int_0^tau smoothstep7
        th0 = np.where(tau < 1.0, v0 * tl / r * integral, v0 / r * (0.5 * tl + t - tl))
        s0, s1, s2, s3 = smoothstep7(tau)
        th1 = v0 / r * s0
        th2 = v0 / (r * tl) * s1
        th3 = v0 / (r * tl**2) * s2
        th4 = v0 / (r * tl**3) * s3
        return th0, th1, th2, th3, th4

    def sample(self, t):
        t = np.atleast_1d(np.asarray(t, dtype=np.float64))
        th, t1, t2, t3, t4 = self.angle_derivs(t)
        c, s, r = np.cos(th), np.sin(th), self.radius
        n = t.shape[0]
        zero = np.zeros(n)

        def vec(x, y):
            return np.stack([r * x, r * y, zero], axis=1)

        pos = vec(c, s) + np.array([self.centre[0], self.centre[1], self.altitude])
        vel = vec(-s * t1, c * t1)
        acc = vec(-c * t1**2 - s * t2, -s * t1**2 + c * t2)
        jerk = vec(s * t1**3 - 3 * c * t1 * t2 - s * t3, -c * t1**3 - 3 * s * t1 * t2 + c * t3)
        snap = vec(c * t1**4 + 6 * s * t1**2 * t2 - 3 * c * t2**2 - 4 * c * t1 * t3 - s * t4,
                   s * t1**4 - 6 * c * t1**2 * t2 - 3 * s * t2**2 - 4 * s * t1 * t3 + c * t4)
        phase = (t >= self.lead_in).astype(np.int64)
        return RefSample(pos, vel, acc, jerk, snap, th + 0.5 * np.pi, t1, t2, phase)


@dataclass(frozen=True)
class Segment:
    """A smooth move from p0/yaw0 to p1/yaw1 over `duration` [s], or a hold when they are equal.

    Each coordinate is a degree-9 polynomial with zero acceleration, jerk and snap at both ends,
    so acceleration, jerk and snap (hence attitude, body rates, angular accelerations and the
    rotor speeds that fly it) are continuous across segments; the
    vertical speed is v0z at the start and v1z at the end (zero but for the landing flare).
    """

    name: str
    p0: tuple[float, float, float]
    p1: tuple[float, float, float]
    yaw0: float
    yaw1: float
    duration: float
    v0z: float = 0.0
    v1z: float = 0.0


DEGREE = 9


def _segment_coeffs(x0, x1, v0, v1, duration):
    """c0..c9 of x(t): x(0) = x0, v(0) = v0, x(T) = x1, v(T) = v1, acceleration, jerk and snap
    zero at both ends."""
    t = duration
    rows, rhs = [], [x1 - x0 - v0 * t, v1 - v0, 0.0, 0.0, 0.0]
    for order in range(5):
        rows.append([np.prod(np.arange(j - order + 1, j + 1)) * t ** (j - order)
                     for j in range(5, DEGREE + 1)])
    high = np.linalg.solve(np.array(rows, dtype=float), np.array(rhs))
    return np.array([x0, v0, 0.0, 0.0, 0.0, *high])


class PiecewisePolynomial(Reference):
    """Consecutive `Segment`s; constant after the last one (a landing keeps descending at its
    final vertical speed so that a late vehicle is still pressed gently onto the pad)."""

    def __init__(self, segments: list[Segment]):
        self.segments = segments
        self.phase_names = tuple(s.name for s in segments)
        self.starts = np.concatenate([[0.0], np.cumsum([s.duration for s in segments])])
        self.duration = float(self.starts[-1])
        # coeffs[k] is (4, DEGREE + 1): x, y, z, yaw polynomials of segment k in local time
        self.coeffs = np.array([
            [_segment_coeffs(s.p0[i], s.p1[i], s.v0z if i == 2 else 0.0,
                            s.v1z if i == 2 else 0.0, s.duration) for i in range(3)]
            + [_segment_coeffs(s.yaw0, s.yaw1, 0.0, 0.0, s.duration)]
            for s in segments])

    def phase_of(self, t):
        return np.clip(np.searchsorted(self.starts, t, side="right") - 1, 0, len(self.segments) - 1)

    def phase_start(self, name: str) -> float | None:
        if name not in self.phase_names:
            return None
        return float(self.starts[self.phase_names.index(name)])

    def progress(self, t) -> np.ndarray:
        """The elapsed share of the phase at time t [s], 0 at its start to 1 at its end (1 after
        the last one)."""
        t = np.atleast_1d(np.asarray(t, dtype=np.float64))
        k = self.phase_of(t)
        return np.clip((t - self.starts[k]) / (self.starts[k + 1] - self.starts[k]), 0.0, 1.0)

    def sample(self, t):
        t = np.atleast_1d(np.asarray(t, dtype=np.float64))
        k = self.phase_of(t)
        local = np.clip(t - self.starts[k], 0.0, None)
        seg_len = self.starts[k + 1] - self.starts[k]
        after = t > self.duration
        tl = np.minimum(local, seg_len)
        c = self.coeffs[k]  # (N, 4, DEGREE + 1)
        derivs = []
        for order in range(5):
            powers = np.zeros((t.shape[0], DEGREE + 1))
            for j in range(order, DEGREE + 1):
                fact = np.prod(np.arange(j - order + 1, j + 1)) if order else 1.0
                powers[:, j] = fact * tl ** (j - order)
            derivs.append(np.einsum("nij,nj->ni", c, powers))
        pos, vel, acc, jerk, snap = (d[:, :3].copy() for d in derivs)
        # beyond the end: continue at the final vertical speed (zero for a hold)
        vz_end = vel[:, 2].copy()
        pos[:, 2] += np.where(after, vz_end * (t - self.duration), 0.0)
        return RefSample(pos, vel, acc, jerk, snap, derivs[0][:, 3], derivs[1][:, 3],
                         derivs[2][:, 3], k.astype(np.int64))


#: Touchdown target speed of the landing flare [m/s] (goal: <= 0.01 m/s, report II.C.3).
#: A tenth of the bound, not half of it: a vehicle touches down at the first moment its height
#: reaches zero, which is more likely while its vertical velocity fluctuates downwards, so the
#: touchdown speeds are the fluctuation (std s) weighted by speed, about v p(v) around the
#: mean descent speed. With the perturbed profile's noise, s = 0.57 cm/s for the feedback
#: baseline in the last 2 s: that predicts 61 % of touchdowns within 1 cm/s at a 4 mm/s flare
#: and 75 % at 1 mm/s; measured on 150 episodes (seeds 0-149): 55 % and 74 %.
FLARE_SPEED = 0.001
FLARE_HEIGHT = 0.01  # [m] where the flare's constant slow descent begins (10 s above it)


def maneuver_reference(line_length: float = 5.0, altitude: float = 1.0) -> PiecewisePolynomial:
    """Performance goal 3: spin-up, takeoff to 1 m, 5 m along +x, stop, yaw +90 deg, 5 m along
    +y, stop, descend with a flare that reaches the ground at FLARE_SPEED.

    Lines take 5 s (average 1 m/s, peak 2.46 m/s); total 37.0 s.
    """
    a, d = altitude, line_length
    half = 0.5 * np.pi
    flare_time = FLARE_HEIGHT / FLARE_SPEED
    return PiecewisePolynomial([
        Segment("spin_up", (0, 0, 0), (0, 0, 0), 0.0, 0.0, 1.0),
        Segment("takeoff", (0, 0, 0), (0, 0, a), 0.0, 0.0, 3.0),
        Segment("hold_1", (0, 0, a), (0, 0, a), 0.0, 0.0, 1.0),
        Segment("line_1", (0, 0, a), (d, 0, a), 0.0, 0.0, 5.0),
        Segment("stop_1", (d, 0, a), (d, 0, a), 0.0, 0.0, 2.0),
        Segment("yaw", (d, 0, a), (d, 0, a), 0.0, half, 3.0),
        Segment("hold_2", (d, 0, a), (d, 0, a), half, half, 1.0),
        Segment("line_2", (d, 0, a), (d, d, a), half, half, 5.0),
        Segment("stop_2", (d, d, a), (d, d, a), half, half, 2.0),
        Segment("descend", (d, d, a), (d, d, FLARE_HEIGHT), half, half, 4.0, v1z=-FLARE_SPEED),
        Segment("flare", (d, d, FLARE_HEIGHT), (d, d, 0.0), half, half, flare_time,
                v0z=-FLARE_SPEED, v1z=-FLARE_SPEED),
    ])
