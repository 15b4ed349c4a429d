"""Presets: the report's table, the self-consistent preset, and registry behaviour."""

import numpy as np
import pytest

from quad_env import vehicles
from quad_env.vehicles import mt2216
from quad_env.vehicles.components import ae352_components, mass_properties


def test_names_and_unknown_preset():
    assert vehicles.names() == sorted(vehicles.names())
    assert {"ae352", "ae352_paper"} <= set(vehicles.names())
    with pytest.raises(ValueError, match=r"'nope'.*ae352"):
        vehicles.get("nope")


def test_default_preset_is_ae352():
    assert vehicles.get().name == "ae352"


def test_every_field_has_a_source():
    for name in vehicles.names():
        p = vehicles.get(name)
        for field in ("mass", "inertia", "k_thrust", "k_moment", "omega_max", "motor_tau"):
            assert p.sources.get(field), (name, field)


def test_paper_preset_reproduces_the_report_table():
    p = vehicles.get("ae352_paper")
    assert p.k_moment == pytest.approx(1.564e-6, rel=1e-3)
    assert p.hover_rotor_speed == pytest.approx(804.649, abs=1e-3)
    climb = p.rotor_speed_for_thrust(p.mass * (p.gravity + 0.5))
    sink = p.rotor_speed_for_thrust(p.mass * (p.gravity - 0.5))
    assert climb == pytest.approx(824.90, abs=5e-3)
    assert sink == pytest.approx(783.875, abs=5e-4)
    bank = np.arctan(0.5**2 / (p.gravity * 2.0))
    assert np.degrees(bank) == pytest.approx(0.730, abs=5e-4)
    assert p.rotor_speed_for_thrust(p.weight / np.cos(bank)) == pytest.approx(804.6817, abs=1e-3)


def test_ae352_is_built_from_components():
    p = vehicles.get("ae352")
    mass, com, inertia = mass_properties(ae352_components())
    assert mass == pytest.approx(0.792, abs=1e-12)  # the report's total, now derived
    np.testing.assert_allclose(com, 0.0, atol=1e-15)
    np.testing.assert_allclose(np.diag(inertia), p.inertia)
    np.testing.assert_allclose(inertia - np.diag(np.diag(inertia)), 0.0, atol=1e-15)
    # thrust fit reproduces the table within 6 %
    pred = p.k_thrust * mt2216.OMEGA_RAD_S**2
    assert np.abs(pred / mt2216.THRUST_N - 1).max() < 0.06
    assert p.omega_max == pytest.approx(7000 * 2 * np.pi / 60)
    assert 2.0 < p.thrust_to_weight < 5.0
    assert 0.005 < p.k_moment / p.k_thrust < 0.03  # typical propeller torque/thrust ratio [m]


def test_mixer_inverse_round_trip():
    for name in vehicles.names():
        p = vehicles.get(name)
        w2 = np.array([1.0, 2.0, 3.0, 4.0]) * 1e4
        np.testing.assert_allclose(p.mixer_inverse @ (p.mixer @ w2), w2, rtol=1e-10)
    p = vehicles.get("ae352")
    assert p.mixer_inverse is p.mixer_inverse and not p.mixer_inverse.flags.writeable  # once
    heavier = p.replace(k_thrust=2 * p.k_thrust)  # its own, not the cached one
    np.testing.assert_allclose(heavier.mixer_inverse[:, 0], p.mixer_inverse[:, 0] / 2)


def test_invalid_params_are_rejected():
    p = vehicles.get("ae352")
    with pytest.raises(ValueError, match="mass"):
        p.replace(mass=-1.0)
    with pytest.raises(ValueError, match="motor_tau"):
        p.replace(motor_tau=float("nan"))
