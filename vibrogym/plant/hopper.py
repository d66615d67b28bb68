"""Hopper inlet, simulation side: the reservoir's content, dumps into it, insertion angles.

The kernel (:mod:`vibrogym.dem.inlet`) inserts reservoir particles into the chute
under the gate; this module owns the reservoir's bookkeeping on a
:class:`vibrogym.world.World` of a ``left_end = "hopper"`` scene:

* a particle is in exactly one place: the trough (``P_ACTIVE`` = 1), the
  reservoir (``P_ACTIVE`` = 0, ``P_RESERVOIR`` = 1) or outside the plant
  (discharged over the right end, or never dumped);  ``istate[I_RESERVOIR]``
  counts the reservoir;
* :func:`dump` moves particles from outside into the reservoir (lowest index
  first) and draws each one's insertion angle from the caller's generator (uniform
  in [0, pi) for rotating ellipses, 0 for disks or frozen rotation), so the kernel
  needs no random numbers and the same seed and calls give the same trajectory;
* :func:`inlet_slots` lists the insertion slots (the kernel's own rule);
* :func:`reservoir_state` / :func:`restore_reservoir` read and put back the reservoir
  (which particles, their pre-drawn insertion angles) exactly, for a saved state that is
  restored with ``Simulation.place`` (the envs' settled-pile cache, :mod:`vibrogym.env.piles`);
* :func:`measure_choke_flow` measures the steady discharge of a choke-fed trough
  and compares it with rho_bulk * h_g * L * V_m (``benchmarks/hopper_flow.py``).

Counts are particles; masses kg.
"""
from __future__ import annotations

import dataclasses
import math

import numpy as np

from ..dem import layout as L
from ..dem.inlet import MAX_SLOTS, slot_centre, slot_grid
from ..scene import Scene
from .. import validation as V

__all__ = ["HopperControls", "level", "outside", "dump", "insertion_angles", "inlet_slots",
           "reservoir_state", "restore_reservoir", "bed_profile", "linear_trend",
           "measure_choke_flow"]


def level(world) -> int:
    """Particles in the reservoir."""
    return int(world.istate[L.I_RESERVOIR])


def outside(world) -> np.ndarray:
    """Mask of the particles neither in the trough nor in the reservoir."""
    st = world.state
    return (st[L.P_ACTIVE] == 0.0) & (st[L.P_RESERVOIR] == 0.0)


def insertion_angles(scene: Scene, rng: np.random.Generator, count: int) -> np.ndarray:
    """``count`` insertion angles (rad): uniform in [0, pi) for rotating ellipses, else 0."""
    if scene.rotation and scene.flat_ratio < 1.0:
        return rng.uniform(0.0, math.pi, size=count)
    return np.zeros(count)


def dump(world, scene: Scene, rng: np.random.Generator, count: int,
         overflow: str = "raise") -> int:
    """Put ``count`` particles from outside the plant into the reservoir; returns those taken.

    ``overflow = "raise"``: more than the free capacity (``hopper_capacity`` - level)
    raises ``ValueError``; ``"spill"``: the excess is refused (spilt) and the count
    actually taken is returned.  Asking for more particles than are outside the plant
    (the simulation holds ``n_particles`` in all) raises ``ValueError`` either way.
    """
    if not scene.has_hopper:
        V.invalid("scene.left_end", scene.left_end, "'hopper' to use the hopper reservoir")
    count = V.integer("n", count, "an integer >= 0", lambda v: v >= 0)
    V.choice("overflow", overflow, ("raise", "spill"))
    free = scene.reservoir_capacity - level(world)
    if count > free:
        if overflow == "raise":
            V.invalid("n", count, f"<= the hopper's free capacity {free} (capacity "
                      f"{scene.reservoir_capacity}, level {level(world)}); dump with "
                      "overflow='spill' to refuse the excess instead")
        count = free
    idle = np.flatnonzero(outside(world))
    if count > idle.size:
        V.invalid("n", count, f"<= the {idle.size} particles outside the trough and the hopper "
                  f"(the simulation holds n_particles = {scene.n_particles} in all; the others "
                  "are in the trough or the hopper)")
    take = idle[:count]
    st = world.state
    st[L.P_RESERVOIR, take] = 1.0
    st[L.P_INSERT_TH, take] = insertion_angles(scene, rng, count)
    world.istate[L.I_RESERVOIR] += count
    return int(count)


