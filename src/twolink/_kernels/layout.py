"""Named layouts of the arrays the compiled kernels take; no numba here.

The kernels work on flat float64 arrays. Every column, index and code of
those arrays is named once, in this module, and used by name on both sides:
by the producers that pack them in numpy (:class:`twolink.Arm`,
:class:`twolink.Env`, :class:`twolink.trajectory.Polynomial` and each
controller's ``kernel_spec``) and by the kernels that read them. numba sees
the module-level integers as compile-time constants, so naming costs nothing.

Arrays:

``P``, shape (P_SIZE,)
    An arm's lumped parameters, :class:`twolink._model.Params` in order: lengths, inertias,
    gravity terms and base (the ``P_`` columns up to ``P_BY``), the constant part of ``M12``
    (``P_D12``, which differs from ``P_D`` by the rotor's terms), the joint friction
    (``P_B1`` .. ``P_CF2``) and ``P_FRICTION``, 1.0 if any friction is nonzero (the kernels skip
    the friction's ``atan`` without it).
``W``, shape (n_walls, W_SIZE)
    One row per wall: start point, unit tangent, unit normal pointing away
    from the arm's base, length, slab thickness, contact stiffness and
    damping, friction coefficient and its regularising speed.
``PL``, shape (B, PL_SIZE)
    One quintic plan per arm: coefficients ``c0..c5`` of each joint in
    normalised time, duration ``T``, start time, end position, the end rate
    times ``T`` and the end time (past the end a plan goes on at its end rate).
``C``, shape (B, n)
    One row of controller constants per arm, laid out per controller kind
    (the ``CT_``, ``PD_``, ``IMP_`` and ``WP_`` columns below; 2x2 matrices
    row-major; flags 0/1).
``R``, shape (R_SIZE,)
    A loop's settings (the ``R_`` entries): kind, integrator, steps, period, substeps, recording,
    the call's first and end step, time step, start time, divergence limit, torque limits.
``X``, shape (X_SIZE, B)
    The arms' state, in and out, one row per quantity and one column per arm (structure of
    arrays, so that the loops over arms run in SIMD lanes; the ``X_`` rows).
``S``, shape (S_SIZE,)
    The lab stepper's state of one arm, in and out: the ``X_`` rows, then the ``S_`` entries.
``WK``, shape (blocks, WK_SIZE, BLOCK)
    The batch loop's own work array, in blocks of ``BLOCK`` arms: the ``X_`` rows, then scratch
    rows (``SC_``: the sines, the walls' force at the start of a step, the phase each arm reached).

An edit here makes every kernel module built from this one recompile: the
loader stamps a module's cached machine code with a hash of all the sources
it is built from (:func:`twolink._kernels.cache.source_stamp`), not of its
own file alone as numba would.
"""

from __future__ import annotations

# ------------------------------------------------------------- arm parameters
P_L1, P_L2, P_A, P_B, P_D, P_G1, P_G2, P_BX, P_BY = range(9)
P_D12, P_B1, P_B2, P_CF1, P_CF2, P_FRICTION = range(9, 15)
P_SIZE = 15

# ------------------------------------------------------------------ wall table
(W_AX, W_AY, W_UX, W_UY, W_NX, W_NY, W_LENGTH, W_THICKNESS, W_STIFFNESS, W_DAMPING, W_FRICTION,
 W_V_EPS) = range(12)
W_SIZE = 12

# ------------------------------------------------------------------ plan table
PL_C1 = 0          # c0..c5 of joint 1: columns PL_C1 .. PL_C1 + 5
PL_C2 = 6          # c0..c5 of joint 2
PL_DURATION = 12
PL_T0 = 13
PL_END1, PL_END2 = 14, 15
PL_VEND1, PL_VEND2 = 16, 17
PL_T_END = 18
PL_SIZE = 19
PL_DEGREE = 5

# ----------------------------------------------------------- integrator codes
RK4, SEMI_IMPLICIT_EULER = 0, 1
METHODS = {"rk4": RK4, "semi-implicit-euler": SEMI_IMPLICIT_EULER}

# ------------------------------------------------------------ controller kinds
PASSIVE, COMPUTED_TORQUE, PD_GRAVITY, IMPEDANCE, WALL_PUSH = range(5)
# A torque held from an earlier controller tick (a zero-order hold, as a user's law at its own period):
# at a tick the lab stepper applies C[0, HT_TAU1:HT_TAU2 + 1] (before saturation) and computes nothing.
HELD_TORQUE = 5

