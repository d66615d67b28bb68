"""Kernel arrays of one world built from a scene: allocation, parameters, growth.

``World`` owns the plain arrays the kernels in ``vibrogym.dem`` work on (see
``vibrogym.dem.layout``) and the Python side of calling them: growing the
pair buffer and repeating the step when the broad phase overflows, and the
batched variant stacks several worlds' arrays.
"""
from __future__ import annotations

import math

import numpy as np

from .contact_params import damping_ratio, scene_dt
from .dem import layout as L
from .scene import Scene

DRIVE_CODES = {"kinematic": L.DRIVE_KINEMATIC, "resonant": L.DRIVE_RESONANT}
RIGHT_CODES = {"wall": L.RIGHT_WALL, "open": L.RIGHT_OPEN, "periodic": L.RIGHT_PERIODIC,
               "recirculate": L.RIGHT_RECIRCULATE}
NORMAL_CODES = {"linear": L.NORMAL_LINEAR, "hertz": L.NORMAL_HERTZ}
FRICTION_CODES = {"coulomb": L.FRICTION_COULOMB, "cundall_strack": L.FRICTION_CUNDALL_STRACK}

SKIN_FRACTION = 0.2          # neighbour-list skin as a fraction of the semi-major axis
OVERLAP_LIMIT = 0.25         # overlap / minor semi-axis beyond which the state is unstable
SPEED_LIMIT = 50.0           # m/s; no conveyor particle moves this fast
GUARD_EVERY = 1000           # steps between energy-balance checks
PAIRS_PER_PARTICLE = 6       # initial pair-buffer capacity per particle


def scene_parameters(scene: Scene, dt: float | None = None) -> tuple[np.ndarray, np.ndarray]:
    """The ``prm`` and ``cfg`` arrays of a scene (see ``layout``)."""
    prm = np.zeros(L.N_PRM)
    alpha = scene.trough_angle
    prm[L.K_K_PP] = scene.stiffness_pp
    prm[L.K_K_PW] = scene.stiffness_pw
    prm[L.K_MU_PP] = scene.friction_pp
    prm[L.K_MU_PW] = scene.friction_pw
    prm[L.K_ZETA_PP] = damping_ratio(scene.restitution_pp)
    prm[L.K_ZETA_PW] = damping_ratio(scene.restitution_pw)
    prm[L.K_GAMMA_T] = scene.tangential_damping
    prm[L.K_MU_ROLL] = scene.rolling_resistance
    prm[L.K_KT_RATIO] = scene.tangential_stiffness_ratio
    # trough frame: x along the floor, y normal to it; gravity points down in the lab
    prm[L.K_GX] = -scene.gravity * math.sin(alpha)
    prm[L.K_GY] = -scene.gravity * math.cos(alpha)
    prm[L.K_TROUGH_LENGTH] = scene.trough_length
    prm[L.K_DT] = scene_dt(scene) if dt is None else dt
    prm[L.K_SKIN] = SKIN_FRACTION * scene.major_radius
    prm[L.K_TOL] = scene.contact_tolerance
    prm[L.K_OVERLAP_LIMIT] = OVERLAP_LIMIT
    # a step must stay below skin/4 (see the stepper's rebuild rule)
    prm[L.K_SPEED_LIMIT] = min(SPEED_LIMIT, 0.25 * prm[L.K_SKIN] / prm[L.K_DT])
    prm[L.K_LENGTH] = scene.length
    prm[L.K_INLET_GATE_X] = scene.gate_x
    prm[L.K_INLET_GATE_H] = scene.gate_height
    prm[L.K_INLET_INTERVAL] = scene.min_insertion_interval
    prm[L.K_INLET_HEAD] = scene.hopper_head
    prm[L.K_TRAY_M] = scene.tray_mass
    prm[L.K_TRAY_K] = scene.tray_stiffness
    prm[L.K_TRAY_C] = scene.tray_damping
    prm[L.K_TRAY_F0] = scene.tray_force_gain
    cfg = np.zeros(L.N_CFG, dtype=np.int64)
    cfg[L.C_NORMAL] = NORMAL_CODES[scene.normal_model]
    cfg[L.C_FRICTION] = FRICTION_CODES[scene.friction_model]
    cfg[L.C_ROTATION] = 1 if scene.rotation else 0
    cfg[L.C_LEFT_WALL] = 1 if scene.left_wall else 0
    cfg[L.C_RIGHT_END] = RIGHT_CODES[scene.right_end]
    cfg[L.C_MAX_ITER] = scene.contact_max_iter
    cfg[L.C_GUARD_EVERY] = GUARD_EVERY
    cfg[L.C_LEFT_END] = L.LEFT_HOPPER if scene.has_hopper else L.LEFT_WALL
    cfg[L.C_DRIVE_MODEL] = DRIVE_CODES[scene.drive_model]
    return prm, cfg


