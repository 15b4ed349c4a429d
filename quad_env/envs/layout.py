"""Every array layout of the env step, written once: the compiled step (`kernels`), `QuadCore`
and the baselines read their offsets here.

Per vehicle: the episode buffer (float64), a block of per-step noise and a block of reset draws.
Per step: the observation and three info arrays. Constant vectors: the env's (`E_*`), the start
distribution's (`S_*`) and the task's (`quad_env.tasks.checks.C_*`).
"""

from __future__ import annotations

from ..dynamics.layout import LANE_ROWS
from ..tasks.checks import A_DIM

# ---- episode buffer `episode` (N, EP_DIM) float64: what an episode carries besides the
# 17-value simulator state
EP_ERR_AVG = 0  # 0:3 moving average of the observed position error [m]
EP_GUST = 3  # 3:6 gust force, world [N]
EP_WIND = 6  # 6:9 mean wind force, world [N]
EP_SQ_ERR, EP_MAX_ERR, EP_MAX_HEAD, EP_ENERGY, EP_RETURN, EP_TOUCHDOWN = 9, 10, 11, 12, 13, 14
EP_AIRBORNE, EP_LANDED = 15, 16  # flags 1/0: climbed above the airborne height; has landed
EP_K, EP_STEPS = 17, 18  # reference index k (t = k dt) and steps in this episode (integers)
EP_ACC = 19  # 19:23 the task's accumulators (quad_env.tasks.checks A_*)
# 23:30 the episode's parameter mismatch, relative: mass, Ixx, Iyy, Izz, k_t, k_m, motor tau
EP_MISMATCH = EP_ACC + A_DIM
MISMATCH_DIM = 7
# the filter of the filtered observation (`estimate`): estimated position 0:3 and velocity
# 3:6, world; disturbance acceleration 6:9; the nominal thrust acceleration at the last
# observation 9:12 (the prediction's input)
EP_FILT = EP_MISMATCH + MISMATCH_DIM
FILT_POS, FILT_VEL, FILT_DIST, FILT_ACC = 0, 3, 6, 9
FILT_STATE_DIM = 12
EP_ACT_HIST = EP_FILT + FILT_STATE_DIM  # then the last k actions, newest first (4 k values)
EP_DIM = EP_ACT_HIST  # without an action history

# ---- per-step noise (N, NOISE_BLOCK, NOISE_DIM) standard normal, one row per step
NOISE_GUST = 0  # 0:3 gust innovation
NOISE_OBS_POS = 3  # 3:6 observed position
NOISE_OBS_VEL = 6  # 6:9 observed velocity
NOISE_OBS_RATE = 9  # 9:12 observed body rates
NOISE_ROTOR = 12  # 12:16 actuator noise of rotors 1..4
NOISE_DIM = 16

# ---- reset draws (N, RESET_BLOCK, RESET_DRAWS) uniform in [0, 1), one row per reset
DRAW_START = 0  # start time (row floor(draw * S_SPAN_STEPS) of the reference)
DRAW_POS = 1  # 1:4 position offset
DRAW_ATT = 4  # 4:7 roll, pitch, yaw offsets
DRAW_VEL = 7  # 7:10 velocity offset
DRAW_RATE = 10  # 10:13 body-rate offset
DRAW_MASS, DRAW_INERTIA = 13, 14  # mass factor; 14:17 inertia factors
DRAW_KT, DRAW_KM, DRAW_TAU = 17, 18, 19  # thrust, moment coefficient and motor lag factors
DRAW_WIND = 20  # 20:22 mean wind magnitude and direction
RESET_DRAWS = 22
DRAW_GUIDED = 22  # with a guided-start fraction only: whether the episode starts on the reference

# ---- lane buffers (N / LANES, ENV_LANE_ROWS * LANES) float64: the dynamics' rows
# (quad_env.dynamics.layout), then the env's own per step
LANE_EFFORT = LANE_ROWS  # the effort term's mean squared action deviation
ENV_LANE_ROWS = LANE_ROWS + 1

# ---- observation: the first OBS_BASE_DIM values are every task's (the env docstring's table),
# then the task's own (Circle's previews, the Maneuver's phase and next target). Offsets:
OBS_POS_ERR = 0  # 0:3 position error, world [m]
OBS_VEL = 3  # 3:6 velocity, world [m/s]
OBS_VEL_ERR = 6  # 6:9 velocity error, world [m/s]
OBS_ROT = 9  # 9:18 rotation matrix body to world, row-major
OBS_RATES = 18  # 18:21 body angular rates [rad/s]
OBS_ROTORS = 21  # 21:25 rotor speeds, 2 w / omega_max - 1
OBS_YAW_ERR = 25  # 25:27 sin, cos of the yaw error
OBS_ERR_AVG = 27  # 27:30 recent mean of the observed position error [m]
OBS_BASE_DIM = 30
# per preview time: reference minus own position 0:3, velocity 3:6, sin and cos of the yaw 6:8
OBS_PREVIEW_DIM = 8
# Options at the end of the observation: the action history (4 k values, newest first), the
# filtered block (estimated position error 0:3, velocity error 3:6, disturbance acceleration
# 6:9), then the privileged block (for critics): true position error 0:3, true velocity
# error 3:6, true body rates 6:9, disturbance force (wind and gust, world) 9:12, the parameter
# mismatch 12:19.
PRIV_POS_ERR, PRIV_VEL_ERR, PRIV_RATES, PRIV_FORCE, PRIV_MISMATCH = 0, 3, 6, 9, 12
PRIVILEGED_DIM = PRIV_MISMATCH + MISMATCH_DIM
FILTERED_DIM = 9

