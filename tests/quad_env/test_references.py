import numpy as np
import pytest

from quad_env.tasks.reference import FLARE_SPEED, Circle, SetPoint, maneuver_reference
from quad_env.tasks.tasks import ManeuverTask


def _numeric_derivative_errors(ref, t_end, n=40001):
    t = np.linspace(0.0, t_end, n)
    s = ref.sample(t)
    dt = t[1] - t[0]
    pairs = [(s.pos, s.vel), (s.vel, s.acc), (s.acc, s.jerk), (s.yaw, s.yaw_rate),
             (s.yaw_rate, s.yaw_acc)]
    return [np.abs(np.gradient(a, dt, axis=0) - b)[2:-2].max() for a, b in pairs]


@pytest.mark.parametrize("ref, t_end", [(Circle(), 30.0), (maneuver_reference(), 31.0)])
def test_analytic_derivatives_match_finite_differences(ref, t_end):
    errs = _numeric_derivative_errors(ref, t_end)
    assert max(errs) < 1e-2, errs  # continuous through jerk: only O(dt^2) differences


def test_circle_reference_geometry():
    c = Circle()
    s = c.sample(np.array([0.0, 5.0, 20.0]))
    np.testing.assert_allclose(s.pos[0], [2.0, 0.0, 1.0])
    np.testing.assert_allclose(s.vel[0], 0.0, atol=1e-15)
    np.testing.assert_allclose(np.linalg.norm(s.vel[1:], axis=1), 0.5)
    np.testing.assert_allclose(np.linalg.norm(s.pos[1:, :2], axis=1), 2.0)
    # counter-clockwise, nose along the path
    heading = np.arctan2(s.vel[2, 1], s.vel[2, 0])
    assert np.cos(heading - s.yaw[2]) == pytest.approx(1.0)
    assert s.pos[2, 0] * s.vel[2, 1] - s.pos[2, 1] * s.vel[2, 0] > 0
    assert s.yaw_rate[2] == pytest.approx(0.25)


def test_maneuver_reference_waypoints_and_soft_touchdown():
    m = maneuver_reference()
    names = m.phase_names
    ends = {n: m.sample(np.array([m.starts[i + 1]])) for i, n in enumerate(names)}
    np.testing.assert_allclose(ends["takeoff"].pos[0], [0, 0, 1], atol=1e-12)
    np.testing.assert_allclose(ends["line_1"].pos[0], [5, 0, 1], atol=1e-12)
    np.testing.assert_allclose(ends["yaw"].yaw[0], np.pi / 2, atol=1e-12)
    np.testing.assert_allclose(ends["line_2"].pos[0], [5, 5, 1], atol=1e-12)
    np.testing.assert_allclose(ends["flare"].pos[0], [5, 5, 0], atol=1e-12)
    assert ends["flare"].vel[0, 2] == pytest.approx(-FLARE_SPEED)
    # the report's bound is 1 cm/s; the flare aims at a tenth of it (why: FLARE_SPEED)
    assert FLARE_SPEED <= 0.1 * ManeuverTask.touchdown_speed_max
    assert ManeuverTask.touchdown_speed_max == 0.01
    i1 = names.index("line_1")
    assert 5.0 / (m.starts[i1 + 1] - m.starts[i1]) == pytest.approx(1.0)  # average 1 m/s
    assert m.duration < 60.0


def test_set_point_is_constant():
    s = SetPoint().sample(np.linspace(0, 100, 7))
    np.testing.assert_allclose(s.pos, np.broadcast_to([0, 0, 1], (7, 3)))
    assert np.all(s.vel == 0) and np.all(s.yaw == 0)
