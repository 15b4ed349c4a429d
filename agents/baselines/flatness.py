"""Differential flatness of the quadrotor (Mellinger and Kumar 2011), batched over samples.

From a reference (position with derivatives up to snap, yaw up to its second derivative) to
the attitude, body rates, body angular accelerations, collective thrust and body torques that
fly it exactly under the nominal model (`quad_env/dynamics/kernels.py`, no drag, no wind):

    thrust vector  F = m (a + g e_z),  z_b = F / |F|,  T = |F|
    heading        x_b = normalize(y_c x z_b) with y_c = (-sin yaw, cos yaw, 0), y_b = z_b x x_b
                   (the ZYX yaw of x_b is then exactly the reference yaw; Mellinger's x_c form
                   gives ZXY yaw instead)
    rates          [omega_b]x = R^T R',   [omega_b']x = R^T R'' - [omega_b]x^2
    torques        tau_b = J omega_b' + omega_b x (J omega_b)      (Euler's equation)

R', R'' are exact: every unit vector's derivatives follow from those of the vector it
normalises (`_unit`), which come from jerk, snap and the yaw derivatives.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from quad_env.tasks.reference import RefSample
from quad_env.vehicles.params import VehicleParams


@dataclass
class FlatInputs:
    """Per sample: R_wb (N, 3, 3), omega_b, domega_b (N, 3) [rad/s, rad/s^2], thrust (N,) [N],
    torque_b (N, 3) [N m], and the rotor speeds that produce them (N, 4) [rad/s]."""

    rot: np.ndarray
    omega_b: np.ndarray
    domega_b: np.ndarray
    thrust: np.ndarray
    torque_b: np.ndarray
    rotor_speed: np.ndarray


def _unit(v, dv, ddv):
    """n = v / |v| and its first two time derivatives (rows are samples)."""
    s = np.linalg.norm(v, axis=1, keepdims=True)
    n = v / s
    ds = np.sum(n * dv, axis=1, keepdims=True)
    dn = (dv - n * ds) / s
    dds = np.sum(dn * dv + n * ddv, axis=1, keepdims=True)
    ddn = (ddv - dds * n - 2.0 * ds * dn) / s
    return n, dn, ddn, s[:, 0]


def cross(a, b):
    """a x b, batched (N, 3): np.cross's own arithmetic without its axis handling, which is
    most of its time on a few rows (the feedback agent's step)."""
    a0, a1, a2 = a[:, 0], a[:, 1], a[:, 2]
    b0, b1, b2 = b[:, 0], b[:, 1], b[:, 2]
    return np.stack([a1 * b2 - a2 * b1, a2 * b0 - a0 * b2, a0 * b1 - a1 * b0], axis=1)


def vee(m):
    """The vector of each skew-symmetric part: (m - m^T) / 2 = [v]x, batched (N, 3, 3)."""
    return np.stack([m[:, 2, 1] - m[:, 1, 2], m[:, 0, 2] - m[:, 2, 0],
                     m[:, 1, 0] - m[:, 0, 1]], axis=1) * 0.5


def rotor_speeds_for(params: VehicleParams, thrust, torque_b) -> np.ndarray:
    """Rotor speeds [rad/s] for collective thrust and body torques through the inverse mixer,
    squares clipped to [0, omega_max^2] (a request beyond the motors is the nearest it can do)."""
    wrench = np.concatenate([np.asarray(thrust)[:, None], torque_b], axis=1)
    w2 = wrench @ params.mixer_inverse.T
    return np.sqrt(np.clip(w2, 0.0, params.omega_max**2))


def flat_inputs(ref: RefSample, params: VehicleParams) -> FlatInputs:
    """The exact inputs that fly `ref` (see the module docstring)."""
    m, g = params.mass, params.gravity
    f = m * (ref.acc + np.array([0.0, 0.0, g]))
    df, ddf = m * ref.jerk, m * ref.snap
    zb, dzb, ddzb, thrust = _unit(f, df, ddf)
    c, s = np.cos(ref.yaw), np.sin(ref.yaw)
    r1, r2 = ref.yaw_rate[:, None], ref.yaw_acc[:, None]
    zero = np.zeros_like(c)
    yc = np.stack([-s, c, zero], axis=1)
    xc = np.stack([c, s, zero], axis=1)
    dyc = -r1 * xc
    ddyc = -r2 * xc - r1**2 * yc
    u = cross(yc, zb)
    du = cross(dyc, zb) + cross(yc, dzb)
    ddu = cross(ddyc, zb) + 2.0 * cross(dyc, dzb) + cross(yc, ddzb)
    xb, dxb, ddxb, _ = _unit(u, du, ddu)
    yb = cross(zb, xb)
    dyb = cross(dzb, xb) + cross(zb, dxb)
    ddyb = cross(ddzb, xb) + 2.0 * cross(dzb, dxb) + cross(zb, ddxb)
    rot = np.stack([xb, yb, zb], axis=2)
    drot = np.stack([dxb, dyb, dzb], axis=2)
    ddrot = np.stack([ddxb, ddyb, ddzb], axis=2)
    rt = np.transpose(rot, (0, 2, 1))
    omega_hat = rt @ drot
    omega = vee(omega_hat)
    domega = vee(rt @ ddrot - omega_hat @ omega_hat)
    inertia = np.asarray(params.inertia)
    torque = domega * inertia + cross(omega, omega * inertia)
    return FlatInputs(rot, omega, domega, thrust, torque, rotor_speeds_for(params, thrust, torque))
