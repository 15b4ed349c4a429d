"""Compiled (numba) 6-DOF quadrotor dynamics. Pure functions of (params, state, commands).

Why numba: plain numpy RK4 runs ~2,700 single steps/s (Python overhead per step); a compiled
loop removes that limit (`docs/speed.md`). Vehicles are integrated in blocks of up to LANES,
held in a lane buffer (structure of arrays, layout in `quad_env.dynamics.layout`), so that LLVM
computes several vehicles at once in SIMD lanes (`advance_lanes`); large batches run as ranges
of blocks on several threads (`quad_env.threads`). The arithmetic is strict IEEE (no
fast-math): a vehicle gets the same bits in a SIMD lane as in the scalar loop that takes a
block's last vehicles or a lone vehicle, alone or in a batch of 4096 (a test checks it).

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
from ..compilation import inline, jit, jit_nogil, kernel, typed_inline
from ..rotations import rotmat_rows
from ..threads import DONE, atomic_add, claim
from .layout import (L_CMD, L_DECAY, L_FORCE, L_PARAM, L_STATE, L_TORQUE, L_TOUCH, LANE_ROWS,
                     LANES, P_ARM, P_DRAG_LIN, P_DRAG_QUAD, P_G, P_INV_I, P_INV_MASS, P_IXX,
                     P_IYY, P_IZZ, P_KM, P_KT, P_TAU, P_WMAX, PARAM_DIM, STATE_DIM)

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


# typed once (a literal row would compile one version each)
@typed_inline("UniTuple(float64, 3)(float64[::1], int64, int64)")
def _lanes3(buf, row, j):
    """Rows row .. row + 2 of lane j of the buffer buf, as a tuple.

    Explicit indices: with views of the buffer, or with loops over the rows, LLVM did not
    vectorize the loop over the lanes."""
    b = row * LANES + j
    return buf[b], buf[b + LANES], buf[b + 2 * LANES]


@typed_inline("UniTuple(float64, 4)(float64[::1], int64, int64)")
def _lanes4(buf, row, j):
    """Rows row .. row + 3 of lane j, as a tuple (see `_lanes3`)."""
    b = row * LANES + j
    return buf[b], buf[b + LANES], buf[b + 2 * LANES], buf[b + 3 * LANES]


@inline
def _lane_params(buf, j):
    """The PARAM_DIM parameters of lane j, as a tuple (derivative indexes it by constants)."""
    return (_lanes4(buf, L_PARAM, j) + _lanes4(buf, L_PARAM + 4, j) + _lanes4(buf, L_PARAM + 8, j)
            + _lanes4(buf, L_PARAM + 12, j) + _lanes4(buf, L_PARAM + 16, j))


@inline
def _lane_state(buf, j):
    """(13-tuple rigid state, 4-tuple rotor speeds) of lane j."""
    return ((_lanes3(buf, L_STATE, j) + _lanes3(buf, L_STATE + 3, j) + _lanes4(buf, L_STATE + 6, j)
             + _lanes3(buf, L_STATE + 10, j)), _lanes4(buf, L_STATE + 13, j))


@inline
def _lane_store(buf, j, s, w):
    """Write the state tuples s, w into lane j (explicit indices, as `_lanes3`)."""
    b = L_STATE * LANES + j
    buf[b], buf[b + LANES], buf[b + 2 * LANES] = s[0], s[1], s[2]
    buf[b + 3 * LANES], buf[b + 4 * LANES], buf[b + 5 * LANES] = s[3], s[4], s[5]
    buf[b + 6 * LANES], buf[b + 7 * LANES], buf[b + 8 * LANES] = s[6], s[7], s[8]
    buf[b + 9 * LANES], buf[b + 10 * LANES], buf[b + 11 * LANES] = s[9], s[10], s[11]
    buf[b + 12 * LANES], buf[b + 13 * LANES], buf[b + 14 * LANES] = s[12], w[0], w[1]
    buf[b + 15 * LANES], buf[b + 16 * LANES] = w[2], w[3]


@inline
def _lane_inputs(buf, j):
    """Lane j's parameters, state, command, external force and torque, and the motor lag's
    decay factors over no time, half a substep and a whole substep."""
    p = _lane_params(buf, j)
    s, w = _lane_state(buf, j)
    e_half = buf[L_DECAY * LANES + j]
    e_start = 1.0 if p[P_TAU] > 0.0 else 0.0  # an ideal motor is at its command
    return (p, s, w, _lanes4(buf, L_CMD, j), _lanes3(buf, L_FORCE, j), _lanes3(buf, L_TORQUE, j),
            e_start, e_half, e_half * e_half)


@inline
def _lane_finish(buf, j, s, w, s0, ground):
    """Normalise the quaternion of the new state s, apply the ground plane (s0: the state
    before the substep), and store s and the rotor speeds w into lane j."""
    qn = math.sqrt(s[6] * s[6] + s[7] * s[7] + s[8] * s[8] + s[9] * s[9])
    s = (s[0], s[1], s[2], s[3], s[4], s[5], s[6] / qn, s[7] / qn, s[8] / qn, s[9] / qn,
         s[10], s[11], s[12])
    if ground and (s[2] < 0.0 or (s[2] == 0.0 and s[5] < 0.0)):
        # Ground plane z = 0: no penetration, no bounce, friction stops sliding. A vehicle that
        # rested on it keeps its place and attitude (the substep's creep from forces and
        # torques the ground takes up is undone); one that touched down keeps where it hit.
        airborne = s0[2] > 0.0 or s0[5] < 0.0
        t = L_TOUCH * LANES + j
        if airborne and s[5] < 0.0 and math.isnan(buf[t]):
            buf[t] = -s[5]
        h = s if airborne else s0  # horizontal place and attitude from here
        s = (h[0], h[1], 0.0, 0.0, 0.0, max(s[5], 0.0), h[6], h[7], h[8], h[9],
             0.0, 0.0, 0.0)
    _lane_store(buf, j, s, w)


# One substep h of the vehicle in lane j of the buffer buf, in place, one function per
# integrator (see `advance_lanes`).
@inline
def _substep_rk4(buf, j, h, drag, ground):
    p, s, w, c, fe, te, e_start, e_half, e_full = _lane_inputs(buf, j)
    wb = _lag(w, c, e_half)
    k1 = derivative(p, s, _lag(w, c, e_start), fe, te, drag)
    k2 = derivative(p, _axpy(s, 0.5 * h, k1), wb, fe, te, drag)
    k3 = derivative(p, _axpy(s, 0.5 * h, k2), wb, fe, te, drag)
    wc = _lag(w, c, e_full)
    k4 = derivative(p, _axpy(s, h, k3), wc, fe, te, drag)
    _lane_finish(buf, j, _rk4_sum(s, h, k1, k2, k3, k4), wc, s, ground)


@inline
def _substep_report(buf, j, h, drag, ground):
    p, s, w, c, fe, te, e_start, e_half, e_full = _lane_inputs(buf, j)
    k = derivative(p, s, _lag(w, c, e_start), fe, te, drag)
    _lane_finish(buf, j, _report_step(s, h, k), _lag(w, c, e_full), s, ground)


@inline
def _substep_euler(buf, j, h, drag, ground):
    p, s, w, c, fe, te, e_start, e_half, e_full = _lane_inputs(buf, j)
    k = derivative(p, s, _lag(w, c, e_start), fe, te, drag)
    _lane_finish(buf, j, _axpy(s, h, k), _lag(w, c, e_full), s, ground)


@kernel
def advance_lanes(buf, m, dt, substeps, integ, drag, ground):
    """One control step of `dt` [s] for the vehicles in lanes 0 .. m - 1 of the lane buffer buf
    (layout: `quad_env.dynamics.layout`), in place: their states, and in row L_TOUCH the
    vertical speed [m/s] at each one's first touchdown on the ground plane within the step
    (NaN if none). Commands must be clipped already. One loop over the lanes per substep and
    integrator, so that LLVM vectorizes it (it does not vectorize a loop that holds another)."""
    for j in range(m):
        buf[L_TOUCH * LANES + j] = np.nan
    h = dt / substeps
    for _ in range(substeps):
        if integ == RK4:
            for j in range(m):
                _substep_rk4(buf, j, h, drag, ground)
        elif integ == REPORT:
            for j in range(m):
                _substep_report(buf, j, h, drag, ground)
        else:
            for j in range(m):
                _substep_euler(buf, j, h, drag, ground)


@inline
def lanes_put_vehicle(buf, j, p, decay):
    """A vehicle's parameters p and motor decay factor into lane j (what stays the same from
    step to step)."""
    for r in range(PARAM_DIM):
        buf[(L_PARAM + r) * LANES + j] = p[r]
    buf[L_DECAY * LANES + j] = decay


@inline
def lanes_put_state(buf, j, x):
    """State x (17 values) into lane j."""
    for r in range(STATE_DIM):
        buf[(L_STATE + r) * LANES + j] = x[r]


@inline
def lanes_put_inputs(buf, j, c, fe):
    """A step's inputs into lane j: clipped commands c (4 values), external force fe (3)."""
    for r in range(4):
        buf[(L_CMD + r) * LANES + j] = c[r]
    for r in range(3):
        buf[(L_FORCE + r) * LANES + j] = fe[r]


