"""Equal-area disks with rolling resistance as a cheaper shape model (issue 13, item 4).

    python benchmarks/rolling_calibration.py            # calibrate + check, resumable
    python benchmarks/rolling_calibration.py --quick    # smoke run (tiny budget, temp dir)

Plain equal-area disks overshoot V_m of elliptic particles (+206 % on the paper heap at
p = 0.64): a disk rolls where an ellipse must tip over its corners.  The candidate adds
the rolling-resistance torque of ``Scene.rolling_resistance`` (model A of Ai et al. 2011,
Powder Technol. 206, 269-282: M = mu_r R_r f_n against the relative spin) to the disk of
equal area (radius r sqrt(p)) at the ``fast`` time step (dt_fraction 0.4).

* **Calibration** (one scene): the periodic bed of the env's box study
  (:mod:`box_frontier`: 0.3 s settle-in + 1.0 s window, 4 pile seeds per cell) at beta = 30
  deg, its 9 amplitude x frequency cells, for each ellipse shape p in {0.81, 0.64}:
  mu_r from :data:`MU_GRID`; the chosen mu_r(p) minimises the number of flagged cells, then
  the median |relative error| against the paper-fidelity ellipse reference
  (``benchmarks/data/box_frontier.csv``, rows of ``box_frontier.py``).
* **Check** (the others): the chosen mu_r(p) over the whole box (beta 15-60 deg, 36 cells
  per shape) with the box rule of ``box_frontier`` (flagged: |error| - 2 se > 5 %, 1 mm/s
  where V_m < 10 mm/s).

Rows land in ``benchmarks/data/rolling_calibration.csv`` (the sweep engine; a rerun skips
finished points); the summary goes to ``docs/speed_accuracy.md`` (block "rolling") and
``docs/rolling_calibration.json``.
"""
from __future__ import annotations

import argparse
import json
import math
import random
import sys
import tempfile
from pathlib import Path

HERE = Path(__file__).resolve().parent
ROOT = HERE.parent
sys.path.insert(0, str(HERE))

import box_frontier as BF                                              # noqa: E402
from vibrogym.scene import load_scene                                   # noqa: E402
from vibrogym.studies.docs_blocks import replace_block                  # noqa: E402
from vibrogym.studies.sweep import make_grid, read_results, run_sweep   # noqa: E402

SHAPES = (0.81, 0.64)
MU_GRID = (0.0, 0.02, 0.05, 0.1, 0.2)
CAL_ANGLE = 30.0
DT_FRACTION = 0.4


def candidate(p: float, mu_r: float) -> dict:
    r = load_scene(BF.SCENE).major_radius
    return dict(major_radius=r * math.sqrt(p), rolling_resistance=mu_r, dt_fraction=DT_FRACTION)


def name_of(mu_r: float) -> str:
    return f"equal-area disk, mu_r {mu_r:g}, dt x8"


def grid(p, mu_r, angles, seeds, quick=False):
    pts, where = [], {}
    for pt in make_grid(BF.SCENE, dict(candidate(p, mu_r), **({"n_particles": 8} if quick else {})),
                        amplitudes=BF.AMPLITUDES[-1:] if quick else BF.AMPLITUDES,
                        frequencies=BF.FREQUENCIES[-1:] if quick else BF.FREQUENCIES,
                        angles=angles, flat_ratios=[1.0], seeds=list(range(seeds)),
                        settle=0.02 if quick else BF.SETTLE,
                        duration=0.05 if quick else BF.DURATION):
        pts.append(pt)
        where[pt.key()] = (name_of(mu_r), p, pt.angle_deg, pt.amplitude, pt.frequency)
    return pts, where


def reference_where(seeds=12):
    """CSV keys of the paper reference rows of the box study (up to ``seeds`` seeds)."""
    _pts, where = BF.points(settings=BF.SETTINGS[:1], seeds=seeds)
    return where


def run(pts, csv, quick, workers, progress):
    random.Random(2028).shuffle(pts)
    return run_sweep(pts, csv, workers=0 if quick else workers, progress=progress)


