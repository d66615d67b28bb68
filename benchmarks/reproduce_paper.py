"""Reproduce the seed paper's figures (Figs. 5-7 and V_m against the drive angle).

One command regenerates every figure and table of ``docs/reproduction.md``::

    python benchmarks/reproduce_paper.py            # full budget, writes docs/repro_*
    python benchmarks/reproduce_paper.py --quick    # smoke run, tiny budget (~15 s, temp dir)

What it runs (all points through :mod:`vibrogym.studies.sweep`, resumable CSVs, a local
Dask cluster of ``--workers`` processes, default 2):

* ``repro_fig6_paper.csv``    -- paper pile, V_m(a) for p = 1, 0.81, 0.64 (Fig. 6)
* ``repro_fig6_periodic.csv`` -- 40-particle periodic bed, same grid (Fig. 6)
* ``repro_fig7.csv``          -- paper pile, p = 1, T = 0.015 and 0.02 s (Fig. 7; the
  T = 0.01 s curve is the p = 1 curve of ``repro_fig6_paper.csv``)
* ``repro_fig7_periodic.csv`` -- the same on the periodic bed (T = 0.01 s from
  ``repro_fig6_periodic.csv``)
* ``repro_beta.csv``          -- paper pile, V_m(beta), beta = 10..60 deg, a = 0.1 mm
* ``repro_beta_p064.csv``     -- the same for p = 0.64 (one seed)
* ``repro_rotation.csv``      -- mean |omega|, mean omega and the pile's spreading,
  sampled through the Python API (``Simulation.angular_velocities``), p = 1, 0.81,
  0.64 in both scenes at a = 0.1 mm
* ``repro_theory.csv``        -- the single-particle rigid theory
  (:func:`vibrogym.theory.conveying_velocity`, mu = 0.25, e = 0.76, Table 1's
  particle-wall values) on a fine amplitude grid

and draws ``repro_fig5.png`` (p = 1 and 0.64, beta = 20 and 45 deg; one PNG each as
``repro_fig5_p<p>_beta<beta>.png``, the numbers in ``repro_fig5.csv``, and
``repro_fig5.gif``),
``repro_fig6.png``, ``repro_fig7.png``, ``repro_beta.png``.  A rerun skips every
finished point (sweep CSVs) or finished table (rotation, theory), so it only
redraws.  Error bars: mean +- standard deviation over seeds.
"""
from __future__ import annotations

import argparse
import math
import sys
import tempfile
import time
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
if str(ROOT) not in sys.path:
    sys.path.insert(0, str(ROOT))

from vibrogym.studies import sweep  # noqa: E402
from vibrogym.theory import throw_number  # noqa: E402

from benchmarks.repro_figures import (BETA0, F0, ok_rows, read_csv, write_csv,  # noqa: E402,F401
                                   aggregate, fig5, fig6, fig7, fig_beta)

MU_PW, E_PW = 0.25, 0.76
FLATS = (1.0, 0.81, 0.64)


def budgets(quick: bool) -> dict:
    """Every grid and run length; ``quick`` is the smoke budget."""
    if quick:
        return dict(amps="1.5e-4", amps0="0", periods="0.02", angles="45", seeds="0",
                    seeds_beta="0", flats="1", settle=0.02, duration=0.05,
                    fig5_frames=3, fig5_every=0.01, rot_settle=0.02, rot_measure=0.02,
                    theory_n=2, theory_periods=(10, 5), beta_p064=False, fig5_flats=(1.0,))
    return dict(amps="2e-5,5e-5,8e-5,1e-4,1.3e-4,1.6e-4,2e-4", amps0="0", periods="0.015,0.02",
                angles="10:60:11", seeds="0:2", seeds_beta="0:2", flats="1,0.81,0.64",
                settle=0.5, duration=1.5, fig5_frames=40, fig5_every=0.03,
                rot_settle=0.5, rot_measure=1.5, theory_n=37, theory_periods=(150, 400),
                beta_p064=True, fig5_flats=(1.0, 0.64))


