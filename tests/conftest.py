"""Shared test setup: one thread per BLAS and torch pool, as `.ci/run` sets it, so that tests
running side by side (pytest-xdist) do not oversubscribe the cores with small MLPs."""

import os

os.environ.setdefault("OMP_NUM_THREADS", "1")
