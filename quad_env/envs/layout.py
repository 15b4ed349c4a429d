"""Array layouts shared by the compiled env step (`kernels`) and `QuadCore` (written once, here).

Per-vehicle buffer `vb` (N, VB_DIM) float64: everything an episode carries besides the 17-value
simulator state. Info arrays (floats, counts, flags): what each step reports.
"""

from __future__ import annotations

from ..dynamics.layout import LANE_ROWS
from ..tasks.checks import A_DIM

# ---- per-vehicle buffer
V_ERR_AVG = 0  # 0:3 moving average of the observed position error [m]
V_GUST = 3  # 3:6 gust force, world [N]
V_WIND = 6  # 6:9 mean wind force, world [N]
V_SQ_ERR, V_MAX_ERR, V_MAX_HEAD, V_ENERGY, V_RETURN, V_TOUCHDOWN = 9, 10, 11, 12, 13, 14
V_AIRBORNE, V_LANDED = 15, 16  # flags 1/0: climbed above the airborne height; has landed
V_K, V_STEPS = 17, 18  # reference index k (t = k dt) and steps in this episode (integers)
V_ACC = 19  # 19:23 the task's accumulators (quad_env.tasks.checks A_*)
VB_DIM = V_ACC + A_DIM

# ---- lane buffers (N / LANES, ENV_LANE_ROWS * LANES) float64: the dynamics' rows
# (quad_env.dynamics.layout), then the env's own per step: the effort term's mean squared
# action deviation
X_EFFORT = LANE_ROWS
ENV_LANE_ROWS = LANE_ROWS + 1

# ---- observation: the first OBS_BASE_DIM values are every task's (the env docstring's table),
# then the task's own (Circle's previews, the Maneuver's phase and next target)
OBS_BASE_DIM = 30

# ---- reference tables: (1 + previews, K, REF_DIM), row k = the reference at t = k dt (+ h)
R_POS, R_VEL, R_YAW, R_PHASE, R_COS, R_SIN = 0, 3, 6, 7, 8, 9  # cos, sin of the yaw
REF_DIM = 10

# ---- info: three key-major arrays per step, one per value type (each key one contiguous row
# of N values): floats (INFO_DIM, N) float64, counts (COUNT_DIM, N) int64, flags (FLAG_DIM, N)
# bool. The compiled step writes each value in its final type: no conversions in Python.
REWARD_KEYS = ("position", "velocity", "heading", "alive", "rates", "effort", "terminal")
STEP_FLOAT_KEYS = ("t", "pos_err", "yaw_err", "touchdown_speed") + tuple("reward_" + k
                                                                         for k in REWARD_KEYS)
STEP_INT_KEYS = ("phase",)
STEP_BOOL_KEYS = ("touchdown", "crashed", "landed")
SUMMARY_FLOAT_KEYS = ("pos_rmse", "max_pos_err", "max_heading_err_deg", "energy_wh",
                      "battery_fraction", "touchdown_speed_final", "episode_return")
SUMMARY_INT_KEYS = ("episode_steps",)
SUMMARY_BOOL_KEYS = ("is_success", "has_touchdown")
STEP_KEYS = STEP_FLOAT_KEYS + STEP_INT_KEYS + STEP_BOOL_KEYS  # reported every step
SUMMARY_KEYS = SUMMARY_FLOAT_KEYS + SUMMARY_INT_KEYS + SUMMARY_BOOL_KEYS  # the episode so far
INFO_KEYS = STEP_KEYS + SUMMARY_KEYS
FLOAT_KEYS = STEP_FLOAT_KEYS + SUMMARY_FLOAT_KEYS  # rows of each array: step keys first
INT_KEYS = STEP_INT_KEYS + SUMMARY_INT_KEYS
BOOL_KEYS = STEP_BOOL_KEYS + SUMMARY_BOOL_KEYS
INFO_DIM, COUNT_DIM, FLAG_DIM = len(FLOAT_KEYS), len(INT_KEYS), len(BOOL_KEYS)
I_ = {k: j for keys in (FLOAT_KEYS, INT_KEYS, BOOL_KEYS) for j, k in enumerate(keys)}  # rows

# ---- env constants vector `ec` (float64): time step, dynamics, action map, perturbations
(E_DT, E_SUBSTEPS, E_INTEG, E_DRAG, E_W_HOVER, E_W_MAX, E_NORMALIZED, E_N_PREV, E_PHASE_OBS,
 E_N_PHASES, E_ERR_DECAY, E_KT_NOMINAL, E_BATTERY_WH, E_ACT_NOISE, E_GUST_STD, E_GUST_PHI,
 E_OBS_POS, E_OBS_VEL, E_OBS_RATE, E_NOISE, E_DELAY, E_MAX_STEPS) = range(22)
E_DIM = 22  # E_MAX_STEPS: the vector env's time limit (0: none)

# ---- reset constants vector `rc` (float64): start distribution and parameter mismatch
(RC_POS_SPREAD, RC_VEL_SPREAD, RC_ATT_SPREAD, RC_RATE_SPREAD, RC_YAW_SPREAD, RC_ON_GROUND,
 RC_W_HOVER, RC_AIRBORNE_H, RC_RANDOMIZE, RC_MASS, RC_INERTIA, RC_KT, RC_KM, RC_TAU,
 RC_WIND, RC_HALF_SUBSTEP, RC_SPAN_STEPS) = range(17)
RC_DIM = 17  # spreads are already scaled by the start_spread factor; RC_SPAN_STEPS: start rows
# are floor(uniform draw * span_steps)
