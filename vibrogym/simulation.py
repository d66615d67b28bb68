"""The simulation API: build and settle a pile, drive the vessel, advance, measure.

``Simulation`` is the one object users and the environments drive::

    sim = Simulation(load_scene("paper"), seed=0)     # random deposition + settling
    sim.set_drive(amplitude=1e-4, frequency=100.0, angle_deg=30.0)
    sim.advance(0.5)
    res = sim.measure(2.0)                           # V_m of eq. (15), m/s

Positions are in the trough frame (x along the floor from the left end at
rest, y normal to it), SI units.  The time stepping itself is in
``vibrogym.dem``; this layer owns the drive schedule, the initial pile, the
stability guard's translation into ``SimulationUnstable`` and measurements.
"""
from __future__ import annotations

import math
import warnings
from dataclasses import dataclass

import numpy as np

from .contact_params import auto_dt
from .dem import layout as L
from .drive_rules import DEFAULT_RAMP_TIME, MIN_STEPS_PER_PERIOD, check_angle_deg
from .dem.drive import drive_phase, drive_values, vessel_kinematics
from .dem.stepper import advance_world, mechanical_energy
from .errors import PileNotSettledWarning, SimulationUnstable
from .measurement import conveying_velocity, mean_stderr, snapshot
from .scene import Scene
from .world import OVERLAP_LIMIT, World
from . import validation as V

MAX_STEPS_PER_CALL = 20_000
REST_SPEED = 2e-3             # m/s, rms particle speed (incl. omega*r) of a pile "at rest"
# (regularised Coulomb friction lets a resting pile creep at ~1e-3 m/s, so "at rest"
#  is an rms threshold, not zero)

_ERR_REASONS = {
    L.ERR_NONFINITE: "non-finite position or velocity",
    L.ERR_OVERLAP: f"overlap beyond {OVERLAP_LIMIT:.0%} of the minor semi-axis",
    L.ERR_ENERGY: "mechanical energy grew without a source",
    L.ERR_SPEED: "particle speed beyond the physical limit",
}


@dataclass(frozen=True)
class PileStats:
    """State statistics of the particles in the trough (SI units, trough frame)."""
    n_active: int            # particles still in the trough
    centroid_x: float        # m, mean x relative to the vessel's left end
    centroid_y: float        # m, mean height of centres above the floor
    spread_x: float          # m, standard deviation of x
    height: float            # m, highest particle top above the floor
    kinetic_energy: float    # J, translational + rotational, lab frame
    max_speed: float         # m/s
    in_flight_fraction: float  # share of particles touching nothing (no wall, no particle)


@dataclass(frozen=True)
class MeasureResult:
    """Result of :meth:`Simulation.measure`.

    ``conveying_velocity`` is eq. (15): the mean over the particles in the
    trough for the whole window of their x displacement per second (m/s).

    ``conveying_velocity_stderr`` (m/s) is the standard error of this run's V_m as an
    estimate of the long-run time average of *this pile* (this seed, from the state the
    window starts in): from the series of per-drive-period V_m values
    (``sample_velocities``), whose correlation in time is taken into account by the
    integrated autocorrelation time (Geyer's initial monotone sequence,
    :func:`vibrogym.measurement.mean_stderr`): stderr = sqrt(s^2 tau / n).  It does
    **not** contain the pile-to-pile spread: two piles of the same scene built from
    different seeds can keep different V_m for far longer than a measuring window (on the
    periodic bed, after 2 s the seed spread is 1.8-4.8x this stderr, and it hardly shrinks
    over 20 s while this stderr does; docs/uncertainty.md).
    For an error bar that covers a rerun with another seed, use
    :func:`vibrogym.measure_ensemble` (the spread over seeds).  ``effective_samples`` =
    n / tau; below ~10 the stderr is rough and biased low (the run is short compared with
    its own correlation time).  NaN when fewer than 2 samples were taken.
    """
    conveying_velocity: float            # m/s
    conveying_velocity_stderr: float     # m/s, see the class docstring
    window_velocities: np.ndarray        # m/s, V_m of each of the n_windows sub-windows
    duration: float                      # s
    n_measured: int                      # particles in the trough for the whole window
    n_discharged: int                    # particles discharged during the window
    stats: PileStats                     # at the end of the window
    steps: int
    sample_velocities: np.ndarray = None  # m/s, V_m of each drive period (the stderr's series)
    sample_time: float = math.nan         # s, duration of one sample (one drive period)
    autocorrelation_time: float = math.nan   # s, integrated autocorrelation time of the samples
    effective_samples: float = math.nan      # samples / autocorrelation time (in samples)

    def to_dict(self) -> dict:
        out = {"conveying_velocity": self.conveying_velocity,
               "conveying_velocity_stderr": self.conveying_velocity_stderr,
               "stderr_method": STDERR_METHOD,
               "effective_samples": self.effective_samples,
               "autocorrelation_time": self.autocorrelation_time,
               "window_velocities": [float(v) for v in self.window_velocities],
               "duration": self.duration, "n_measured": self.n_measured,
               "n_discharged": self.n_discharged, "steps": self.steps}
        out.update({f"pile_{k}": v for k, v in self.stats.__dict__.items()})
        return out


