"""Vehicle parameters: one frozen dataclass in SI units; derived values are properties."""

from __future__ import annotations

import dataclasses
import functools
from dataclasses import dataclass, field

import numpy as np

#: Rotor i sits at azimuth i * 90 deg counter-clockwise from body +x, at distance `arm_length`:
#: rotor 1 on +y (left), 2 on -x (back), 3 on -y (right), 4 on +x (front). Rotors 1 and 3 spin
#: clockwise seen from above (their reaction pushes the body counter-clockwise, +z), rotors 2 and
#: 4 counter-clockwise. This is the placement that makes the report's torque equations
#: tau_x = l k_t (w1^2 - w3^2), tau_y = l k_t (w2^2 - w4^2) true for r x F.
ROTOR_AZIMUTH = np.array([0.5, 1.0, 1.5, 2.0]) * np.pi  # [rad]
ROTOR_SPIN = np.array([-1.0, 1.0, -1.0, 1.0])  # +1 = counter-clockwise seen from above (+z)


@dataclass(frozen=True)
class VehicleParams:
    """A "+" quadrotor. Units SI; `sources` names where each value comes from.

    Attributes:
        name: preset name.
        mass: total mass [kg].
        arm_length: centre to rotor axis [m].
        inertia: principal moments (Ixx, Iyy, Izz) [kg m^2], body axes principal.
        k_thrust: rotor thrust coefficient, thrust = k_thrust omega^2 [N/(rad/s)^2].
        k_moment: rotor drag-torque coefficient, torque = k_moment omega^2 [N m/(rad/s)^2].
        omega_max: maximum rotor speed [rad/s].
        motor_tau: first-order motor time constant [s]; 0 = ideal motor.
        gravity: gravitational acceleration [m/s^2], acting along world -z.
        drag_linear: body-axis linear drag coefficients [N/(m/s)] (used when drag is on).
        drag_quadratic: body-axis quadratic drag coefficients [N/(m/s)^2].
        rotor_inertia: rotor + propeller inertia about the spin axis [kg m^2] (motor torque only).
        battery_energy_wh: battery energy [Wh].
        sources: field name -> source of the value.
    """

    name: str
    mass: float
    arm_length: float
    inertia: tuple[float, float, float]
    k_thrust: float
    k_moment: float
    omega_max: float
    motor_tau: float
    gravity: float = 9.81
    drag_linear: tuple[float, float, float] = (0.0, 0.0, 0.0)
    drag_quadratic: tuple[float, float, float] = (0.0, 0.0, 0.0)
    rotor_inertia: float = 0.0
    battery_energy_wh: float = 0.0
    sources: dict = field(default_factory=dict, compare=False, hash=False, repr=False)

    def __post_init__(self):
        for name in ("mass", "arm_length", "k_thrust", "k_moment", "omega_max", "gravity"):
            value = getattr(self, name)
            if not (np.isfinite(value) and value > 0):
                raise ValueError(f"VehicleParams.{name} must be finite and > 0, got {value!r}")
        if not (np.isfinite(self.motor_tau) and self.motor_tau >= 0):
            raise ValueError(f"VehicleParams.motor_tau must be >= 0 [s], got {self.motor_tau!r}")
        if len(self.inertia) != 3 or not all(np.isfinite(i) and i > 0 for i in self.inertia):
            raise ValueError(f"VehicleParams.inertia must be 3 positive moments, got "
                             f"{self.inertia!r}")

    # ---- derived values -------------------------------------------------------------------
    @property
    def weight(self) -> float:
        """m g [N]."""
        return self.mass * self.gravity

    @property
    def hover_rotor_speed(self) -> float:
        """Rotor speed at which four rotors carry the weight, sqrt(m g / (4 k_t)) [rad/s]."""
        return float(np.sqrt(self.weight / (4.0 * self.k_thrust)))

    def rotor_speed_for_thrust(self, thrust: float) -> float:
        """Equal rotor speed giving total thrust `thrust` [N] -> [rad/s]."""
        return float(np.sqrt(thrust / (4.0 * self.k_thrust)))

    @property
    def max_thrust(self) -> float:
        """Total thrust at omega_max [N]."""
        return 4.0 * self.k_thrust * self.omega_max**2

    @property
    def thrust_to_weight(self) -> float:
        """max_thrust / weight [-]; below 1 the vehicle cannot hover."""
        return self.max_thrust / self.weight

    @property
    def rotor_positions(self) -> np.ndarray:
        """(4, 3) rotor hub positions in the body frame [m]."""
        return self.arm_length * np.stack(
            [np.cos(ROTOR_AZIMUTH), np.sin(ROTOR_AZIMUTH), np.zeros(4)], axis=1).round(15)

    @property
    def mixer(self) -> np.ndarray:
        """(4, 4) matrix A with [T, tau_x, tau_y, tau_z] = A @ omega^2 (body frame)."""
        pos = self.rotor_positions
        k, b = self.k_thrust, self.k_moment
        return np.stack([
            np.full(4, k),
            k * pos[:, 1],           # tau_x = y F
            -k * pos[:, 0],          # tau_y = -x F
            -b * ROTOR_SPIN,         # reaction to the rotor's spin
        ])

    @functools.cached_property
    def mixer_inverse(self) -> np.ndarray:
        """(4, 4) inverse of `mixer`: omega^2 = mixer_inverse @ [T, tau_x, tau_y, tau_z].
        Computed once (a controller asks for it every step), read-only."""
        inv = np.linalg.inv(self.mixer)
        inv.setflags(write=False)
        return inv

    def replace(self, **changes) -> VehicleParams:
        """A copy with some fields changed (dataclasses.replace)."""
        return dataclasses.replace(self, **changes)
