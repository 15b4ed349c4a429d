"""Episodes to rerun (.rrd) recordings: a function for episode logs and a Gymnasium wrapper.

`write_rrd(log, path, ...)` writes one episode from its per-step arrays (the keys of
`EPISODE_KEYS`, as `EpisodeLog.arrays()` gives them; `RerunRecorder` and
`agents.evaluation.episodes` keep one per recorded episode) with its own
`rerun.RecordingStream` (never the global one), columnar (`send_columns`), so a 6000-step
episode takes a fraction of a second. Open a file with `rerun path/to/episode.rrd`.

Entities (world z-up, metres, the timelines `step` and `sim_time` [s]):

    /world/vehicle                 pose (Transform3D, quaternion xyzw as rerun wants)
    /world/vehicle/arms, /heading  the "+" airframe and a nose arrow (static, body frame)
    /world/vehicle/rotors          the four rotors, coloured blue (stopped) to red (omega_max)
    /world/trail                   the path flown so far (every TRAIL_EVERY steps)
    /world/reference, /waypoints, /pad   the task's reference path, phase end points, landing pad
    /errors/position, /errors/yaw_deg, /errors/pos_xyz   tracking errors [m, deg, m]
    /attitude/roll_deg, /pitch_deg, /yaw_deg
    /rotors/commanded, /rotors/actual   rotor speeds [rad/s] (4 series each)
    /thrust                        collective thrust [N]
    /reward/<term>                 reward components
    /energy_wh                     battery energy used [Wh]
    /phase                         the reference phase as text
"""

from __future__ import annotations

import uuid
from dataclasses import dataclass, field
from pathlib import Path

import gymnasium as gym
import numpy as np

from .. import energy
from ..dynamics.layout import OMEGA, POS, QUAT, ROTOR, VEL
from ..files import write_atomic
from ..extras import require
from ..rotations import quat_to_euler_zyx
from .layout import REWARD_KEYS

@dataclass
class EpisodeLog:
    """Per-step record of one episode (row k is the state after step k+1; row 0 the start)."""

    t: list = field(default_factory=list)
    pos_w: list = field(default_factory=list)
    vel_w: list = field(default_factory=list)
    quat_wxyz: list = field(default_factory=list)
    omega_b: list = field(default_factory=list)
    rotor_speed: list = field(default_factory=list)  # actual [rad/s]
    rotor_cmd: list = field(default_factory=list)  # commanded [rad/s] (NaN at row 0)
    pos_err: list = field(default_factory=list)
    yaw_err: list = field(default_factory=list)
    phase: list = field(default_factory=list)
    reward: dict = field(default_factory=lambda: {k: [] for k in REWARD_KEYS})

    def add(self, t, state, cmd, pos_err, yaw_err, phase, rewards):
        self.t.append(float(t))
        self.pos_w.append(state[POS].copy())
        self.vel_w.append(state[VEL].copy())
        self.quat_wxyz.append(state[QUAT].copy())
        self.omega_b.append(state[OMEGA].copy())
        self.rotor_speed.append(state[ROTOR].copy())
        self.rotor_cmd.append(np.asarray(cmd, dtype=float).copy())
        self.pos_err.append(float(pos_err))
        self.yaw_err.append(float(yaw_err))
        self.phase.append(int(phase))
        for k in REWARD_KEYS:
            self.reward[k].append(float(rewards[k]))

    def arrays(self) -> dict[str, np.ndarray]:
        out = {k: np.asarray(getattr(self, k)) for k in
               ("t", "pos_w", "vel_w", "quat_wxyz", "omega_b", "rotor_speed", "rotor_cmd",
                "pos_err", "yaw_err", "phase")}
        for k in REWARD_KEYS:
            out["reward_" + k] = np.asarray(self.reward[k])
        return out

    def add_start(self, t, state, reference):
        """Row 0: the start state (no command yet, error to the reference, no rewards)."""
        err = np.linalg.norm(state[POS] - reference.sample(np.array([t])).pos[0])
        self.add(t, state, np.full(4, np.nan), err, np.nan, 0, dict.fromkeys(REWARD_KEYS, 0.0))

    def __len__(self):
        return len(self.t)


EPISODE_KEYS = tuple(EpisodeLog().arrays())
TRAIL_EVERY = 5
ROTOR_COLOURS = ("1", "2", "3", "4")


def _speed_colours(w, w_max):
    """RGBA per rotor: blue at rest to red at omega_max."""
    x = np.clip(w / w_max, 0.0, 1.0)
    rgb = np.stack([255 * x, 60 + 0 * x, 255 * (1 - x)], axis=-1)
    return np.concatenate([rgb, np.full(x.shape + (1,), 255.0)], axis=-1).astype(np.uint8)


