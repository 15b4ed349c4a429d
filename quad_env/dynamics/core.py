"""Python entry points to the compiled dynamics: validation, broadcasting, dispatch."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from .. import arguments, compilation, threads
from ..vehicles import VehicleParams
from . import kernels
from .layout import (INTEGRATORS, P_ARM, P_DRAG_LIN, P_DRAG_QUAD, P_G, P_INV_I, P_INV_MASS,
                     P_IXX, P_KM, P_KT, P_MASS, P_TAU, P_WMAX, PARAM_DIM, STATE_DIM)

#: From this many vehicles on the kernels run on several threads (`quad_env.threads`); below,
#: threading overhead costs more than it saves (measured: benchmarks/speed/bench_dynamics.py).
PARALLEL_MIN_VEHICLES = 256


def _run(num_threads: int, p, s0, cmds, fe, te, dt, substeps, integ, drag, ground, out, touch,
         bad) -> None:
    """The compiled integration of every vehicle, in blocks of chunks over `num_threads`."""
    n = s0.shape[0]
    compilation.announce("the dynamics", kernels.run_chunks)
    chunks = -(-n // kernels.CHUNK)
    args = (p, s0, cmds, fe, te, dt, substeps, integ, drag, ground, out, touch, bad)
    if num_threads <= 1 or n < PARALLEL_MIN_VEHICLES:
        kernels.run_chunks(0, chunks, *args)
        return
    run = kernels.run_claimed
    threads.run_claimed(lambda counter: run(counter, num_threads, *args), chunks, num_threads)


def pack_params(params: VehicleParams | Sequence[VehicleParams] | np.ndarray) -> np.ndarray:
    """VehicleParams (one, or one per vehicle) -> (N, PARAM_DIM) float64 array for the kernels.

    A packed array is accepted as it is, its derived columns recomputed."""
    if isinstance(params, np.ndarray):
        arr = np.array(np.atleast_2d(params), dtype=np.float64, order="C")
        if arr.ndim != 2 or arr.shape[1] != PARAM_DIM:
            raise ValueError(f"packed params must have {PARAM_DIM} columns, got shape {arr.shape}")
        return _derive(arr)
    items = [params] if isinstance(params, VehicleParams) else list(params)
    arr = np.zeros((len(items), PARAM_DIM))
    for row, v in zip(arr, items, strict=True):
        if not isinstance(v, VehicleParams):
            raise TypeError(f"expected VehicleParams, got {type(v).__name__}")
        row[P_MASS] = v.mass
        row[P_IXX:P_IXX + 3] = v.inertia
        row[P_ARM] = v.arm_length
        row[P_KT] = v.k_thrust
        row[P_KM] = v.k_moment
        row[P_WMAX] = v.omega_max
        row[P_TAU] = v.motor_tau
        row[P_G] = v.gravity
        row[P_DRAG_LIN:P_DRAG_LIN + 3] = v.drag_linear
        row[P_DRAG_QUAD:P_DRAG_QUAD + 3] = v.drag_quadratic
    return _derive(arr)


def _derive(arr: np.ndarray) -> np.ndarray:
    arr[:, P_INV_MASS] = 1.0 / arr[:, P_MASS]
    arr[:, P_INV_I:P_INV_I + 3] = 1.0 / arr[:, P_IXX:P_IXX + 3]
    return arr


def _check_state(state: np.ndarray) -> np.ndarray:
    s = np.array(state, dtype=np.float64, copy=True, order="C")
    if s.ndim == 1:
        s = s[None]
    if s.ndim != 2 or s.shape[1] != STATE_DIM:
        raise ValueError(f"state must have shape (N, {STATE_DIM}), got {np.shape(state)}")
    if not np.all(np.isfinite(s)):
        bad = np.argwhere(~np.isfinite(s))[0]
        raise ValueError(f"state must be finite; state[{bad[0]}, {bad[1]}] = {s[tuple(bad)]}")
    qn = np.linalg.norm(s[:, 6:10], axis=1)
    if np.any(np.abs(qn - 1.0) > 1e-6):
        i = int(np.argmax(np.abs(qn - 1.0)))
        raise ValueError(f"state[{i}, 6:10] must be a unit quaternion (wxyz), norm is {qn[i]}")
    return s


def _check_cmds(cmds: np.ndarray, n: int, ndim: int) -> np.ndarray:
    """Shape and dtype; finiteness is checked inside the kernels (`_raise_if_bad`)."""
    c = np.asarray(cmds)
    if c.dtype.kind not in "fiu":
        raise TypeError(f"rotor commands must be real numbers [rad/s], got dtype {c.dtype}")
    c = np.ascontiguousarray(c, dtype=np.float64)
    want = "(T, N, 4)" if ndim == 3 else "(N, 4)"
    if c.ndim != ndim or c.shape[-1] != 4 or c.shape[-2] != n:
        raise ValueError(f"rotor commands must have shape {want} with N = {n}, got {c.shape}")
    return c


def _raise_if_bad(bad: np.ndarray, cmds: np.ndarray) -> None:
    """The kernels leave the flat index of a non-finite command in bad[0] (else -1)."""
    if bad[0] >= 0:
        flat = cmds.reshape(-1)
        k = int(bad[0]) + int(np.flatnonzero(~np.isfinite(flat[bad[0]:bad[0] + 4]))[0])
        where = [int(j) for j in np.unravel_index(k, cmds.shape)]
        raise ValueError(f"rotor commands must be finite [rad/s]; rotor_cmds{where} = {flat[k]}")


def _check_ext(ext, name: str, steps: int | None, n: int) -> np.ndarray:
    """Broadcastable external input -> (Te, Ne, 3) (rollout) or (Ne, 3) (step)."""
    a = np.zeros(3) if ext is None else np.asarray(ext, dtype=np.float64)
    if not np.all(np.isfinite(a)):
        raise ValueError(f"{name} must be finite, got {a}")
    if a.shape[-1:] != (3,) or a.ndim > (3 if steps is not None else 2):
        raise ValueError(f"{name} must end in an axis of 3 (x, y, z), got shape {a.shape}")
    if steps is None:
        a = a.reshape((-1, 3)) if a.ndim == 2 else a[None]
        if a.shape[0] not in (1, n):
            raise ValueError(f"{name} must have shape (3,) or (N={n}, 3), got {a.shape}")
        return np.ascontiguousarray(a)
    while a.ndim < 3:
        a = a[None]
    if a.shape[0] not in (1, steps) or a.shape[1] not in (1, n):
        raise ValueError(f"{name} must broadcast to (T={steps}, N={n}, 3), got {a.shape}")
    return np.ascontiguousarray(a)


def check_integration(dt: float, substeps: int, integrator: str) -> int:
    """Validate the time step, substeps and integrator name; return the integrator code."""
    if not (np.isfinite(dt) and dt > 0):
        raise ValueError(f"dt must be a finite positive time step [s], got {dt!r}")
    if int(substeps) != substeps or substeps < 1:
        raise ValueError(f"substeps must be a positive integer, got {substeps!r}")
    if integrator not in INTEGRATORS:
        raise ValueError(f"unknown integrator {integrator!r}; expected one of {list(INTEGRATORS)}")
    return INTEGRATORS[integrator]


def _check_params(params, n: int) -> np.ndarray:
    p = pack_params(params)
    if p.shape[0] not in (1, n):
        raise ValueError(f"need one parameter set or one per vehicle (N={n}), got {p.shape[0]}")
    return p


@dataclass(frozen=True)
class Trajectory:
    """Result of `simulate`.

    Attributes:
        states: (T + 1, N, 17) states, the first being the initial state.
        touchdown_speed: (T, N) vertical speed [m/s] at a touchdown during step t, NaN if none.
    """

    states: np.ndarray
    touchdown_speed: np.ndarray


def simulate(params, state0, rotor_cmds, dt, *, substeps=1, integrator="rk4", drag=False,
             ground=False, ext_force_w=None, ext_torque_w=None, out=None,
             num_threads=None) -> Trajectory:
    """Integrate N vehicles for T control steps of constant rotor commands.

    Args:
        params: VehicleParams, a sequence of N of them, or a packed (N, PARAM_DIM) array.
        state0: (N, 17) initial states (layout in `quad_env.dynamics.layout`).
        rotor_cmds: (T, N, 4) commanded rotor speeds [rad/s], held over each step and clipped
            to [0, omega_max]; the motors follow them with their first-order lag.
        dt: control step [s].
        substeps: integration substeps per control step.
        integrator: "rk4" (default), "report" (the AE352 report's x += v dt + a dt^2/2,
            v += a dt) or "euler".
        drag: apply the vehicle's linear and quadratic body drag (default off, as the report).
        ground: the plane z = 0 supports the vehicle (default off: free flight).
        ext_force_w: external force, world frame [N], broadcastable to (T, N, 3).
        ext_torque_w: external torque, world frame [N m], broadcastable to (T, N, 3).
        out: optional (T + 1, N, 17) float64 C-contiguous array to write the states into (saves
            allocating, and the operating system zeroing, a fresh trajectory on every call).
        num_threads: threads for large batches (default `quad_env.threads.default_threads()`).

    Returns:
        Trajectory with the (T + 1, N, 17) states and (T, N) touchdown speeds.
    """
    s0 = _check_state(state0)
    n = s0.shape[0]
    cmds = _check_cmds(rotor_cmds, n, 3)
    steps = cmds.shape[0]
    integ = check_integration(dt, substeps, integrator)
    p = _check_params(params, n)
    fe = _check_ext(ext_force_w, "ext_force_w", steps, n)
    te = _check_ext(ext_torque_w, "ext_torque_w", steps, n)
    want = (steps + 1, n, STATE_DIM)
    if out is None:
        out = np.empty(want)
    elif (not isinstance(out, np.ndarray) or out.shape != want or out.dtype != np.float64
          or not out.flags.c_contiguous):
        raise ValueError(f"out must be a C-contiguous float64 array of shape {want}, got "
                         f"{getattr(out, 'shape', type(out).__name__)} "
                         f"{getattr(out, 'dtype', '')}")
    out[0] = s0
    touch = np.empty((steps, n))
    bad = np.full(1, -1, dtype=np.int64)
    _run(threads.resolve_threads(num_threads), p, s0, cmds, fe, te, float(dt), int(substeps),
         integ, int(bool(drag)), int(bool(ground)), out, touch, bad)
    _raise_if_bad(bad, cmds)
    return Trajectory(out, touch)


def rollout(params, state0, rotor_cmds, dt, *, substeps=1, integrator="rk4", **options):
    """The (T + 1, N, 17) trajectory of `simulate` (same arguments, effect options and `out`)."""
    return simulate(params, state0, rotor_cmds, dt, substeps=substeps, integrator=integrator,
                    **options).states


class Stepper:
    """Advance a batch of states in place, one control step per call (the env's hot path).

    Validation of the settings happens once at construction; `step` checks the arrays' shapes,
    types and layout (cheap) and the commands' finiteness (in the kernel).
    """

    def __init__(self, params, n: int, dt: float, *, substeps: int = 1, integrator: str = "rk4",
                 drag: bool = False, ground: bool = False, num_threads: int | None = None):
        self.n = arguments.number("n", n, low=1, integer=True)
        self.integ = check_integration(dt, substeps, integrator)
        self.dt, self.substeps = float(dt), int(substeps)
        self.params = _check_params(params, self.n)
        self.drag, self.ground = int(bool(drag)), int(bool(ground))
        self.num_threads = threads.resolve_threads(num_threads)
        self.touchdown = np.full((1, self.n), np.nan)
        self._zero = np.zeros((1, 1, 3))
        self._no_record = np.empty((0, self.n, STATE_DIM))
        self._bad = np.full(1, -1, dtype=np.int64)

    def _ext(self, ext, name: str) -> np.ndarray:
        if ext is None:
            return self._zero
        return _check_ext(ext, name, None, self.n)[None]

    def step(self, state: np.ndarray, rotor_cmds: np.ndarray, ext_force_w=None,
             ext_torque_w=None) -> np.ndarray:
        """Advance `state` (N, 17, float64, C-contiguous, writable) in place; return touchdown
        speeds (N,) (NaN: none).

        rotor_cmds: (N, 4) [rad/s]. ext_force_w / ext_torque_w: (3,), (1, 3) or (N, 3), world.
        """
        want = (self.n, STATE_DIM)
        if (not isinstance(state, np.ndarray) or state.shape != want
                or state.dtype != np.float64 or not state.flags.c_contiguous
                or not state.flags.writeable):
            raise ValueError(f"state must be a writable C-contiguous float64 array of shape "
                             f"{want} (it is advanced in place), got "
                             f"{getattr(state, 'shape', type(state).__name__)} "
                             f"{getattr(state, 'dtype', '')}")
        cmds = _check_cmds(rotor_cmds, self.n, 2)[None]
        fe, te = self._ext(ext_force_w, "ext_force_w"), self._ext(ext_torque_w, "ext_torque_w")
        self._bad[0] = -1
        _run(self.num_threads, self.params, state, cmds, fe, te, self.dt, self.substeps,
             self.integ, self.drag, self.ground, self._no_record, self.touchdown, self._bad)
        _raise_if_bad(self._bad, cmds)
        return self.touchdown[0]


def derivative(params, state, rotor_cmds, *, drag=False, ext_force_w=None, ext_torque_w=None):
    """(N, 17) time derivative of `state` under `rotor_cmds` (N, 4) [rad/s] (free flight)."""
    s = _check_state(state)
    n = s.shape[0]
    cmds = _check_cmds(rotor_cmds, n, 2)
    if not np.isfinite(cmds).all():
        bad = tuple(np.argwhere(~np.isfinite(cmds))[0])
        raise ValueError(f"rotor commands must be finite [rad/s]; rotor_cmds{list(bad)} = "
                         f"{cmds[bad]}")
    out = np.empty_like(s)
    kernels.derivative_batch(_check_params(params, n), s, cmds,
                             _check_ext(ext_force_w, "ext_force_w", None, n),
                             _check_ext(ext_torque_w, "ext_torque_w", None, n), int(bool(drag)),
                             out)
    return out