def grids(b: dict) -> dict:
    """name -> list of SweepPoints (resumable CSV docs/repro_<name>.csv)."""
    common = dict(settle=b["settle"], duration=b["duration"])
    out = {
        "fig6_paper": sweep.make_grid("paper", {}, amplitudes=b["amps"], frequencies=F0,
                                      angles=BETA0, flat_ratios=b["flats"], seeds=b["seeds"],
                                      **common),
        "fig6_periodic": sweep.make_grid("periodic", {}, amplitudes=b["amps"], frequencies=F0,
                                         angles=BETA0, flat_ratios=b["flats"],
                                         seeds=b["seeds"], **common),
        "fig7": sweep.make_grid("paper", {}, amplitudes=b["amps"], periods=b["periods"],
                                angles=BETA0, flat_ratios="1", seeds=b["seeds"], **common),
        "fig7_periodic": sweep.make_grid("periodic", {}, amplitudes=b["amps"],
                                         periods=b["periods"], angles=BETA0, flat_ratios="1",
                                         seeds=b["seeds"], **common),
        "beta": sweep.make_grid("paper", {}, amplitudes=1e-4, frequencies=F0,
                                angles=b["angles"], flat_ratios="1", seeds=b["seeds_beta"],
                                **common),
    }
    # a = 0: the pile's own spreading (no vibration), the reference for Fig. 6
    for sc in ("paper", "periodic"):
        out[f"fig6_{sc}"] += sweep.make_grid(sc, {}, amplitudes=b["amps0"], frequencies=F0,
                                             angles=BETA0, flat_ratios=b["flats"],
                                             seeds=b["seeds"], **common)
    if b["beta_p064"]:
        out["beta_p064"] = sweep.make_grid("paper", {}, amplitudes=1e-4, frequencies=F0,
                                           angles=b["angles"], flat_ratios="0.64", seeds="0",
                                           **common)
    return out


# ------------------------------------------------------------------ small tables




def rotation_probe(job: tuple) -> dict:
    """One run through the Python API: V_m, mean |omega|, mean omega, spreading."""
    import vibrogym as vg
    scene_name, p, seed, settle, measure = job
    t0 = time.perf_counter()
    sim = vg.Simulation(vg.load_scene(scene_name).replace(flat_ratio=p), seed=seed)
    sim.set_drive(1e-4, F0, BETA0)
    sim.advance(settle)
    st0 = sim.stats()
    x0 = sim.unwrapped_x.copy()
    act0 = sim.active.copy()
    n_samples = 50
    absw, w = [], []
    r = sim.scene.major_radius
    for _ in range(n_samples):
        sim.advance(measure / n_samples)
        act = sim.active
        om = sim.angular_velocities[act]
        absw.append(float(np.mean(np.abs(om))))
        w.append(float(np.mean(om)))
    keep = act0 & sim.active
    vm = float(np.mean(sim.unwrapped_x[keep] - x0[keep]) / measure)
    st = sim.stats()
    mean_w = float(np.mean(w))
    return dict(scene=scene_name, flat_ratio=p, seed=seed, amplitude=1e-4, frequency=F0,
                angle_deg=BETA0, settle=settle, measure=measure, conveying_velocity=vm,
                mean_abs_omega=float(np.mean(absw)), mean_omega=mean_w,
                # V_m a disk of radius r would have rolling without slip at -mean omega
                rolling_velocity=-mean_w * r,
                spread_x_start=st0.spread_x, spread_x_end=st.spread_x,
                centroid_x_start=st0.centroid_x, centroid_x_end=st.centroid_x,
                height_end=st.height, wall_time_s=time.perf_counter() - t0)


def rotation_table(out: Path, b: dict, workers: int) -> list[dict]:
    path = out / "repro_rotation.csv"
    if path.exists():
        rows = read_csv(path)
        if rows and rows[0]["measure"] == b["rot_measure"] and len(rows) == 2 * len(
                b["flats"].split(",")):
            return rows
    jobs = [(s, float(p), 0, b["rot_settle"], b["rot_measure"])
            for s in ("paper", "periodic") for p in b["flats"].split(",")]
    if workers > 0:
        with ProcessPoolExecutor(max_workers=workers) as ex:
            rows = list(ex.map(rotation_probe, jobs))
    else:
        rows = [rotation_probe(j) for j in jobs]
    write_csv(path, rows)
    return rows


def _theory_one(job):
    from vibrogym.theory import conveying_velocity
    series, a, f, beta, pt, pa = job
    r = conveying_velocity(a, f, beta, MU_PW, E_PW, periods_transient=pt, periods_average=pa)
    return dict(series=series, amplitude=a, frequency=f, angle_deg=beta, conveying_velocity=r.velocity,
                regime=r.regime, throw_number=r.throw_number)


