"""Array layout shared by every kernel: which row of which array holds what.

The kernels work on a handful of plain float64 / int64 arrays (structure of
arrays: one contiguous row per field) so that every compiled function has one
fixed signature whatever the scene.  This module names the rows.  All values
are SI (m, s, kg, N, rad).

Arrays of one world
-------------------
``state``   float64 (N_PFIELD, n)   per-particle fields (rows ``P_*``)
``pairs``   int64   (2, capacity)   candidate pair list (i, j), i < j, sorted
``pdata``   float64 (N_PAIRF, capacity) per-pair history (rows ``PD_*``)
``pairs2``, ``pdata2``              scratch of the same shape (rebuilds)
``cells``   int64   (n_cells_max + n)  cell-list scratch (heads then links)
``istate``  int64   (N_ISTATE,)     integer counters and flags (``I_*``)
``diag``    float64 (N_DIAG,)       time, energy ledger and solver stats (``D_*``)
``prm``     float64 (N_PRM,)        physical and numerical parameters (``K_*``)
``cfg``     int64   (N_CFG,)        model switches, fixed when the simulation is built (``C_*``)
``drive``   float64 (N_DRIVE,)      vessel drive schedule (``DR_*``)

Batched worlds stack each array with a leading world axis.
"""

# ---- per-particle float fields (rows of ``state``) ----
P_X, P_Y, P_TH = 0, 1, 2            # centre (m) in the trough frame, angle (rad)
P_VX, P_VY, P_W = 3, 4, 5           # velocity (m/s), angular velocity (rad/s)
P_FX, P_FY, P_TQ = 6, 7, 8          # force (N) and torque (N m) of the last evaluation
P_R, P_B = 9, 10                    # semi-major and semi-minor axes (m)
P_M, P_I = 11, 12                   # mass (kg), moment of inertia (kg m^2)
P_XREF, P_YREF = 13, 14             # position at the last neighbour-list build (m)
P_XI_FLOOR, P_XI_LEFT, P_XI_RIGHT = 15, 16, 17   # tangential history of wall contacts (as PD_XI)
P_UNWRAP = 18                       # x offset added by periodic wraps / recirculation (m)
P_ACTIVE = 19                       # 1.0 while in the trough, 0.0 once discharged
P_KX, P_KY, P_KW = 20, 21, 22       # first half-kick of the current step (m/s, rad/s)
P_COS, P_SIN = 23, 24               # cos and sin of P_TH, refreshed after every drift
P_NCONTACT = 25                     # contacts (walls + particles) at the last force evaluation
P_NCONTACT_PREV = 26                # max(1, contacts at the evaluation before): friction's mass splitting
P_SPLIT_M, P_SPLIT_I = 27, 28       # P_NCONTACT_PREV / m (1/kg), / I (1/(kg m^2); 0 without rotation)
P_INV_M, P_INV_I = 29, 30           # 1/m (1/kg), 1/I (1/(kg m^2)), refreshed at every stepper call
P_C_PW, P_C_PP = 31, 32             # linear dashpot 2 zeta sqrt(m_eff k) (N s/m) against a wall and
                                    # against an equal-mass particle (m_eff = m/2), refreshed likewise
P_SPLIT_Q = 33                      # P_SPLIT_M + P_SPLIT_I r^2: a disk's split tangential compliance
P_T_OUT = 34                        # time (s) of the last discharge over the right end (open or
                                    # recirculate), T_OUT_NONE if none since ``place``; whoever
                                    # (re)activates a particle (``place``, a hopper inlet) resets it
T_OUT_NONE = -1.0                   # P_T_OUT of a particle never discharged (times are >= 0)
P_RESERVOIR = 35                    # 1.0 while held in the hopper reservoir (then P_ACTIVE = 0.0)
P_INSERT_TH = 36                    # angle (rad) the particle takes when the inlet inserts it (pre-drawn)
P_INSERT_TIME = 37                  # time (s) of the particle's last insertion by the inlet (-1 = never)
P_XI_GATE = 38                      # tangential history of the inlet gate contact (as PD_XI)
N_PFIELD = 39

# ---- per-pair history (rows of ``pdata``) ----
PD_NX, PD_NY = 0, 1   # common normal of the last solve (unit vector), warm start
PD_XI = 2       # tangential spring elongation (m), Cundall-Strack; applied friction force (N), coulomb
PD_WARM = 3     # 1.0 when PD_NX, PD_NY hold a usable start from the previous step
N_PAIRF = 4

