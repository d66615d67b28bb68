"""Profile the DEM kernels with Linux ``perf``: a perf map of the numba functions, then a run.

    NUMBA_CACHE_DIR=$(mktemp -d) perf record -F 3000 -o perf.data \\
        python benchmarks/perf_map.py --flat-ratio 0.81 --steps 1000000
    perf report -i perf.data --no-children --sort sym

``perf`` cannot name JIT code by itself.  This script compiles the kernels in-process (an
empty ``NUMBA_CACHE_DIR``: numba keeps a library's object code only when it compiled it, not
when it loaded it from the cache), reads every defined symbol and its size from each
kernel's object code (``nm -S``), resolves its address in this process, and writes
``/tmp/perf-<pid>.map``, the file ``perf report`` reads for JIT symbols.  Then it steps the
dense environment bed (``vibrogym.studies.bench.dense_simulation``) for ``--steps`` steps.
The object files go to ``--objects`` (default ``/tmp/vibrogym-perf``) with ``symbols.txt``
(address, size, offset in the object, object, name), so an instruction-level histogram can
be matched against ``objdump -d`` of the object (``perf script -F ip,sym``; offset = ip -
symbol address + symbol offset).  Compile time is in the profile too (Python and LLVM
frames); the kernel frames are the ``[JIT]`` ones.

``--split`` (no perf needed) times, on a snapshot of the same bed, one whole step, one force
evaluation and the ellipse geometry alone (``pair_contact_cs`` over the listed pairs whose
bounding circles overlap, warm-started as the step would be), 20 000 repetitions each.
docs/speed.md quotes both.
"""
from __future__ import annotations

import argparse
import os
import subprocess
import sys
import time
from pathlib import Path

import numba

from vibrogym.dem import layout as L
from vibrogym.dem.contacts import compute_forces
from vibrogym.dem.geometry import pair_contact_cs
from vibrogym.studies.bench import dense_simulation

KERNEL_MODULES = ("stepper", "contacts", "disk_forces", "geometry", "forces", "neighbors",
                  "inlet", "tray", "drive")


def kernel_symbols(objects: Path) -> list[tuple[int, int, int, str, str]]:
    """(address, size, offset, object file, name) of every compiled kernel function."""
    objects.mkdir(parents=True, exist_ok=True)
    seen, rows = set(), []
    for mod in KERNEL_MODULES:
        module = sys.modules.get("vibrogym.dem." + mod)
        for disp in vars(module).values() if module else ():
            if not isinstance(disp, numba.core.registry.CPUDispatcher):
                continue
            for cres in disp.overloads.values():
                lib = cres.library
                if id(lib) in seen:
                    continue
                try:     # numba's public serialiser: (name, "object", (object code, bitcode))
                    obj = lib.serialize_using_object_code()[2][0]
                except RuntimeError:     # loaded from the cache: no object code kept
                    continue
                seen.add(id(lib))
                path = objects / f"lib{len(seen):03d}.o"
                path.write_bytes(obj)
                listing = subprocess.run(["nm", "-S", "--defined-only", str(path)],
                                         capture_output=True, text=True, check=True).stdout
                for line in listing.splitlines():
                    parts = line.split()
                    if len(parts) != 4 or parts[2] not in "tT":
                        continue
                    try:
                        addr = lib.get_pointer_to_function(parts[3])
                    except Exception:     # noqa: BLE001  (a symbol the library does not export)
                        addr = 0
                    if addr:
                        rows.append((addr, int(parts[1], 16), int(parts[0], 16), str(path),
                                     parts[3]))
    return rows


