"""Mass properties of the AE352 airframe summed from its components (report sections III, IV.A).

Every body is a homogeneous solid; its principal axes are aligned with the body frame, so the
inertia tensor is diagonal. Body frame: x forward (rotor 4's arm), y left (rotor 1's arm), z up.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class Component:
    """A homogeneous body: mass [kg], centre [m] and inertia about its own centre [kg m^2]."""

    name: str
    mass: float
    centre: tuple[float, float, float]
    inertia_own: tuple[float, float, float]


def solid_cylinder(name: str, mass: float, radius: float, length: float, axis: int,
                   centre=(0.0, 0.0, 0.0)) -> Component:
    """A solid cylinder whose axis is body axis `axis` (0 = x, 1 = y, 2 = z)."""
    axial = 0.5 * mass * radius**2
    transverse = mass * (3.0 * radius**2 + length**2) / 12.0
    inertia = [transverse] * 3
    inertia[axis] = axial
    return Component(name, mass, tuple(centre), tuple(inertia))


def solid_box(name: str, mass: float, size_xyz: tuple[float, float, float],
              centre=(0.0, 0.0, 0.0)) -> Component:
    """A solid cuboid with edges `size_xyz` [m] along the body axes."""
    a, b, c = size_xyz
    inertia = (mass * (b**2 + c**2) / 12.0, mass * (a**2 + c**2) / 12.0,
               mass * (a**2 + b**2) / 12.0)
    return Component(name, mass, tuple(centre), inertia)


def ae352_components(arm_length: float = 0.15) -> list[Component]:
    """The report's parts: two crossed carbon tubes, four motors at the arm tips, the battery.

    Sources (report): tubes 0.3 m long, 0.03 m diameter, 0.05 kg each (III.A, IV.A); MT2216
    motors 75 g, solid cylinders 27.5 mm x 34 mm (III.B) at 0.15 m (IV.A), their centres taken
    in the arms' plane; Lumenier 3S 5200 mAh battery 152 x 48 x 25 mm, 392 g at the centre
    (III.C), long side along x as in the report's own battery inertia.
    """
    parts = [
        solid_cylinder("arm_x", 0.05, 0.015, 0.30, axis=0),
        solid_cylinder("arm_y", 0.05, 0.015, 0.30, axis=1),
        solid_box("battery", 0.392, (0.152, 0.048, 0.025)),
    ]
    for i, azimuth in enumerate((0.5 * np.pi, np.pi, 1.5 * np.pi, 2.0 * np.pi), start=1):
        centre = (arm_length * np.cos(azimuth), arm_length * np.sin(azimuth), 0.0)
        parts.append(solid_cylinder(f"motor_{i}", 0.075, 0.0275 / 2, 0.034, axis=2,
                                    centre=centre))
    return parts


def mass_properties(parts: list[Component]) -> tuple[float, np.ndarray, np.ndarray]:
    """Total mass [kg], centre of mass [m] and inertia about it (3x3) [kg m^2].

    Parallel-axis theorem: I = sum(I_own + m (|d|^2 E - d d^T)) with d from the centre of mass.
    """
    mass = sum(p.mass for p in parts)
    com = sum(p.mass * np.asarray(p.centre) for p in parts) / mass
    inertia = np.zeros((3, 3))
    for p in parts:
        d = np.asarray(p.centre) - com
        inertia += np.diag(p.inertia_own) + p.mass * (d @ d * np.eye(3) - np.outer(d, d))
    return float(mass), com, inertia
