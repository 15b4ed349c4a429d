"""The three performance goals as tasks: reference, start, flight volume and, in words, the
per-step checks and the success definition. The checks themselves are compiled, written once in
`quad_env.tasks.checks`, from the constants each task packs here (`Task.constants()`); the envs
report the result as info["is_success"].
"""

from __future__ import annotations

import numpy as np

from . import checks as C
from .reference import Circle, Reference, SetPoint, maneuver_reference

DEG = np.pi / 180.0


class Task:
    """Base task. Subclasses set the class attributes and `_pack` their check constants."""

    name = "task"
    kind = -1  # quad_env.tasks.checks.HOVER, CIRCLE or MANEUVER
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

    def constants(self) -> np.ndarray:
        """The float64 vector `quad_env.tasks.checks` reads (indices C_*)."""
        c = np.zeros(C.C_DIM)
        c[C.C_KIND] = self.kind
        c[C.C_VOL_LO:C.C_VOL_LO + 3] = self.volume_lo
        c[C.C_VOL_HI:C.C_VOL_HI + 3] = self.volume_hi
        c[C.C_COS_MAX_TILT] = np.cos(self.max_tilt)
        c[C.C_HARD_LANDING] = self.hard_landing_speed
        c[C.C_AIRBORNE_H] = self.airborne_height
        c[C.C_ON_GROUND] = self.start_on_ground
        c[C.C_DURATION] = self.duration_s
        self._pack(c)
        return c

    def _pack(self, c: np.ndarray) -> None:
        """Write the task's own constants."""
        raise NotImplementedError


class HoverTask(Task):
    """Goal 1: hold (0, 0, 1 m), yaw 0, for 120 s.

    Success: position error <= 0.10 m and |yaw| <= 5 deg at every step from t = 3 s to the end,
    no ground contact (any contact terminates the episode).
    """

    name = "hover"
    kind = C.HOVER
    duration_s = 120.0
    settle_s = 3.0
    pos_tol = 0.10
    yaw_tol = 5.0 * DEG

    def make_reference(self):
        return SetPoint((0.0, 0.0, 1.0), 0.0)

    def _pack(self, c):
        c[C.C_SETTLE], c[C.C_POS_TOL], c[C.C_YAW_TOL] = self.settle_s, self.pos_tol, self.yaw_tol


class CircleTask(Task):
    """Goal 2: radius 2 m, altitude 1 m, 0.5 m/s counter-clockwise, nose along the path.

    65 s from rest at (2, 0, 1) facing +y: 5 s lead-in, then 60 s scored. Success over the scored
    time: radial error <= 0.10 m, altitude error <= 0.10 m, heading error <= 10 deg at every
    step, and mean speed within 0.5 +/- 0.05 m/s.
    """

    name = "circle"
    kind = C.CIRCLE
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

    def _pack(self, c):
        c[C.C_LEAD_IN], c[C.C_RADIUS], c[C.C_ALT] = self.lead_in_s, self.radius, self.altitude
        c[C.C_RADIAL_TOL], c[C.C_ALT_TOL] = self.radial_tol, self.alt_tol
        c[C.C_HEAD_TOL], c[C.C_SPEED], c[C.C_SPEED_TOL] = (self.heading_tol, self.speed,
                                                          self.speed_tol)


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
    kind = C.MANEUVER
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

    def _pack(self, c):
        ref, names = self.reference, self.reference.phase_names
        c[C.C_LINE_TOL], c[C.C_STOP_TOL], c[C.C_STOP_SPEED] = (self.line_tol, self.stop_tol,
                                                              self.stop_speed)
        c[C.C_TURN_YAW_TOL] = self.yaw_tol
        c[C.C_PAD:C.C_PAD + 3] = self.pad
        c[C.C_PAD_TOL], c[C.C_TD_SPEED_MAX] = self.pad_tol, self.touchdown_speed_max
        c[C.C_TD_TILT_MAX], c[C.C_CRASH_TILT] = self.touchdown_tilt_max, self.crash_tilt
        c[C.C_PH_LINE1], c[C.C_PH_LINE2] = names.index("line_1"), names.index("line_2")
        # the checks at the end of each stop and of the hold after the turn
        c[C.C_T_STOP1_END] = ref.starts[names.index("stop_1") + 1]
        c[C.C_T_STOP2_END] = ref.starts[names.index("stop_2") + 1]
        c[C.C_T_HOLD2_END] = ref.starts[names.index("hold_2") + 1]
        c[C.C_T_REF_LAND] = ref.starts[-1]  # the reference touches down


TASKS = {"hover": HoverTask, "circle": CircleTask, "maneuver": ManeuverTask}
