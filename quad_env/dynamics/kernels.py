"""Compiled (numba) 6-DOF quadrotor dynamics. Pure functions of (params, state, commands).

Why numba: plain numpy RK4 runs ~2,700 single steps/s (Python overhead per step) and ~1e6
vehicle-steps/s batched; a compiled loop removes both limits (`docs/speed.md`). Each vehicle is
integrated with its state held in scalars (tuples that LLVM keeps in registers), one vehicle
after another; batches spread the vehicles over all cores. A vehicle therefore runs the very
same instructions alone or in a batch of 4096, and gets the same bits.
(Measured: an earlier structure-of-arrays design, SIMD over blocks of 32 vehicles, ran 1.1 M
single and 9.8 M batched steps/s against this one's numbers in the README.)

Model (body frame b, world frame w, R = R(q) body to world):
    p' = v
    v' = (R [0, 0, k_t sum(w_i^2)] + R F_drag_b + F_ext_w) / m - g e_z
    q' = 1/2 q (x) [0, omega_b]
    I omega_b' = tau_rotors + R^T tau_ext_w - omega_b x (I omega_b)
    w_i' = (clip(cmd_i, 0, w_max) - w_i) / motor_tau       (solved exactly over a step)
with tau_rotors = (l k_t (w1^2 - w3^2), l k_t (w2^2 - w4^2), k_m (w1^2 - w2^2 + w3^2 - w4^2)).
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit, prange

from ..rotations import rotmat_rows
from .layout import (P_ARM, P_DRAG_LIN, P_DRAG_QUAD, P_G, P_INV_I, P_INV_MASS, P_IXX, P_IYY,
                     P_IZZ, P_KM, P_KT, P_TAU, P_WMAX)

CACHE = True  # compiled code is cached next to the sources (numba's __pycache__)
# Fast-math without its no-NaN/no-inf assumptions (NaN marks "no touchdown" and non-finite
# states must stay detectable): fused multiply-adds, reassociation, reciprocals. Measured +40 %
# (9.0 M against 6.2 M vehicle-steps/s on one core). Every vehicle runs the same instructions,
# so a vehicle still gets the same bits alone or in a batch (a test checks it).
FASTMATH = {"contract", "arcp", "nsz", "reassoc"}

jit = njit(cache=CACHE, error_model="numpy", fastmath=FASTMATH)
jit_parallel = njit(cache=CACHE, error_model="numpy", fastmath=FASTMATH, parallel=True)
# Per-vehicle helpers are inlined at numba's IR level (no call overhead). Their array parameters
# are still reference counted where numba's NRT is on, as here: turning it off (as the env step
# does, `quad_env.envs.kernels`) measured only 5 % faster rollouts, one core, N = 4096.
inline = njit(cache=CACHE, error_model="numpy", fastmath=FASTMATH, inline="always")

RK4, REPORT, EULER = 0, 1, 2  # integrator codes (layout.INTEGRATORS)


@inline
def derivative(p, s, w, fe, te, drag):
    """Time derivative of the 13 rigid-body states of one vehicle.

    Args:
        p: (PARAM_DIM,) parameters of the vehicle.
        s: 13-tuple pos_w, vel_w, quat_wxyz, omega_b.
        w: 4-tuple rotor speeds [rad/s].
        fe, te: 3-tuples, external force [N] and torque [N m], world frame.
        drag: True to apply body drag.

    Returns:
        13-tuple, the derivative of `s`.
    """
    kt = p[P_KT]
    im = p[P_INV_MASS]
    w1 = w[0] * w[0]
    w2 = w[1] * w[1]
    w3 = w[2] * w[2]
    w4 = w[3] * w[3]
    thrust = kt * (w1 + w2 + w3 + w4)
    qw, qx, qy, qz = s[6], s[7], s[8], s[9]
    # R(q), normalised: q is not quite unit inside an RK4 stage
    r00, r01, r02, r10, r11, r12, r20, r21, r22 = rotmat_rows(qw, qx, qy, qz)
    vx, vy, vz = s[3], s[4], s[5]
    fx = r02 * thrust + fe[0]
    fy = r12 * thrust + fe[1]
    fz = r22 * thrust + fe[2]
    if drag:
        ub = r00 * vx + r10 * vy + r20 * vz  # body-frame velocity
        vb = r01 * vx + r11 * vy + r21 * vz
        wb = r02 * vx + r12 * vy + r22 * vz
        dx = -(p[P_DRAG_LIN] * ub + p[P_DRAG_QUAD] * abs(ub) * ub)
        dy = -(p[P_DRAG_LIN + 1] * vb + p[P_DRAG_QUAD + 1] * abs(vb) * vb)
        dz = -(p[P_DRAG_LIN + 2] * wb + p[P_DRAG_QUAD + 2] * abs(wb) * wb)
        fx += r00 * dx + r01 * dy + r02 * dz
        fy += r10 * dx + r11 * dy + r12 * dz
        fz += r20 * dx + r21 * dy + r22 * dz
    wx, wy, wz = s[10], s[11], s[12]
    ixx, iyy, izz = p[P_IXX], p[P_IYY], p[P_IZZ]
    lk = p[P_ARM] * kt
    taux = lk * (w1 - w3) + r00 * te[0] + r10 * te[1] + r20 * te[2]
    tauy = lk * (w2 - w4) + r01 * te[0] + r11 * te[1] + r21 * te[2]
    tauz = p[P_KM] * (w1 - w2 + w3 - w4) + r02 * te[0] + r12 * te[1] + r22 * te[2]
    return (vx, vy, vz, fx * im, fy * im, fz * im - p[P_G],
            0.5 * (-qx * wx - qy * wy - qz * wz),
            0.5 * (qw * wx + qy * wz - qz * wy),
            0.5 * (qw * wy - qx * wz + qz * wx),
            0.5 * (qw * wz + qx * wy - qy * wx),
            # Euler's equation: I w' = tau - w x (I w)
            (taux - (wy * izz * wz - wz * iyy * wy)) * p[P_INV_I],
            (tauy - (wz * ixx * wx - wx * izz * wz)) * p[P_INV_I + 1],
            (tauz - (wx * iyy * wy - wy * ixx * wx)) * p[P_INV_I + 2])


@inline
def _axpy(s, h, k):
    """s + h k for 13-tuples."""
    return (s[0] + h * k[0], s[1] + h * k[1], s[2] + h * k[2], s[3] + h * k[3],
            s[4] + h * k[4], s[5] + h * k[5], s[6] + h * k[6], s[7] + h * k[7],
            s[8] + h * k[8], s[9] + h * k[9], s[10] + h * k[10], s[11] + h * k[11],
            s[12] + h * k[12])


@inline
def _rk4_sum(s, h, k1, k2, k3, k4):
    """s + h / 6 (k1 + 2 k2 + 2 k3 + k4) for 13-tuples."""
    c = h / 6.0
    return (s[0] + c * (k1[0] + 2.0 * k2[0] + 2.0 * k3[0] + k4[0]),
            s[1] + c * (k1[1] + 2.0 * k2[1] + 2.0 * k3[1] + k4[1]),
            s[2] + c * (k1[2] + 2.0 * k2[2] + 2.0 * k3[2] + k4[2]),
            s[3] + c * (k1[3] + 2.0 * k2[3] + 2.0 * k3[3] + k4[3]),
            s[4] + c * (k1[4] + 2.0 * k2[4] + 2.0 * k3[4] + k4[4]),
            s[5] + c * (k1[5] + 2.0 * k2[5] + 2.0 * k3[5] + k4[5]),
            s[6] + c * (k1[6] + 2.0 * k2[6] + 2.0 * k3[6] + k4[6]),
            s[7] + c * (k1[7] + 2.0 * k2[7] + 2.0 * k3[7] + k4[7]),
            s[8] + c * (k1[8] + 2.0 * k2[8] + 2.0 * k3[8] + k4[8]),
            s[9] + c * (k1[9] + 2.0 * k2[9] + 2.0 * k3[9] + k4[9]),
            s[10] + c * (k1[10] + 2.0 * k2[10] + 2.0 * k3[10] + k4[10]),
            s[11] + c * (k1[11] + 2.0 * k2[11] + 2.0 * k3[11] + k4[11]),
            s[12] + c * (k1[12] + 2.0 * k2[12] + 2.0 * k3[12] + k4[12]))


@inline
def _report_step(s, h, k):
    """The AE352 report's scheme: x += v h + a h^2 / 2, every other state += k h."""
    hh = 0.5 * h * h
    return (s[0] + h * k[0] + hh * k[3], s[1] + h * k[1] + hh * k[4],
            s[2] + h * k[2] + hh * k[5], s[3] + h * k[3], s[4] + h * k[4], s[5] + h * k[5],
            s[6] + h * k[6], s[7] + h * k[7], s[8] + h * k[8], s[9] + h * k[9],
            s[10] + h * k[10], s[11] + h * k[11], s[12] + h * k[12])