def blueprint():
    import rerun.blueprint as rrb

    return rrb.Blueprint(rrb.Horizontal(
        rrb.Spatial3DView(origin="/world", name="3D"),
        rrb.Vertical(
            rrb.TimeSeriesView(origin="/errors", name="tracking errors"),
            rrb.TimeSeriesView(origin="/rotors", name="rotor speeds [rad/s]"),
            rrb.TimeSeriesView(origin="/attitude", name="attitude [deg]"),
            rrb.TimeSeriesView(origin="/reward", name="reward terms"),
            rrb.Horizontal(rrb.TimeSeriesView(contents=["/thrust", "/energy_wh"],
                                              name="thrust [N], energy [Wh]"),
                           rrb.TextLogView(origin="/phase", name="phase")),
        ), column_shares=[3, 2]))


def log_scene(rec, params, reference, duration: float) -> None:
    """The static entities: world frame, airframe, reference path over `duration` [s],
    waypoints, landing pad, the names of the series."""
    import rerun as rr

    rec.log("world", rr.ViewCoordinates.RIGHT_HAND_Z_UP, static=True)
    arm = params.arm_length
    tips = params.rotor_positions
    rec.log("world/vehicle/arms", rr.LineStrips3D([[tips[0], tips[2]], [tips[1], tips[3]]],
                                                  colors=[200, 200, 200], radii=0.006),
            static=True)
    rec.log("world/vehicle/heading", rr.Arrows3D(origins=[[0, 0, 0]], vectors=[[arm, 0, 0]],
                                                 colors=[255, 200, 0]), static=True)
    ref = reference.sample(np.linspace(0.0, duration, 400))
    rec.log("world/reference", rr.LineStrips3D([ref.pos], colors=[0, 200, 0], radii=0.004),
            static=True)
    starts = getattr(reference, "starts", None)
    if starts is not None:
        ends = reference.sample(np.asarray(starts[1:]))
        rec.log("world/waypoints", rr.Points3D(ends.pos, radii=0.03, colors=[0, 160, 255],
                                               labels=list(reference.phase_names)), static=True)
        pad = ends.pos[-1] * np.array([1.0, 1.0, 0.0])
        rec.log("world/pad", rr.Boxes3D(centers=[pad], half_sizes=[[0.1, 0.1, 0.002]],
                                        colors=[255, 255, 255]), static=True)
    rec.log("rotors/commanded", rr.SeriesLines(names=[f"cmd {i}" for i in ROTOR_COLOURS]),
            static=True)
    rec.log("rotors/actual", rr.SeriesLines(names=[f"rotor {i}" for i in ROTOR_COLOURS]),
            static=True)
    rec.log("errors/pos_xyz", rr.SeriesLines(names=["x", "y", "z"]), static=True)


def log_state(rec, params, state: np.ndarray, pos_err: float, trail: np.ndarray) -> None:
    """One state (17 values) at the stream's current time: pose, rotor colours, trail, the
    position error and rotor speeds (the live view of `render_mode="human"`)."""
    import rerun as rr

    q = state[QUAT]
    rec.log("world/vehicle", rr.Transform3D(translation=state[POS],
                                            quaternion=rr.Quaternion(xyzw=q[[1, 2, 3, 0]])))
    rec.log("world/vehicle/rotors", rr.Points3D(
        params.rotor_positions, colors=_speed_colours(state[ROTOR], params.omega_max),
        radii=0.05))
    rec.log("world/trail", rr.LineStrips3D([trail[::TRAIL_EVERY]], colors=[255, 120, 0],
                                           radii=0.003))
    rec.log("errors/position", rr.Scalars(pos_err))
    rec.log("rotors/actual", rr.Scalars(state[ROTOR]))


