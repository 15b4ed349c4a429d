"""Checks of constructor arguments: a bad value raises before anything is allocated, naming the
argument, the value and what is expected; so do buffers that would not fit in memory."""

from __future__ import annotations

import math
import os

import numpy as np


def number(name: str, value, *, low: float | None = None, high: float | None = None,
           low_open: bool = False, integer: bool = False) -> float | int:
    """`value` as a float (or int) in [low, high] ((low, high] with low_open); TypeError for a
    non-number (bools and strings included), ValueError for NaN, inf or out of range."""
    kinds = (int, np.integer) if integer else (int, float, np.integer, np.floating)
    if isinstance(value, bool | np.bool_) or not isinstance(value, kinds):
        want = "an integer" if integer else "a real number"
        raise TypeError(f"{name} must be {want}, got {value!r} ({type(value).__name__})")
    v = int(value) if integer else float(value)
    if not math.isfinite(v):
        raise ValueError(f"{name} must be finite, got {value!r}")
    if low is not None and (v < low or (low_open and v == low)):
        raise ValueError(f"{name} must be {'>' if low_open else '>='} {low}, got {value!r}")
    if high is not None and v > high:
        raise ValueError(f"{name} must be <= {high}, got {value!r}")
    return v


def flag(name: str, value) -> bool:
    if not isinstance(value, bool | np.bool_):
        raise TypeError(f"{name} must be True or False, got {value!r}")
    return bool(value)


def available_memory() -> int | None:
    """Bytes of memory available to allocate now (Linux: MemAvailable), None if unknown."""
    try:
        with open("/proc/meminfo") as f:
            for line in f:
                if line.startswith("MemAvailable:"):
                    return int(line.split()[1]) * 1024
    except (OSError, ValueError, IndexError):
        pass
    try:
        return os.sysconf("SC_PAGE_SIZE") * os.sysconf("SC_AVPHYS_PAGES")
    except (ValueError, OSError, AttributeError):
        return None


def check_fits(what: str, nbytes: float, headroom: float = 0.8) -> None:
    """MemoryError naming `what` and the size when `nbytes` exceed this share of the memory
    available (the rest of the process needs some too)."""
    free = available_memory()
    if free is not None and nbytes > headroom * free:
        raise MemoryError(f"{what} would need {nbytes / 1e9:,.1f} GB of buffers; "
                          f"{free / 1e9:,.1f} GB are available")