@numba.njit(cache=True)
def _geometry(state, pairs, pdata, n_pair, tol, max_iter, reps):
    """The ellipse solves of ``reps`` force evaluations (bounding-circle test first)."""
    solves = 0
    total = 0.0
    for _ in range(reps):
        for p in range(n_pair):
            i = pairs[0, p]
            j = pairs[1, p]
            dx = state[L.P_X, j] - state[L.P_X, i]
            dy = state[L.P_Y, j] - state[L.P_Y, i]
            reach = state[L.P_R, i] + state[L.P_R, j]
            if dx * dx + dy * dy >= reach * reach:
                continue
            res = pair_contact_cs(dx, dy, state[L.P_COS, i], state[L.P_SIN, i], state[L.P_R, i],
                                  state[L.P_B, i], state[L.P_COS, j], state[L.P_SIN, j],
                                  state[L.P_R, j], state[L.P_B, j], pdata[L.PD_NX, p],
                                  pdata[L.PD_NY, p], pdata[L.PD_WARM, p] != 0.0, tol, max_iter)
            total += res[0]
            solves += 1
    return solves, total


@numba.njit(cache=True)
def _forces(state, pairs, pdata, istate, diag, prm, cfg, reps):
    for _ in range(reps):
        compute_forces(state, pairs, pdata, istate, diag, prm, cfg, 0.0, 0.0, 0.0, 0.0,
                       prm[L.K_DT], False)


def split(flat_ratio: float, reps: int = 20_000) -> None:
    """Print step, force evaluation and ellipse geometry times on a snapshot (process time)."""
    sim = dense_simulation(flat_ratio)
    sim.step(5000)
    w = sim.world
    n_pair = int(w.istate[L.I_NPAIR])
    args = (w.state, w.pairs, w.pdata.copy(), n_pair, w.prm[L.K_TOL], int(w.cfg[L.C_MAX_ITER]))
    _geometry(*args, 1)
    t = time.process_time()
    solves, _ = _geometry(*args, reps)
    geometry = (time.process_time() - t) / reps
    arrays = (w.state.copy(), w.pairs, w.pdata.copy(), w.istate.copy(), w.diag.copy(), w.prm,
              w.cfg)
    _forces(*arrays, 1)
    t = time.process_time()
    _forces(*arrays, reps)
    forces = (time.process_time() - t) / reps
    t = time.process_time()
    sim.step(reps)
    step = (time.process_time() - t) / reps
    print(f"b/a {flat_ratio}, {sim.scene.n_particles} particles, {n_pair} listed pairs, "
          f"{solves / reps:.0f} ellipse solves per evaluation: step {1e6 * step:.2f} us, force "
          f"evaluation {1e6 * forces:.2f} us, ellipse geometry {1e6 * geometry:.2f} us "
          f"({1e9 * geometry / max(solves / reps, 1):.0f} ns per solve)")


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--flat-ratio", type=float, default=0.81, help="b/a of the dense bed's particles")
    ap.add_argument("--steps", type=int, default=1_000_000, help="DEM steps profiled")
    ap.add_argument("--objects", type=Path, default=Path("/tmp/vibrogym-perf"))
    ap.add_argument("--split", action="store_true",
                    help="time step / force evaluation / ellipse geometry on a snapshot instead")
    args = ap.parse_args(argv)
    if args.split:
        split(args.flat_ratio)
        return
    sim = dense_simulation(args.flat_ratio)
    sim.step(2000)                                   # compile (in-process) and warm
    rows = kernel_symbols(args.objects)
    if not rows:
        raise SystemExit("no kernel object code kept: run with an empty NUMBA_CACHE_DIR "
                         "(numba keeps object code only for what it compiled itself)")
    with open(f"/tmp/perf-{os.getpid()}.map", "w") as fh:
        for addr, size, _off, _obj, name in rows:
            fh.write(f"{addr:x} {size:x} {name}\n")
    with open(args.objects / "symbols.txt", "w") as fh:
        for addr, size, off, obj, name in rows:
            fh.write(f"{addr:x} {size:x} {off:x} {obj} {name}\n")
    print(f"perf map: /tmp/perf-{os.getpid()}.map ({len(rows)} symbols)", flush=True)
    t = time.perf_counter()
    sim.step(args.steps)
    wall = time.perf_counter() - t
    n = sim.scene.n_particles
    print(f"{args.steps} steps of {n} particles (b/a {args.flat_ratio}) in {wall:.2f} s: "
          f"{1e9 * wall / (args.steps * n):.0f} ns per particle-step")


if __name__ == "__main__":
    main()