@inline
def _lag(w, c, e):
    """Rotor speeds after a first-order lag with decay factor e from w towards command c."""
    return (c[0] + (w[0] - c[0]) * e, c[1] + (w[1] - c[1]) * e, c[2] + (w[2] - c[2]) * e,
            c[3] + (w[3] - c[3]) * e)


@inline
def motor_decay(p, h):
    """exp(-h / (2 tau)): the motor lag's decay over half a substep h (0 for an ideal motor)."""
    tau = p[P_TAU]
    return math.exp(-0.5 * h / tau) if tau > 0.0 else 0.0


@inline
def advance(p, s, w, c, fe, te, dt, substeps, integ, drag, ground, e_half):
    """One control step of `dt` [s] for one vehicle: (s, w, touchdown speed or NaN).

    s: 13-tuple rigid state, w: 4-tuple rotor speeds, c: 4-tuple commands (already clipped),
    fe, te: 3-tuples, e_half: motor_decay(p, dt / substeps). The touchdown speed is the
    vertical speed [m/s] at the vehicle's first touchdown on the ground plane within the step.
    """
    h = dt / substeps
    e_start = 1.0 if p[P_TAU] > 0.0 else 0.0  # an ideal motor is at its command
    e_full = e_half * e_half
    touch = np.nan
    for _ in range(substeps):
        z0, vz0 = s[2], s[5]
        wa = _lag(w, c, e_start)
        wc = _lag(w, c, e_full)
        if integ == RK4:
            wb = _lag(w, c, e_half)
            k1 = derivative(p, s, wa, fe, te, drag)
            k2 = derivative(p, _axpy(s, 0.5 * h, k1), wb, fe, te, drag)
            k3 = derivative(p, _axpy(s, 0.5 * h, k2), wb, fe, te, drag)
            k4 = derivative(p, _axpy(s, h, k3), wc, fe, te, drag)
            s = _rk4_sum(s, h, k1, k2, k3, k4)
        elif integ == REPORT:
            s = _report_step(s, h, derivative(p, s, wa, fe, te, drag))
        else:  # forward Euler
            s = _axpy(s, h, derivative(p, s, wa, fe, te, drag))
        w = wc
        qn = math.sqrt(s[6] * s[6] + s[7] * s[7] + s[8] * s[8] + s[9] * s[9])
        s = (s[0], s[1], s[2], s[3], s[4], s[5], s[6] / qn, s[7] / qn, s[8] / qn, s[9] / qn,
             s[10], s[11], s[12])
        if ground and s[2] < 0.0:
            # Ground plane z = 0: no penetration, no bounce, friction stops sliding.
            airborne = z0 > 0.0 or vz0 < 0.0
            if airborne and s[5] < 0.0 and math.isnan(touch):
                touch = -s[5]
            s = (s[0], s[1], 0.0, 0.0, 0.0, max(s[5], 0.0), s[6], s[7], s[8], s[9],
                 0.0, 0.0, 0.0)
    return s, w, touch


