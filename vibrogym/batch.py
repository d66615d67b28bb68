"""Many independent simulations advanced by one compiled, parallel call.

``BatchSimulation`` stacks the kernel arrays of several :class:`Simulation`
objects (same particle count) and re-points each simulation's arrays to its
slice of the stack, so every per-simulation method (``set_drive``, ``place``,
``stats``, ``unwrapped_x``, ...) keeps working on the shared storage while
``step`` advances all worlds with ``advance_batch`` (one thread per world,
bit-identical to stepping each simulation alone).  The native vector
environment runs on this.
"""
from __future__ import annotations

from typing import Sequence

import numpy as np

from .dem import layout as L
from .dem.stepper import advance_batch
from .errors import SimulationUnstable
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
