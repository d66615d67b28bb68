"""Settled piles for the environments: one settling per configuration, reused by resets.

This module owns the process-wide cache of settled piles (:data:`PILES`): pile k of a
scene is the state of ``Simulation(scene, seed=k)`` after settling (for a gated,
non-periodic scene also relaxed after the gate opens), so it is a pure function of
its key and a reset restores it with ``Simulation.place`` in well under a millisecond.
A configuration that differs from the env's configured scene only in contact
parameters is settled starting from that scene's pile (``donor_scene``).

A pile also carries the plant state ``place`` alone would lose: which particles are in
the trough (``active``; the others are outside the plant) and, for a ``left_end =
"hopper"`` scene, the reservoir (its particles and their pre-drawn insertion angles,
:func:`vibrogym.plant.hopper.reservoir_state`), restored exactly after ``place``.  Not
carried: the inlet's time of its last insertion (a reset starts a new clock at t = 0, so
the first insertion may come at once instead of up to ``min_insertion_interval`` later).
"""
from __future__ import annotations

from collections import OrderedDict
from dataclasses import dataclass, field

import numpy as np

from ..plant.hopper import reservoir_state, restore_reservoir
from ..scene import Scene
from ..simulation import Simulation

# scene fields that do not change the particles' shapes, number or the trough's geometry:
# a pile settled with other values of these is a good start for settling a new one
_NON_GEOMETRIC = ("friction_pp", "friction_pw", "restitution_pp", "restitution_pw",
                  "tangential_damping", "trough_angle_deg", "stiffness_pp", "stiffness_pw",
                  "tray_quality_factor", "tray_natural_frequency", "tray_mass", "tray_force_gain",
                  "density")


def _scene_key(scene: Scene) -> tuple:
    return tuple(sorted(scene.to_dict().items()))


@dataclass(frozen=True)
class Pile:
    """A settled pile: the arguments of :meth:`Simulation.place` (``active``: the particles
    in the trough), the hopper reservoir (``reservoir``: its particles' indices,
    ``insertion_angles``: theirs, rad; empty without a hopper), and whether it came to
    rest within the scene's ``settle_time_max`` (``settled``)."""
    positions: np.ndarray
    angles: np.ndarray
    velocities: np.ndarray
    angular_velocities: np.ndarray
    settled: bool
    active: np.ndarray | None = None
    reservoir: np.ndarray = field(default_factory=lambda: np.zeros(0, dtype=np.int64))
    insertion_angles: np.ndarray = field(default_factory=lambda: np.zeros(0))

    @classmethod
    def of(cls, sim: Simulation) -> "Pile":
        rows, angles = reservoir_state(sim.world)
        return cls(sim.positions, sim.angles, sim.velocities, sim.angular_velocities,
                   bool(sim.settled), sim.active, rows, angles)

    @property
    def hopper_level(self) -> int:
        """Particles in the pile's hopper reservoir."""
        return int(self.reservoir.size)

    def place_into(self, sim: Simulation) -> None:
        """Put this pile into ``sim``: :meth:`Simulation.place` with the active mask, then the
        reservoir (:func:`vibrogym.plant.hopper.restore_reservoir`)."""
        sim.place(self.positions, self.angles, self.velocities, self.angular_velocities,
                  active=self.active)
        restore_reservoir(sim.world, sim.scene, self.reservoir, self.insertion_angles)


class PileCache:
    """Settled piles per physical configuration, so that ``reset`` need not settle.

    ``get(scene, k)`` returns pile number ``k`` of ``scene``: the state of
    ``Simulation(scene, seed=k)`` after its settling.  When a ``donor`` scene
    is given that differs from ``scene`` only in non-geometric fields
    (friction, restitution, damping, stiffness, trough angle, density, a resonant
    tray's fields), the pile is
    instead pile ``k`` of the donor placed into ``scene`` and settled there
    (a few hundredths of a simulated second instead of a fill from scratch).
    With ``relax`` (the throughput task), the pile is then relaxed without the
    settling gate (:func:`relax_pile`), so the episode does not start with the
    gated pile collapsing.  Either way a pile is a pure function of
    (scene, k, donor, relax) and is cached
    under that key, so the cache never changes results, only their cost.  At
    most ``max_configs`` scenes are kept (least recently used dropped).
    """

    def __init__(self, max_configs: int = 64):
        self.max_configs = max_configs
        self._piles: OrderedDict = OrderedDict()
        self.settles = 0      # piles built (cache misses)

    def __len__(self):
        return sum(len(v) for v in self._piles.values())

    def clear(self):
        self._piles.clear()

    def get(self, scene: Scene, k: int, donor: Scene | None = None, relax: bool = False) -> Pile:
        if donor is not None and (donor == scene or not geometric_twin(donor, scene)):
            donor = None
        relax = bool(relax) and not scene.is_periodic
        key = (_scene_key(scene), None if donor is None else _scene_key(donor), relax)
        if key not in self._piles:
            self._piles[key] = {}
        self._piles.move_to_end(key)
        piles = self._piles[key]
        if k not in piles:
            piles[k] = self._build(scene, k, donor, relax)
            self.settles += 1
        while len(self._piles) > self.max_configs:
            self._piles.popitem(last=False)
        return piles[k]

    def _build(self, scene: Scene, k: int, donor: Scene | None, relax: bool) -> Pile:
        if donor is not None:
            # the donor's pile (relaxed without the gate when ``relax``) settled in this scene;
            # a relaxed pile has spread past fill_width, so it is re-settled without the gate
            sim = Simulation(scene, seed=k, settle=False)
            self.get(donor, k, relax=relax).place_into(sim)
            sim.settle(gate=not relax)
        else:
            sim = Simulation(scene, seed=k)
            if relax:
                relax_pile(sim)
        return Pile.of(sim)


def relax_pile(sim: Simulation) -> float:
    """Advance with the vessel at rest and no settling gate until the pile is at rest.

    :meth:`Simulation.settle` with ``gate=False`` (the same rest criterion, at most
    ``scene.settle_time_max``).  A pile settled behind the gate collapses when the gate
    goes; relaxing lets that happen before an episode starts.  Returns the time taken (s).
    """
    return sim.settle(gate=False)


def geometric_twin(a: Scene, b: Scene) -> bool:
    """True when the scenes differ only in non-geometric fields (see :class:`PileCache`)."""
    da, db = a.to_dict(), b.to_dict()
    return all(da[k] == db[k] for k in da if k not in _NON_GEOMETRIC)


def donor_scene(scene: Scene, nominal: Scene) -> Scene:
    """``scene`` with its non-geometric fields set back to the nominal scene's values."""
    return scene.replace(**{k: getattr(nominal, k) for k in _NON_GEOMETRIC
                            if k not in ("stiffness_pp", "stiffness_pw")})


PILES = PileCache()   # shared by all envs of a process (piles are pure functions of their key)