def write_rrd(log: dict, path: str | Path, *, params, reference, task_name: str = "",
              recording_id: str | None = None) -> Path:
    """Write one episode (dict of per-step arrays, row 0 = the start) to `path`.

    The recording is built in memory and written by `quad_env.files.write_atomic` (rerun's own
    file sink, on a full disk, logged the error and then blocked the process in its flush): a
    write that fails raises `quad_env.files.WriteError` naming the path and the free space,
    and leaves no partial file."""
    import rerun as rr

    missing = [k for k in EPISODE_KEYS if k not in log]
    if missing:
        raise ValueError(f"episode log lacks {missing}")
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    rec = rr.RecordingStream("quad_env", recording_id=recording_id or str(uuid.uuid4()))
    memory = rec.memory_recording()
    rec.send_blueprint(blueprint(), make_active=False, make_default=True)
    n = len(log["t"])
    steps = np.arange(n)
    t = np.asarray(log["t"], dtype=float)
    times = [rr.TimeColumn("step", sequence=steps), rr.TimeColumn("sim_time", duration=t)]
    later = [rr.TimeColumn("step", sequence=steps[1:]),
             rr.TimeColumn("sim_time", duration=t[1:])]

    log_scene(rec, params, reference, max(t[-1], 1e-3))

    # per step
    pos = np.asarray(log["pos_w"], dtype=float)
    quat = np.asarray(log["quat_wxyz"], dtype=float)
    rec.send_columns("world/vehicle", indexes=times, columns=rr.Transform3D.columns(
        translation=pos, quaternion=quat[:, [1, 2, 3, 0]]))
    w = np.asarray(log["rotor_speed"], dtype=float)
    rec.send_columns("world/vehicle/rotors", indexes=times, columns=rr.Points3D.columns(
        positions=np.tile(params.rotor_positions, (n, 1)),
        colors=_speed_colours(w, params.omega_max).reshape(-1, 4),
        radii=np.full(4 * n, 0.05)).partition([4] * n))
    for k in range(0, n, TRAIL_EVERY):
        rec.set_time("step", sequence=int(k))
        rec.set_time("sim_time", duration=float(t[k]))
        rec.log("world/trail", rr.LineStrips3D([pos[:k + 1:TRAIL_EVERY]], colors=[255, 120, 0],
                                               radii=0.003))
    ref_now = reference.sample(t)
    scalars = {
        "errors/position": np.asarray(log["pos_err"], dtype=float),
        "errors/yaw_deg": np.degrees(np.asarray(log["yaw_err"], dtype=float)),
        "thrust": params.k_thrust * np.sum(w**2, axis=1),
        "energy_wh": np.concatenate([[0.0], np.cumsum(
            energy.electrical_power(params, w[1:]) * np.diff(t) / 3600.0)]),
    }
    euler = quat_to_euler_zyx(quat)  # (roll, pitch, yaw)
    for i, name in enumerate(("roll_deg", "pitch_deg", "yaw_deg")):
        scalars[f"attitude/{name}"] = np.degrees(euler[:, i])
    for name, values in scalars.items():
        first = 1 if name == "errors/yaw_deg" else 0  # no yaw error before the first step
        rec.send_columns(name, indexes=times if first == 0 else later,
                         columns=rr.Scalars.columns(scalars=values[first:]))
    rec.send_columns("errors/pos_xyz", indexes=times, columns=rr.Scalars.columns(
        scalars=(pos - ref_now.pos).reshape(-1)).partition([3] * n))
    rec.send_columns("rotors/actual", indexes=times, columns=rr.Scalars.columns(
        scalars=w.reshape(-1)).partition([4] * n))
    cmd = np.asarray(log["rotor_cmd"], dtype=float)[1:]
    rec.send_columns("rotors/commanded", indexes=later, columns=rr.Scalars.columns(
        scalars=cmd.reshape(-1)).partition([4] * (n - 1)))
    for k in REWARD_KEYS:
        rec.send_columns(f"reward/{k}", indexes=later, columns=rr.Scalars.columns(
            scalars=np.asarray(log["reward_" + k], dtype=float)[1:]))
    phase = np.asarray(log["phase"], dtype=int)
    change = np.flatnonzero(np.diff(phase, prepend=-1) != 0)
    names = reference.phase_names
    rec.send_columns("phase", indexes=[rr.TimeColumn("step", sequence=steps[change]),
                                       rr.TimeColumn("sim_time", duration=t[change])],
                     columns=rr.TextLog.columns(text=[f"{task_name}: {names[p]}"
                                                      for p in phase[change]]))
    rec.flush()
    data = memory.drain_as_bytes()
    rec.disconnect()
    write_atomic(path, data)
    return path


class RerunRecorder(gym.Wrapper):
    """Record every `every`-th episode of a single quad_env env to `folder/episode_<k>.rrd`.

    Works on any wrapper stack over `QuadEnv`. The recording stream is created per file and
    never kept, so the wrapper pickles (and unpickles into a recorder that goes on writing).
    """

    def __init__(self, env, folder: str | Path, every: int = 1, prefix: str = "episode"):
        require("rerun", "RerunRecorder")
        super().__init__(env)
        if every < 1:
            raise ValueError(f"every must be >= 1, got {every!r}")
        self.folder, self.every, self.prefix = Path(folder), int(every), prefix
        self.episode = -1
        self.log: EpisodeLog | None = None
        self.paths: list[Path] = []

    def _core(self):
        return self.env.unwrapped.core

    def _row(self, cmd, info):
        core = self._core()
        self.log.add(core.t[0], core.state[0], cmd, info["pos_err"], info["yaw_err"],
                     info["phase"], {k: info["reward_" + k] for k in REWARD_KEYS})

    def reset(self, **kwargs):
        self._flush()
        obs, info = self.env.reset(**kwargs)
        self.episode += 1
        self.log = EpisodeLog() if self.episode % self.every == 0 else None
        if self.log is not None:
            core = self._core()
            self.log.add_start(core.t[0], core.state[0], core.task.reference)
        return obs, info

    def step(self, action):
        cmd = None
        if self.log is not None:
            cmd = self._core().action_to_rotor_speed(np.asarray(action, np.float64).reshape(4))
        obs, reward, terminated, truncated, info = self.env.step(action)
        if self.log is not None:
            self._row(cmd, info)
            if terminated or truncated:
                self._flush()
        return obs, reward, terminated, truncated, info

    def _flush(self):
        if self.log is not None and len(self.log) > 1:
            core = self._core()
            path = self.folder / f"{self.prefix}_{self.episode:04d}.rrd"
            write_rrd(self.log.arrays(), path,
                      params=core.params, reference=core.task.reference,
                      task_name=core.task.name)
            self.paths.append(path)
        self.log = None

    def close(self):
        self._flush()
        super().close()