# Phase names per kind, by code: the kernels switch phases by code.
PHASES = {
    PASSIVE: ("passive",),
    COMPUTED_TORQUE: ("move", "hold"),
    PD_GRAVITY: ("move", "hold"),
    IMPEDANCE: ("spring", "move", "drag"),
    WALL_PUSH: ("move", "approach", "push"),
    HELD_TORQUE: ("run",),
}
MOVE, HOLD = 0, 1                       # computed torque, PD gravity
SPRING, IMP_MOVE, DRAG = 0, 1, 2        # impedance
WP_MOVE, APPROACH, PUSH = 0, 1, 2       # wall push

# Computed torque: gains per joint, whether any integral gain is set, the plan's end time.
CT_KP1, CT_KP2, CT_KD1, CT_KD2, CT_KI1, CT_KI2, CT_ANY_KI, CT_T_END = range(8)
CT_SIZE = 8

# PD with gravity compensation: gains, whether a plan is followed, the step goal, the plan's end time.
PD_KP1, PD_KP2, PD_KD1, PD_KD2, PD_HAS_PLAN, PD_QG1, PD_QG2, PD_T_END = range(8)
PD_SIZE = 8

# Impedance. The spring law reads a stiffness at column o (4 values) and its damping at o + 4,
# for o = IMP_K (the spring) or IMP_DRAG_K (the drag coupling).
IMP_K = 0              # K row-major, 4 columns
IMP_B = 4              # B row-major
IMP_GC = 8             # gravity compensation flag
IMP_REST = 9           # rest point, 2 columns
IMP_DRAG_K = 11        # drag stiffness, 4 columns
IMP_DRAG_B = 15        # drag damping, 4 columns
IMP_DRAG_TARGET = 19   # drag point, 2 columns
IMP_KP = 21            # move gains per joint, 2 columns
IMP_KD = 23
IMP_RELEASE_AT = 25    # end of a location-mode move (s)
IMP_SIZE = 26
IMP_DAMPING_OFFSET = 4
assert IMP_B - IMP_K == IMP_DRAG_B - IMP_DRAG_K == IMP_DAMPING_OFFSET

# Wall push: set force and force gains, normal damping, tangential spring, contact threshold,
# contact point, wall normal and tangent, move gains, approach speed, the move's end time.
(WP_FORCE, WP_KF, WP_KI, WP_BN, WP_KT, WP_BT, WP_THRESHOLD, WP_CX, WP_CY, WP_NX, WP_NY, WP_UX, WP_UY,
 WP_KP1, WP_KP2, WP_KD1, WP_KD2, WP_APPROACH_SPEED, WP_T_END) = range(19)
WP_SIZE = 19

# The tracking law's gains sit in four columns in this order for every kind that tracks a plan with
# computed torque: kp1, kp2, kd1, kd2 from CT_KP1, IMP_KP and WP_KP1.
TRACK_KP1, TRACK_KP2, TRACK_KD1, TRACK_KD2 = range(4)
assert (CT_KP2 - CT_KP1, CT_KD1 - CT_KP1, CT_KD2 - CT_KP1) == (TRACK_KP2, TRACK_KD1, TRACK_KD2)
assert (IMP_KP + 1 - IMP_KP, IMP_KD - IMP_KP, IMP_KD + 1 - IMP_KP) == (TRACK_KP2, TRACK_KD1, TRACK_KD2)
assert (WP_KP2 - WP_KP1, WP_KD1 - WP_KP1, WP_KD2 - WP_KP1) == (TRACK_KP2, TRACK_KD1, TRACK_KD2)

# Held torque: the torque before saturation (N m).
HT_TAU1, HT_TAU2 = range(2)
HT_SIZE = 2

