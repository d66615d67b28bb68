"""Speed benchmark of the DEM kernels: ``vibrogym bench`` and ``benchmarks/speed.py``.

Scene: a periodic trough segment at the paper's contact parameters (Table 1),
``DEPTH`` layers deep, its length growing with the particle count so that the
cost per particle-step is comparable across n.  The bed is deposited, settled
(see ``prepared_simulation``) and driven at a = 0.1 mm, f = 100 Hz, beta = 30 deg before
timing.  Reported per case: particle-steps per second on one core, steps per
second, the split of a step into broad phase / contact forces / integration
(the first two timed separately on a snapshot of the state), contact-solve
iterations, and for the batched kernel the throughput over B worlds on 1 and
2 threads.  Particle-steps count the particles in the trough only (``n_active``: the mean of the
counts before and after the timed run): inactive particles (a hopper's reservoir,
discharged ones) are skipped by every loop and cost next to nothing.  Dense rows: the environment's own bed (periodic scene, 40 particles, driven at
throw number ~1, a = 0.05 mm), with ~2 particle contacts per particle instead of the
bench bed's ~0.2.  Compile time is measured in fresh subprocesses with an empty and
then a filled numba cache.  Timings are wall-clock on this machine; nothing
here asserts a speed.
"""
from __future__ import annotations

import json
import os
import platform
import subprocess
import sys
import tempfile
import time
import warnings

import numba as nb
import numpy as np

from ..batch import BatchSimulation
from ..dem import layout as L
from ..dem.neighbors import build_pairs
from ..dem.stepper import all_disks, compute_forces
from ..scene import load_scene
from ..errors import PileNotSettledWarning
from ..simulation import Simulation

DEPTH = 4                 # layers of particles in the bed
SETTLE_TIME = 0.05        # s of settling before the drive starts
WARMUP_TIME = 0.05        # s of driven motion (after a 20 ms drive ramp) before timing
DRIVE = (1e-4, 100.0, 30.0)
DENSE_DRIVE = (5e-5, 100.0, 30.0)   # throw number ~1: a dense bed, ~2 contacts per particle


def bench_scene(flat_ratio: float, n: int):
    """The periodic bench bed of ``n`` particles of flat ratio ``flat_ratio``."""
    sc = load_scene("periodic")
    length = n / DEPTH * 2.0 * sc.major_radius
    return sc.replace(n_particles=n, flat_ratio=flat_ratio, trough_length=length,
                      fill_width=length, name=f"bench-p{flat_ratio}-n{n}")


def prepared_simulation(flat_ratio: float, n: int, seed: int = 0) -> Simulation:
    """A settled, driven bench bed at paper stiffness.

    The bed is first settled with 100x softer contacts (10x larger dt, same
    geometry), then placed into the paper-stiffness simulation and settled
    for ``SETTLE_TIME`` more, which is ~10x cheaper than settling stiff.
    """
    scene = bench_scene(flat_ratio, n)
    soft = Simulation(scene.replace(stiffness_pp=scene.stiffness_pp / 100,
                                    stiffness_pw=scene.stiffness_pw / 100), seed=seed)
    sim = Simulation(scene, seed=seed, settle=False)
    sim.place(soft.unwrapped_x[:, None] * [1, 0] + soft.positions * [0, 1], soft.angles)
    with warnings.catch_warnings():    # a deliberately short settle: the bed is driven next
        warnings.simplefilter("ignore", PileNotSettledWarning)
        sim.settle(max_time=SETTLE_TIME)
    sim.set_drive(*DRIVE)
    sim.advance(WARMUP_TIME)
    return sim


@nb.njit(cache=True, error_model="numpy")
def _forces_repeat(k, state, pairs, pdata, istate, diag, prm, cfg, vessel):
    for _ in range(k):
        compute_forces(state, pairs, pdata, istate, diag, prm, cfg, vessel[0], vessel[1],
                       vessel[2], vessel[3], 0.0, all_disks(state))


@nb.njit(cache=True, error_model="numpy")
def _build_repeat(k, state, pairs, pdata, pairs2, pdata2, cells, istate, skin, periodic_length):
    for _ in range(k):
        build_pairs(state, pairs, pdata, pairs2, pdata2, cells, istate, skin, periodic_length)


def _copies(world):
    return {name: getattr(world, name).copy() for name in
            ("state", "pairs", "pdata", "pairs2", "pdata2", "cells", "istate", "diag")}