@inline
def lanes_get(buf, j, x):
    """The state of lane j into x (17 values)."""
    for r in range(STATE_DIM):
        x[r] = buf[(L_STATE + r) * LANES + j]


@inline
def load_state(x):
    """(17,) array -> (13-tuple rigid state, 4-tuple rotor speeds)."""
    return ((x[0], x[1], x[2], x[3], x[4], x[5], x[6], x[7], x[8], x[9], x[10], x[11], x[12]),
            (x[13], x[14], x[15], x[16]))


@inline
def clip_cmds(c, w_max):
    """(4,) commands [rad/s] -> 4-tuple clipped to [0, w_max]."""
    return (min(max(c[0], 0.0), w_max), min(max(c[1], 0.0), w_max),
            min(max(c[2], 0.0), w_max), min(max(c[3], 0.0), w_max))


@inline
def vec3(a):
    return (a[0], a[1], a[2])


CHUNK = LANES  # vehicles advanced together, step by step, in one lane buffer


@jit
def _run_chunk(k, params, states, cmds, fext, text, dt, substeps, integ, drag, ground, out,
               touch_out, bad):
    """Vehicles of chunk k through all T steps in a lane buffer, `states` updated at the end;
    each step is also recorded into out[t + 1] unless `out` has no rows. Time runs outside the
    vehicles, so each step reads and writes contiguous rows (measured: vehicle-outer order was
    3x slower at N = 64, striding through memory). A non-finite command stops the chunk and
    leaves its flat index in bad[0] (checked here rather than by a separate pass over the
    commands in numpy, which cost 5 % of a rollout)."""
    n = states.shape[0]
    record = out.shape[0] > 0
    i0, i1 = k * CHUNK, min((k + 1) * CHUNK, n)
    m = i1 - i0
    buf = np.empty(LANE_ROWS * LANES)
    for j in range(m):
        p = params[i0 + j if params.shape[0] > 1 else 0]
        lanes_put_vehicle(buf, j, p, motor_decay(p, dt / substeps))  # once per call
        lanes_put_state(buf, j, states[i0 + j])
    for t in range(cmds.shape[0]):
        tf = t if fext.shape[0] > 1 else 0
        tt = t if text.shape[0] > 1 else 0
        for j in range(m):
            i = i0 + j
            ct = cmds[t, i]
            if not (math.isfinite(ct[0]) and math.isfinite(ct[1]) and math.isfinite(ct[2])
                    and math.isfinite(ct[3])):
                bad[0] = (t * n + i) * 4
                for q in range(m):  # the states after the steps done
                    lanes_get(buf, q, states[i0 + q])
                return
            c = clip_cmds(ct, params[i if params.shape[0] > 1 else 0, P_WMAX])
            lanes_put_inputs(buf, j, c, fext[tf, i if fext.shape[1] > 1 else 0])
            te = text[tt, i if text.shape[1] > 1 else 0]
            for r in range(3):
                buf[(L_TORQUE + r) * LANES + j] = te[r]
        advance_lanes(buf, m, dt, substeps, integ, drag, ground)
        for j in range(m):
            touch_out[t, i0 + j] = buf[L_TOUCH * LANES + j]
            if record:
                lanes_get(buf, j, out[t + 1, i0 + j])
    for j in range(m):
        lanes_get(buf, j, states[i0 + j])


@jit_nogil
def run_chunks(k0, k1, params, states, cmds, fext, text, dt, substeps, integ, drag, ground, out,
               touch, bad):
    """Integrate the vehicles of chunks k0 .. k1 - 1 on the calling thread (see `_run_chunk`)."""
    for k in range(k0, k1):
        _run_chunk(k, params, states, cmds, fext, text, dt, substeps, integ, drag, ground, out,
                   touch, bad)


@jit_nogil
def run_claimed(counter, threads, params, states, cmds, fext, text, dt, substeps, integ, drag,
                ground, out, touch, bad):
    """`_run_chunk` for ranges of chunks claimed from `counter` until none is left, on each of
    the `threads` threads of a parallel rollout (`quad_env.threads.run_claimed`); returns the
    chunks done after this thread's last range."""
    chunks = (states.shape[0] + CHUNK - 1) // CHUNK
    done = 0
    while True:
        k0, k1 = claim(counter, chunks, threads)
        if k0 >= chunks:
            return done
        for k in range(k0, k1):
            _run_chunk(k, params, states, cmds, fext, text, dt, substeps, integ, drag, ground,
                       out, touch, bad)
        done = atomic_add(counter, DONE, k1 - k0) + k1 - k0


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
