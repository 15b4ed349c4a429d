"""Batched 6-DOF dynamics of a "+" quadrotor driven by rotor speeds (no gym import)."""

from .core import (PARALLEL_MIN_VEHICLES, Stepper, Trajectory, check_integration, derivative,
                   pack_params, rollout, simulate)
from .layout import INTEGRATORS, OMEGA, POS, QUAT, ROTOR, STATE_DIM, VEL
from .state import hover_state, make_state

__all__ = ["INTEGRATORS", "OMEGA", "PARALLEL_MIN_VEHICLES", "POS", "QUAT", "ROTOR", "STATE_DIM",
           "VEL", "Stepper", "Trajectory", "check_integration",
           "derivative", "hover_state", "make_state",
           "pack_params", "rollout", "simulate"]