def grown_pair_capacity(needed: int, capacity: int) -> int:
    """The pair-buffer growth rule: after an overflow that needed ``needed`` pairs,
    max(1.5 needed, 2 capacity), so repeated overflows cost O(log n) regrowths."""
    return max(int(needed * 1.5), 2 * capacity)


class World:
    """The kernel arrays of one simulated conveyor (SI units, trough frame)."""

    def __init__(self, scene: Scene, dt: float | None = None):
        n = scene.n_particles
        self.scene = scene
        self.prm, self.cfg = scene_parameters(scene, dt)
        self.state = np.zeros((L.N_PFIELD, n))
        self.state[L.P_R] = scene.major_radius
        self.state[L.P_B] = scene.minor_radius
        self.state[L.P_M] = scene.particle_mass
        self.state[L.P_I] = scene.particle_inertia
        self.state[L.P_ACTIVE] = 1.0
        self.state[L.P_T_OUT] = L.T_OUT_NONE
        self.state[L.P_INSERT_TIME] = -1.0
        self.istate = np.zeros(L.N_ISTATE, dtype=np.int64)
        self.diag = np.zeros(L.N_DIAG)
        self.diag[L.D_LAST_INSERT] = -1e300
        self.drive = np.zeros(L.N_DRIVE)
        self.drive[L.DR_OUT_TIME] = -1.0
        n_heads = max(8 * n, 1024)
        self.istate[L.I_NCELLS_MAX] = n_heads
        self.cells = np.zeros(n_heads + n, dtype=np.int64)
        self.allocate_pairs(max(PAIRS_PER_PARTICLE * n, 16))

    @property
    def dt(self) -> float:
        return float(self.prm[L.K_DT])

    @property
    def pair_capacity(self) -> int:
        """Pairs the neighbour-list buffers hold."""
        return int(self.pairs.shape[1])

    def allocate_pairs(self, capacity: int) -> None:
        """New, empty pair buffers for ``capacity`` pairs (contact history is lost)."""
        self.pairs = np.zeros((2, capacity), dtype=np.int64)
        self.pdata = np.zeros((L.N_PAIRF, capacity))
        self.pairs2 = np.zeros((2, capacity), dtype=np.int64)
        self.pdata2 = np.zeros((L.N_PAIRF, capacity))

    def resize_pairs(self, capacity: int) -> None:
        """Pair buffers for ``capacity`` pairs, the listed pairs and their history kept."""
        count = int(self.istate[L.I_NPAIR])
        pairs, pdata = self.pairs, self.pdata
        self.allocate_pairs(capacity)
        self.pairs[:, :count] = pairs[:, :count]
        self.pdata[:, :count] = pdata[:, :count]

    def grow_pairs(self, needed: int) -> None:
        """Enlarge the pair buffers to hold at least ``needed`` pairs (history kept)."""
        self.resize_pairs(grown_pair_capacity(needed, self.pair_capacity))

    def reset_history(self) -> None:
        """Forget contact history and force a fresh neighbour list (after ``place``)."""
        self.istate[L.I_NPAIR] = 0
        self.istate[L.I_FORCES_VALID] = 0
        self.istate[L.I_FORCE_REBUILD] = 1
        self.state[L.P_XI_FLOOR:L.P_XI_RIGHT + 1] = 0.0
        self.state[L.P_XI_GATE] = 0.0
        self.state[L.P_FX:L.P_TQ + 1] = 0.0

    def kernel_args(self):
        return (self.state, self.pairs, self.pdata, self.pairs2, self.pdata2, self.cells,
                self.istate, self.diag, self.prm, self.cfg, self.drive)
