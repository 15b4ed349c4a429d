"""Named vehicle presets. See docs/physics.md for why each differs from the report."""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

from . import mt2216
from .components import ae352_components, mass_properties
from .params import VehicleParams

REPORT = "AE352 report"

# Report section IV.C / its code: b = 0.5 R^3 rho C_d 0.00354838 (the last factor is unexplained).
PAPER_PROP_RADIUS = 0.1397  # [m], 11 in / 2 (report III.D)
PAPER_AIR_DENSITY = 1.293  # [kg/m^3] (report's code)
PAPER_DRAG_COEFF = 0.25  # [-] (report's code)
PAPER_K_MOMENT = 0.5 * PAPER_PROP_RADIUS**3 * PAPER_AIR_DENSITY * PAPER_DRAG_COEFF * 0.00354838

BATTERY_WH = 3 * 3.6 * 5.2  # 56.16 Wh exactly as the report computes (III.C)

# Body drag (not in the report): quadratic c = 1/2 rho C_d A per body axis with C_d = 1 (bluff
# body) and the projected areas of the arms, battery and motors; linear rotor drag of the order
# measured on quadrotors of this size. Only used when drag is switched on.
_RHO = 1.225  # ISA sea level [kg/m^3]
_AREA_X = 0.30 * 0.03 + 0.048 * 0.025 + 2 * 0.0275 * 0.034  # seen along x [m^2]
_AREA_Y = 0.30 * 0.03 + 0.152 * 0.025 + 2 * 0.0275 * 0.034  # seen along y [m^2]
_AREA_Z = 2 * 0.30 * 0.03 - 0.03**2 + 0.152 * 0.048 + 4 * np.pi * 0.01375**2  # seen along z
DRAG_QUADRATIC = tuple(0.5 * _RHO * 1.0 * a for a in (_AREA_X, _AREA_Y, _AREA_Z))
DRAG_LINEAR = (0.05, 0.05, 0.02)

# 11x3.7 CF propeller (about 13 g, as a thin rod of 0.279 m) plus the motor's rotating bell
# (about 30 g at 13.75 mm): an estimate, used only to report motor torque during spin-up.
ROTOR_INERTIA = 0.013 * 0.2794**2 / 12.0 + 0.030 * 0.01375**2


# What both airframes share: the report's arm and gravity, our drag and rotor estimates, the
# report's battery.
SHARED = dict(arm_length=0.15, gravity=9.81, drag_linear=DRAG_LINEAR, drag_quadratic=DRAG_QUADRATIC,
              rotor_inertia=ROTOR_INERTIA, battery_energy_wh=BATTERY_WH)
SHARED_SOURCES = {
    "arm_length": f"{REPORT} IV.A (0.15 m)",
    "gravity": f"{REPORT} code (9.81)",
    "rotor_inertia": "estimate: 13 g 11x3.7 prop as a thin rod + 30 g motor bell",
    "battery_energy_wh": f"{REPORT} III.C (3 x 3.6 V x 5.2 Ah)",
}


def ae352_paper() -> VehicleParams:
    """The report's numbers verbatim. omega_max is not in the report: see `sources`."""
    hover = np.sqrt(0.792 * 9.81 / (4 * 3.0e-6))
    return VehicleParams(
        name="ae352_paper",
        mass=0.792,
        inertia=(0.00914, 0.00982, 0.00348),
        k_thrust=3.0e-6,
        k_moment=PAPER_K_MOMENT,
        omega_max=float(np.sqrt(2.0) * hover),
        motor_tau=0.0,
        **SHARED,
        sources={
            **SHARED_SOURCES,
            "mass": f"{REPORT} IV.A (0.792 kg)",
            "inertia": f"{REPORT} IV.A final moments (inconsistent: Izz < Ixx, see docs)",
            "k_thrust": f"{REPORT} code (3e-6; contradicts its thrust table, see docs)",
            "k_moment": f"{REPORT} code: 0.5 R^3 rho C_d 0.00354838",
            "omega_max": "not in the report: set so thrust/weight = 2 (the real motor limit, "
                         "733 rad/s, cannot carry this preset: see ae352_paper_7000rpm)",
            "motor_tau": "report treats rotor speeds as instantly set",
            "drag": "not in the report; same estimate as ae352",
        },
    )


def ae352_paper_7000rpm() -> VehicleParams:
    """`ae352_paper` with the motor's real limit (7000 rpm with the 11x3.7 prop) applied."""
    base = ae352_paper()
    return base.replace(
        name="ae352_paper_7000rpm",
        omega_max=mt2216.max_rotor_speed(),
        sources={**base.sources, "omega_max": f"{REPORT} III.B table, 11x3.7 100 % row"},
    )


def ae352() -> VehicleParams:
    """The same airframe made self-consistent from the report's own component data."""
    mass, _, inertia = mass_properties(ae352_components(0.15))
    return VehicleParams(
        name="ae352",
        mass=mass,
        inertia=tuple(float(v) for v in np.diag(inertia)),
        k_thrust=mt2216.thrust_coefficient(),
        k_moment=mt2216.moment_coefficient(),
        omega_max=mt2216.max_rotor_speed(),
        motor_tau=0.05,
        **SHARED,
        sources={
            **SHARED_SOURCES,
            "mass": "sum of the report's components (III, IV.A): tubes, motors, battery",
            "inertia": "computed from the same components (quad_env.vehicles.components)",
            "k_thrust": "least-squares fit to the report's MT2216 11x3.7 rows at 11.1 V",
            "k_moment": "fit of tau = eta P / omega to the same rows, eta = "
                        f"{mt2216.MOTOR_EFFICIENCY}",
            "omega_max": f"{REPORT} III.B table, 11x3.7 100 % row (7000 rpm)",
            "motor_tau": "assumed 50 ms: typical of 2216-size motors with 11 in props "
                         "(the report gives none)",
            "drag": "estimate: projected areas, C_d = 1; linear rotor drag assumed",
        },
    )


PRESETS: dict[str, Callable[[], VehicleParams]] = {
    "ae352": ae352,
    "ae352_paper": ae352_paper,
    "ae352_paper_7000rpm": ae352_paper_7000rpm,
}
DEFAULT = "ae352"