def dense_simulation(flat_ratio: float, seed: int = 0) -> Simulation:
    """The environment's bed: the periodic scene (40 particles), settled, driven at
    throw number ~1 (``DENSE_DRIVE``) for ``WARMUP_TIME`` after the drive ramp.
    About 2 particle contacts per particle (the hopping bench bed has ~0.2)."""
    sim = Simulation(load_scene("periodic").replace(flat_ratio=flat_ratio), seed=seed)
    sim.set_drive(*DENSE_DRIVE)
    sim.advance(WARMUP_TIME)
    return sim


def measure_dense(flat_ratio: float, particle_steps: float = 2e7) -> dict:
    """Time the single-world stepper on the dense environment bed (``dense_simulation``)."""
    sim = dense_simulation(flat_ratio)
    return dict(_measure(sim, flat_ratio, sim.scene.n_particles, particle_steps), bed="dense")


def measure_single(flat_ratio: float, n: int, particle_steps: float = 2e7) -> dict:
    """Time the single-world stepper on one bench bed."""
    return _measure(prepared_simulation(flat_ratio, n), flat_ratio, n, particle_steps)


def measure_inactive(flat_ratio: float, n: int, n_inactive: int,
                     particle_steps: float = 2e7) -> dict:
    """The bench bed of ``n`` particles with ``n_inactive`` more held inactive (outside the
    trough, as a hopper's reservoir): set against the plain bed's row, its particle-steps/s
    (active particles) shows what inactive particles cost."""
    base = prepared_simulation(flat_ratio, n)
    scene = base.scene.replace(n_particles=n + n_inactive, name=f"{base.scene.name}+{n_inactive}")
    sim = Simulation(scene, seed=0, settle=False)
    park = np.zeros((n_inactive, 2))
    sim.place(np.vstack([base.positions, park]),
              angles=np.concatenate([base.angles, np.zeros(n_inactive)]),
              velocities=np.vstack([base.velocities, park]),
              angular_velocities=np.concatenate([base.angular_velocities, np.zeros(n_inactive)]),
              active=np.arange(n + n_inactive) < n)
    sim.set_drive(*DRIVE, ramp_time=0.0)
    sim.advance(WARMUP_TIME)
    return dict(_measure(sim, flat_ratio, n, particle_steps), bed="inactive",
                n_inactive=n_inactive)