def reservoir_state(world) -> tuple[np.ndarray, np.ndarray]:
    """The reservoir now: (indices of the particles in it, their insertion angles in rad)."""
    st = world.state
    rows = np.flatnonzero(st[L.P_RESERVOIR] != 0.0)
    return rows, st[L.P_INSERT_TH, rows].copy()


def restore_reservoir(world, scene: Scene, rows, angles) -> None:
    """Put particles ``rows`` (outside the plant) back into the reservoir with their saved
    insertion ``angles`` (rad): the exact inverse of :func:`reservoir_state` after a
    ``Simulation.place`` (which empties the reservoir).  Unlike :func:`dump` nothing is
    drawn, so a restored state continues as the saved one would."""
    rows = np.asarray(rows, dtype=np.int64).reshape(-1)
    angles = np.asarray(angles, dtype=float).reshape(-1)
    if rows.size == 0:
        return
    if not scene.has_hopper:
        V.invalid("scene.left_end", scene.left_end, "'hopper' to restore a reservoir")
    if angles.shape != rows.shape or not np.all(np.isfinite(angles)):
        V.invalid("angles", angles.tolist(), f"{rows.size} finite angles (one per row)")
    free = outside(world)
    if np.any(rows < 0) or np.any(rows >= free.size) or not free[rows].all() \
            or np.unique(rows).size != rows.size:
        V.invalid("rows", rows.tolist(), "distinct indices of particles outside the trough "
                  "and the hopper")
    if level(world) + rows.size > scene.reservoir_capacity:
        V.invalid("rows", rows.size, f"<= the hopper's free capacity "
                  f"{scene.reservoir_capacity - level(world)}")
    st = world.state
    st[L.P_RESERVOIR, rows] = 1.0
    st[L.P_INSERT_TH, rows] = angles
    world.istate[L.I_RESERVOIR] += rows.size


def inlet_slots(scene: Scene) -> np.ndarray:
    """Centres (k, 2) of the insertion slots (m, from the left wall and the floor), in the
    order the inlet fills them."""
    r = scene.major_radius
    top = scene.gate_height + scene.hopper_head
    n_cols, n_rows = slot_grid(scene.gate_x, top, r)
    count = min(n_cols * n_rows, MAX_SLOTS)
    return np.array([slot_centre(k, n_cols, n_rows, scene.gate_x, top, r)
                     for k in range(count)])


def bed_profile(sim, x_lo: float, x_hi: float) -> tuple[float, float]:
    """Mass (kg) of the trough particles with centres in [x_lo, x_hi) (m from the left
    wall) and the mean bed height there (m): the top of the highest particle in each bin
    of one diameter, averaged over the bins (an empty bin counts as 0)."""
    st = sim.world.state
    act = st[L.P_ACTIVE] != 0.0
    ves_x, ves_y, _vx, _vy = sim.vessel
    x = st[L.P_X] - ves_x
    inside = act & (x >= x_lo) & (x < x_hi)
    th = st[L.P_TH]
    top = st[L.P_Y] - ves_y + np.sqrt((st[L.P_R] * np.sin(th)) ** 2 + (st[L.P_B] * np.cos(th)) ** 2)
    n_bins = max(1, int(round((x_hi - x_lo) / (2.0 * sim.scene.major_radius))))
    edges = np.linspace(x_lo, x_hi, n_bins + 1)
    heights = np.zeros(n_bins)
    idx = np.clip(np.searchsorted(edges, x[inside], side="right") - 1, 0, n_bins - 1)
    np.maximum.at(heights, idx, top[inside])
    return float(st[L.P_M, inside].sum()), float(heights.mean())


def linear_trend(values) -> tuple[float, float]:
    """Least-squares slope of ``values`` against their index and its standard error."""
    y = np.asarray(values, dtype=float)
    k = np.arange(y.size, dtype=float)
    if y.size < 3:
        return math.nan, math.nan
    kc = k - k.mean()
    slope = float(np.dot(kc, y - y.mean()) / np.dot(kc, kc))
    resid = y - y.mean() - slope * kc
    stderr = float(math.sqrt(np.dot(resid, resid) / (y.size - 2) / np.dot(kc, kc)))
    return slope, stderr


