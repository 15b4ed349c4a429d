import numpy as np

from quad_env.rotations import (euler_zyx_to_quat, euler_zyx_to_rotmat, quat_to_euler_zyx,
                                quat_to_rotmat, rotmat_to_quat)


def _angles(n=200, seed=0):
    rng = np.random.default_rng(seed)
    return (rng.uniform(-np.pi, np.pi, n), rng.uniform(-1.5, 1.5, n), rng.uniform(-np.pi, np.pi, n))


def test_quaternion_matches_zyx_matrix_product():
    roll, pitch, yaw = _angles()
    np.testing.assert_allclose(quat_to_rotmat(euler_zyx_to_quat(roll, pitch, yaw)),
                               euler_zyx_to_rotmat(roll, pitch, yaw), atol=1e-14)


def test_round_trips():
    roll, pitch, yaw = _angles(seed=1)
    q = euler_zyx_to_quat(roll, pitch, yaw)
    np.testing.assert_allclose(quat_to_euler_zyx(q), np.stack([roll, pitch, yaw], 1), atol=1e-9)
    q2 = rotmat_to_quat(quat_to_rotmat(q))
    np.testing.assert_allclose(np.abs(np.sum(q * q2, axis=1)), 1.0, atol=1e-12)


def test_rotation_matrices_are_proper():
    r = quat_to_rotmat(euler_zyx_to_quat(*_angles(seed=2)))
    np.testing.assert_allclose(np.einsum("nij,nkj->nik", r, r), np.broadcast_to(np.eye(3), r.shape),
                               atol=1e-14)
    np.testing.assert_allclose(np.linalg.det(r), 1.0, atol=1e-13)


def test_positive_yaw_turns_x_towards_y():
    r = quat_to_rotmat(euler_zyx_to_quat(0.0, 0.0, np.pi / 2))[0]
    np.testing.assert_allclose(r @ [1, 0, 0], [0, 1, 0], atol=1e-15)