# ---- reference tables (1 + previews, K, REF_DIM): row k = the reference at t = k dt (+ h)
REF_POS, REF_VEL, REF_YAW, REF_PHASE, REF_COS, REF_SIN = 0, 3, 6, 7, 8, 9  # cos, sin of the yaw
REF_PROGRESS = 10  # the elapsed share of the current phase, 0 to 1 (1 after the reference)
REF_DIM = 11

# ---- info: three key-major arrays per step, one per value type (each key one contiguous row
# of N values): floats (INFO_DIM, N) float64, counts (COUNT_DIM, N) int64, flags (FLAG_DIM, N)
# bool. The compiled step writes each value in its final type: no conversions in Python.
REWARD_KEYS = ("position", "velocity", "heading", "alive", "rates", "effort", "terminal",
               "takeoff", "flare", "flare_height")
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
INFO_ROW = {k: j for keys in (FLOAT_KEYS, INT_KEYS, BOOL_KEYS) for j, k in enumerate(keys)}

# ---- env constants `env_consts` (float64): time step, dynamics, action map, perturbations,
# reward weights, observation options
(E_DT, E_SUBSTEPS, E_INTEG, E_DRAG, E_W_HOVER, E_W_MAX, E_NORMALIZED, E_N_PREV, E_PHASE_OBS,
 E_N_PHASES, E_ERR_DECAY, E_KT_NOMINAL, E_BATTERY_WH, E_ACT_NOISE, E_GUST_STD, E_GUST_PHI,
 E_OBS_POS, E_OBS_VEL, E_OBS_RATE, E_NOISE, E_DELAY, E_MAX_STEPS) = range(22)
# E_MAX_STEPS: the vector env's time limit (0: none)
E_WEIGHTS = 22  # 22:32 the reward weights, in REWARD_WEIGHTS order
(E_MAX_POS_ERR, E_ACT_HIST, E_OBS_ACT_HIST, E_PRIVILEGED, E_OBS_PRIVILEGED,
 E_R_MAX, E_HEAD_COSINE, E_MAX_YAW_ERR, E_FILTERED, E_OBS_FILTERED, E_FILT_KT_M,
 E_GRAVITY) = range(32, 44)
E_FILT_GAIN = 44  # 44:50 the filter's steady gain (3, 2), row-major
E_PROGRESS, E_OBS_PROGRESS = 50, 51  # 1 with the phase's progress observed; where it is
E_LANDING_WINDOW = 52  # [s] the Maneuver's full landing bonus from this long before 37 s
E_LANDING_SHARPNESS = 53  # the landing quality's speed factor k (1: v1's curve)
E_DIM = 54  # E_MAX_POS_ERR: terminate beyond this position error [m] (0: never); E_ACT_HIST:
# actions in the history, E_OBS_ACT_HIST and E_OBS_PRIVILEGED where they start in the
# observation; E_R_MAX: the best step reward (the landing bonus pays it per step);
# E_HEAD_COSINE: 1 for v0's broad heading term (1 + cos e) / 2, 0 for v1's 1 - |e| / pi;
# E_MAX_YAW_ERR: terminate beyond this heading error [rad] (0: never); E_FILTERED: 1 with the
# filtered block, E_OBS_FILTERED where it starts; E_FILT_KT_M: nominal k_t / mass
# the reward's weights, as the env's keyword arguments name them
REWARD_WEIGHTS = ("position_weight", "velocity_weight", "heading_weight", "alive_weight",
                  "rate_weight", "effort_weight", "crash_penalty", "takeoff_weight",
                  "flare_weight", "flare_height_weight")
(RW_POS, RW_VEL, RW_HEAD, RW_ALIVE, RW_RATE, RW_EFFORT, RW_CRASH, RW_TAKEOFF,
 RW_FLARE, RW_FLARE_HEIGHT) = range(E_WEIGHTS, E_WEIGHTS + 10)

# ---- start constants `start_consts` (float64): start distribution and parameter mismatch;
# spreads are already scaled by the start_spread factor
(S_POS_SPREAD, S_VEL_SPREAD, S_ATT_SPREAD, S_RATE_SPREAD, S_YAW_SPREAD, S_ON_GROUND,
 S_W_HOVER, S_AIRBORNE_H, S_RANDOMIZE, S_MASS, S_INERTIA, S_KT, S_KM, S_TAU,
 S_WIND, S_SUBSTEP_DT, S_SPAN_STEPS, S_GUIDED, S_RANDOM_SHARE, S_AIRBORNE_ROW,
 S_SPAN_LO) = range(21)
S_DIM = 21  # S_SUBSTEP_DT: dt / substeps [s]; S_SPAN_STEPS: start rows span, in steps;
# S_SPAN_LO: the first row a random start may take, in steps;
# S_GUIDED: the fraction of episodes that start on the reference, at rest, level;
# S_RANDOM_SHARE: the fraction that starts at a random time (the others at t = 0);
# S_AIRBORNE_ROW: an episode started at this reference row or later has taken off (the first
# row where the reference is above the airborne height; never for tasks that start aloft)