def measure_choke_flow(sim, transient: float, duration: float, n_windows: int = 10,
                       sub_windows: int = 4) -> dict:
    """Steady mass flow of a choke-fed trough and the estimate rho_bulk * h_g * L * V_m.

    The drive must be set.  The hopper is refilled from the discharged particles at
    the end of every window (it never runs dry, so the gate, not the supply, sets the
    flow).  After ``transient`` s, ``duration`` s are split into ``n_windows``
    windows: the flow of each is the mass discharged in it per second (kg/s).  In
    ``sub_windows`` parts of each window (whole drive periods when they are longer
    than one) V_m (eq. 15) is measured on the particles that start downstream of the
    gate (x >= gate_x + 2r) and stay in the trough, and the bulk density rho_bulk =
    M / (w H L) on the bed between gate_x + 4r and trough_length - 4r (M its mass, w
    its width, H its mean height, :func:`bed_profile`).  Returns means and standard
    errors (over windows) of the flow, V_m, rho_bulk, H, the bed height just after the
    gate (the two diameters from gate_x, ``exit_bed_height``), the estimate with h_g, the
    ratio flow / estimate, the continuity check M/w * V_m, the windows' counts and
    the count trend (slope per window and its standard error, :func:`linear_trend`).
    """
    from ..measurement import conveying_velocity, snapshot
    sc = sim.scene
    if not sc.has_hopper:
        V.invalid("sim.scene.left_end", sc.left_end, "'hopper' for a choke-fed flow")
    transient = V.number("transient", transient, "a finite number >= 0 (s)", lambda v: v >= 0)
    duration = V.number("duration", duration, "a finite number > 0 (s)", lambda v: v > 0)
    n_windows = V.integer("n_windows", n_windows, "an integer >= 3", lambda v: v >= 3)
    sub_windows = V.integer("sub_windows", sub_windows, "an integer >= 1", lambda v: v >= 1)
    r = sc.major_radius
    m = sc.particle_mass
    sim.refill_hopper()
    t_end = sim.time + transient
    window = duration / n_windows
    while sim.time < t_end - 0.5 * sim.dt:
        sim.advance(min(window, t_end - sim.time))
        sim.refill_hopper()
    _a, freq, _b = sim.drive
    sub = window / sub_windows
    if freq > 0 and sub * freq >= 1.0:
        sub = round(sub * freq) / freq
    x_lo, x_hi = sc.gate_x + 4.0 * r, sc.trough_length - 4.0 * r
    flows, counts, v_ms, rhos, heights, lams, exits = [], [], [], [], [], [], []
    for _ in range(n_windows):
        n0, t0 = sim.n_discharged, sim.time
        v_w, rho_w, h_w, lam_w, e_w = [], [], [], [], []
        for _s in range(sub_windows):
            before = snapshot(sim)
            downstream = before.x - before.vessel_x >= sc.gate_x + 2.0 * r
            sim.advance(sub)
            after = snapshot(sim)
            masked = dataclasses.replace(before, active=before.active & downstream)
            v_w.append(conveying_velocity(masked, after))
            mass, h = bed_profile(sim, x_lo, x_hi)
            lam_w.append(mass / (x_hi - x_lo))
            e_w.append(bed_profile(sim, sc.gate_x, sc.gate_x + 4.0 * r)[1])
            h_w.append(h)
            rho_w.append(mass / ((x_hi - x_lo) * h * sc.length) if h > 0 else math.nan)
        count = sim.n_discharged - n0
        counts.append(count)
        flows.append(count * m / (sim.time - t0))
        v_ms.append(np.nanmean(v_w))
        rhos.append(np.nanmean(rho_w))
        heights.append(np.mean(h_w))
        exits.append(np.mean(e_w))
        lams.append(np.mean(lam_w))
        sim.refill_hopper()

    def mean_err(values):
        a = np.asarray(values, dtype=float)
        return float(np.mean(a)), float(np.std(a, ddof=1) / math.sqrt(a.size))

    flow, flow_err = mean_err(flows)
    v_m, v_err = mean_err(v_ms)
    rho, rho_err = mean_err(rhos)
    height, h_err = mean_err(heights)
    exit_height, exit_err = mean_err(exits)
    lam, _lam_err = mean_err(lams)
    estimate = rho * sc.gate_height * sc.length * v_m
    est_err = estimate * math.hypot(rho_err / rho, v_err / v_m) if rho > 0 and v_m != 0 else math.nan
    slope, slope_err = linear_trend(counts)
    return {"flow_kg_s": flow, "flow_stderr": flow_err, "conveying_velocity": v_m,
            "conveying_velocity_stderr": v_err, "rho_bulk": rho, "rho_bulk_stderr": rho_err,
            "bed_height": height, "bed_height_stderr": h_err, "gate_height": sc.gate_height,
            "exit_bed_height": exit_height, "exit_bed_height_stderr": exit_err,
            "estimate_kg_s": estimate, "estimate_stderr": est_err,
            "ratio": flow / estimate if estimate else math.nan,
            "continuity_kg_s": lam * v_m, "window_s": window, "counts": counts,
            "count_trend": slope, "count_trend_stderr": slope_err,
            "max_insertion_rate_kg_s": (m / sc.min_insertion_interval
                                        if sc.min_insertion_interval > 0 else math.inf)}