STDERR_METHOD = ("per-period V_m series, integrated autocorrelation time (Geyer initial monotone "
                 "sequence); within this pile, pile-to-pile spread not included")


def measure_schedule(duration: float, n_windows: int, frequency: float, dt: float) -> list[int]:
    """Step counts of the samples of a measuring window (one definition for
    :meth:`Simulation.measure` and :func:`vibrogym.measure_ensemble`).

    The window is ``n_windows`` sub-windows of whole drive periods (each rounded to whole
    steps); each sub-window is cut into its periods, boundaries rounded to whole steps, so
    the samples are the drive periods (or the sub-windows, when one is shorter than a
    period or the frequency is 0).  Returns the ``n_windows * k`` step counts; every
    ``k``-th boundary is a sub-window boundary (``k = len(result) // n_windows``).
    """
    sub = duration / n_windows
    periods = 1
    if frequency > 0 and sub * frequency >= 1.0:
        periods = int(round(sub * frequency))
        sub = periods / frequency
    steps_per = max(1, int(round(sub / dt)))
    periods = min(periods, steps_per)
    cuts = [int(round(j * steps_per / periods)) for j in range(periods + 1)]
    chunk = [b - a for a, b in zip(cuts[:-1], cuts[1:])]
    return chunk * n_windows


def measure_result(snaps, n_windows: int, stats: PileStats, steps: int) -> MeasureResult:
    """The :class:`MeasureResult` of the snapshots taken at the boundaries of
    :func:`measure_schedule` (``snaps[0]`` at the start)."""
    per = (len(snaps) - 1) // n_windows
    wsnaps = snaps[::per]
    window_v = np.array([conveying_velocity(a, b) for a, b in zip(wsnaps[:-1], wsnaps[1:])])
    first, last = snaps[0], snaps[-1]
    v_m = conveying_velocity(first, last)
    keep = first.active & last.active
    span = last.time - first.time
    if keep.any():
        samples = np.array([float(np.mean(b.x[keep] - a.x[keep])) / (b.time - a.time)
                            for a, b in zip(snaps[:-1], snaps[1:])])
    else:
        samples = np.full(len(snaps) - 1, math.nan)
    _mean, stderr, tau = mean_stderr(samples)
    sample_time = span / max(len(samples), 1)
    return MeasureResult(v_m, stderr, window_v, span, int(keep.sum()),
                         last.n_discharged - first.n_discharged, stats, steps,
                         sample_velocities=samples, sample_time=sample_time,
                         autocorrelation_time=tau * sample_time,
                         effective_samples=len(samples) / tau if tau > 0 else math.nan)