def theory_table(out: Path, b: dict, workers: int) -> list[dict]:
    """Rigid single-particle V_m over amplitude (three periods) and over beta."""
    path = out / "repro_theory.csv"
    n = b["theory_n"]
    if path.exists():
        rows = read_csv(path)
        if len(rows) == 4 * n:
            return rows
    pt, pa = b["theory_periods"]
    amps = np.linspace(1e-5, 2e-4, n)
    jobs = [("amplitude", float(a), f, BETA0, pt, pa) for f in (F0, 1 / 0.015, 1 / 0.02)
            for a in amps]
    jobs += [("angle", 1e-4, F0, float(bt), pt, pa) for bt in np.linspace(5, 65, n)]
    if workers > 0:
        with ProcessPoolExecutor(max_workers=workers) as ex:
            rows = list(ex.map(_theory_one, jobs))
    else:
        rows = [_theory_one(j) for j in jobs]
    write_csv(path, rows)
    return rows


# ------------------------------------------------------------------ aggregation










# ------------------------------------------------------------------ figures








# ------------------------------------------------------------------ summary
def _fit_slope(xs, ys):
    if len(xs) < 2:
        return math.nan
    return float(np.polyfit(xs, ys, 1)[0])


def summary(f6: dict, f7: dict, fb: dict, rot: list[dict], f5: list[dict]) -> str:
    """The numbers the claims of docs/reproduction.md quote (mm, mm/s)."""
    L = []
    for scene, agg in f6.items():
        L.append(f"== Fig. 6, {scene}: V_m (mm/s) mean +- std over seeds")
        ref = agg.get((1.0,))
        for (p,), (xs, m, s, n) in sorted(agg.items(), reverse=True):
            pts = ", ".join(f"{a * 1e3:g}:{v * 1e3:.1f}+-{e * 1e3:.1f}"
                            for a, v, e in zip(xs, m, s))
            L.append(f"  p = {p:g}: {pts}")
            if ref is not None and p != 1.0:
                common = [i for i, a in enumerate(xs) if a in set(ref[0]) and a > 0]
                ratio = [m[i] / ref[1][list(ref[0]).index(xs[i])] for i in common]
                L.append("    ratio to p = 1 (a > 0): " + ", ".join(
                    f"{xs[i] * 1e3:g}:{r:.2f}" for i, r in zip(common, ratio)) +
                    f"; mean {np.mean(ratio):.2f}" if ratio else "")
            pos = xs > 0
            L.append(f"    slope dV/da over a > 0: {_fit_slope(xs[pos] * 1e3, m[pos] * 1e3):.0f}"
                     f" (mm/s)/mm; V(a_max) - V(a_min>0) = {(m[pos][-1] - m[pos][0]) * 1e3:.1f}")
    for scene, agg in f7.items():
        L.append(f"== Fig. 7 ({scene}, p = 1): slope of V_m(a), (mm/s)/mm")
        for (T,), (xs, m, s, n) in sorted(agg.items()):
            g = np.array([throw_number(a, 1 / T, BETA0) for a in xs])
            sl = g <= 1.0
            L.append(f"  T = {T:g}: all a {_fit_slope(xs * 1e3, m * 1e3):.0f}; Gamma <= 1 "
                     f"{_fit_slope(xs[sl] * 1e3, m[sl] * 1e3):.0f}; V_m: " + ", ".join(
                         f"{a * 1e3:g}:{v * 1e3:.1f}+-{e * 1e3:.1f}" for a, v, e in zip(xs, m, s)))
    L.append("== V_m vs beta (a = 0.1 mm, T = 0.01 s)")
    for (p,), (xs, m, s, n) in sorted(fb.items(), reverse=True):
        L.append(f"  p = {p:g}: " + ", ".join(f"{b:g}:{v * 1e3:.1f}+-{e * 1e3:.1f}"
                                              for b, v, e in zip(xs, m, s)) +
                 f"; max at beta = {xs[int(np.argmax(m))]:g}")
    L.append("== rotation probe (a = 0.1 mm, seed 0)")
    for r in rot:
        L.append(f"  {r['scene']:8s} p = {r['flat_ratio']:g}: V_m {r['conveying_velocity'] * 1e3:.1f}"
                 f" mm/s, mean|w| {r['mean_abs_omega']:.2f} rad/s, -mean(w) r "
                 f"{r['rolling_velocity'] * 1e3:.1f} mm/s, spread_x {r['spread_x_start'] * 1e3:.1f}"
                 f" -> {r['spread_x_end'] * 1e3:.1f} mm, centroid {r['centroid_x_start'] * 1e3:.1f}"
                 f" -> {r['centroid_x_end'] * 1e3:.1f} mm")
    L.append("== Fig. 5 (paper pile, seed 0, T = 0.01 s, from the settled pile)")
    for r in f5:
        L.append(f"  p = {r['flat_ratio']:g}, a = {r['amplitude'] * 1e3:g} mm, beta = {r['angle_deg']:g}"
                 f" (Gamma {r['throw_number']:.2f}): after "
                 f"{r['drive_time']:.2f} s mean displacement {r['mean_displacement'] * 1e3:.1f} mm,"
                 f" centroid {r['centroid_x'] * 1e3:.1f} mm, front {r['front_x'] * 1e3:.1f} mm, "
                 f"discharged {r['n_discharged']:g}")
    return "\n".join(L)