# ---- integer state ----
I_NPAIR = 0         # number of candidate pairs in ``pairs``
I_NREBUILD = 1      # neighbour-list builds so far
I_OVERFLOW = 2      # set to the capacity needed when the pair buffer was too small
I_ERR = 3           # 0 ok, else an ERR_* code
I_ERR_PARTICLE = 4  # particle that triggered the error
I_STEP = 5          # steps taken so far
I_NDISCHARGED = 6   # particles that left over the right end (open / recirculate)
I_NLOST_LEFT = 7    # particles that left over an open left end
I_FORCES_VALID = 8  # 1 when P_FX.. hold the forces of the current state
I_NCONTACT = 9      # particle-particle contacts at the last force evaluation
I_NCELLS_MAX = 10   # number of cell heads available in ``cells``
I_FORCE_REBUILD = 11  # 1 asks for a neighbour-list build on the next step
I_RESERVOIR = 12    # particles held in the hopper reservoir (rows with P_RESERVOIR = 1)
I_NINSERTED = 13    # particles the hopper inlet inserted so far
N_ISTATE = 14

ERR_NONE = 0
ERR_NONFINITE = 1
ERR_OVERLAP = 2
ERR_ENERGY = 3
ERR_SPEED = 4

# ---- float diagnostics ----
D_TIME = 0          # simulated time (s)
D_WORK_IN = 1       # work done by the vessel on the particles since the ledger start (J)
D_E_REMOVED = 2     # mechanical energy carried off by discharged / re-fed particles (J)
D_E_START = 3       # mechanical energy at the ledger start (J)
D_E_TOL = 4         # allowed unexplained energy gain before ERR_ENERGY (J)
D_E_ELASTIC = 5     # elastic energy stored in contacts at the last evaluation (J)
D_ITER_SUM = 6      # Newton iterations summed over ellipse-ellipse solves
D_SOLVES = 7        # ellipse-ellipse solves
D_ITER_MAX = 8      # largest iteration count of one solve
D_FALLBACKS = 9     # cold starts / fallbacks of the ellipse-ellipse solve
D_MAX_OVERLAP = 10  # largest overlap / minor semi-axis seen
D_ERR_VALUE = 11    # value that triggered the error (overlap ratio, energy excess)
D_WORK_ABS = 12     # integral of |power| from the vessel (J), scales the energy guard
D_UNCONVERGED = 13  # solves that hit the iteration cap
D_CONTACT_SUM = 14  # particle-particle contacts summed over force evaluations
D_FORCE_EVALS = 15  # force evaluations (steps) counted in D_CONTACT_SUM
D_LAST_INSERT = 16  # time (s) of the hopper inlet's last insertion (-1e300 = none yet)
D_WALL_FX, D_WALL_FY = 17, 18   # sum of the tray's contact forces (floor, walls, settling and
                                # inlet gates) on the particles at the last evaluation (N)
D_E_TRAY = 19       # resonant drive: the tray's kinetic + spring energy (J); 0 when kinematic
N_DIAG = 20

# ---- parameters ----
K_K_PP, K_K_PW = 0, 1               # normal stiffness (N/m)
K_MU_PP, K_MU_PW = 2, 3             # Coulomb friction coefficients
K_ZETA_PP, K_ZETA_PW = 4, 5         # damping ratio (calibrated from restitution)
K_GAMMA_T = 6                       # tangential regularisation / viscosity (1/s)
K_KT_RATIO = 7                      # Cundall-Strack k_t / k_n
K_GX, K_GY = 8, 9                   # gravity in the trough frame (m/s^2)
K_TROUGH_LENGTH = 10                # m
K_DT = 11                           # time step (s)
K_SKIN = 12                         # neighbour-list skin (m)
K_TOL = 13                          # contact normal angle tolerance (rad)
K_OVERLAP_LIMIT = 14                # allowed overlap / minor semi-axis
K_SPEED_LIMIT = 15                  # speed beyond which the state is unstable (m/s)
K_LENGTH = 16                       # cylinder length (m), Hertz line contact
K_GATE = 17                         # x of a temporary retaining wall (m) used while settling; 0 = none
K_INLET_GATE_X = 18                 # hopper inlet: x of the gate from the vessel's left end (m)
K_INLET_GATE_H = 19                 # hopper inlet: gate height h_g, its lower edge above the floor (m)
K_INLET_INTERVAL = 20               # hopper inlet: least time between two insertions (s)
K_INLET_HEAD = 21                   # hopper inlet: height of the slots' top above the gate's edge (m)
K_TRAY_M = 22                       # resonant drive: tray mass m_t (kg)
K_TRAY_K = 23                       # resonant drive: spring stiffness k = m_t (2 pi f_n)^2 (N/m)
K_TRAY_C = 24                       # resonant drive: damper c = 2 pi f_n m_t / Q (N s/m)
K_TRAY_F0 = 25                      # resonant drive: force amplitude at duty 1 (N)
K_MU_ROLL = 26                      # rolling resistance coefficient mu_r (-): torque mu_r R_r f_n
N_PRM = 27

