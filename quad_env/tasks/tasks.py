"""The three performance goals as tasks: reference, start, flight volume, per-step checks and
the success definition (written once, here; envs report it as info["is_success"]).

Every check works on batches: arrays with a leading vehicle axis.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .reference import Circle, Reference, SetPoint, maneuver_reference

DEG = np.pi / 180.0


def wrap_angle(a: np.ndarray) -> np.ndarray:
    """Angle wrapped to [-pi, pi)."""
    return (a + np.pi) % (2.0 * np.pi) - np.pi


@dataclass
class StepView:
    """What a task's checks see at one step (arrays over vehicles)."""

    t: np.ndarray  # time after the step [s]
    pos: np.ndarray  # (N, 3)
    vel: np.ndarray  # (N, 3)
    yaw: np.ndarray  # (N,)
    tilt: np.ndarray  # angle between body z and world z [rad]
    ref_pos: np.ndarray
    ref_vel: np.ndarray
    ref_yaw: np.ndarray
    phase: np.ndarray  # (N,) int
    touchdown: np.ndarray  # (N,) vertical speed at a touchdown in this step, NaN if none


class Task:
    """Base task. Subclasses set the class attributes and `check`."""

    name = "task"
    duration_s = 10.0  # evaluation episode length [s]
    volume_lo = np.array([-6.0, -6.0, -0.5])  # flight volume [m]
    volume_hi = np.array([6.0, 6.0, 5.0])
    max_tilt = 60.0 * DEG  # beyond this the episode terminates (crash)
    hard_landing_speed = 0.5  # [m/s] a touchdown faster than this is a crash
    airborne_height = 0.2  # [m] above this a vehicle counts as having taken off
    preview_s: tuple[float, ...] = ()  # reference preview times in the observation [s]
    phase_obs = False  # observation has the phase one-hot and the next target
    start_on_ground = False
    # random start offsets at start_spread = 1 (uniform +/-): position [m], roll/pitch, yaw
    # [rad], body rates [rad/s], velocity [m/s]
    start_pos_spread = 0.2
    start_att_spread = 10.0 * DEG
    start_yaw_spread = 15.0 * DEG
    start_rate_spread = 0.3
    start_vel_spread = 0.2

    def __init__(self):
        self.reference: Reference = self.make_reference()

    def make_reference(self) -> Reference:
        raise NotImplementedError

    @property
    def n_phases(self) -> int:
        return len(self.reference.phase_names)

    def ground_contact_is_crash(self, view: StepView, was_airborne: np.ndarray) -> np.ndarray:
        """Touchdowns that end the episode as a crash (default: any)."""
        return ~np.isnan(view.touchdown)

    def new_checks(self, n: int) -> dict[str, np.ndarray]:
        """Per-vehicle accumulators for `check`."""
        return {"ok": np.ones(n, dtype=bool)}

    def check(self, view: StepView, acc: dict[str, np.ndarray], dt: float) -> None:
        """Update the accumulators with one step."""

    def success(self, acc: dict[str, np.ndarray], terminated: np.ndarray, landed: np.ndarray,
                t: np.ndarray) -> np.ndarray:
        """Success flags at episode end."""
        return acc["ok"] & ~terminated


class HoverTask(Task):
    """Goal 1: hold (0, 0, 1 m), yaw 0, for 120 s.

    Success: position error <= 0.10 m and |yaw| <= 5 deg at every step from t = 3 s to the end,
    no ground contact (any contact terminates the episode).
    """

    name = "hover"
    duration_s = 120.0
    settle_s = 3.0
    pos_tol = 0.10
    yaw_tol = 5.0 * DEG

    def make_reference(self):
        return SetPoint((0.0, 0.0, 1.0), 0.0)

    def check(self, view, acc, dt):
        scored = view.t >= self.settle_s - 1e-9
        err = np.linalg.norm(view.pos - view.ref_pos, axis=1)
        yaw_err = np.abs(wrap_angle(view.yaw - view.ref_yaw))
        acc["ok"] &= ~scored | ((err <= self.pos_tol) & (yaw_err <= self.yaw_tol))


