"""Analytic baselines: flatness is exact, the open-loop agent flies the nominal tasks, the feedback
agent survives the perturbations, and the report's numbers come out of the agent."""

import gymnasium as gym
import numpy as np
import pytest
from hypothesis import given, settings, strategies as st
from hypothesis.extra.numpy import arrays

from agents.baselines import FeedForwardAgent, FeedbackAgent
from agents.evaluation.episodes import run_episodes
from agents.baselines.flatness import cross, flat_inputs
from quad_env.envs.core import R_MAX
from quad_env import dynamics, vehicles
from quad_env.rotations import rotmat_to_quat
from quad_env.tasks.reference import Circle, RefSample, SetPoint

IDS = ["quad_env/Hover-v1", "quad_env/Circle-v1", "quad_env/Maneuver-v1"]


def agent(kind, vehicle="ae352"):
    # reference and period are (re)read from the env in run_episodes via bind()
    return {"ff": FeedForwardAgent, "fb": FeedbackAgent}[kind](
        SetPoint(), vehicles.get(vehicle), 0.02, lambda w: w)


def flat_state(ref, t, p):
    r = ref.sample(np.array([t]))
    f = flat_inputs(r, p)
    s = np.zeros((1, dynamics.STATE_DIM))
    s[0, 0:3], s[0, 3:6] = r.pos[0], r.vel[0]
    s[0, 6:10] = rotmat_to_quat(f.rot)[0]
    s[0, 10:13], s[0, 13:17] = f.omega_b[0], f.rotor_speed[0]
    return s, f


def test_exact_circle_open_loop_stays_on_the_circle_for_a_lap():
    """Constant bank and yaw rate with constant rotor speeds is an exact solution: one test of
    mixer, quaternion kinematics, the gyroscopic term and the thrust direction together."""
    p = vehicles.get("ae352")
    ref = Circle()
    t0 = ref.lead_in + 1.0
    s0, f = flat_state(ref, t0, p)
    lap = 2 * np.pi * ref.radius / ref.speed
    dt = 0.02
    n = int(np.ceil(lap / dt))
    cmds = np.broadcast_to(f.rotor_speed, (n, 1, 4)).copy()
    traj = dynamics.rollout(p, s0, cmds, dt, substeps=2)
    t = t0 + dt * np.arange(1, n + 1)
    err = np.linalg.norm(traj[1:, 0, 0:3] - ref.sample(t).pos, axis=1)
    assert lap > 25.0
    assert err.max() < 1e-6
    # the rotors really differ (gyroscopic torque and yaw drag balance), and the vehicle banks
    assert np.ptp(f.rotor_speed) > 0
    assert np.degrees(np.arccos(f.rot[0, 2, 2])) == pytest.approx(
        np.degrees(np.arctan(ref.speed**2 / ref.radius / p.gravity)), rel=1e-9)


def test_flat_inputs_recover_attitude_rates_and_yaw():
    ref = Circle()
    t = np.linspace(0.3, 12.0, 40)
    r = ref.sample(t)
    f = flat_inputs(r, vehicles.get("ae352"))
    yaw = np.arctan2(f.rot[:, 1, 0], f.rot[:, 0, 0])
    np.testing.assert_allclose(np.angle(np.exp(1j * (yaw - r.yaw))), 0.0, atol=1e-12)
    # body rates agree with a finite difference of the attitude
    h = 1e-5
    fp = flat_inputs(ref.sample(t + h), vehicles.get("ae352"))
    fm = flat_inputs(ref.sample(t - h), vehicles.get("ae352"))
    rdot = (fp.rot - fm.rot) / (2 * h)
    omega_hat = np.transpose(f.rot, (0, 2, 1)) @ rdot
    np.testing.assert_allclose(omega_hat[:, 2, 1], f.omega_b[:, 0], atol=1e-8)
    np.testing.assert_allclose(omega_hat[:, 0, 2], f.omega_b[:, 1], atol=1e-8)
    np.testing.assert_allclose(omega_hat[:, 1, 0], f.omega_b[:, 2], atol=1e-8)
    np.testing.assert_allclose((fp.omega_b - fm.omega_b) / (2 * h), f.domega_b, atol=1e-6)


def test_report_numbers_through_the_agent_on_ae352_paper():
    p = vehicles.get("ae352_paper")

    def steady(acc_z=0.0, speed=0.0, radius=2.0):
        z3 = np.zeros((1, 3))
        acc = np.array([[-speed**2 / radius, 0.0, acc_z]])
        r = RefSample(np.array([[radius, 0, 1.0]]), np.array([[0, speed, 0.0]]), acc, z3, z3,
                      np.zeros(1), np.zeros(1), np.zeros(1), np.zeros(1, dtype=int))
        return flat_inputs(r, p)

    assert steady().rotor_speed[0] == pytest.approx(804.649, abs=1e-3)
    assert steady(0.5).rotor_speed[0] == pytest.approx(824.90, abs=5e-3)
    assert steady(-0.5).rotor_speed[0] == pytest.approx(783.875, abs=5e-4)
    circ = steady(speed=0.5)
    assert circ.rotor_speed[0] == pytest.approx(804.68, abs=5e-3)
    assert np.degrees(np.arccos(circ.rot[0, 2, 2])) == pytest.approx(0.730, abs=5e-4)


@pytest.mark.parametrize("env_id", IDS)
def test_feedforward_alone_meets_every_nominal_task(env_id):
    res = run_episodes(agent("ff"), env_id, 1, seed=3)
    ep = res.episodes[0]
    assert ep["is_success"], ep
    assert ep["max_pos_err"] < 0.01
    if env_id.endswith("Maneuver-v1"):
        assert ep["has_touchdown"] and ep["touchdown_speed_final"] <= 0.01