class Simulation:
    """A DEM simulation of one scene.  See the module docstring."""

    def __init__(self, scene: Scene, seed: int = 0, *, settle: bool = True, dt: float | None = None):
        if not isinstance(scene, Scene):
            V.invalid("scene", scene, "a vibrogym.Scene (use vibrogym.load_scene)")
        V.integer("seed", seed, "a non-negative integer", lambda v: v >= 0)
        if dt is not None:
            dt = V.number("dt", dt, "a positive number of seconds", lambda v: v > 0)
        self.scene = scene
        self.seed = int(seed)
        self.world = World(scene, dt if dt is not None else scene.dt)
        self.rng = np.random.default_rng(self.seed)
        self._dead: SimulationUnstable | None = None
        self.settled: bool | None = None   # settle(): the pile came to rest in its time limit
        self._deposit()
        if settle:
            self.settle()

    # ----------------------------------------------------------------- state
    @property
    def time(self) -> float:
        """Simulated time (s)."""
        return float(self.world.diag[L.D_TIME])

    @property
    def dt(self) -> float:
        """Time step (s)."""
        return self.world.dt

    @property
    def safe_dt(self) -> float:
        """The automatic (documented safe) time step of this scene (s)."""
        return auto_dt(self.scene)

    @property
    def active(self) -> np.ndarray:
        """Boolean mask of particles still in the trough."""
        return self.world.state[L.P_ACTIVE] != 0.0

    @property
    def positions(self) -> np.ndarray:
        """Centres (n, 2) in m, trough frame; discharged particles keep their last position."""
        return self.world.state[[L.P_X, L.P_Y]].T.copy()

    @property
    def angles(self) -> np.ndarray:
        """Orientation of the major axis (n,) in rad."""
        return self.world.state[L.P_TH].copy()

    @property
    def velocities(self) -> np.ndarray:
        """Velocities (n, 2) in m/s, lab (non-vibrating) frame."""
        return self.world.state[[L.P_VX, L.P_VY]].T.copy()

    @property
    def angular_velocities(self) -> np.ndarray:
        """Angular velocities (n,) in rad/s."""
        return self.world.state[L.P_W].copy()

    @property
    def unwrapped_x(self) -> np.ndarray:
        """x positions (m) with periodic wraps and re-feeds undone (for displacements)."""
        return self.world.state[L.P_X] + self.world.state[L.P_UNWRAP]

    @property
    def n_discharged(self) -> int:
        """Particles that left over the right end since the start."""
        return int(self.world.istate[L.I_NDISCHARGED])

    @property
    def vessel(self) -> tuple[float, float, float, float]:
        """Vessel displacement (m) and velocity (m/s): (X, Y, VX, VY)."""
        return tuple(float(v) for v in vessel_kinematics(self.time, self.world.drive))

    @property
    def drive(self) -> tuple[float, float, float]:
        """Current amplitude (m), frequency (Hz) and drive angle (deg)."""
        a, f, b = drive_values(self.time, self.world.drive)
        return float(a), float(f), math.degrees(b)

    def energy(self) -> float:
        """Mechanical energy (J): kinetic + gravitational + elastic."""
        return float(mechanical_energy(self.world.state, self.world.diag, self.world.prm))

    def solver_stats(self) -> dict:
        """Contact-solve and broad-phase counters since the start (``max_overlap_ratio``: largest
        overlap / minor semi-axis seen)."""
        d, i = self.world.diag, self.world.istate
        solves = max(d[L.D_SOLVES], 1.0)
        return {"solves": int(d[L.D_SOLVES]), "mean_iterations": float(d[L.D_ITER_SUM] / solves),
                "max_iterations": int(d[L.D_ITER_MAX]), "fallbacks": int(d[L.D_FALLBACKS]),
                "unconverged": int(d[L.D_UNCONVERGED]), "rebuilds": int(i[L.I_NREBUILD]),
                "max_overlap_ratio": float(d[L.D_MAX_OVERLAP]),
                "pairs": int(i[L.I_NPAIR]), "contacts": int(i[L.I_NCONTACT]),
                "mean_contacts": float(d[L.D_CONTACT_SUM] / max(d[L.D_FORCE_EVALS], 1.0)),
                "steps": int(i[L.I_STEP])}

    def stats(self) -> PileStats:
        """Pile statistics of the particles in the trough."""
        st = self.world.state
        act = self.active
        ves_x, ves_y, _, _ = self.vessel
        if not act.any():
            return PileStats(0, math.nan, math.nan, math.nan, 0.0, 0.0, 0.0, 0.0)
        x = st[L.P_X, act] - (ves_x if not self.scene.is_periodic else 0.0)
        y = st[L.P_Y, act] - ves_y
        th = st[L.P_TH, act]
        top = y + np.sqrt((st[L.P_R, act] * np.sin(th)) ** 2 + (st[L.P_B, act] * np.cos(th)) ** 2)
        v2 = st[L.P_VX, act] ** 2 + st[L.P_VY, act] ** 2
        ke = 0.5 * np.sum(st[L.P_M, act] * v2) + 0.5 * np.sum(st[L.P_I, act] * st[L.P_W, act] ** 2)
        flying = float(np.mean(st[L.P_NCONTACT, act] == 0.0))
        return PileStats(int(act.sum()), float(x.mean()), float(y.mean()), float(x.std()),
                         float(top.max()), float(ke), float(np.sqrt(v2.max())), flying)

    # ----------------------------------------------------------- set-up
    def _deposit(self) -> None:
        """Random deposition: a jittered lattice at the left end, random angles and order."""
        sc = self.scene
        r = sc.major_radius
        spacing = 2.2 * r
        n_cols = max(1, int((sc.fill_width - 2.0 * r) / spacing) + 1)
        n_rows = -(-sc.n_particles // n_cols)
        slots = self.rng.permutation(n_cols * n_rows)[:sc.n_particles]
        slots.sort()                                   # fill bottom rows first
        cols = slots % n_cols
        rows = slots // n_cols
        jitter = self.rng.uniform(-0.1 * r, 0.1 * r, size=(2, sc.n_particles))
        x = 1.1 * r + cols * spacing + jitter[0]
        y = 1.1 * r + rows * spacing + jitter[1]
        angles = self.rng.uniform(0.0, math.pi, size=sc.n_particles) if sc.rotation and sc.flat_ratio < 1.0 \
            else np.zeros(sc.n_particles)
        self.place(np.column_stack([x, y]), angles=angles)

    def place(self, positions, angles=None, velocities=None, angular_velocities=None) -> None:
        """Set an explicit state (trough frame, SI).  Contact history is cleared.

        The geometry is checked first: a particle whose centre is below the floor, or that
        overlaps the floor, an end wall or another particle by more than ``OVERLAP_LIMIT``
        (25 %) of its minor semi-axis, raises ``ValueError`` naming it (settled piles
        overlap by far less; such a state would only explode on the first step).
        """
        n = self.scene.n_particles
        pos = self._as_array("positions", positions, (n, 2))
        ang = np.zeros(n) if angles is None else self._as_array("angles", angles, (n,))
        vel = np.zeros((n, 2)) if velocities is None else self._as_array("velocities", velocities, (n, 2))
        omg = np.zeros(n) if angular_velocities is None else \
            self._as_array("angular_velocities", angular_velocities, (n,))
        if not self.scene.rotation and np.any(omg != 0.0):
            raise ValueError("angular_velocities must be zero when the scene has rotation = false")
        st = self.world.state
        st[L.P_X], st[L.P_Y] = pos[:, 0], pos[:, 1]
        if self.scene.is_periodic:
            st[L.P_X] = np.mod(st[L.P_X], self.scene.trough_length)
        st[L.P_TH] = ang
        st[L.P_VX], st[L.P_VY] = vel[:, 0], vel[:, 1]
        st[L.P_W] = omg
        st[L.P_UNWRAP] = pos[:, 0] - st[L.P_X]
        st[L.P_ACTIVE] = 1.0
        self.world.reset_history()
        self._dead = None
        self.world.istate[L.I_ERR] = 0
        self._check_walls(pos, ang)
        self._check_overlaps()
        self.reset_energy_ledger()

    def _check_walls(self, pos: np.ndarray, ang: np.ndarray) -> None:
        """``ValueError`` for a placed particle below the floor or into a wall."""
        sc = self.scene
        X, Y, _vx, _vy = self.vessel
        r, b = sc.major_radius, sc.minor_radius
        c, s = np.cos(ang), np.sin(ang)
        half_h = np.sqrt((r * s) ** 2 + (b * c) ** 2)     # support distances along y and x
        half_w = np.sqrt((r * c) ** 2 + (b * s) ** 2)
        limit = OVERLAP_LIMIT * b
        where = {"the floor": (Y + half_h) - pos[:, 1]}
        if not sc.is_periodic and sc.left_wall:
            where["the left wall"] = (X + half_w) - pos[:, 0]
        if not sc.is_periodic and sc.right_end == "wall":
            where["the right wall"] = pos[:, 0] + half_w - (X + sc.trough_length)
        below = np.flatnonzero(pos[:, 1] < Y)
        if below.size:
            i = int(below[0])
            V.invalid(f"positions[{i}]", tuple(pos[i]), f"above the floor (y > {Y:.3g} m): "
                      f"particle {i}'s centre is below it")
        for name, depth in where.items():
            bad = np.flatnonzero(depth > limit)
            if bad.size:
                i = int(bad[0])
                V.invalid(f"positions[{i}]", tuple(pos[i]),
                          f"clear of {name}: particle {i} overlaps it by {depth[i]:.3g} m, more "
                          f"than {OVERLAP_LIMIT:.0%} of its minor semi-axis ({limit:.3g} m)")

    def _check_overlaps(self) -> None:
        """``ValueError`` when two placed particles overlap beyond ``OVERLAP_LIMIT``."""
        w = self.world
        while True:       # forces of the placed state: the kernel flags excessive overlaps
            advance_world(0, *w.kernel_args())
            if w.istate[L.I_OVERFLOW] == 0:
                break
            w.grow_pairs(int(w.istate[L.I_OVERFLOW]))
        if w.istate[L.I_ERR] == L.ERR_OVERLAP:
            i, ratio = int(w.istate[L.I_ERR_PARTICLE]), float(w.diag[L.D_ERR_VALUE])
            w.istate[L.I_ERR] = 0
            w.reset_history()
            V.invalid("positions", f"<particle {i} at {tuple(self.positions[i])}>",
                      f"a state without deep overlaps: particle {i} overlaps another particle "
                      f"by {ratio:.3g} of the minor semi-axis (at most {OVERLAP_LIMIT:g})")
        w.istate[L.I_ERR] = 0

    @staticmethod
    def _as_array(name, value, shape):
        arr = np.asarray(value, dtype=float)
        if arr.shape != shape:
            raise ValueError(f"{name} has shape {arr.shape}, expected {shape}")
        if not np.all(np.isfinite(arr)):
            raise ValueError(f"{name} contains non-finite values")
        return arr.copy()

    def settle(self, max_time: float | None = None, check_every: float = 0.01,
               gate: bool = True) -> float:
        """Advance with the vessel at rest until the pile is at rest; returns the time taken (s).

        "At rest" means an rms particle speed (including omega*r) below
        ``REST_SPEED`` = 2 mm/s, checked every ``check_every`` seconds, within
        ``max_time`` (default ``scene.settle_time_max``).  :attr:`settled` says whether
        it was reached; if not, a :class:`PileNotSettledWarning` says so.  A scene that cannot come
        to rest at all (a trough steeper than the wall friction angle with nothing
        holding the pile at its downhill end) raises ``ValueError`` before anything runs.

        With ``gate`` in a non-periodic trough, a temporary gate at ``fill_width`` holds
        the pile against the left wall while it settles (disks have no rolling
        resistance and would otherwise roll away); the gate is removed on every exit,
        an exception or ``KeyboardInterrupt`` included.  ``gate=False`` settles without
        it (e.g. a pile that has already spread past ``fill_width``).
        """
        max_time = self.scene.settle_time_max if max_time is None else \
            V.number("max_time", max_time, "a finite number > 0 (s)", lambda v: v > 0)
        check_every = V.number("check_every", check_every, "a finite number > 0 (s)",
                               lambda v: v > 0)
        self._check_can_rest()
        start = self.time
        sc = self.scene
        gated = gate and not sc.is_periodic and sc.fill_width < sc.trough_length
        self.settled = False
        try:
            if gated:   # a retaining gate holds the pile "piled up evenly on the left-hand side"
                self.world.prm[L.K_GATE] = sc.fill_width
            while self.time - start < max_time:
                self.advance(check_every)
                if self.rms_speed() < REST_SPEED:
                    self.settled = True
                    break
        finally:
            if gated:
                self.world.prm[L.K_GATE] = 0.0
                self.world.istate[L.I_FORCES_VALID] = 0
        if not self.settled:
            warnings.warn(f"scene '{sc.name}' (seed {self.seed}): the pile did not come to rest "
                          f"within {max_time:g} s (rms speed {self.rms_speed():.3g} m/s >= "
                          f"{REST_SPEED:g} m/s); Simulation.settled is False", PileNotSettledWarning,
                          stacklevel=2)
        return self.time - start

    def rms_speed(self) -> float:
        """Rms speed (m/s) of the particles in the trough, omega * r included (0 if none)."""
        st = self.world.state
        act = self.active
        if not act.any():
            return 0.0
        r = self.scene.major_radius
        speed2 = st[L.P_VX, act] ** 2 + st[L.P_VY, act] ** 2 + (st[L.P_W, act] * r) ** 2
        return float(math.sqrt(speed2.mean()))

    def _check_can_rest(self) -> None:
        """``ValueError`` when the trough is steeper than the wall friction angle and
        nothing holds the pile at its downhill end (it would slide forever)."""
        sc = self.scene
        alpha = sc.trough_angle
        if abs(math.tan(alpha)) <= sc.friction_pw:
            return
        held = (not sc.is_periodic) and (sc.left_wall if alpha > 0 else sc.right_end == "wall")
        if not held:
            V.invalid("trough_angle_deg", sc.trough_angle_deg,
                      f"within the wall friction angle atan(friction_pw) = "
                      f"{math.degrees(math.atan(sc.friction_pw)):.3g} deg for scene "
                      f"'{sc.name}' to come to rest (or a wall at its downhill end)")

    # ------------------------------------------------------------ drive
    def set_drive(self, amplitude: float, frequency: float, angle_deg: float | None = None,
                  ramp_time: float = DEFAULT_RAMP_TIME) -> None:
        """Retune the vessel: amplitude (m), frequency (Hz), drive angle to the floor (deg).

        The change follows a smoothstep ramp of ``ramp_time`` seconds with
        accumulated phase, so vessel position and velocity stay continuous.  The time
        step must resolve the drive: a frequency above 1 / (``MIN_STEPS_PER_PERIOD`` dt)
        (``vibrogym.drive_rules``, 10 steps per period) raises ``ValueError``.
        """
        a = V.number("amplitude", amplitude, "a finite number >= 0 (m)", lambda v: v >= 0)
        f_max = 1.0 / (MIN_STEPS_PER_PERIOD * self.dt)
        f = V.number("frequency", frequency,
                     f"a finite number in (0, {f_max:.4g}] Hz (at most 1 / ({MIN_STEPS_PER_PERIOD}"
                     f" dt) with dt = {self.dt:.3g} s)", lambda v: 0 < v <= f_max)
        cur_a, cur_f, cur_b = drive_values(self.time, self.world.drive)
        if angle_deg is None:
            beta = cur_b
        else:
            beta = math.radians(check_angle_deg("angle_deg", angle_deg))
        ramp = V.number("ramp_time", ramp_time, "a finite number >= 0 (s)", lambda v: v >= 0)
        drv = self.world.drive
        phase = math.fmod(drive_phase(self.time, drv), 2.0 * math.pi)
        drv[L.DR_T0] = self.time
        drv[L.DR_TRAMP] = ramp
        drv[L.DR_PHASE0] = phase
        drv[L.DR_A0], drv[L.DR_A1] = (cur_a, a) if ramp > 0 else (a, a)
        drv[L.DR_F0], drv[L.DR_F1] = (cur_f, f) if ramp > 0 else (f, f)
        drv[L.DR_B0], drv[L.DR_B1] = (cur_b, beta) if ramp > 0 else (beta, beta)
        self._update_energy_tolerance()

    # ---------------------------------------------------------- stepping
    def _run_kernel(self, n_steps: int) -> int:
        """One kernel call; grows the pair buffer and repeats on overflow."""
        w = self.world
        while True:
            taken = advance_world(n_steps, *w.kernel_args())
            if w.istate[L.I_ERR] != 0:
                self.raise_kernel_error()
            if w.istate[L.I_OVERFLOW] > 0:
                w.grow_pairs(int(w.istate[L.I_OVERFLOW]))
                if taken == 0:
                    continue
            return taken

    def reset_energy_ledger(self) -> None:
        """Start a new energy-balance window at the current state (forces made valid)."""
        w = self.world
        if w.istate[L.I_FORCES_VALID] == 0:
            self._run_kernel(0)       # forces (and elastic energy) of the current state
        w.diag[L.D_E_START] = self.energy()
        w.diag[L.D_WORK_IN] = 0.0
        w.diag[L.D_WORK_ABS] = 0.0
        w.diag[L.D_E_REMOVED] = 0.0
        self._update_energy_tolerance()

    def _update_energy_tolerance(self) -> None:
        sc = self.scene
        a = max(self.world.drive[L.DR_A0], self.world.drive[L.DR_A1])
        f = max(self.world.drive[L.DR_F0], self.world.drive[L.DR_F1])
        v_drive = 2.0 * math.pi * f * a
        m_total = sc.n_particles * sc.particle_mass
        self.world.diag[L.D_E_TOL] = m_total * (0.5 * max(sc.gravity, 1.0) * sc.major_radius
                                                 + 2.0 * v_drive ** 2)

    def advance(self, duration: float, progress: bool = False) -> int:
        """Advance by ``duration`` simulated seconds (rounded to whole steps).  Returns steps."""
        duration = V.number("duration", duration, "a finite number >= 0 (s)", lambda v: v >= 0)
        n_steps = int(round(duration / self.dt))
        return self.step(n_steps, progress=progress)

    def step(self, n_steps: int, progress: bool = False) -> int:
        """Advance by ``n_steps`` time steps.  Raises SimulationUnstable on failure."""
        n_steps = V.integer("n_steps", n_steps, "an integer >= 0", lambda v: v >= 0)
        self.check_alive()
        self.reset_energy_ledger()
        bar = None
        if progress:
            from tqdm import tqdm
            bar = tqdm(total=n_steps, unit="step", unit_scale=True, desc="simulating")
        done = 0
        try:
            while done < n_steps:
                taken = self._run_kernel(min(MAX_STEPS_PER_CALL, n_steps - done))
                done += taken
                if bar is not None:
                    bar.update(taken)
        finally:
            if bar is not None:
                bar.close()
        return done

    def check_alive(self) -> None:
        """Raise the stored :class:`SimulationUnstable` if this simulation failed before."""
        if self._dead is not None:
            raise self._dead

    def raise_kernel_error(self):
        """Raise the :class:`SimulationUnstable` of the error the kernel flagged (and keep it:
        every later step raises it again)."""
        w = self.world
        code = int(w.istate[L.I_ERR])
        particle = int(w.istate[L.I_ERR_PARTICLE])
        safe = auto_dt(self.scene)
        reason = _ERR_REASONS.get(code, f"error code {code}")
        value = float(w.diag[L.D_ERR_VALUE])
        detail = {L.ERR_OVERLAP: f" (overlap/minor axis = {value:.3g})",
                  L.ERR_ENERGY: f" (unexplained energy gain {value:.3g} J)",
                  L.ERR_SPEED: f" (speed {value:.3g} m/s)"}.get(code, "")
        if self.dt > safe * (1.0 + 1e-9):
            advice = (f"; the time step {self.dt:.3g} s exceeds the scene's safe step "
                      f"{safe:.3g} s: use dt <= {safe:.3g} s (or dt = None)")
        else:
            advice = (f"; the time step is not the cause (it is within the scene's safe step "
                      f"{safe:.3g} s): check the placed state, the drive (amplitude, "
                      f"frequency) and the contact parameters")
        self._dead = SimulationUnstable(
            f"simulation of scene '{self.scene.name}' became unstable: {reason}{detail}{advice}",
            time=self.time, particle=particle if particle >= 0 else None, dt_used=self.dt,
            dt_safe=safe, reason=reason)
        raise self._dead

    # ---------------------------------------------------------- measure
    def measure(self, duration: float, n_windows: int = 10, progress: bool = False) -> MeasureResult:
        """Advance ``duration`` seconds while measuring the conveying velocity V_m (eq. 15).

        The window is split into ``n_windows`` sub-windows; each is rounded to
        whole periods of the current drive so the vessel's oscillation does
        not bias the displacement.  V_m averages over the particles that stay
        in the trough for the whole window.  Its standard error comes from the series of
        per-period V_m values with their autocorrelation (:class:`MeasureResult`): the
        uncertainty within this pile, not the spread over piles (seeds); for that use
        :func:`vibrogym.measure_ensemble`.
        """
        duration = V.number("duration", duration, "a finite number > 0 (s)", lambda v: v > 0)
        n_windows = V.integer("n_windows", n_windows, "an integer >= 1", lambda v: v >= 1)
        _a, freq, _b = self.drive
        chunks = measure_schedule(duration, n_windows, freq, self.dt)
        snaps = [snapshot(self)]
        total_steps = 0
        bar = None
        if progress:
            from tqdm import tqdm
            bar = tqdm(total=sum(chunks), unit="step", unit_scale=True, desc="measuring")
        for n in chunks:
            total_steps += self.step(n, progress=False)
            if bar is not None:
                bar.update(n)
            snaps.append(snapshot(self))
        if bar is not None:
            bar.close()
        return measure_result(snaps, n_windows, self.stats(), total_steps)