@inline
def load_state(x):
    """(17,) array -> (13-tuple rigid state, 4-tuple rotor speeds)."""
    return ((x[0], x[1], x[2], x[3], x[4], x[5], x[6], x[7], x[8], x[9], x[10], x[11], x[12]),
            (x[13], x[14], x[15], x[16]))


@inline
def store_state(x, s, w):
    """Write the tuples back into a (17,) array."""
    for r in range(13):
        x[r] = s[r]
    for r in range(4):
        x[13 + r] = w[r]


@inline
def clip_cmds(c, w_max):
    """(4,) commands [rad/s] -> 4-tuple clipped to [0, w_max]."""
    return (min(max(c[0], 0.0), w_max), min(max(c[1], 0.0), w_max),
            min(max(c[2], 0.0), w_max), min(max(c[3], 0.0), w_max))


@inline
def vec3(a):
    return (a[0], a[1], a[2])


CHUNK = 64  # vehicles advanced together, step by step (cache: their rows of the inputs)


@jit
def _run_chunk(k, params, states, cmds, fext, text, dt, substeps, integ, drag, ground, out,
               touch_out, bad):
    """Vehicles of chunk k through all T steps, `states` updated in place; each step is also
    recorded into out[t + 1] unless `out` has no rows. Time runs outside the vehicles, so each
    step reads and writes contiguous rows (measured: vehicle-outer order was 3x slower at
    N = 64, striding through memory). A non-finite command stops the chunk and leaves its flat
    index in bad[0] (checked here rather than by a separate pass over the commands in numpy,
    which cost 5 % of a rollout)."""
    n = states.shape[0]
    record = out.shape[0] > 0
    i0, i1 = k * CHUNK, min((k + 1) * CHUNK, n)
    decay = np.empty(i1 - i0)  # per vehicle, once per call rather than once per step
    for i in range(i0, i1):
        decay[i - i0] = motor_decay(params[i if params.shape[0] > 1 else 0], dt / substeps)
    for t in range(cmds.shape[0]):
        tf = t if fext.shape[0] > 1 else 0
        tt = t if text.shape[0] > 1 else 0
        for i in range(i0, i1):
            p = params[i if params.shape[0] > 1 else 0]
            s, w = load_state(states[i])
            ct = cmds[t, i]
            if not (math.isfinite(ct[0]) and math.isfinite(ct[1]) and math.isfinite(ct[2])
                    and math.isfinite(ct[3])):
                bad[0] = (t * n + i) * 4
                return
            c = clip_cmds(ct, p[P_WMAX])
            fe = vec3(fext[tf, i if fext.shape[1] > 1 else 0])
            te = vec3(text[tt, i if text.shape[1] > 1 else 0])
            s, w, touch = advance(p, s, w, c, fe, te, dt, substeps, integ, drag, ground,
                                  decay[i - i0])
            touch_out[t, i] = touch
            store_state(states[i], s, w)
            if record:
                store_state(out[t + 1, i], s, w)