class CircleTask(Task):
    """Goal 2: radius 2 m, altitude 1 m, 0.5 m/s counter-clockwise, nose along the path.

    65 s from rest at (2, 0, 1) facing +y: 5 s lead-in, then 60 s scored. Success over the scored
    time: radial error <= 0.10 m, altitude error <= 0.10 m, heading error <= 10 deg at every
    step, and mean speed within 0.5 +/- 0.05 m/s.
    """

    name = "circle"
    duration_s = 65.0
    lead_in_s = 5.0
    radius = 2.0
    speed = 0.5
    altitude = 1.0
    radial_tol = 0.10
    alt_tol = 0.10
    heading_tol = 10.0 * DEG
    speed_tol = 0.05
    preview_s = (0.5, 1.0)

    def make_reference(self):
        return Circle(self.radius, self.speed, self.altitude, (0.0, 0.0), self.lead_in_s)

    def new_checks(self, n):
        return {"ok": np.ones(n, dtype=bool), "speed_sum": np.zeros(n), "scored_steps": np.zeros(n)}

    def check(self, view, acc, dt):
        scored = view.t > self.lead_in_s + 1e-9
        radial = np.abs(np.linalg.norm(view.pos[:, :2], axis=1) - self.radius)
        alt = np.abs(view.pos[:, 2] - self.altitude)
        heading = np.abs(wrap_angle(view.yaw - view.ref_yaw))
        good = (radial <= self.radial_tol) & (alt <= self.alt_tol) & (heading <= self.heading_tol)
        acc["ok"] &= ~scored | good
        acc["speed_sum"] += np.where(scored, np.linalg.norm(view.vel[:, :2], axis=1), 0.0)
        acc["scored_steps"] += scored

    def success(self, acc, terminated, landed, t):
        mean_speed = acc["speed_sum"] / np.maximum(acc["scored_steps"], 1)
        speed_ok = (acc["scored_steps"] > 0) & (np.abs(mean_speed - self.speed) <= self.speed_tol)
        return acc["ok"] & ~terminated & speed_ok


class ManeuverTask(Task):
    """Goal 3: takeoff to 1 m, 5 m along +x, stop, yaw +90 deg, 5 m along +y, stop, land.

    Starts at rest on the ground at the origin, rotors stopped. Success: cross-track error
    <= 0.15 m on both lines; within 0.10 m of the stop point and slower than 0.05 m/s at the end
    of each stop; yaw 90 +/- 3 deg at the end of the turn's hold; touchdown within 0.10 m of
    (5, 5, 0) with vertical speed <= 0.01 m/s and tilt <= 5 deg; all within 60 s. A touchdown
    after having climbed above 0.2 m ends the episode (landed); faster than 0.5 m/s or tilted
    beyond 30 deg it is a crash.
    """

    name = "maneuver"
    duration_s = 60.0
    volume_lo = np.array([-3.0, -3.0, -0.5])
    volume_hi = np.array([8.0, 8.0, 5.0])
    start_on_ground = True
    preview_s = (0.5, 1.0)
    phase_obs = True
    line_tol = 0.15
    stop_tol = 0.10
    stop_speed = 0.05
    yaw_tol = 3.0 * DEG
    pad = np.array([5.0, 5.0, 0.0])
    pad_tol = 0.10
    touchdown_speed_max = 0.01
    touchdown_tilt_max = 5.0 * DEG
    crash_tilt = 30.0 * DEG

    def make_reference(self):
        return maneuver_reference()

    def _phase_index(self, name):
        return self.reference.phase_names.index(name)

    def ground_contact_is_crash(self, view, was_airborne):
        td = ~np.isnan(view.touchdown) & was_airborne
        return td & ((view.touchdown > self.hard_landing_speed) | (view.tilt > self.crash_tilt))

    def new_checks(self, n):
        return {"ok": np.ones(n, dtype=bool), "td_ok": np.zeros(n, dtype=bool)}

    def check(self, view, acc, dt):
        names = self.reference.phase_names
        ph = view.phase
        err = view.pos - view.ref_pos
        for line, axis in (("line_1", 1), ("line_2", 0)):  # cross-track axis of each line
            on = ph == names.index(line)
            cross = np.hypot(err[:, axis], err[:, 2])
            acc["ok"] &= ~on | (cross <= self.line_tol)
        starts = self.reference.starts
        for stop in ("stop_1", "stop_2"):
            k = names.index(stop)
            at_end = np.abs(view.t - starts[k + 1]) < 0.5 * dt
            ok = ((np.linalg.norm(err, axis=1) <= self.stop_tol)
                  & (np.linalg.norm(view.vel, axis=1) < self.stop_speed))
            acc["ok"] &= ~at_end | ok
        k = names.index("hold_2")
        at_end = np.abs(view.t - starts[k + 1]) < 0.5 * dt
        yaw_ok = np.abs(wrap_angle(view.yaw - 0.5 * np.pi)) <= self.yaw_tol
        acc["ok"] &= ~at_end | yaw_ok

    def landing_quality(self, view) -> tuple[np.ndarray, np.ndarray]:
        """(success flag, quality in [0, 1]) of touchdowns in this step."""
        dist = np.linalg.norm(view.pos[:, :2] - self.pad[:2], axis=1)
        speed = np.nan_to_num(view.touchdown, nan=np.inf)
        ok = ((dist <= self.pad_tol) & (speed <= self.touchdown_speed_max)
              & (view.tilt <= self.touchdown_tilt_max))
        quality = (np.exp(-np.maximum(speed - self.touchdown_speed_max, 0.0) / 0.05)
                   * np.exp(-dist / 0.2))
        return ok, np.where(np.isfinite(speed), quality, 0.0)

    def success(self, acc, terminated, landed, t):
        return acc["ok"] & acc["td_ok"] & landed & (t <= self.duration_s + 1e-9)


TASKS = {"hover": HoverTask, "circle": CircleTask, "maneuver": ManeuverTask}