# The underactuated arm's swing-up laws (twolink._kernels.swingup). Energy swing-up: the active joint
# (0/1), the outer loop's gains, the upright energy, the upright LQR's gain (4) and cost-to-go S (16,
# row-major), its region's level rho, the level factor of the fall back to swinging, the torque limit,
# the command filter's time constant, and whether the loop's phase follows the arm's (a single arm).
ENERGY_SWINGUP, TVLQR = 6, 7
PHASES[ENERGY_SWINGUP] = ("swing", "balance")
PHASES[TVLQR] = ("track", "balance", "swing")
TVP_TRACK, TVP_BALANCE, TVP_SWING = 0.0, 1.0, 2.0     # TVLQR's phase codes, as the arm's i2 holds them
(ES_ACTIVE, ES_KP, ES_KD, ES_KE, ES_E_UP) = range(5)
ES_K = 5               # 4 columns
ES_S = 9               # 16 columns
ES_RHO, ES_FALLBACK, ES_LIMIT, ES_SMOOTHING, ES_REPORT = range(25, 30)
ES_SIZE = 30
# TVLQR: its start time (s), step (s), steps N, early balance, fallback (0/1), the errors that start the
# re-swing (rad, rad/s), the balance's level factor, whether the loop's phase follows the arm's; an energy
# swing-up block at TV_ES (the balance and the fallback); then per step k, TV_ROW columns from
# TV_TABLE + TV_ROW k: the gain K_k (4), the nominal state x_k (4) and torque u_k on the active joint.
TV_T0, TV_DT, TV_N, TV_EARLY, TV_FALLBACK, TV_ERR_Q, TV_ERR_V, TV_LEVEL, TV_REPORT = range(9)
TV_ES = 9
TV_TABLE = TV_ES + ES_SIZE
TV_ROW = 9

C_SIZE = {PASSIVE: 1, COMPUTED_TORQUE: CT_SIZE, PD_GRAVITY: PD_SIZE, IMPEDANCE: IMP_SIZE, WALL_PUSH: WP_SIZE,
          HELD_TORQUE: HT_SIZE, ENERGY_SWINGUP: ES_SIZE, TVLQR: TV_TABLE}   # (TVLQR's rows: + TV_ROW N)

# --------------------------------------------------------------- loop settings R
# What every loop over time is told (one float64 array, so that no kernel takes a long row of scalars):
# the controller kind, the integrator, the steps, the controller period in steps, the physics substeps
# per step, the recorded rows (every-th step and the last; 0: the last alone), the first step and the
# end of this call (the batch loop and the lab's stepper run a part of a run per call), the first
# controller tick of the call's sampled plan, the step (s), the start time (s), the joint rate counted
# as divergence (rad/s) and the torque limits (N m, inf for none). Integers are stored exactly.
(R_KIND, R_METHOD, R_N, R_M, R_SUBSTEPS, R_EVERY, R_K0, R_K1, R_TICK0, R_DT, R_T0, R_QD_LIMIT, R_LIM1,
 R_LIM2) = range(14)
R_SIZE = 14

# ------------------------------------------------------------ whole-run events
# EV[p - 1] is the step at which the run switched into phase p (1, 2), -1 if never;
# EV[EV_FINAL_PHASE] is the final phase of the last arm (the batch loop: the phase in and out).
EV_FINAL_PHASE = 3
EV_SIZE = 4

# ---------------------------------------------- an arm's state: X (batch loop), S (lab stepper)
# The batch loop keeps these rows per arm (X[row, arm]); the lab stepper's state S of one arm is the
# same rows, then its own entries.
X_Q1, X_Q2, X_QD1, X_QD2 = 0, 1, 2, 3
X_TAU1, X_TAU2 = 4, 5        # the torque latched at the last controller tick
X_FC1, X_FC2 = 6, 7          # sensed contact force (by the arm on the walls)
X_SAT1, X_SAT2 = 8, 9        # 0/1
X_I1, X_I2 = 10, 11          # the controller's integral terms
X_SIZE = 12
S_PHASE = X_SIZE             # the phase code, in and out
S_SUBSTEPS = X_SIZE + 1      # the substeps in effect, in and out
S_TICKED = X_SIZE + 2        # out: whether a controller tick ran
S_STATUS = X_SIZE + 3        # out: DONE, PHASE_CHANGED or DIVERGED
S_TICK_FC1, S_TICK_FC2 = X_SIZE + 4, X_SIZE + 5  # out: the sensed contact force the last tick ran with (if one ran)
S_SIZE = X_SIZE + 6
DONE, PHASE_CHANGED, DIVERGED = 0, 1, 2
# The batch loop's work array WK: the X rows, then scratch rows.
SC_S1, SC_C1, SC_S2, SC_C2 = 12, 13, 14, 15   # in WK: sin, cos of q1 and q2
SC_FX, SC_FY = 16, 17                         # the walls' force on the end effector (N)
SC_PHASE = 18                                 # the phase code an arm's law reached at a tick
WK_SIZE = 19
assert SC_S1 == X_SIZE
# Arms per block of WK. A compile-time constant, so that LLVM sees the rows of a block a constant
# distance apart, knows that they do not overlap and vectorises the passes without runtime checks.
BLOCK = 512

