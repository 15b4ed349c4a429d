import numpy as np
import pytest

from quad_env import energy, vehicles
from quad_env.vehicles import mt2216


def test_power_table_is_reproduced_and_extrapolated():
    np.testing.assert_allclose(energy.electrical_power_per_rotor(mt2216.THRUST_N), mt2216.POWER_W)
    assert energy.electrical_power_per_rotor(0.0) == 0.0
    t50 = mt2216.THRUST_N[0]
    assert energy.electrical_power_per_rotor(t50 / 4) == pytest.approx(mt2216.POWER_W[0] / 8)
    low = energy.electrical_power_per_rotor(np.linspace(0, 8, 200))
    assert np.all(np.diff(low) > 0)  # monotonic and continuous through the table's ends


def test_hover_endurance_exceeds_the_report_claim():
    """Report ER3: 'hover time of over 35 minutes' (xcopterCalc)."""
    p = vehicles.get("ae352")
    assert energy.hover_endurance_min(p) == pytest.approx(56.5, abs=0.1)
    assert energy.hover_endurance_min(p, usable_fraction=0.8) > 35.0


def test_energy_integral():
    p = vehicles.get("ae352")
    w = np.full((121, 1, 4), p.hover_rotor_speed)
    used = energy.energy_used_wh(p, w, 1.0)  # 120 s of hover
    assert used[0] == pytest.approx(energy.hover_power(p) * 120 / 3600)


def test_motor_torque_includes_spin_up():
    p = vehicles.get("ae352")
    w = np.array([400.0])
    assert energy.motor_torque(p, w, 0.0)[0] == pytest.approx(p.k_moment * 400**2)
    assert energy.motor_torque(p, w, 1000.0)[0] > energy.motor_torque(p, w, 0.0)[0]