@jit
def run_serial(params, states, cmds, fext, text, dt, substeps, integ, drag, ground, out, touch,
               bad):
    """Integrate all vehicles on one core (see `_run_chunk`)."""
    for k in range((states.shape[0] + CHUNK - 1) // CHUNK):
        _run_chunk(k, params, states, cmds, fext, text, dt, substeps, integ, drag, ground, out,
                   touch, bad)


@jit_parallel
def run_parallel(params, states, cmds, fext, text, dt, substeps, integ, drag, ground, out, touch,
                 bad):
    """Integrate all vehicles, chunks spread over all cores (see `_run_chunk`)."""
    for k in prange((states.shape[0] + CHUNK - 1) // CHUNK):
        # np.int64: a prange index is unsigned, and unsigned with signed unifies to float
        _run_chunk(np.int64(k), params, states, cmds, fext, text, dt, substeps, integ, drag,
                   ground, out, touch, bad)


@jit
def derivative_batch(params, state, cmds, fext, text, drag, out):
    """Full 17-state derivative at `state` with rotor commands `cmds` (tests and analysis)."""
    for i in range(state.shape[0]):
        p = params[i if params.shape[0] > 1 else 0]
        s, w = load_state(state[i])
        c = clip_cmds(cmds[i], p[P_WMAX])
        d = derivative(p, s, w, vec3(fext[i if fext.shape[0] > 1 else 0]),
                       vec3(text[i if text.shape[0] > 1 else 0]), drag)
        for r in range(13):
            out[i, r] = d[r]
        tau = p[P_TAU]
        for r in range(4):
            out[i, 13 + r] = (c[r] - w[r]) / tau if tau > 0.0 else 0.0
