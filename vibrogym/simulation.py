"""The simulation API: build and settle a pile, drive the vessel, advance, measure.

``Simulation`` is the one object users and the environments drive::

    sim = Simulation(load_scene("paper"), seed=0)     # random deposition + settling
    sim.set_drive(amplitude=1e-4, frequency=100.0, angle_deg=30.0)
    sim.advance(0.5)
    res = sim.measure(2.0)                           # V_m of eq. (15), m/s

Positions are in the trough frame (x along the floor from the left end at
rest, y normal to it), SI units.  The time stepping itself is in
``vibrogym.dem``; this layer owns the drive schedule (a prescribed vessel motion,
:meth:`Simulation.set_drive`, or a resonant tray's duty and frequency,
:meth:`Simulation.set_drive_resonant`, with the tray's measured response), the initial pile, the
stability guard's translation into ``SimulationUnstable`` and measurements.
"""
from __future__ import annotations

import math
import warnings

import numpy as np

from .contact_params import auto_dt
from .dem import layout as L
from .drive_rules import DEFAULT_RAMP_TIME, MIN_STEPS_PER_PERIOD, check_angle_deg
from .dem.drive import drive_phase, drive_values, vessel_kinematics
from .dem.tray import tray_vessel
from .dem.stepper import advance_world, mechanical_energy
from .errors import PileNotSettledWarning, SimulationUnstable
from .measurement import MeasureResult, PileStats, measure_result, measure_schedule, snapshot
from .plant import hopper as hopper_plant
from .plant.hopper import HopperControls
from .resonant_drive import ResonantDriveControls
from .discharge import DischargeRecords
from .scene import Scene
from .placement import check_can_rest, check_overlaps, check_walls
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


