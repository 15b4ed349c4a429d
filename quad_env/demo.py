"""Short demo: the presets' physics summary and a 120 s hover flown through rotor speeds.

Run: python -m quad_env.demo
"""

from __future__ import annotations

import time

import numpy as np

from . import dynamics, energy, vehicles

RPM = 60.0 / (2.0 * np.pi)


def main() -> None:
    print(f"{'preset':<22}{'mass kg':>8}{'hover rad/s':>12}{'hover rpm':>10}{'T/W':>6}"
          f"{'Ixx,Iyy,Izz [1e-3 kg m^2]':>28}{'hover W':>9}{'endur. min':>11}")
    for name in vehicles.names():
        p = vehicles.get(name)
        inertia = ", ".join(f"{1e3 * i:.2f}" for i in p.inertia)
        print(f"{name:<22}{p.mass:>8.3f}{p.hover_rotor_speed:>12.3f}"
              f"{p.hover_rotor_speed * RPM:>10.0f}{p.thrust_to_weight:>6.2f}{inertia:>28}"
              f"{energy.hover_power(p):>9.1f}{energy.hover_endurance_min(p):>11.1f}")
    print("\nPerformance goal 1: hover at 1 m for 120 s at constant hover rotor speed, dt = 0.01 s")
    for name in ("ae352", "ae352_paper"):
        p = vehicles.get(name)
        for integrator in ("rk4", "report"):
            t0 = time.perf_counter()
            traj = dynamics.rollout(p, dynamics.hover_state(p),
                                    np.full((12_000, 1, 4), p.hover_rotor_speed), 0.01,
                                    integrator=integrator)
            wall = time.perf_counter() - t0
            drift = np.abs(traj[:, 0, :3] - traj[0, 0, :3]).max()
            used = energy.energy_used_wh(p, traj[:, :, 13:], 0.01)[0]
            print(f"  {name:<12} {integrator:<7} max position drift {drift:.2e} m, "
                  f"energy {used:.2f} Wh of {p.battery_energy_wh:.2f}, wall {wall * 1e3:.0f} ms")
    p = vehicles.get("ae352_paper_7000rpm")
    print(f"\nae352_paper with the motor's real 7000 rpm limit: max thrust {p.max_thrust:.2f} N "
          f"< weight {p.weight:.2f} N, so the report's own k_t cannot hover (docs/physics.md E1).")


if __name__ == "__main__":
    main()
