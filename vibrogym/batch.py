"""Many independent simulations advanced by one compiled, parallel call.

``BatchSimulation`` stacks the kernel arrays of several :class:`Simulation`
objects (same particle count) and re-points each simulation's arrays to its
slice of the stack, so every per-simulation method (``set_drive``, ``place``,
``stats``, ``unwrapped_x``, ...) keeps working on the shared storage while
``step`` advances all worlds with ``advance_batch`` (one thread per world,
bit-identical to stepping each simulation alone).  The native vector
environment runs on this.

:func:`measure_ensemble` measures V_m (eq. 15) on many piles (seeds) of one scene in
one batched run and reports the mean over seeds with the standard error *over seeds*:
the error bar that covers what a rerun with another seed gives (a single run's
stderr only covers its own pile; docs/uncertainty.md).
"""
from __future__ import annotations

import math
import time
from dataclasses import dataclass
from typing import Sequence

import numpy as np

from .dem import layout as L
from .dem.stepper import advance_batch
from .errors import SimulationUnstable
from .measurement import snapshot
from .measurement import measure_result, measure_schedule
from .simulation import MAX_STEPS_PER_CALL, Simulation
from .world import grown_pair_capacity
from . import validation as V

ARRAY_NAMES = ("state", "pairs", "pdata", "pairs2", "pdata2", "cells", "istate", "diag", "prm",
               "cfg", "drive")


class BatchSimulation:
    """B simulations of scenes with equal particle counts, stepped together."""

    def __init__(self, sims: Sequence[Simulation]):
        sims = list(sims)
        if not sims:
            raise ValueError("sims is empty: BatchSimulation needs at least one Simulation")
        counts = {s.scene.n_particles for s in sims}
        if len(counts) != 1:
            raise ValueError(f"sims have particle counts {sorted(counts)}: a batch needs one count")
        if len({id(s) for s in sims}) != len(sims):
            raise ValueError("sims contains the same Simulation twice")
        self.sims = sims
        self._stack(max(s.world.pair_capacity for s in sims))

    def __len__(self) -> int:
        return len(self.sims)

    def _stack(self, capacity: int) -> None:
        """(Re)build the stacked arrays with pair capacity ``capacity`` and re-point the worlds."""
        for s in self.sims:          # every world to the same capacity, history kept
            if s.world.pair_capacity < capacity:
                s.world.resize_pairs(capacity)
        self.arrays = {}
        for name in ARRAY_NAMES:
            stacked = np.ascontiguousarray(np.stack([getattr(s.world, name) for s in self.sims]))
            self.arrays[name] = stacked
            for k, s in enumerate(self.sims):
                setattr(s.world, name, stacked[k])

    def replace(self, index: int, sim: Simulation) -> None:
        """Put ``sim`` (same particle count) into slot ``index``, e.g. for a new episode."""
        if sim.scene.n_particles != self.sims[0].scene.n_particles:
            raise ValueError(f"sim has {sim.scene.n_particles} particles, the batch "
                             f"{self.sims[0].scene.n_particles}")
        self.sims[index] = sim
        self._stack(max(s.world.pair_capacity for s in self.sims))

    def step(self, n_steps) -> None:
        """Advance the worlds by ``n_steps`` steps (an int, or one int per world).

        Raises SimulationUnstable with an extra attribute ``world`` (its index).
        """
        raw = np.asarray(n_steps)
        if raw.dtype.kind not in "iu" or raw.ndim > 1 or (raw.ndim == 1 and raw.size != len(self))\
                or raw.min(initial=0) < 0:
            V.invalid("n_steps", n_steps, f"an integer >= 0 or {len(self)} such integers")
        todo = np.broadcast_to(raw.astype(np.int64), (len(self.sims),)).copy()
        for s in self.sims:
            s.check_alive()
        self._run(np.zeros(len(self.sims), dtype=np.int64))   # forces of the current states
        for s in self.sims:
            s.reset_energy_ledger()
        self._run(todo)

    def _run(self, todo: np.ndarray) -> None:
        """Kernel calls until every world took its ``todo`` steps (zero: only initial forces)."""
        done = np.zeros(len(self.sims), dtype=np.int64)
        args = [self.arrays[name] for name in ARRAY_NAMES]
        first = True
        while first or todo.max() > 0:
            first = False
            chunk = np.minimum(todo, MAX_STEPS_PER_CALL)
            advance_batch(chunk, *args, done)
            todo -= done
            istate = self.arrays["istate"]
            for k in np.flatnonzero(istate[:, L.I_ERR] != 0):
                try:
                    self.sims[k].raise_kernel_error()
                except SimulationUnstable as err:
                    err.world = int(k)
                    raise
            need = int(istate[:, L.I_OVERFLOW].max())
            if need > 0:
                self._stack(grown_pair_capacity(need, self.arrays["pairs"].shape[2]))
                args = [self.arrays[name] for name in ARRAY_NAMES]
                first = True      # worlds that stopped before their forces were valid

    def advance(self, duration: float) -> None:
        """Advance every world by ``duration`` seconds (all worlds must share one dt)."""
        dts = {s.dt for s in self.sims}
        if len(dts) != 1:
            raise ValueError(f"worlds have time steps {sorted(dts)}: advance() needs one dt; "
                             "use step(n_steps)")
        self.step(int(round(duration / dts.pop())))