C_NORMAL = 0        # 0 linear spring-dashpot, 1 Hertz line contact
C_FRICTION = 1      # 0 regularised Coulomb (implicit), 1 Cundall-Strack, 2 explicit Coulomb
C_ROTATION = 2      # 1 rotation integrated, 0 frozen angles
C_LEFT_WALL = 3     # 1 left end wall present
C_RIGHT_END = 4     # RIGHT_* code
C_MAX_ITER = 5      # contact solve iteration cap
C_GUARD_EVERY = 6   # steps between energy checks
C_LEFT_END = 7      # LEFT_* code
C_DRIVE_MODEL = 8   # DRIVE_* code: prescribed vessel motion or a resonant tray
N_CFG = 9

NORMAL_LINEAR, NORMAL_HERTZ = 0, 1
FRICTION_COULOMB, FRICTION_CUNDALL_STRACK = 0, 1
FRICTION_COULOMB_EXPLICIT = 2   # kernel-only: the explicit regularised Coulomb law (reference)
RIGHT_WALL, RIGHT_OPEN, RIGHT_PERIODIC, RIGHT_RECIRCULATE = 0, 1, 2, 3
LEFT_WALL, LEFT_HOPPER = 0, 1   # left end: the wall of C_LEFT_WALL; a hopper inlet (back wall + gate)
DRIVE_KINEMATIC, DRIVE_RESONANT = 0, 1   # eq. (1) prescribed; a tray on springs (dem/tray.py)

# ---- drive schedule: a smooth ramp from (A0, F0, B0) to (A1, F1, B1) ----
DR_T0 = 0       # ramp start time (s)
DR_TRAMP = 1    # ramp duration (s); 0 means no ramp
DR_PHASE0 = 2   # accumulated phase at DR_T0 (rad)
DR_A0, DR_A1 = 3, 4     # amplitude before / after the ramp (m)
DR_F0, DR_F1 = 5, 6     # frequency before / after (Hz)
DR_B0, DR_B1 = 7, 8     # drive angle to the trough floor before / after (rad)
# resonant drive (cfg[C_DRIVE_MODEL] == DRIVE_RESONANT; dem/tray.py): the tray's state along
# the drive line, its duty schedule (same ramp), and the per-period demodulation
DR_U0, DR_U1 = 9, 10    # duty before / after the ramp (-, in [0, 1])
DR_S, DR_V = 11, 12     # tray displacement (m) and velocity (m/s) along the drive line
DR_FORCE = 13           # total force on the tray at the last evaluation (N, along the line)
DR_KICK = 14            # first half-kick of the current step (m/s)
DR_CYCLE = 15           # floor(phase / 2 pi) at the last step: period boundaries
DR_ACC_T = 16           # accumulated over the current period: time (s),
DR_ACC_SS, DR_ACC_CC, DR_ACC_SC = 17, 18, 19   # sum sin^2, cos^2, sin cos of the phase (s),
DR_ACC_YS, DR_ACC_YC = 20, 21   # sum s sin, s cos (m s), drive work F v (J), peak |s| (m)
DR_ACC_W, DR_ACC_PEAK = 22, 23
DR_OUT_AMP = 24         # last whole period: tray amplitude (m, first harmonic),
DR_OUT_LAG = 25         # lag of the displacement behind the drive force (rad),
DR_OUT_POWER = 26       # mean drive power F v (W),
DR_OUT_PEAK = 27        # peak |s| (m),
DR_OUT_TIME = 28        # and the time the period ended (s; -1 = none yet)
DR_OUT_COUNT = 29       # whole periods demodulated so far
N_DRIVE = 30
