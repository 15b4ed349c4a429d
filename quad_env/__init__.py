"""quad_env: Gymnasium environments for the AE352 quadrotor digital twin.

Importing the package registers quad_env/Hover-v0, quad_env/Circle-v0 and quad_env/Maneuver-v0.
"""

from .compilation import configure_cache

configure_cache()  # before any compiled kernel is defined

from .registration import ENVS, register_all  # noqa: E402

register_all()

__all__ = ["ENVS", "register_all"]