@dataclass(frozen=True)
class EnsembleResult:
    """Result of :func:`measure_ensemble`: V_m (eq. 15) over piles built from several seeds.

    ``conveying_velocity`` is the mean over seeds of the per-seed V_m;
    ``conveying_velocity_stderr`` = ``seed_spread / sqrt(n_seeds)`` is its standard error
    as an estimate of the ensemble mean over piles (the scene's V_m for a random pile),
    from the observed seed-to-seed scatter, so it contains both the within-run noise and
    the pile-to-pile differences.  A single further run with a new seed is expected
    within ``rerun_spread`` = ``seed_spread * sqrt(1 + 1/n_seeds)`` of the mean (one
    standard deviation).  ``pile_spread`` is the part of ``seed_spread`` not explained
    by the runs' own (within-pile) stderrs: sqrt(max(seed_spread^2 - mean stderr^2, 0)).
    """
    conveying_velocity: float          # m/s, mean over seeds
    conveying_velocity_stderr: float   # m/s, seed_spread / sqrt(n_seeds)
    seed_spread: float                 # m/s, standard deviation (ddof 1) of the per-seed V_m
    pile_spread: float                 # m/s, seed spread beyond the within-run stderrs
    seeds: tuple                       # the seeds, in the order of ``velocities``
    velocities: np.ndarray             # m/s, V_m of each seed
    runs: tuple                        # MeasureResult of each seed (stderr: within its pile)
    settle: float                      # s of driving before the window
    duration: float                    # s, measured window (whole periods, whole steps)
    dt: float                          # s, time step of every world
    wall_time_s: float                 # s, building + settling + driving + measuring

    @property
    def n_seeds(self) -> int:
        return len(self.seeds)

    @property
    def rerun_spread(self) -> float:
        """m/s: one-sigma scatter of a further single run (new seed) about the mean."""
        n = len(self.seeds)
        return self.seed_spread * math.sqrt(1.0 + 1.0 / n) if n > 1 else math.nan

    def to_dict(self) -> dict:
        return {"conveying_velocity": self.conveying_velocity,
                "conveying_velocity_stderr": self.conveying_velocity_stderr,
                "stderr_method": "standard deviation over seeds / sqrt(n_seeds)",
                "seed_spread": self.seed_spread, "pile_spread": self.pile_spread,
                "rerun_spread": self.rerun_spread, "n_seeds": self.n_seeds,
                "seeds": [int(s) for s in self.seeds],
                "velocities": [float(v) for v in self.velocities],
                "run_stderrs": [float(r.conveying_velocity_stderr) for r in self.runs],
                "settle": self.settle, "duration": self.duration, "dt": self.dt,
                "wall_time_s": self.wall_time_s}


def measure_ensemble(scene, seeds, drive, settle: float = 0.5, duration: float = 2.0,
                     n_windows: int = 10) -> EnsembleResult:
    """V_m (eq. 15) of ``scene`` on one pile per seed, all advanced in one batched call.

    ``seeds``: an int n (seeds 0..n-1) or a sequence of distinct non-negative ints (at
    least 2 for a standard error).  ``drive``: (amplitude m, frequency Hz, angle_deg) or
    a dict with those keys.  Each pile is built and settled as ``Simulation(scene, seed)``
    does, the drive is switched on (its default ramp), ``settle`` s pass, then each world
    is measured exactly as :meth:`Simulation.measure` ``(duration, n_windows)`` would
    (bit-identical per seed).  Returns an :class:`EnsembleResult`.  A world that becomes
    unstable raises :class:`vibrogym.SimulationUnstable` (attribute ``world``: its index).
    """
    t0 = time.perf_counter()
    if isinstance(seeds, (int, np.integer)) and not isinstance(seeds, bool):
        seeds = range(V.integer("seeds", seeds, "an integer >= 1 or a list of seeds",
                                lambda v: v >= 1))
    seeds = tuple(int(V.integer("seeds", s, "non-negative integers", lambda v: v >= 0))
                  for s in seeds)
    if not seeds or len(set(seeds)) != len(seeds):
        V.invalid("seeds", seeds, "at least one seed, no seed twice")
    if isinstance(drive, dict):
        drive = (drive.get("amplitude"), drive.get("frequency"), drive.get("angle_deg"))
    try:
        amplitude, frequency, angle_deg = drive
    except (TypeError, ValueError):
        V.invalid("drive", drive, "(amplitude m, frequency Hz, angle_deg)")
    settle = V.number("settle", settle, "a finite number >= 0 (s)", lambda v: v >= 0)
    duration = V.number("duration", duration, "a finite number > 0 (s)", lambda v: v > 0)
    n_windows = V.integer("n_windows", n_windows, "an integer >= 1", lambda v: v >= 1)
    sims = [Simulation(scene, seed=s) for s in seeds]
    for sim in sims:
        sim.set_drive(amplitude, frequency, angle_deg)
    batch = BatchSimulation(sims)
    batch.advance(settle)
    chunks = measure_schedule(duration, n_windows, sims[0].drive[1], sims[0].dt)
    snaps = [[snapshot(sim)] for sim in sims]
    for n in chunks:
        batch.step(n)
        for k, sim in enumerate(sims):
            snaps[k].append(snapshot(sim))
    runs = tuple(measure_result(sn, n_windows, sim.stats(), int(sum(chunks)))
                 for sn, sim in zip(snaps, sims))
    v = np.array([r.conveying_velocity for r in runs])
    n = len(v)
    spread = float(np.std(v, ddof=1)) if n > 1 else math.nan
    within2 = float(np.mean([r.conveying_velocity_stderr ** 2 for r in runs]))
    pile = math.sqrt(max(spread ** 2 - within2, 0.0)) if math.isfinite(within2) else math.nan
    return EnsembleResult(float(np.mean(v)), spread / math.sqrt(n) if n > 1 else math.nan,
                          spread, pile, seeds, v, runs, settle, runs[0].duration, sims[0].dt,
                          time.perf_counter() - t0)
