"""Compiled (numba) 6-DOF quadrotor dynamics. Pure functions of (params, state, commands).

Why numba: plain numpy RK4 runs ~2,700 single steps/s (Python overhead per step) and ~1e6
vehicle-steps/s batched; a compiled loop removes both limits (README, "Speed"). Vehicles are
processed in blocks of `BLOCK` held structure-of-arrays ((component, vehicle) arrays), so the
inner loops over vehicles compile to SIMD instructions; blocks run in parallel on all cores.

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

from .layout import (P_ARM, P_DRAG_LIN, P_DRAG_QUAD, P_G, P_IXX, P_IYY, P_IZZ, P_KM, P_KT,
                     P_MASS, P_TAU, P_WMAX, PARAM_DIM)

CACHE = True  # compiled code is cached next to the sources (numba's __pycache__)
# No fast-math: a vehicle must get the same bits alone, in a vector lane or in a remainder loop.
FASTMATH = False  # bit-identical results whatever the SIMD lane or block size
BLOCK = 32  # vehicles per block (SIMD width x a few; measured in benchmarks/bench_dynamics.py)

jit = njit(cache=CACHE, error_model="numpy", fastmath=FASTMATH)
jit_parallel = njit(cache=CACHE, error_model="numpy", fastmath=FASTMATH, parallel=True)


@jit
def derivative_block(pb, s, w, fe, te, drag, out, nb):
    """Time derivative of the 13 rigid-body states of `nb` vehicles into `out`.

    Args:
        pb: (PARAM_DIM, B) parameters per vehicle.
        s: (13, B) pos_w, vel_w, quat_wxyz, omega_b.
        w: (4, B) rotor speeds [rad/s].
        fe: (3, B) external force, world [N]. te: (3, B) external torque, world [N m].
        drag: 1 to apply body drag.
        out: (13, B) result.
        nb: number of valid vehicles (columns) in the block.
    """
    for j in range(nb):
        m = pb[P_MASS, j]
        kt = pb[P_KT, j]
        w1 = w[0, j] * w[0, j]
        w2 = w[1, j] * w[1, j]
        w3 = w[2, j] * w[2, j]
        w4 = w[3, j] * w[3, j]
        thrust = kt * (w1 + w2 + w3 + w4)
        qw, qx, qy, qz = s[6, j], s[7, j], s[8, j], s[9, j]
        # R(q) for a not-quite-unit q inside an RK4 stage: scale by 2 / |q|^2
        sc = 2.0 / (qw * qw + qx * qx + qy * qy + qz * qz)
        r00 = 1.0 - sc * (qy * qy + qz * qz)
        r01 = sc * (qx * qy - qw * qz)
        r02 = sc * (qx * qz + qw * qy)
        r10 = sc * (qx * qy + qw * qz)
        r11 = 1.0 - sc * (qx * qx + qz * qz)
        r12 = sc * (qy * qz - qw * qx)
        r20 = sc * (qx * qz - qw * qy)
        r21 = sc * (qy * qz + qw * qx)
        r22 = 1.0 - sc * (qx * qx + qy * qy)
        vx, vy, vz = s[3, j], s[4, j], s[5, j]
        fx = r02 * thrust + fe[0, j]
        fy = r12 * thrust + fe[1, j]
        fz = r22 * thrust + fe[2, j]
        if drag:
            ub = r00 * vx + r10 * vy + r20 * vz  # body-frame velocity
            vb = r01 * vx + r11 * vy + r21 * vz
            wb = r02 * vx + r12 * vy + r22 * vz
            dx = -(pb[P_DRAG_LIN, j] * ub + pb[P_DRAG_QUAD, j] * abs(ub) * ub)
            dy = -(pb[P_DRAG_LIN + 1, j] * vb + pb[P_DRAG_QUAD + 1, j] * abs(vb) * vb)
            dz = -(pb[P_DRAG_LIN + 2, j] * wb + pb[P_DRAG_QUAD + 2, j] * abs(wb) * wb)
            fx += r00 * dx + r01 * dy + r02 * dz
            fy += r10 * dx + r11 * dy + r12 * dz
            fz += r20 * dx + r21 * dy + r22 * dz
        out[0, j] = vx
        out[1, j] = vy
        out[2, j] = vz
        out[3, j] = fx / m
        out[4, j] = fy / m
        out[5, j] = fz / m - pb[P_G, j]
        wx, wy, wz = s[10, j], s[11, j], s[12, j]
        out[6, j] = 0.5 * (-qx * wx - qy * wy - qz * wz)
        out[7, j] = 0.5 * (qw * wx + qy * wz - qz * wy)
        out[8, j] = 0.5 * (qw * wy - qx * wz + qz * wx)
        out[9, j] = 0.5 * (qw * wz + qx * wy - qy * wx)
        ixx, iyy, izz = pb[P_IXX, j], pb[P_IYY, j], pb[P_IZZ, j]
        lk = pb[P_ARM, j] * kt
        tx, ty, tz = te[0, j], te[1, j], te[2, j]
        taux = lk * (w1 - w3) + r00 * tx + r10 * ty + r20 * tz
        tauy = lk * (w2 - w4) + r01 * tx + r11 * ty + r21 * tz
        tauz = pb[P_KM, j] * (w1 - w2 + w3 - w4) + r02 * tx + r12 * ty + r22 * tz
        # Euler's equation: I w' = tau - w x (I w)
        out[10, j] = (taux - (wy * izz * wz - wz * iyy * wy)) / ixx
        out[11, j] = (tauy - (wz * ixx * wx - wx * izz * wz)) / iyy
        out[12, j] = (tauz - (wx * iyy * wy - wy * ixx * wx)) / izz


# Rows of the (SCRATCH_ROWS, 13, B) work array of `advance_block`.
K1, K2, K3, K4, TMP, WA, WB, WC, CMD, EH, AUX = range(11)
SCRATCH_ROWS = 11


@jit
def advance_block(pb, s, w, fe, te, dt, substeps, integ, drag, ground, work, touch, nb):
    """Advance `nb` vehicles by one control step of `dt` [s] in place.

    `s` (13, B) rigid states and `w` (4, B) rotor speeds are updated; the clipped rotor commands
    must be in work[CMD, :4]. touch[j] gets the vertical speed [m/s] at vehicle j's first
    touchdown on the ground plane in this step, or NaN if there was none.
    """
    h = dt / substeps
    k1, k2, k3, k4, tmp = work[K1], work[K2], work[K3], work[K4], work[TMP]
    wa, wb, wc, c = work[WA], work[WB], work[WC], work[CMD]
    eh = work[EH, 0]
    zv = work[AUX]  # rows 0, 1: z and vz before the substep
    for j in range(nb):
        tau = pb[P_TAU, j]
        eh[j] = math.exp(-0.5 * h / tau) if tau > 0.0 else 0.0
        touch[j] = np.nan
    for _ in range(substeps):
        for j in range(nb):
            e_start = 1.0 if pb[P_TAU, j] > 0.0 else 0.0  # an ideal motor is at its command
            e_half = eh[j]
            e_full = e_half * e_half
            for r in range(4):
                d = w[r, j] - c[r, j]
                wa[r, j] = c[r, j] + d * e_start
                wb[r, j] = c[r, j] + d * e_half
                wc[r, j] = c[r, j] + d * e_full
            zv[0, j] = s[2, j]
            zv[1, j] = s[5, j]
        if integ == 0:  # classical RK4
            derivative_block(pb, s, wa, fe, te, drag, k1, nb)
            for r in range(13):
                for j in range(nb):
                    tmp[r, j] = s[r, j] + 0.5 * h * k1[r, j]
            derivative_block(pb, tmp, wb, fe, te, drag, k2, nb)
            for r in range(13):
                for j in range(nb):
                    tmp[r, j] = s[r, j] + 0.5 * h * k2[r, j]
            derivative_block(pb, tmp, wb, fe, te, drag, k3, nb)
            for r in range(13):
                for j in range(nb):
                    tmp[r, j] = s[r, j] + h * k3[r, j]
            derivative_block(pb, tmp, wc, fe, te, drag, k4, nb)
            for r in range(13):
                for j in range(nb):
                    s[r, j] += h / 6.0 * (k1[r, j] + 2.0 * k2[r, j] + 2.0 * k3[r, j] + k4[r, j])
        else:
            derivative_block(pb, s, wa, fe, te, drag, k1, nb)
            if integ == 1:  # the report's scheme: x += v dt + a dt^2 / 2, v += a dt
                for r in range(3):
                    for j in range(nb):
                        s[r, j] += h * k1[r, j] + 0.5 * h * h * k1[r + 3, j]
                for r in range(3, 13):
                    for j in range(nb):
                        s[r, j] += h * k1[r, j]
            else:  # forward Euler
                for r in range(13):
                    for j in range(nb):
                        s[r, j] += h * k1[r, j]
        for j in range(nb):
            for r in range(4):
                w[r, j] = wc[r, j]
            qn = math.sqrt(s[6, j] ** 2 + s[7, j] ** 2 + s[8, j] ** 2 + s[9, j] ** 2)
            for r in range(6, 10):
                s[r, j] /= qn
        if ground:
            for j in range(nb):
                if s[2, j] < 0.0:
                    # Ground plane z = 0: no penetration, no bounce, friction stops sliding.
                    airborne = zv[0, j] > 0.0 or zv[1, j] < 0.0
                    if airborne and s[5, j] < 0.0 and math.isnan(touch[j]):
                        touch[j] = -s[5, j]
                    s[2, j] = 0.0
                    s[3, j] = 0.0
                    s[4, j] = 0.0
                    s[5, j] = max(s[5, j], 0.0)
                    s[10, j] = 0.0
                    s[11, j] = 0.0
                    s[12, j] = 0.0


@jit
def _load_params(params, i0, nb, pb):
    shared = params.shape[0] == 1
    for j in range(nb):
        src = 0 if shared else i0 + j
        for k in range(PARAM_DIM):
            pb[k, j] = params[src, k]


@jit
def _load_inputs(t, i0, nb, cmds, fext, text, pb, c, fe, te):
    """Clipped commands and external inputs of step t for vehicles i0 .. i0 + nb (SoA)."""
    tf = t if fext.shape[0] > 1 else 0
    tt = t if text.shape[0] > 1 else 0
    for j in range(nb):
        i = i0 + j
        for r in range(4):
            c[r, j] = min(max(cmds[t, i, r], 0.0), pb[P_WMAX, j])
        jf = i if fext.shape[1] > 1 else 0
        jt = i if text.shape[1] > 1 else 0
        for r in range(3):
            fe[r, j] = fext[tf, jf, r]
            te[r, j] = text[tt, jt, r]


@jit
def _run_block(b, params, states, cmds, fext, text, dt, substeps, integ, drag, ground, out,
               touch_out):
    """Vehicles of block b through all T steps. out is None-like (0 rows) for in-place use."""
    n = states.shape[0]
    i0 = b * BLOCK
    nb = min(BLOCK, n - i0)
    pb = np.empty((PARAM_DIM, BLOCK))
    s = np.empty((13, BLOCK))
    w = np.empty((4, BLOCK))
    fe = np.empty((3, BLOCK))
    te = np.empty((3, BLOCK))
    work = np.zeros((SCRATCH_ROWS, 13, BLOCK))
    touch = np.empty(BLOCK)
    _load_params(params, i0, nb, pb)
    for j in range(nb):
        for r in range(13):
            s[r, j] = states[i0 + j, r]
        for r in range(4):
            w[r, j] = states[i0 + j, 13 + r]
    c = work[CMD, :4]
    steps = cmds.shape[0]
    record = out.shape[0] > 0
    for t in range(steps):
        _load_inputs(t, i0, nb, cmds, fext, text, pb, c, fe, te)
        advance_block(pb, s, w, fe, te, dt, substeps, integ, drag, ground, work, touch, nb)
        for j in range(nb):
            touch_out[t, i0 + j] = touch[j]
        if record:
            for j in range(nb):
                for r in range(13):
                    out[t + 1, i0 + j, r] = s[r, j]
                for r in range(4):
                    out[t + 1, i0 + j, 13 + r] = w[r, j]
    if not record:  # in place: the final state goes back into `states`
        for j in range(nb):
            for r in range(13):
                states[i0 + j, r] = s[r, j]
            for r in range(4):
                states[i0 + j, 13 + r] = w[r, j]


@jit
def run_serial(params, states, cmds, fext, text, dt, substeps, integ, drag, ground, out, touch):
    """Integrate all vehicles on one core (see `_run_block`)."""
    for b in range((states.shape[0] + BLOCK - 1) // BLOCK):
        _run_block(b, params, states, cmds, fext, text, dt, substeps, integ, drag, ground, out,
                   touch)


@jit_parallel
def run_parallel(params, states, cmds, fext, text, dt, substeps, integ, drag, ground, out, touch):
    """Integrate all vehicles, blocks spread over all cores (see `_run_block`)."""
    for b in prange((states.shape[0] + BLOCK - 1) // BLOCK):
        _run_block(np.int64(b), params, states, cmds, fext, text, dt, substeps, integ, drag,
                   ground, out, touch)


@jit
def derivative_batch(params, state, cmds, fext, text, drag, out):
    """Full 17-state derivative at `state` with rotor commands `cmds` (tests and analysis)."""
    n = state.shape[0]
    pb = np.empty((PARAM_DIM, 1))
    s = np.empty((13, 1))
    w = np.empty((4, 1))
    fe = np.empty((3, 1))
    te = np.empty((3, 1))
    c = np.empty((4, 1))
    d = np.empty((13, 1))
    cm = cmds.reshape((1, n, 4))
    for i in range(n):
        _load_params(params[i:i + 1] if params.shape[0] > 1 else params, 0, 1, pb)
        _load_inputs(0, i, 1, cm, fext.reshape((1,) + fext.shape), text.reshape((1,) + text.shape),
                     pb, c, fe, te)
        for r in range(13):
            s[r, 0] = state[i, r]
        for r in range(4):
            w[r, 0] = state[i, 13 + r]
        derivative_block(pb, s, w, fe, te, drag, d, 1)
        for r in range(13):
            out[i, r] = d[r, 0]
        tau = pb[P_TAU, 0]
        for r in range(4):
            out[i, 13 + r] = (c[r, 0] - w[r, 0]) / tau if tau > 0.0 else 0.0
