"""Vehicle presets: `get(name)` and `names()`.

>>> from quad_env import vehicles
>>> vehicles.names()
['ae352', 'ae352_paper', 'ae352_paper_7000rpm']
"""

from __future__ import annotations

from functools import cache

from .params import ROTOR_AZIMUTH, ROTOR_SPIN, VehicleParams
from .presets import DEFAULT, PRESETS

__all__ = ["DEFAULT", "ROTOR_AZIMUTH", "ROTOR_SPIN", "VehicleParams", "get", "names"]


def names() -> list[str]:
    """The preset names, sorted."""
    return sorted(PRESETS)


@cache
def get(name: str = DEFAULT) -> VehicleParams:
    """The preset `name` (frozen, so it is safe to share)."""
    if isinstance(name, VehicleParams):
        return name
    if name not in PRESETS:
        raise ValueError(f"unknown vehicle preset {name!r}; expected one of {names()}")
    return PRESETS[name]()
