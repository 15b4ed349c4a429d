"""Robustness profiles: what differs between the simulated world and the nominal model."""

from __future__ import annotations

import dataclasses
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


def resolve(profile: str | Profile, overrides: dict | None = None) -> Profile:
    """A profile by name (or as given) with some fields overridden."""
    if isinstance(profile, str):
        if profile not in PROFILES:
            raise ValueError(f"unknown profile {profile!r}; expected one of {sorted(PROFILES)}")
        profile = PROFILES[profile]
    if not isinstance(profile, Profile):
        raise TypeError(f"profile must be a name or a Profile, got {type(profile).__name__}")
    if overrides:
        fields = {f.name for f in dataclasses.fields(Profile)}
        bad = sorted(set(overrides) - fields)
        if bad:
            raise ValueError(f"unknown profile field(s) {bad}; expected some of {sorted(fields)}")
        profile = dataclasses.replace(profile, **overrides)
    for f in dataclasses.fields(profile):
        v = getattr(profile, f.name)
        if isinstance(v, (int, float)) and not isinstance(v, bool) and v < 0:
            raise ValueError(f"profile field {f.name} must be >= 0, got {v!r}")
    return profile