class HopperControls:
    """The hopper API of :class:`vibrogym.Simulation` (a mixin: it works on the
    simulation's ``world``, ``scene``, ``active`` and ``hopper_rng``)."""

    @property
    def hopper_level(self) -> int:
        """Particles in the hopper reservoir (0 without a hopper)."""
        return level(self.world)

    @property
    def hopper_mass(self) -> float:
        """Mass (kg) in the hopper reservoir."""
        st = self.world.state
        return float(np.sum(st[L.P_M] * (st[L.P_RESERVOIR] != 0.0)))

    @property
    def n_outside(self) -> int:
        """Particles neither in the trough nor in the hopper (discharged, or never dumped)."""
        return int(np.count_nonzero(outside(self.world)))

    @property
    def n_inserted(self) -> int:
        """Particles the hopper inlet inserted into the trough since the start."""
        return int(self.world.istate[L.I_NINSERTED])

    @property
    def insertion_times(self) -> np.ndarray:
        """Time (s) of each particle's last insertion by the hopper inlet (-1 = never)."""
        return self.world.state[L.P_INSERT_TIME].copy()

    def dump_into_hopper(self, n: int, overflow: str = "raise") -> int:
        """Dump ``n`` particles from outside the plant into the hopper; returns those taken.

        More than the free capacity (``scene.hopper_capacity`` - :attr:`hopper_level`)
        raises ``ValueError``, or with ``overflow="spill"`` the excess is refused (the
        return value says how many went in).  Only particles outside the trough and the
        hopper (:attr:`n_outside`: discharged ones, or never dumped) can be dumped:
        the simulation holds ``n_particles`` in all.  Each gets an insertion angle from
        the simulation's seeded generator.
        """
        return dump(self.world, self.scene, self.hopper_rng, n, overflow)

    def refill_hopper(self) -> int:
        """Fill the hopper to its capacity from the particles outside the plant (as many as
        there are); returns how many went in."""
        free = max(self.scene.reservoir_capacity - self.hopper_level, 0)
        return self.dump_into_hopper(min(free, self.n_outside))   # raises without a hopper

    def mass_balance(self) -> dict:
        """Masses (kg) in the hopper, the trough and outside the plant, and their total (the
        simulation's own split; the envs' ``info["mass_balance"]`` splits "outside" further
        into falling, on the scale and removed: :mod:`vibrogym.plant.mass_balance`)."""
        st = self.world.state
        m = st[L.P_M]
        act = st[L.P_ACTIVE] != 0.0
        res = st[L.P_RESERVOIR] != 0.0
        out = {"hopper": float(m[res].sum()), "trough": float(m[act].sum()),
               "outside": float(m[~act & ~res].sum())}
        out["total"] = float(m.sum())
        return out
