"""Rendering: rgb_array frames (single and vector env), RecordVideo's mp4, human mode headless."""

import warnings

import gymnasium as gym
import numpy as np
import pytest

import quad_env
from quad_env.envs.rendering import Camera, speed_colour


def _frames(env_id, steps, **kw):
    env = gym.make(env_id, render_mode="rgb_array", **kw)
    env.reset(seed=0)
    out = [env.render()]
    for _ in range(steps):
        env.step(np.full(4, 0.02, np.float32))
        out.append(env.render())
    return out


@pytest.mark.parametrize("env_id", list(quad_env.ENVS))
def test_rgb_array_frames_show_the_vehicle_moving(env_id):
    frames = _frames(env_id, 60)
    f0, f1 = frames[0], frames[-1]
    assert f0.shape == (480, 640, 3) and f0.dtype == np.uint8
    assert f0.std() > 10  # a scene, not a blank
    changed = np.any(f0 != f1, axis=2)
    assert 0.001 < changed.mean() < 0.2  # the vehicle, trail and text moved; the scene stayed


def test_render_size_is_configurable_and_checked():
    env = gym.make("quad_env/Hover-v1", render_mode="rgb_array", render_size=(320, 200))
    env.reset(seed=0)
    assert env.render().shape == (200, 320, 3)
    with pytest.raises(ValueError, match="render_size"):
        gym.make("quad_env/Hover-v1", render_mode="rgb_array", render_size=(10, 10))


def test_unknown_render_mode_names_the_offered_ones():
    with pytest.raises(ValueError, match=r"'rgb_array', 'human'"):
        gym.make("quad_env/Hover-v1", render_mode="ascii")
    env = gym.make("quad_env/Hover-v1")
    assert env.metadata["render_modes"] == ["rgb_array", "human"]
    assert env.metadata["render_fps"] == 50
    assert gym.make("quad_env/Hover-v1", control_hz=25).metadata["render_fps"] == 25


def test_the_vehicle_is_drawn_where_the_camera_projects_it():
    """The pixel under the vehicle's projected centre changes when the vehicle is there."""
    env = gym.make("quad_env/Hover-v1", render_mode="rgb_array").unwrapped
    env.reset(seed=0)
    with_vehicle = env.render()
    view = env._view
    cam = view.renderer.cam
    (u, v), _ = cam.project(env.core.state[0, 0:3])
    u, v = int(u / 2), int(v / 2)  # the camera works on the 2x canvas
    env.core.state[0, 0:3] = (3.0, 3.0, 0.5)  # move it away
    without = env.render()
    patch = (slice(v - 3, v + 4), slice(u - 3, u + 4))
    assert np.abs(with_vehicle[patch].astype(int) - without[patch]).max() > 40


def test_camera_projects_its_target_to_the_image_centre():
    cam = Camera((1.0, 2.0, 0.5), 5.0, (640, 480))
    uv, depth = cam.project(np.array([1.0, 2.0, 0.5]))
    np.testing.assert_allclose(uv, (320, 240), atol=1e-9)
    assert depth == pytest.approx(5.0)
    (u_hi, v_hi), _ = cam.project(np.array([1.0, 2.0, 1.5]))
    assert v_hi < 240  # z up is up in the image


def test_rotor_colours_blue_at_rest_green_at_hover_red_at_max():
    assert speed_colour(0.0, 380.0, 730.0) == (40, 90, 230)
    assert speed_colour(380.0, 380.0, 730.0) == (40, 175, 90)
    assert speed_colour(730.0, 380.0, 730.0) == (230, 50, 40)


def test_vector_env_renders_the_chosen_sub_envs():
    venv = gym.make_vec("quad_env/Circle-v1", num_envs=4, render_mode="rgb_array",
                        render_envs=[0, 3])
    venv.reset(seed=0)
    venv.step(np.zeros((4, 4), np.float32))
    frames = venv.render()
    assert isinstance(frames, tuple) and len(frames) == 2
    assert all(f.shape == (480, 640, 3) for f in frames)
    with pytest.raises(ValueError, match="render_envs"):
        gym.make_vec("quad_env/Circle-v1", num_envs=4, render_mode="rgb_array", render_envs=[7])
    with pytest.raises(ValueError, match="'rgb_array'"):
        gym.make_vec("quad_env/Circle-v1", num_envs=4, render_mode="human")


@pytest.mark.extra("video")
def test_record_video_writes_a_playable_mp4(tmp_path):
    import imageio_ffmpeg
    from gymnasium.wrappers import RecordVideo

    env = RecordVideo(gym.make("quad_env/Hover-v1", render_mode="rgb_array",
                               max_episode_steps=40), str(tmp_path / "video"),
                      disable_logger=True)
    env.reset(seed=0)
    done = False
    while not done:
        _, _, te, tr, _ = env.step(np.full(4, 0.01, np.float32))
        done = te or tr
    env.close()
    (path,) = (tmp_path / "video").glob("*.mp4")
    reader = imageio_ffmpeg.read_frames(str(path))
    meta = next(reader)
    frames = [np.frombuffer(f, np.uint8) for f in reader]
    assert meta["size"] == (640, 480) and meta["fps"] == 50
    # the reset's frame and one per step (ffmpeg's decoder may repeat the last one)
    assert 41 <= len(frames) <= 42
    assert frames[0].size == 640 * 480 * 3 and np.any(frames[0] != frames[-1])


def test_a_missing_extra_is_named_before_anything_is_built(monkeypatch, tmp_path):
    from quad_env import extras
    from quad_env.envs.recording import RerunRecorder

    monkeypatch.setattr(extras, "installed", lambda module: module != "rerun")
    with pytest.raises(ImportError, match=r"render_mode='human' needs rerun.*quad_env\[rerun\]"):
        gym.make("quad_env/Hover-v1", render_mode="human")
    with pytest.raises(ImportError, match=r"RerunRecorder needs rerun.*quad_env\[rerun\]"):
        RerunRecorder(gym.make("quad_env/Hover-v1"), tmp_path)
    monkeypatch.setattr(extras, "installed", lambda module: module != "stable_baselines3")
    with pytest.raises(ImportError, match=r"SB3VecEnv needs stable_baselines3.*quad_env\[train\]"):
        from quad_env.envs import SB3VecEnv  # noqa: F401


@pytest.mark.extra("rerun")
def test_human_mode_without_a_display_warns_once_and_runs_on(monkeypatch):
    monkeypatch.delenv("DISPLAY", raising=False)
    monkeypatch.delenv("WAYLAND_DISPLAY", raising=False)
    env = gym.make("quad_env/Hover-v1", render_mode="human")
    with warnings.catch_warnings(record=True) as rec:
        warnings.simplefilter("always")
        env.reset(seed=0)
        for _ in range(10):
            obs, *_ = env.step(np.zeros(4, np.float32))
        env.reset(seed=1)
        assert env.render() is None
    msgs = [str(w.message) for w in rec if "render_mode='human'" in str(w.message)]
    assert len(msgs) == 1 and "no display" in msgs[0]
    assert np.all(np.isfinite(obs))