def spreading(out: Path) -> str:
    """Pile spreading at the end of the window from the sweep columns (mm)."""
    L = ["== pile spreading at the end of the window (sweep columns, mean over seeds, mm)"]
    for scene in ("paper", "periodic"):
        rows = ok_rows(out / f"repro_fig6_{scene}.csv")
        for col in ("pile_spread_x", "pile_centroid_x", "pile_height", "pile_in_flight_fraction"):
            agg = aggregate(rows, ("flat_ratio",), "amplitude", col)
            for (p,), (xs, m, s, n) in sorted(agg.items(), reverse=True):
                sc = 1 if col == "pile_in_flight_fraction" else 1e3
                L.append(f"  {scene:8s} {col:24s} p = {p:g}: " + ", ".join(
                    f"{a * 1e3:g}:{v * sc:.2f}" for a, v in zip(xs, m)))
    return "\n".join(L)


def make_figures(out: Path, b: dict) -> None:
    theory = theory_table(out, b, 0) if (out / "repro_theory.csv").exists() else []
    t0 = time.perf_counter()
    f6 = fig6(out, theory)
    f7 = fig7(out, theory)
    fb = fig_beta(out, theory)
    rot = read_csv(out / "repro_rotation.csv") if (out / "repro_rotation.csv").exists() else []
    f5 = fig5(out, b)
    text = summary(f6, f7, fb, rot, f5) + "\n" + spreading(out)
    print(text)
    print(f"figures: {time.perf_counter() - t0:.1f} s", flush=True)


# ------------------------------------------------------------------ driver
def run_sweeps(out: Path, b: dict, workers: int, progress: bool) -> dict:
    times = {}
    for name, points in grids(b).items():
        t0 = time.perf_counter()
        s = sweep.run_sweep(points, out / f"repro_{name}.csv", workers=workers,
                            progress=progress)
        times[name] = time.perf_counter() - t0
        print(f"{name}: {s.to_dict()}", flush=True)
    return times


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--quick", action="store_true", help="smoke budget (tiny grids)")
    ap.add_argument("--out", default=None, help="output folder (default docs/, or "
                    "<tmp>/vibrogym_repro_quick/ with --quick)")
    ap.add_argument("--workers", type=int, default=2, help="local worker processes "
                    "(0 = in this process)")
    ap.add_argument("--stage", choices=("all", "sweeps", "figures"), default="all")
    ap.add_argument("--no-progress", action="store_true")
    args = ap.parse_args(argv)
    b = budgets(args.quick)
    if args.out:
        out = Path(args.out)
    else:   # the smoke run never touches docs/
        out = Path(tempfile.gettempdir()) / "vibrogym_repro_quick" if args.quick else ROOT / "docs"
    out.mkdir(parents=True, exist_ok=True)
    t0 = time.perf_counter()
    if args.stage in ("all", "sweeps"):
        run_sweeps(out, b, args.workers, not args.no_progress)
        t1 = time.perf_counter()
        rotation_table(out, b, args.workers)
        print(f"rotation table: {time.perf_counter() - t1:.1f} s", flush=True)
    if args.stage in ("all", "figures"):
        t1 = time.perf_counter()
        theory_table(out, b, args.workers)
        print(f"theory table: {time.perf_counter() - t1:.1f} s", flush=True)
        make_figures(out, b)
    print(f"total wall time: {time.perf_counter() - t0:.1f} s", flush=True)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