class Simulation(HopperControls, ResonantDriveControls, DischargeRecords):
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
        if scene.is_resonant and scene.tray_natural_frequency > 1.0 / (MIN_STEPS_PER_PERIOD
                                                                        * self.dt):
            V.invalid("tray_natural_frequency", scene.tray_natural_frequency,
                      f"at most 1 / ({MIN_STEPS_PER_PERIOD} dt) = "
                      f"{1.0 / (MIN_STEPS_PER_PERIOD * self.dt):.4g} Hz with dt = {self.dt:.3g} s")
        self.rng = np.random.default_rng(self.seed)
        # insertion angles of hopper particles: their own stream, so hopper calls never
        # shift the draws of the deposition (same seed and calls -> same trajectory)
        self.hopper_rng = np.random.default_rng((self.seed, 0x686F70))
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
    def n_in_trough(self) -> int:
        """Particles in the trough (active)."""
        return int(np.count_nonzero(self.active))

    @property
    def vessel(self) -> tuple[float, float, float, float]:
        """Vessel displacement (m) and velocity (m/s): (X, Y, VX, VY)."""
        kinematics = tray_vessel if self.scene.is_resonant else vessel_kinematics
        return tuple(float(v) for v in kinematics(self.time, self.world.drive))

    @property
    def drive(self) -> tuple[float, float, float]:
        """Current amplitude (m), frequency (Hz) and drive angle (deg).  With a resonant
        tray the amplitude is the tray's, measured over the last whole period
        (:attr:`tray_amplitude`)."""
        a, f, b = drive_values(self.time, self.world.drive)
        if self.scene.is_resonant:
            a = self.tray_amplitude
        return float(a), float(f), math.degrees(b)

    def energy(self) -> float:
        """Mechanical energy (J): kinetic + gravitational + elastic (+ a resonant tray's
        kinetic and spring energy)."""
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
        """Random deposition: a jittered lattice at the left end, random angles and order.

        With a hopper the pile (the ``n_particles - hopper_fill`` particles of lowest
        index) lies right of the gate and the others go into the hopper."""
        sc = self.scene
        r = sc.major_radius
        n = sc.n_particles - sc.reservoir_fill
        x0 = sc.gate_x if sc.has_hopper else 0.0
        spacing = 2.2 * r
        n_cols = max(1, int((sc.fill_width - x0 - 2.0 * r) / spacing) + 1)
        n_rows = -(-n // n_cols)
        slots = self.rng.permutation(n_cols * n_rows)[:n]
        slots.sort()                                   # fill bottom rows first
        cols = slots % n_cols
        rows = slots // n_cols
        jitter = self.rng.uniform(-0.1 * r, 0.1 * r, size=(2, n))
        x = x0 + 1.1 * r + cols * spacing + jitter[0]
        y = 1.1 * r + rows * spacing + jitter[1]
        angles = self.rng.uniform(0.0, math.pi, size=n) if sc.rotation and sc.flat_ratio < 1.0 \
            else np.zeros(n)
        if not sc.has_hopper:
            self.place(np.column_stack([x, y]), angles=angles)
            return
        m = sc.n_particles - n          # hopper particles wait at the first slot (inactive)
        park = np.broadcast_to(hopper_plant.inlet_slots(sc)[0], (m, 2))
        self.place(np.vstack([np.column_stack([x, y]), park]),
                   angles=np.concatenate([angles, np.zeros(m)]),
                   active=np.arange(sc.n_particles) < n)
        self.dump_into_hopper(m)

    def place(self, positions, angles=None, velocities=None, angular_velocities=None, *,
              active=None) -> None:
        """Set an explicit state (trough frame, SI).  Contact history is cleared.

        ``active`` (bool mask, default all): the particles put into the trough; the
        others go outside the plant (their values are kept but not checked).  The
        hopper is emptied (use :meth:`dump_into_hopper` after).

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
        if active is None:
            act = np.ones(n, dtype=bool)
        else:
            act = np.asarray(active)
            if act.shape != (n,) or act.dtype != bool:
                V.invalid("active", active, f"a boolean mask of shape ({n},)")
        st = self.world.state
        st[L.P_X], st[L.P_Y] = pos[:, 0], pos[:, 1]
        if self.scene.is_periodic:
            st[L.P_X] = np.mod(st[L.P_X], self.scene.trough_length)
        st[L.P_TH] = ang
        st[L.P_VX], st[L.P_VY] = vel[:, 0], vel[:, 1]
        st[L.P_W] = omg
        st[L.P_UNWRAP] = pos[:, 0] - st[L.P_X]
        st[L.P_ACTIVE] = act.astype(float)
        st[L.P_RESERVOIR] = 0.0
        st[L.P_T_OUT] = L.T_OUT_NONE
        self.world.istate[L.I_RESERVOIR] = 0
        self.world.reset_history()
        self._dead = None
        self.world.istate[L.I_ERR] = 0
        check_walls(self, pos[act], ang[act], np.flatnonzero(act))
        check_overlaps(self)
        self.reset_energy_ledger()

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
        check_can_rest(self.scene)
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

    # ------------------------------------------------------------ drive
    def set_drive(self, amplitude: float, frequency: float, angle_deg: float | None = None,
                  ramp_time: float = DEFAULT_RAMP_TIME) -> None:
        """Retune the vessel: amplitude (m), frequency (Hz), drive angle to the floor (deg).

        The change follows a smoothstep ramp of ``ramp_time`` seconds with
        accumulated phase, so vessel position and velocity stay continuous.  The time
        step must resolve the drive: a frequency above 1 / (``MIN_STEPS_PER_PERIOD`` dt)
        (``vibrogym.drive_rules``, 10 steps per period) raises ``ValueError``.  A scene with
        ``drive_model = "resonant"`` is driven by :meth:`set_drive_resonant` instead.
        """
        if self.scene.is_resonant:
            raise ValueError(f"set_drive() prescribes the vessel's motion; scene "
                             f"'{self.scene.name}' has drive_model = 'resonant': use "
                             "set_drive_resonant(duty, frequency, angle_deg)")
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
        if sc.is_resonant:   # the tray's speed: F0 u / c at resonance bounds its steady value
            u = max(self.world.drive[L.DR_U0], self.world.drive[L.DR_U1])
            v_drive = max(sc.tray_force_gain * u / sc.tray_damping, abs(self.world.drive[L.DR_V]))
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