# ---------------------------------------------- perturbations of a whole run (twolink.sim.Perturbations)
# PR, shape (B, PR_SIZE), one row per arm: the noise sigmas (measured q1, q2 in rad, qd1, qd2 in rad/s, then the
# motor's tau1, tau2 in N m), the measurement filter's alpha (q1, q2, qd1, qd2; 1: none), the motor's response
# factor per joint and the measurement delay in steps. ZM, shape (B, steps, 4), and ZT, (B, steps, 2): the standard
# normals of each step of the measurement and of the motor, arm by arm (no steps: no such noise). EXT, shape
# (steps, B, 2): the external torque (N m) of each step (zero past its rows). H, shape (B, delay + 1, 4): the
# loop's ring of the last true states.
PR_SIG = 0        # 6 columns
PR_ALPHA = 6      # 4 columns
PR_RESP = 10      # 2 columns
PR_DELAY = 12
PR_SIZE = 13

# ------------------------------------------------------------- spring sweep out
SETTLE, OVERSHOOT, PEAK_TORQUE, FINAL_ERROR, MAX_ERROR = range(5)
N_METRICS = 5
# The spring's goal for the sweep's metrics: the rest point (m), the unit release direction (zero if
# the start is the rest point) and the settling band's radius (m).
SG_RX, SG_RY, SG_UX, SG_UY, SG_BAND = range(5)
SG_SIZE = 5

# Pairs that the adapters read and write as slices must stay adjacent.
assert X_Q2 == X_Q1 + 1 and X_QD2 == X_QD1 + 1 and X_TAU2 == X_TAU1 + 1 and X_FC2 == X_FC1 + 1
assert X_SAT2 == X_SAT1 + 1 and X_I2 == X_I1 + 1 and S_TICK_FC2 == S_TICK_FC1 + 1 and HT_TAU2 == HT_TAU1 + 1
assert CT_KP2 == CT_KP1 + 1 and CT_KD2 == CT_KD1 + 1 and CT_KI2 == CT_KI1 + 1
assert PD_KP2 == PD_KP1 + 1 and PD_KD2 == PD_KD1 + 1 and PD_QG2 == PD_QG1 + 1
assert PL_END2 == PL_END1 + 1 and PL_VEND2 == PL_VEND1 + 1
assert W_AY == W_AX + 1 and W_UY == W_UX + 1 and W_NY == W_NX + 1
assert WP_CY == WP_CX + 1 and WP_NY == WP_NX + 1 and WP_UY == WP_UX + 1

# ------------------------------------------------ Gymnasium environments (twolink.envs)
# The batch state of B environments is stored row-wise, X[row, env], so that every row is contiguous
# over the environments (the kernels' inner, vectorised axis). Observations come out as (B, size) rows,
# as Gymnasium batches them. U[env, :] holds the uniform draws of an environment's next reset.
#
# twolink/Reach-v0. State rows (the first five, the arm's state and the step count, are the same in
# every task):
RX_Q1, RX_Q2, RX_QD1, RX_QD2, RX_STEP, RX_TX, RX_TY = range(7)
RX_SIZE = 7
# Task constants: torque limits, control cost weight, target radius range, start rate range,
# episode length (steps), physics substeps per step and the substep (s).
RC_LIM1, RC_LIM2, RC_CTRL, RC_R_MIN, RC_R_MAX, RC_QD0, RC_STEPS, RC_SUB, RC_H = range(9)
RC_SIZE = 9
# Observation columns: cos q, sin q, qd, target, tip - target.
RO_COS1, RO_COS2, RO_SIN1, RO_SIN2, RO_QD1, RO_QD2, RO_TX, RO_TY, RO_DX, RO_DY = range(10)
RO_SIZE = 10
# Reset draws: start angles, start rates, target radius and bearing.
RU_Q1, RU_Q2, RU_QD1, RU_QD2, RU_R, RU_ANGLE = range(6)
RU_SIZE = 6