def test_feedforward_on_the_paper_vehicle_and_its_real_motor_limit():
    ok = run_episodes(agent("ff", "ae352_paper"), IDS[2], 1, vehicle="ae352_paper")
    assert ok.episodes[0]["is_success"]
    # at the motor's real 7000 rpm the report's vehicle has thrust/weight 0.83: it never leaves
    # the ground, and the episode runs out on the pad
    p = vehicles.get("ae352_paper_7000rpm")
    assert p.thrust_to_weight < 1.0
    res = run_episodes(agent("ff", "ae352_paper_7000rpm"), IDS[2], 1,
                       vehicle="ae352_paper_7000rpm", log=True)
    ep = res.episodes[0]
    assert not ep["is_success"] and not ep["terminated"]
    assert np.max(res.logs[0].arrays()["pos_w"][:, 2]) == 0.0


@pytest.mark.parametrize("env_id", IDS[:2])
def test_perturbed_open_loop_fails_and_feedback_succeeds(env_id):
    ff = run_episodes(agent("ff"), env_id, 4, profile="perturbed", seed=100)
    fb = run_episodes(agent("fb"), env_id, 4, profile="perturbed", seed=100)
    assert ff.rate() == 0.0 and ff.mean("max_pos_err") > 1.0
    assert fb.rate() == 1.0 and fb.mean("pos_rmse") < 0.05


def test_perturbed_feedback_completes_the_maneuver():
    fb = run_episodes(agent("fb"), IDS[2], 4, profile="perturbed", seed=100)
    for ep in fb.episodes:
        assert ep["terminated"] and ep["has_touchdown"]  # landed, not timed out
        assert ep["touchdown_speed_final"] < 0.05 and ep["max_pos_err"] < 0.15


def test_predict_batched_equals_single_and_works_with_sb3_evaluate_policy():
    from stable_baselines3.common.evaluation import evaluate_policy

    env = gym.make(IDS[1])
    fb = FeedbackAgent.for_env(env)
    obs, _ = env.reset(seed=0)
    a1, s1 = fb.predict(obs)
    a4, s4 = fb.predict(np.stack([obs] * 4))
    np.testing.assert_array_equal(a4, np.stack([a1] * 4))
    assert a1.shape == (4,) and env.action_space.contains(a1)
    np.testing.assert_array_equal(s4[0], s1[0])
    from stable_baselines3.common.monitor import Monitor

    hover = Monitor(gym.make(IDS[0]))
    mean, _ = evaluate_policy(FeedForwardAgent.for_env(hover), hover, n_eval_episodes=1)
    assert mean > 0.9 * 6000 * R_MAX


def test_feedback_gains_follow_the_flight_plan():
    # 2.5 rad/s where position is judged, 2 rad/s for the flight plan that lands
    gains = {i: FeedbackAgent.for_env(gym.make(i)).w_pos for i in IDS}
    assert gains == {IDS[0]: 2.5, IDS[1]: 2.5, IDS[2]: 2.0}
    assert FeedbackAgent.for_env(gym.make(IDS[0])).t_flare is None
    # binding to another task re-picks the default and keeps a gain given explicitly
    fb = FeedbackAgent.for_env(gym.make(IDS[0]))
    fb.bind(gym.make(IDS[2]))
    assert fb.w_pos == 2.0 and fb.t_flare == 27.0
    fb = FeedbackAgent.for_env(gym.make(IDS[0]), w_pos=1.5)
    fb.bind(gym.make(IDS[2]))
    assert fb.w_pos == 1.5
    for bad in ({"landing_speed": 0.0}, {"w_land": float("nan")}, {"zeta_land": "2"}):
        (name, value), = bad.items()
        with pytest.raises(ValueError, match=f"{name} must be a finite number > 0, got {value!r}"):
            FeedbackAgent.for_env(gym.make(IDS[2]), **bad)


@pytest.mark.parametrize("speed", [0.0005, 0.001])
def test_the_feedback_landing_descends_at_its_own_speed_from_the_flare(speed):
    # the reference's flare starts 10 mm up at 27 s and descends at 1 mm/s; the agent's vertical
    # target descends from there at landing_speed, and the nominal vehicle rides it down
    env = gym.make(IDS[2])
    fb = FeedbackAgent.for_env(env, landing_speed=speed)
    ref = env.unwrapped.core.task.reference
    assert ref.sample(np.array([27.0])).pos[0, 2] == pytest.approx(0.010)
    res = run_episodes(fb, IDS[2], 1, log=True)
    ep, a = res.episodes[0], res.logs[0].arrays()
    assert ep["is_success"] and ep["terminated"]
    t_touch = a["t"][-1]
    assert t_touch == pytest.approx(27.0 + 0.010 / speed, abs=0.5)
    creep = (a["t"] > 29.0) & (a["t"] < t_touch - 1.0)
    np.testing.assert_allclose(a["vel_w"][creep, 2], -speed, rtol=0.05)
    assert ep["touchdown_speed_final"] == pytest.approx(speed, rel=0.1)


@settings(max_examples=50, deadline=None)
@given(arrays(np.float64, st.tuples(st.integers(1, 5), st.just(6)),
              elements=st.floats(-1e6, 1e6, allow_nan=False)))
def test_the_baselines_cross_product_is_numpys_to_the_bit(ab):
    a, b = ab[:, :3], ab[:, 3:]
    assert cross(a, b).tobytes() == np.cross(a, b).tobytes()