def summarise(result, cells_filter=None):
    out = {}
    for name, r in result.items():
        if name == BF.REFERENCE:
            continue
        cells = [c for c in r["cells"] if cells_filter is None or cells_filter(c)]
        rels = sorted(abs(c["rel"]) for c in cells if not c["small"])
        out[name] = dict(flagged=sum(c["flagged"] for c in cells), resolved=len(cells),
                         median_abs_rel=rels[len(rels) // 2] if rels else math.nan,
                         worst=max(cells, key=lambda c: (c["flagged"], abs(c["rel"]) if not
                                                         c["small"] else 0.0), default=None),
                         speedup=r["speedup"])
    return out


HEAP_MU_GRID = (0.0, 0.05, 0.1, 0.2, 0.3)
HEAP_SEEDS = 6


def heap_calibration(csv, quick, workers, progress, p=0.64):
    """The paper heap of benchmarks/frontier.py (105 particles piled at the left wall, 30 deg,
    100 Hz, a = 0.05-0.3 mm, 0.5 s + 1.5 s, where plain equal-area disks read +206 %):
    V_m of each mu_r against the paper-fidelity ellipse rows of benchmarks/data/frontier.csv.
    Returns {mu_r: [(a, v_ref, se_ref, v, se), ...]}."""
    import frontier as FR
    ref_rows = read_results(ROOT / "benchmarks" / "data" / "frontier.csv")
    r0 = FR.PAPER.major_radius
    pts, where = [], {}
    mus = HEAP_MU_GRID[:2] if quick else HEAP_MU_GRID
    amps = FR.AMPLITUDES[1:2] if quick else FR.AMPLITUDES
    for mu in mus:
        ov = dict(flat_ratio=1.0, major_radius=r0 * math.sqrt(p), rolling_resistance=mu,
                  dt_fraction=DT_FRACTION, **({"n_particles": 12} if quick else {}))
        for pt in make_grid("paper", ov, amplitudes=amps, frequencies=[FR.FREQUENCY],
                            angles=[FR.ANGLE], seeds=list(range(2 if quick else HEAP_SEEDS)),
                            settle=0.02 if quick else FR.SETTLE,
                            duration=0.05 if quick else FR.DURATION):
            pts.append(pt)
            where[pt.key()] = (mu, pt.amplitude)
    run(pts, csv, quick, workers, progress)
    got = {}
    for r in read_results(csv):
        k = BF.row_key(r)
        if k in where and r["status"] == "ok":
            got.setdefault(where[k], []).append(r["conveying_velocity"])
    ref = {}       # the reference rows: paper scene, no overrides (older rows carry a legacy key)
    for r in ref_rows:
        if (r["scene"] == "paper" and r["overrides"] in ("", "{}") and r["status"] == "ok"
                and float(r["flat_ratio"]) == p and float(r["angle_deg"]) == FR.ANGLE
                and float(r["frequency"]) == FR.FREQUENCY
                and float(r["duration"]) == FR.DURATION):
            ref.setdefault(float(r["amplitude"]), []).append(r["conveying_velocity"])
    out = {}
    for mu in mus:
        out[mu] = []
        for a in amps:
            if len(got.get((mu, a), [])) >= 2 and len(ref.get(a, [])) >= 2:
                v, se = BF.mean_se(got[(mu, a)])
                vr, ser = BF.mean_se(ref[a])
                out[mu].append((a, vr, ser, v, se))
    return out


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--quick", action="store_true")
    ap.add_argument("--seeds", type=int, default=4)
    ap.add_argument("--workers", type=int, default=None)
    ap.add_argument("--no-progress", action="store_true")
    args = ap.parse_args(argv)
    out = Path(tempfile.mkdtemp() if args.quick else ROOT / "docs")
    csv = out / "rolling.csv" if args.quick else ROOT / "benchmarks" / "data" / "rolling_calibration.csv"
    ref_csv = ROOT / "benchmarks" / "data" / "box_frontier.csv"
    rows_ref = read_results(ref_csv) if ref_csv.exists() else []
    ref_where = reference_where()
    shapes = SHAPES[-1:] if args.quick else SHAPES
    mus = MU_GRID[:2] if args.quick else MU_GRID
    # 1. calibration at beta = 30 deg
    cal = {}
    for p in shapes:
        pts, where = [], {}
        for mu in mus:
            a, b = grid(p, mu, [CAL_ANGLE], args.seeds, args.quick)
            pts += a
            where.update(b)
        run(pts, csv, args.quick, args.workers, not args.no_progress)
        rows = read_results(csv) + rows_ref
        data = BF.collect(rows, {**ref_where, **where})
        data[BF.REFERENCE] = {c: v for c, v in data.get(BF.REFERENCE, {}).items() if c[0] == p}
        res = summarise(BF.analyse(data), lambda c: c["beta"] == CAL_ANGLE)
        best = min(mus, key=lambda m: (res.get(name_of(m), {}).get("flagged", 1e9),
                                       res.get(name_of(m), {}).get("median_abs_rel", 1e9)))
        cal[p] = dict(mu_r=best, table={m: res.get(name_of(m)) for m in mus})
        print(f"p = {p}: calibrated mu_r = {best}", file=sys.stderr)
    # 1b. calibration on the paper heap (p = 0.64): the scene where plain disks failed
    heap = heap_calibration(csv, args.quick, args.workers, not args.no_progress)

    def heap_score(mu):
        rows = heap[mu]
        return max((abs(v - vr) / abs(vr) for _a, vr, _s, v, _se in rows), default=math.inf)
    heap_mu = min(heap, key=heap_score)
    if not args.quick:
        cal[0.64]["bed_mu_r"] = cal[0.64]["mu_r"]
        cal[0.64]["mu_r"] = heap_mu            # the heap's coefficient is the one checked
    # 2. check over the whole box with the chosen coefficients
    pts, where = [], {}
    for p in shapes:
        a, b = grid(p, cal[p]["mu_r"], [CAL_ANGLE] if args.quick else BF.ANGLES, args.seeds,
                    args.quick)
        pts += a
        where.update({k: (f"{v[0]} (p = {p:g})",) + v[1:] for k, v in b.items()})
    run(pts, csv, args.quick, args.workers, not args.no_progress)
    rows = read_results(csv) + rows_ref
    data = BF.collect(rows, {**ref_where, **where})
    box = {}
    for p in shapes:      # the speed-up against the reference cells of the same shape
        ref = {c: v for c, v in data.get(BF.REFERENCE, {}).items() if c[0] == p}
        mine = {n: d for n, d in data.items() if n.endswith(f"(p = {p:g})")}
        box.update(summarise(BF.analyse({BF.REFERENCE: ref, **mine})))
    lines = ["Calibration on the periodic bed at beta = 30 deg (9 cells per shape, "
             f"{args.seeds} seeds; flagged cells / median |error| in cells above 10 mm/s):", "",
             "| p | " + " | ".join(f"mu_r = {m:g}" for m in mus) + " | checked on the box |",
             "|---|" + "---|" * (len(mus) + 1)]
    for p in shapes:
        t = cal[p]["table"]
        lines.append(f"| {p:g} | " + " | ".join(
            "-" if t[m] is None else f"{t[m]['flagged']} / {t[m]['median_abs_rel'] * 100:.0f} %"
            for m in mus) + f" | **{cal[p]['mu_r']:g}** |")
    lines += ["", "Calibration on the paper heap (p = 0.64, 105 particles, 30 deg, 100 Hz, "
              f"{HEAP_SEEDS} seeds; V_m in mm/s, error against the paper-fidelity ellipse):", "",
              "| mu_r | " + " | ".join(f"a = {a * 1e3:g} mm" for a, *_ in heap[min(heap)]) +
              " | worst |", "|---|" + "---|" * (len(heap[min(heap)]) + 1)]
    for mu, rows_h in heap.items():
        lines.append(f"| {mu:g} | " + " | ".join(
            f"{v * 1e3:.1f} vs {vr * 1e3:.1f} ({(v - vr) / vr * 100:+.0f} %)"
            for _a, vr, _s, v, _se in rows_h) + f" | {heap_score(mu) * 100:.0f} % |")
    lines += ["", f"Heap-calibrated mu_r(0.64) = **{heap_mu:g}** (smallest worst |error|)."]
    lines += ["", "Check over the whole box (beta 15-60 deg, 36 cells per shape), box rule:", "",
              "| candidate | cells | flagged | median abs error | worst cell | speed-up over paper |",
              "|---|---|---|---|---|---|"]
    for name, s in box.items():
        w = s["worst"]
        wtxt = "-" if w is None else (f"beta {w['beta']:g}, a {w['a'] * 1e3:g} mm, "
                                      f"f {w['f']:g} Hz: {w['err'] * 1e3:+.1f} +- "
                                      f"{w['err_se'] * 1e3:.1f} mm/s"
                                      + ("" if w["small"] else f" ({w['rel'] * 100:+.0f} %)"))
        lines.append(f"| {name} | {s['resolved']} | {s['flagged']} | "
                     f"{s['median_abs_rel'] * 100:.0f} % | {wtxt} | {s['speedup']:.1f}x |")
    text = "\n".join(lines)
    print(text)
    (out / "rolling_calibration.json").write_text(json.dumps(
        {"calibration": {str(p): c for p, c in cal.items()}, "box": box}, indent=1,
        default=float))
    if not args.quick:
        replace_block(ROOT / "docs" / "speed_accuracy.md", "rolling", text)
    return 0


if __name__ == "__main__":
    sys.exit(main())