# twolink/Push-v0. State rows: the arm, the step count, the set force, the wall (its foot, the point of
# its line closest to the base, and its unit normal pointing away from the base); the wall also goes to
# the contact model as a W row.
PX_Q1, PX_Q2, PX_QD1, PX_QD2, PX_STEP, PX_FSET, PX_CX, PX_CY, PX_NX, PX_NY = range(10)
PX_SIZE = 10
# Task constants: torque limits, control cost weight, range of the wall's distance from the base, its
# half length and slab thickness, the set-force range, the wall's contact parameters, the no-contact
# penalty, the force scale of the reward, the largest angle between the wall's normal and the start
# tip's bearing, the range of the start elbow angle |q2|, the episode length, the substeps per step and
# the substep (s).
(PC_LIM1, PC_LIM2, PC_CTRL, PC_D_MIN, PC_D_MAX, PC_HALF, PC_THICKNESS, PC_F_MIN, PC_F_MAX, PC_STIFFNESS,
 PC_DAMPING, PC_FRICTION, PC_V_EPS, PC_NO_CONTACT, PC_F_SCALE, PC_SPREAD, PC_Q2_MIN, PC_Q2_MAX,
 PC_STEPS, PC_SUB, PC_H) = range(21)
PC_SIZE = 21
# Observation columns: cos q, sin q, qd, wall foot, wall normal, tip - foot, measured normal force (the
# arm on the wall), set force.
(PO_COS1, PO_COS2, PO_SIN1, PO_SIN2, PO_QD1, PO_QD2, PO_CX, PO_CY, PO_NX, PO_NY, PO_DX, PO_DY, PO_FORCE,
 PO_FSET) = range(14)
PO_SIZE = 14
# Reset draws: start shoulder angle, elbow angle and branch, wall distance, the wall normal's offset from
# the start tip's bearing, set force.
PU_Q1, PU_Q2, PU_ELBOW, PU_DIST, PU_OFFSET, PU_FORCE = range(6)
PU_SIZE = 6
assert (PX_Q1, PX_Q2, PX_QD1, PX_QD2, PX_STEP) == (RX_Q1, RX_Q2, RX_QD1, RX_QD2, RX_STEP)

# twolink/AcrobotSwingUp-v0 and twolink/PendubotSwingUp-v0 (the RealAIGym protocol's arm). State rows:
# the arm (continuous angles, not wrapped: the benchmark's energy criterion differences the angles)
# and the step count.
SX_Q1, SX_Q2, SX_QD1, SX_QD2, SX_STEP = range(5)
SX_SIZE = 5
# Task constants: the active joint's torque limit and index (0 or 1), the start noise (rad and rad/s),
# the episode length (steps), the goal line's height above the shoulder (m), l1 + l2 (m), the bonus per
# step above the line, the control period (s), the two cost normalisations of the reward, and the RK4
# steps per control period and their step (s).
(SC_LIM, SC_ACTIVE, SC_NOISE, SC_STEPS, SC_LINE, SC_REACH, SC_BONUS, SC_DT, SC_TAU_NORM,
 SC_VEL_NORM, SC_SUB, SC_H) = range(12)
SC_SIZE = 12
# Observation columns: cos q, sin q, qd (twolink's angles, as the other tasks).
SO_COS1, SO_COS2, SO_SIN1, SO_SIN2, SO_QD1, SO_QD2 = range(6)
SO_SIZE = 6
# Reset draws: the start's noise on each angle and rate.
SU_Q1, SU_Q2, SU_QD1, SU_QD2 = range(4)
SU_SIZE = 4
# The episode's trace, one row per 2 ms sample (T[B, k, column]): the state, then the torques held from
# that sample to the next (the last row holds the last action's).
TR_Q1, TR_Q2, TR_QD1, TR_QD2, TR_TAU1, TR_TAU2 = range(6)
TR_SIZE = 6
assert (SX_Q1, SX_Q2, SX_QD1, SX_QD2, SX_STEP) == (RX_Q1, RX_Q2, RX_QD1, RX_QD2, RX_STEP)
