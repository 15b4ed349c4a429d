"""Robustness profiles: what differs between the simulated world and the nominal model."""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass


@dataclass(frozen=True)
class Profile:
    """Magnitudes of each perturbation; zero turns it off. All drawn from the env's np_random.

    Attributes:
        mass, inertia, k_thrust, k_moment, motor_tau: relative parameter mismatch, each drawn
            per episode uniformly in [1 - x, 1 + x] (inertia: each axis on its own).
        wind_mean_n: mean horizontal wind force per episode, magnitude uniform in [0, x] [N],
            direction uniform.
        gust_std_n: std of the gust force per axis [N], an Ornstein-Uhlenbeck process with
            correlation time `gust_tau_s` [s].
        obs_noise_pos, obs_noise_vel, obs_noise_rate: Gaussian observation noise std
            [m, m/s, rad/s].
        actuator_noise: relative Gaussian noise on each rotor command [-].
        action_delay_steps: control steps between an action and the motors receiving it.
        drag: apply body drag in the dynamics.
        start_spread: scale of the random start offset (1 = the task's stated spread).
    """

    mass: float = 0.0
    inertia: float = 0.0
    k_thrust: float = 0.0
    k_moment: float = 0.0
    motor_tau: float = 0.0
    wind_mean_n: float = 0.0
    gust_std_n: float = 0.0
    gust_tau_s: float = 1.0
    obs_noise_pos: float = 0.0
    obs_noise_vel: float = 0.0
    obs_noise_rate: float = 0.0
    actuator_noise: float = 0.0
    action_delay_steps: int = 0
    drag: bool = False
    start_spread: float = 0.0

    @property
    def randomizes_params(self) -> bool:
        return any((self.mass, self.inertia, self.k_thrust, self.k_moment, self.motor_tau))

    @property
    def is_deterministic(self) -> bool:
        """No random draw changes an episode (no noise, mismatch, wind or start offsets): every
        seed gives the same episode (with the default start time)."""
        return not (self.randomizes_params or self.per_step_noise or self.wind_mean_n
                    or self.start_spread)

    @property
    def per_step_noise(self) -> bool:
        return any((self.gust_std_n, self.obs_noise_pos, self.obs_noise_vel, self.obs_noise_rate,
                    self.actuator_noise))


PROFILES = {
    "nominal": Profile(),
    "perturbed": Profile(mass=0.10, inertia=0.10, k_thrust=0.05, k_moment=0.10, motor_tau=0.20,
                         wind_mean_n=0.15, gust_std_n=0.05, gust_tau_s=1.0, obs_noise_pos=0.005,
                         obs_noise_vel=0.01, obs_noise_rate=0.01, actuator_noise=0.01,
                         action_delay_steps=0, drag=True, start_spread=1.0),
}


# relative mismatch: a factor drawn in [1 - x, 1 + x] must stay positive
RELATIVE = ("mass", "inertia", "k_thrust", "k_moment", "motor_tau")
MAX_DELAY_STEPS = 1000


def _check_field(name: str, value, kind: type):
    """One Profile field checked: its type, finite and >= 0, and the field's own range."""
    where = f"profile field {name}"
    if kind is bool:
        if not isinstance(value, bool):
            raise TypeError(f"{where} must be True or False, got {value!r}")
        return value
    integer = kind is int
    if isinstance(value, bool) or not isinstance(value, (int,) if integer else (int, float)):
        raise TypeError(f"{where} must be {'an integer' if integer else 'a number'}, got "
                        f"{value!r} ({type(value).__name__})")
    if not math.isfinite(value) or value < 0:
        raise ValueError(f"{where} must be finite and >= 0, got {value!r}")
    if name in RELATIVE and value >= 1.0:
        raise ValueError(f"{where} is a relative mismatch (factors in [1 - x, 1 + x]) and must "
                         f"be < 1, got {value!r}")
    if name == "gust_tau_s" and value <= 0:
        raise ValueError(f"{where} is a correlation time [s] and must be > 0, got {value!r}")
    if name == "action_delay_steps" and value > MAX_DELAY_STEPS:
        raise ValueError(f"{where} must be <= {MAX_DELAY_STEPS}, got {value!r}")
    return value


def resolve(profile: str | Profile, overrides: dict | None = None) -> Profile:
    """A profile by name (or as given) with some fields overridden, every field checked."""
    if isinstance(profile, str):
        if profile not in PROFILES:
            raise ValueError(f"unknown profile {profile!r}; expected one of {sorted(PROFILES)}")
        profile = PROFILES[profile]
    if not isinstance(profile, Profile):
        raise TypeError(f"profile must be a name or a Profile, got {type(profile).__name__}")
    if overrides is not None and not isinstance(overrides, dict):
        raise TypeError(f"profile_overrides must be a dict of Profile fields, got "
                        f"{type(overrides).__name__}")
    fields = {f.name: f for f in dataclasses.fields(Profile)}
    if overrides:
        bad = sorted(set(overrides) - set(fields), key=str)
        if bad:
            raise ValueError(f"unknown profile field(s) {bad}; expected some of {sorted(fields)}")
        profile = dataclasses.replace(profile, **overrides)
    kinds = {"bool": bool, "int": int, "float": float}
    for name, f in fields.items():
        _check_field(name, getattr(profile, name), kinds[f.type])
    return profile