def _measure(sim: Simulation, flat_ratio: float, n: int, particle_steps: float) -> dict:
    steps = max(200, int(particle_steps / n))
    active_before = sim.n_in_trough
    before = sim.solver_stats()
    before_contacts = sim.world.diag[L.D_CONTACT_SUM]
    before_evals = sim.world.diag[L.D_FORCE_EVALS]
    t0 = time.perf_counter()
    sim.step(steps)
    wall = time.perf_counter() - t0
    after = sim.solver_stats()
    # particle-steps count the particles in the trough only (inactive ones -- a hopper's
    # reservoir, discharged ones -- cost nothing); the mean of the counts before and after
    n_act = max(0.5 * (active_before + sim.n_in_trough), 1.0)
    # split on a snapshot: contact forces (walls + pairs) and one neighbour-list build
    w = sim.world
    c = _copies(w)
    reps = max(20, steps // 20)
    vessel = np.array(sim.vessel)
    _forces_repeat(1, c["state"], c["pairs"], c["pdata"], c["istate"], c["diag"], w.prm, w.cfg,
                   vessel)
    t0 = time.perf_counter()
    _forces_repeat(reps, c["state"], c["pairs"], c["pdata"], c["istate"], c["diag"], w.prm, w.cfg,
                   vessel)
    t_forces = (time.perf_counter() - t0) / reps
    plen = sim.scene.trough_length
    c = _copies(w)
    _build_repeat(1, c["state"], c["pairs"], c["pdata"], c["pairs2"], c["pdata2"], c["cells"],
                  c["istate"], w.prm[L.K_SKIN], plen)
    t0 = time.perf_counter()
    _build_repeat(20, c["state"], c["pairs"], c["pdata"], c["pairs2"], c["pdata2"], c["cells"],
                  c["istate"], w.prm[L.K_SKIN], plen)
    t_build = (time.perf_counter() - t0) / 20
    rebuilds = after["rebuilds"] - before["rebuilds"]
    t_step = wall / steps
    broad = t_build * rebuilds / steps
    solves = w.diag[L.D_SOLVES]
    return {
        "flat_ratio": flat_ratio, "n": n, "steps": steps, "wall_s": wall,
        "n_active": n_act,
        "particle_steps_per_s": n_act * steps / wall, "steps_per_s": steps / wall,
        "ns_per_particle_step": 1e9 * t_step / n_act,
        "share_broad_phase": broad / t_step,
        "share_contact": min(t_forces / t_step, 1.0),
        "share_integration": max(0.0, 1.0 - broad / t_step - t_forces / t_step),
        "steps_per_rebuild": steps / max(rebuilds, 1),
        "mean_iterations": float(w.diag[L.D_ITER_SUM] / solves) if solves else 0.0,
        "max_iterations": int(w.diag[L.D_ITER_MAX]),
        "contacts_per_particle": 2.0 * (w.diag[L.D_CONTACT_SUM] - before_contacts)
        / max(w.diag[L.D_FORCE_EVALS] - before_evals, 1.0) / n_act,
        "pairs_per_particle": after["pairs"] / n_act,
    }


def measure_batch(n_worlds: int, threads: int, flat_ratio: float = 0.64, n: int = 105,
                  steps: int = 20000) -> dict:
    """Time ``advance_batch`` over ``n_worlds`` independent bench beds on ``threads`` threads."""
    sims = [prepared_simulation(flat_ratio, n, seed=k) for k in range(n_worlds)]
    batch = BatchSimulation(sims)
    old = nb.get_num_threads()
    nb.set_num_threads(min(threads, nb.config.NUMBA_NUM_THREADS))
    try:
        batch.step(10)        # compile / warm
        active_before = sum(s.n_in_trough for s in sims)
        t0 = time.perf_counter()
        batch.step(steps)
        wall = time.perf_counter() - t0
        n_act = 0.5 * (active_before + sum(s.n_in_trough for s in sims))   # active only
    finally:
        nb.set_num_threads(old)
    return {"worlds": n_worlds, "threads": threads, "flat_ratio": flat_ratio, "n": n,
            "steps": steps, "wall_s": wall, "n_active": n_act,
            "particle_steps_per_s": n_act * steps / wall}


_COMPILE_PROBE = """
import json, time
t0 = time.perf_counter()
import vibrogym as vg
from vibrogym.batch import BatchSimulation
sc = vg.load_scene("periodic").replace(n_particles=8, flat_ratio=0.8)
sims = [vg.Simulation(sc, seed=k, settle=False) for k in range(2)]
for s in sims:
    s.step(2)
BatchSimulation(sims).step(2)
print(json.dumps({"seconds": time.perf_counter() - t0}))
"""


def measure_compile() -> dict:
    """Import + first calls of every kernel in fresh processes: empty cache, then warm cache."""
    out = {}
    with tempfile.TemporaryDirectory() as cache:
        env = dict(os.environ, NUMBA_CACHE_DIR=cache)
        for label in ("cold_cache_s", "warm_cache_s"):
            res = subprocess.run([sys.executable, "-c", _COMPILE_PROBE], env=env, check=True,
                                 capture_output=True, text=True)
            out[label] = json.loads(res.stdout.strip().splitlines()[-1])["seconds"]
    return out


def machine_info() -> dict:
    cpu = platform.processor() or "unknown"
    try:
        with open("/proc/cpuinfo") as fh:
            for line in fh:
                if line.startswith("model name"):
                    cpu = line.split(":", 1)[1].strip()
                    break
    except OSError:
        pass
    return {"cpu": cpu, "cores": os.cpu_count(), "numba": nb.__version__,
            "numpy": np.__version__, "python": platform.python_version(),
            "numba_threads": nb.config.NUMBA_NUM_THREADS}


def run_benchmark(flat_ratios=(1.0, 0.81, 0.64), counts=(105, 420, 1680, 6720),
                  batch_worlds=(1, 2, 8, 32), threads=(1, 2), compile_time=True,
                  particle_steps=2e7, progress=True, dense=(1.0, 0.81),
                  inactive=((0.81, 105, 420),)) -> dict:
    """The whole benchmark as a dict (see the module docstring); ``dense``: flat ratios of
    the dense environment-bed rows (``measure_dense``); ``inactive``: (p, n, n_inactive)
    of the rows with inactive particles (``measure_inactive``)."""
    cases = [(p, n) for p in flat_ratios for n in counts]
    bar = None
    if progress:
        from tqdm import tqdm
        bar = tqdm(total=len(cases) + len(dense) + len(inactive)
                   + len(batch_worlds) * len(threads),
                   desc="bench", unit="case")
    result = {"machine": machine_info(), "single": [], "dense": [], "batch": []}
    for p, n in cases:
        result["single"].append(measure_single(p, n, particle_steps))
        if bar:
            bar.update()
    for p in dense:
        result["dense"].append(measure_dense(p, particle_steps))
        if bar:
            bar.update()
    for p, n, extra in inactive:
        result.setdefault("inactive", []).append(measure_inactive(p, n, extra, particle_steps))
        if bar:
            bar.update()
    for b in batch_worlds:
        for t in threads:
            result["batch"].append(measure_batch(b, t, steps=max(1000, int(particle_steps / (105 * b)))))
            if bar:
                bar.update()
    if bar:
        bar.close()
    if compile_time:
        result["compile"] = measure_compile()
    return result


def format_markdown(result: dict) -> str:
    m = result["machine"]
    lines = [f"Machine: {m['cpu']}, {m['cores']} cores; numba {m['numba']}, numpy {m['numpy']}, "
             f"Python {m['python']}.", "",
             "| p | n | particle-steps/s (1 core) | steps/s | ns per particle-step | broad phase | "
             "contacts | integration | steps per rebuild | solve iterations mean / max | "
             "particle contacts per particle |",
             "|---|---|---|---|---|---|---|---|---|---|---|"]
    rows = result["single"] + result.get("dense", [])
    for r in rows:
        if r.get("bed") == "dense" and r is rows[len(result["single"])]:
            lines.append("| **dense env bed** (periodic scene, a = 0.05 mm, 100 Hz, 30 deg) |"
                         + " |" * 10)
        lines.append(f"| {r['flat_ratio']:g} | {r['n']} | {r['particle_steps_per_s']:.3g} | "
                     f"{r['steps_per_s']:.3g} | {r['ns_per_particle_step']:.0f} | "
                     f"{100 * r['share_broad_phase']:.0f} % | {100 * r['share_contact']:.0f} % | "
                     f"{100 * r['share_integration']:.0f} % | {r['steps_per_rebuild']:.0f} | "
                     f"{r['mean_iterations']:.2f} / {r['max_iterations']} | "
                     f"{r['contacts_per_particle']:.2f} |")
    if result.get("inactive"):
        lines += ["", "Inactive particles (held outside the trough, as a hopper's reservoir): "
                  "particle-steps count the active ones:", "",
                  "| p | active n | inactive | particle-steps/s (1 core) | ns per particle-step |",
                  "|---|---|---|---|---|"]
        for r in result["inactive"]:
            lines.append(f"| {r['flat_ratio']:g} | {r['n']} | {r['n_inactive']} | "
                         f"{r['particle_steps_per_s']:.3g} | {r['ns_per_particle_step']:.0f} |")
    if result["batch"]:
        lines += ["", "Batched kernel (p = 0.64, n = 105 per world):", "",
                  "| worlds B | threads | particle-steps/s (all worlds) |", "|---|---|---|"]
        for r in result["batch"]:
            lines.append(f"| {r['worlds']} | {r['threads']} | {r['particle_steps_per_s']:.3g} |")
    if "compile" in result:
        c = result["compile"]
        lines += ["", f"Compile (import + first call of every kernel, fresh process): cold cache "
                  f"{c['cold_cache_s']:.1f} s, warm cache {c['warm_cache_s']:.1f} s."]
    return "\n".join(lines) + "\n"


def plot_chart(result: dict, path: str) -> None:
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    fig, ax = plt.subplots(figsize=(6.5, 4.0))
    for p in sorted({r["flat_ratio"] for r in result["single"]}, reverse=True):
        rows = [r for r in result["single"] if r["flat_ratio"] == p]
        ax.plot([r["n"] for r in rows], [r["particle_steps_per_s"] for r in rows], "o-",
                label=f"p = {p:g}" + (" (disks)" if p == 1.0 else ""))
    ax.set_xscale("log")
    ax.set_yscale("log")
    ax.set_xlabel("particles n")
    ax.set_ylabel("particle-steps per second (1 core)")
    ax.set_title("vibrogym DEM speed, periodic bed at paper stiffness")
    ax.grid(True, which="both", alpha=0.3)
    ax.legend()
    fig.tight_layout()
    fig.savefig(path, dpi=130)
    plt.close(fig)
