"""Attitude conversions. Quaternions are (w, x, y, z), unit, rotating body vectors into the world.

Euler angles are ZYX (yaw psi, pitch theta, roll phi) with R = Rz(psi) Ry(theta) Rx(phi), as the
AE352 report names it (section IV.B). The numpy functions take a leading batch axis; the compiled
dynamics and env step use the scalar `rotmat_rows` (inlined per vehicle).
"""

from __future__ import annotations

import math

import numpy as np
from .compilation import inline, jit


@inline
def rotmat_rows(qw, qx, qy, qz):
    """R(q) (body to world) as 9 values, row-major; q need not be unit (it is normalised).

    The one formula: the compiled dynamics and env step call it per vehicle (inlined)."""
    s = 2.0 / (qw * qw + qx * qx + qy * qy + qz * qz)
    return (1.0 - s * (qy * qy + qz * qz), s * (qx * qy - qw * qz), s * (qx * qz + qw * qy),
            s * (qx * qy + qw * qz), 1.0 - s * (qx * qx + qz * qz), s * (qy * qz - qw * qx),
            s * (qx * qz - qw * qy), s * (qy * qz + qw * qx), 1.0 - s * (qx * qx + qy * qy))


@jit
def _quat_to_rotmat_batch(q, out):
    for i in range(q.shape[0]):
        r = rotmat_rows(q[i, 0], q[i, 1], q[i, 2], q[i, 3])
        for k in range(9):
            out[i, k // 3, k % 3] = r[k]


def quat_to_rotmat(quat_wxyz: np.ndarray) -> np.ndarray:
    """(N, 4) quaternions wxyz -> (N, 3, 3) rotation matrices (body to world)."""
    q = np.ascontiguousarray(np.atleast_2d(quat_wxyz), dtype=np.float64)
    out = np.empty((q.shape[0], 3, 3))
    _quat_to_rotmat_batch(q, out)
    return out


def rotmat_to_quat(rotmat: np.ndarray) -> np.ndarray:
    """(N, 3, 3) rotation matrices -> (N, 4) unit quaternions wxyz with w >= 0 (Shepperd)."""
    r = np.asarray(rotmat, dtype=np.float64).reshape(-1, 3, 3)
    tr = np.trace(r, axis1=1, axis2=2)
    # Shepperd's method: pick the largest of 4 candidate pivots for numerical safety.
    cand = np.stack([tr, r[:, 0, 0], r[:, 1, 1], r[:, 2, 2]], axis=1)
    k = np.argmax(cand, axis=1)
    q = np.empty((r.shape[0], 4))
    for idx in range(r.shape[0]):
        m = r[idx]
        if k[idx] == 0:
            s = 2.0 * np.sqrt(1.0 + tr[idx])
            q[idx] = [0.25 * s, (m[2, 1] - m[1, 2]) / s, (m[0, 2] - m[2, 0]) / s,
                      (m[1, 0] - m[0, 1]) / s]
        elif k[idx] == 1:
            s = 2.0 * np.sqrt(1.0 + m[0, 0] - m[1, 1] - m[2, 2])
            q[idx] = [(m[2, 1] - m[1, 2]) / s, 0.25 * s, (m[0, 1] + m[1, 0]) / s,
                      (m[0, 2] + m[2, 0]) / s]
        elif k[idx] == 2:
            s = 2.0 * np.sqrt(1.0 + m[1, 1] - m[0, 0] - m[2, 2])
            q[idx] = [(m[0, 2] - m[2, 0]) / s, (m[0, 1] + m[1, 0]) / s, 0.25 * s,
                      (m[1, 2] + m[2, 1]) / s]
        else:
            s = 2.0 * np.sqrt(1.0 + m[2, 2] - m[0, 0] - m[1, 1])
            q[idx] = [(m[1, 0] - m[0, 1]) / s, (m[0, 2] + m[2, 0]) / s,
                      (m[1, 2] + m[2, 1]) / s, 0.25 * s]
    q *= np.where(q[:, :1] < 0, -1.0, 1.0)
    return q / np.linalg.norm(q, axis=1, keepdims=True)


@inline
def euler_zyx_to_quat_scalar(roll, pitch, yaw):
    """ZYX Euler angles [rad] -> quaternion (w, x, y, z) of R = Rz(yaw) Ry(pitch) Rx(roll)."""
    cr, sr = math.cos(0.5 * roll), math.sin(0.5 * roll)
    cp, sp = math.cos(0.5 * pitch), math.sin(0.5 * pitch)
    cy, sy = math.cos(0.5 * yaw), math.sin(0.5 * yaw)
    return (cy * cp * cr + sy * sp * sr, cy * cp * sr - sy * sp * cr,
            cy * sp * cr + sy * cp * sr, sy * cp * cr - cy * sp * sr)


@jit
def _euler_to_quat_batch(roll, pitch, yaw, out):
    for i in range(out.shape[0]):
        out[i, 0], out[i, 1], out[i, 2], out[i, 3] = euler_zyx_to_quat_scalar(roll[i], pitch[i],
                                                                              yaw[i])


def euler_zyx_to_quat(roll: np.ndarray, pitch: np.ndarray, yaw: np.ndarray) -> np.ndarray:
    """ZYX Euler angles [rad] -> (N, 4) quaternion wxyz of R = Rz(yaw) Ry(pitch) Rx(roll)."""
    roll, pitch, yaw = np.broadcast_arrays(*(np.atleast_1d(np.asarray(a, dtype=np.float64))
                                             for a in (roll, pitch, yaw)))
    out = np.empty(roll.shape + (4,))
    flat = out.reshape(-1, 4)
    _euler_to_quat_batch(roll.ravel(), pitch.ravel(), yaw.ravel(), flat)
    return flat.reshape(out.shape)


def quat_to_euler_zyx(quat_wxyz: np.ndarray) -> np.ndarray:
    """(N, 4) quaternion wxyz -> (N, 3) ZYX Euler angles (roll, pitch, yaw) [rad].

    Pitch is clipped to [-pi/2, pi/2] (the ZYX singularity at |pitch| = 90 deg).
    """
    q = np.atleast_2d(np.asarray(quat_wxyz, dtype=np.float64))
    w, x, y, z = q[:, 0], q[:, 1], q[:, 2], q[:, 3]
    roll = np.arctan2(2 * (w * x + y * z), 1 - 2 * (x * x + y * y))
    pitch = np.arcsin(np.clip(2 * (w * y - z * x), -1.0, 1.0))
    yaw = np.arctan2(2 * (w * z + x * y), 1 - 2 * (y * y + z * z))
    return np.stack([roll, pitch, yaw], axis=-1)


def euler_zyx_to_rotmat(roll, pitch, yaw) -> np.ndarray:
    """R = Rz(yaw) Ry(pitch) Rx(roll) as explicit matrix products (the report's definition)."""
    roll, pitch, yaw = (np.atleast_1d(np.asarray(a, dtype=np.float64)) for a in (roll, pitch, yaw))
    out = []
    for r, p, y in zip(roll, pitch, yaw, strict=True):
        rx = np.array([[1, 0, 0], [0, np.cos(r), -np.sin(r)], [0, np.sin(r), np.cos(r)]])
        ry = np.array([[np.cos(p), 0, np.sin(p)], [0, 1, 0], [-np.sin(p), 0, np.cos(p)]])
        rz = np.array([[np.cos(y), -np.sin(y), 0], [np.sin(y), np.cos(y), 0], [0, 0, 1]])
        out.append(rz @ ry @ rx)
    return np.array(out)


