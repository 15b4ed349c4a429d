"""quad_env: Gymnasium environments for the AE352 quadrotor digital twin.

Importing the package registers quad_env/Hover-v1, quad_env/Circle-v1 and quad_env/Maneuver-v1,
and the former -v0 ids with their behaviour (`registration.FORMER`).
"""

from .compilation import configure_cache

configure_cache()  # before any compiled kernel is defined

from .registration import ENVS, register_all  # noqa: E402

register_all()

__all__ = ["ENVS", "register_all"]
