"""quad_env: Gymnasium environments for the AE352 quadrotor digital twin.

Importing the package registers quad_env/Hover-v0, quad_env/Circle-v0 and quad_env/Maneuver-v0.
"""

from .registration import ENVS, register_all

register_all()

__all__ = ["ENVS", "register_all"]
