"""Fidelity over the env's whole operating box: error maps per preset and the box rule.

    python benchmarks/box_frontier.py                # the study (resumable; see the budget)
    python benchmarks/box_frontier.py --report-only  # tables and charts from the CSV so far
    python benchmarks/box_frontier.py --quick --out /tmp/box   # smoke run, ~20 s

Observable: V_m of the env's scene (``periodic``: 40 paper particles on a 10-diameter
periodic segment) over the env's action box -- amplitudes :data:`AMPLITUDES` x
frequencies :data:`FREQUENCIES` (the corners and the middle of the default
``amplitude_range`` / ``frequency_range``) -- at drive angles :data:`ANGLES` for the flat
ratios :data:`FLAT_RATIOS`; 0.3 s settle-in + 1.0 s window, :data:`SEEDS` pile seeds per
cell and setting.  Each candidate setting (:data:`SETTINGS`) is compared cell by cell with
the ``paper`` reference.

The box rule (issue 13): a cell is *flagged* for a setting when its relative V_m error
exceeds 5 % by more than two standard errors (|e| - 2 se > 5 %), or, where the reference
V_m is below 10 mm/s, when the absolute error exceeds 1 mm/s by more than two standard
errors.  The default preset of an env is the cheapest setting with no flagged cell.
Rows land in ``benchmarks/data/box_frontier.csv`` through ``vibrogym sweep``'s engine, so
a rerun skips finished points (raise ``--seeds`` to add seeds to every cell).
"""
from __future__ import annotations

import argparse
import json
import math
import random
import sys
import tempfile
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
ROOT = HERE.parent
sys.path.insert(0, str(HERE))

from frontier import mean_se                                          # noqa: E402

from vibrogym.studies.docs_blocks import replace_block               # noqa: E402
from vibrogym.studies.sweep import make_grid, read_results, row_key, run_sweep  # noqa: E402

SCENE = "periodic"
AMPLITUDES = (5e-5, 1.5e-4, 3e-4)          # m: low, middle, top of the env's range
FREQUENCIES = (40.0, 80.0, 120.0)          # Hz: the env's range
ANGLES = (15.0, 30.0, 45.0, 60.0)          # deg
FLAT_RATIOS = (1.0, 0.81, 0.64)
SEEDS = 4                                  # first pass; --seeds adds more to every cell
SETTLE, DURATION = 0.3, 1.0                # s
REL_LIMIT, ABS_LIMIT, SMALL_V = 0.05, 1e-3, 1e-2   # 5 %; 1 mm/s where V_m < 10 mm/s
G = 9.81


@dataclass(frozen=True)
class Setting:
    """A candidate fidelity: Scene overrides relative to the scene's own (paper) values."""
    name: str
    overrides: dict = field(default_factory=dict)


def _soft(scale, **extra):
    from vibrogym.scene import load_scene
    sc = load_scene(SCENE)
    return dict(stiffness_pp=sc.stiffness_pp / scale, stiffness_pw=sc.stiffness_pw / scale,
                **extra)


SETTINGS = (
    Setting("paper"),
    Setting("dt x4", dict(dt_fraction=0.2)),
    Setting("dt x8", dict(dt_fraction=0.4)),
    Setting("old fast: k/10, gt/4, dt x4", _soft(10.0, tangential_damping=2.5e3,
                                                   dt_fraction=0.2)),
)
REFERENCE = SETTINGS[0].name


def points(settings=SETTINGS, seeds=SEEDS, quick=False):
    """The sweep points of every setting and cell, and a map key -> (setting, p, beta, a, f)."""
    pts, where = [], {}
    for st in settings:
        ov = dict(st.overrides, **({"n_particles": 8} if quick else {}))
        grid = make_grid(SCENE, ov, amplitudes=AMPLITUDES[-1:] if quick else AMPLITUDES,
                         frequencies=FREQUENCIES[-1:] if quick else FREQUENCIES,
                         angles=ANGLES[1:2] if quick else ANGLES,
                         flat_ratios=FLAT_RATIOS[:1] if quick else FLAT_RATIOS,
                         seeds=list(range(2 if quick else seeds)),
                         settle=0.02 if quick else SETTLE, duration=0.05 if quick else DURATION)
        for pt in grid:
            pts.append(pt)
            where[pt.key()] = (st.name, pt.flat_ratio, pt.angle_deg, pt.amplitude, pt.frequency)
    random.Random(2026).shuffle(pts)            # contention hits every setting alike
    return pts, where


def refine_points(result, seeds, min_score=0.3, settings=SETTINGS):
    """Points that raise every setting to ``seeds`` seeds in the cells where some candidate's
    error is within reach of the limit: (|e| - 2 se) / limit > ``min_score``."""
    cells = set()
    for name, r in result.items():
        for c in r["cells"] if name != REFERENCE else ():
            limit = ABS_LIMIT if c["small"] else REL_LIMIT * abs(c["v_ref"])
            if (abs(c["err"]) - 2 * c["err_se"]) / limit > min_score:
                cells.add((c["p"], c["beta"], c["a"], c["f"]))
    pts, where = [], {}
    for st in settings:
        for p, beta, a, f in sorted(cells):
            for pt in make_grid(SCENE, st.overrides, amplitudes=[a], frequencies=[f],
                                angles=[beta], flat_ratios=[p], seeds=list(range(seeds)),
                                settle=SETTLE, duration=DURATION):
                pts.append(pt)
                where[pt.key()] = (st.name, p, beta, a, f)
    random.Random(2027).shuffle(pts)
    return pts, where, sorted(cells)


def throw_number(a, f, beta_deg):
    return a * (2 * math.pi * f) ** 2 * math.sin(math.radians(beta_deg)) / G


def collect(rows, where):
    """{setting: {cell: {"v": [...], "cost": [...], "failed": n}}} (cell = (p, beta, a, f))."""
    out = {}
    for r in rows:
        k = row_key(r)
        if k not in where:
            continue
        name, *cell = where[k]
        c = out.setdefault(name, {}).setdefault(tuple(cell), dict(v=[], wall=[], sim=[],
                                                                  failed=0))
        if r["status"] != "ok" or not math.isfinite(r["conveying_velocity"]):
            c["failed"] += 1
            continue
        c["v"].append(r["conveying_velocity"])
        c["wall"].append(r["wall_time_s"] - r["build_time_s"])
        c["sim"].append(r["settle"] + r["duration"])
    return out


def analyse(data):
    """Per setting: per-cell errors and flags, worst cell, cost and speed-up over paper."""
    ref = data.get(REFERENCE, {})
    ref_cost = _cost(ref)
    result = {}
    for name, cells in data.items():
        rows = []
        for cell, c in sorted(cells.items()):
            if cell not in ref or len(ref[cell]["v"]) < 2 or len(c["v"]) < 2:
                continue
            vr, ser = mean_se(ref[cell]["v"])
            v, se = mean_se(c["v"])
            err, err_se = v - vr, math.hypot(se, ser)
            small = abs(vr) < SMALL_V
            if small:
                score, limit = abs(err) - 2 * err_se, ABS_LIMIT
            else:
                score, limit = (abs(err) - 2 * err_se) / abs(vr), REL_LIMIT
            p, beta, a, f = cell
            rows.append(dict(p=p, beta=beta, a=a, f=f, gamma=throw_number(a, f, beta),
                             v_ref=vr, v_ref_se=ser, v=v, v_se=se, err=err, err_se=err_se,
                             rel=err / vr if vr else math.nan, small=small,
                             flagged=bool(score > limit or c["failed"] > 0),
                             failed=c["failed"], n=len(c["v"]), n_ref=len(ref[cell]["v"])))
        cost = _cost(cells)
        worst = max(rows, key=lambda r: (r["flagged"], abs(r["rel"]) if not r["small"]
                                         else abs(r["err"]) / ABS_LIMIT * REL_LIMIT),
                    default=None)
        result[name] = dict(cells=rows, flagged=sum(r["flagged"] for r in rows),
                            cost=cost, speedup=ref_cost / cost if cost else math.nan,
                            worst=worst, resolved=len(rows))
    return result


def _cost(cells):
    wall = sum(sum(c["wall"]) for c in cells.values())
    sim = sum(sum(c["sim"]) for c in cells.values())
    return wall / sim if sim else math.nan


def choose(result, total_cells):
    """The cheapest setting with every cell resolved and none flagged (None if none yet)."""
    ok = [(r["cost"], n) for n, r in result.items()
          if r["flagged"] == 0 and r["resolved"] == total_cells]
    return min(ok)[1] if ok else None


def report(result, total_cells, out: Path, docs: bool):
    lines = ["| setting | speed-up over paper | cells resolved | flagged | worst cell | "
             "its error |", "|---|---|---|---|---|---|"]
    for name, r in sorted(result.items(), key=lambda kv: -kv[1]["speedup"]
                          if math.isfinite(kv[1]["speedup"]) else 0):
        w = r["worst"]
        where = "-" if w is None else (f"p = {w['p']:g}, beta = {w['beta']:g} deg, "
                                       f"a = {w['a'] * 1e3:g} mm, f = {w['f']:g} Hz "
                                       f"(Gamma = {w['gamma']:.2f})")
        err = "-" if w is None else (f"{w['err'] * 1e3:+.2f} +- {w['err_se'] * 1e3:.2f} mm/s"
                                     + ("" if w["small"] else
                                        f" ({w['rel'] * 100:+.1f} %)"))
        lines.append(f"| {name} | {r['speedup']:.1f}x | {r['resolved']}/{total_cells} | "
                     f"{r['flagged']} | {where} | {err} |")
    chosen = choose(result, total_cells)
    lines += ["", f"Box rule: cheapest setting with no flagged cell over all {total_cells} "
              f"cells: **{chosen or 'none yet (cells unresolved or flagged)'}**."]
    text = "\n".join(lines)
    (out / "box_frontier.json").write_text(json.dumps(
        {n: {k: v for k, v in r.items()} for n, r in result.items()}, indent=1, default=float))
    chart(result, out / "box_frontier.png")
    if docs:
        replace_block(ROOT / "docs" / "speed_accuracy.md", "box-frontier", text)
    print(text)
    return chosen


def chart(result, path):
    """Error maps: one row of panels per setting, one panel per (p, beta); a x f cells."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    names = [n for n in result if n != REFERENCE]
    if not names:
        return
    panels = [(p, b) for p in FLAT_RATIOS for b in ANGLES]
    fig, axes = plt.subplots(len(names), len(panels), figsize=(1.3 * len(panels) + 1,
                                                               1.4 * len(names) + 1),
                             squeeze=False, sharex=True, sharey=True)
    for i, name in enumerate(names):
        cells = {(r["p"], r["beta"], r["a"], r["f"]): r for r in result[name]["cells"]}
        for j, (p, b) in enumerate(panels):
            ax = axes[i, j]
            grid = np.full((len(AMPLITUDES), len(FREQUENCIES)), np.nan)
            for ia, a in enumerate(AMPLITUDES):
                for jf, f in enumerate(FREQUENCIES):
                    r = cells.get((p, b, a, f))
                    if r is None:
                        continue
                    grid[ia, jf] = (r["err"] / ABS_LIMIT * REL_LIMIT if r["small"]
                                    else r["rel"]) * 100
                    if r["flagged"]:
                        ax.text(jf, ia, "x", ha="center", va="center", fontsize=9)
            ax.imshow(grid, cmap="RdBu_r", vmin=-15, vmax=15, origin="lower")
            ax.set_xticks(range(len(FREQUENCIES)), [f"{f:g}" for f in FREQUENCIES], fontsize=6)
            ax.set_yticks(range(len(AMPLITUDES)), [f"{a * 1e3:g}" for a in AMPLITUDES],
                          fontsize=6)
            if i == 0:
                ax.set_title(f"p {p:g}, {b:g} deg", fontsize=7)
            if j == 0:
                ax.set_ylabel(f"{name}\na (mm)", fontsize=6)
    fig.suptitle("V_m error vs paper (%; cells with V_m < 10 mm/s: 5 % = 1 mm/s); "
                 "x = flagged; columns f (Hz)", fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=130)
    plt.close(fig)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--quick", action="store_true", help="smoke run on a tiny budget")
    ap.add_argument("--out", default=None, help="folder for CSV, JSON, chart (default: "
                    "benchmarks/data + docs)")
    ap.add_argument("--seeds", type=int, default=SEEDS, help="pile seeds per cell and setting")
    ap.add_argument("--workers", type=int, default=None, help="Dask workers (default: cores)")
    ap.add_argument("--report-only", action="store_true", help="no new runs")
    ap.add_argument("--refine-seeds", type=int, default=0, help="then raise every setting to "
                    "this many seeds in the cells near the limit (0: no refinement)")
    ap.add_argument("--no-progress", action="store_true")
    args = ap.parse_args(argv)
    out = Path(args.out or (tempfile.mkdtemp() if args.quick else ROOT / "docs"))
    out.mkdir(parents=True, exist_ok=True)
    csv_path = out / "box_frontier.csv" if args.quick or args.out else \
        ROOT / "benchmarks" / "data" / "box_frontier.csv"
    pts, where = points(seeds=args.seeds, quick=args.quick)
    if not args.report_only:
        summary = run_sweep(pts, csv_path, workers=0 if args.quick else args.workers,
                            progress=not args.no_progress)
        print("box frontier:", summary.to_dict(), file=sys.stderr)
    rows = read_results(csv_path) if csv_path.exists() else []
    total = len({w[1:] for w in where.values()})
    if args.refine_seeds and not args.report_only:
        more, more_where, cells = refine_points(analyse(collect(rows, where)), args.refine_seeds)
        print(f"refining {len(cells)} cells to {args.refine_seeds} seeds", file=sys.stderr)
        summary = run_sweep(more, csv_path, workers=0 if args.quick else args.workers,
                            progress=not args.no_progress)
        print("box frontier (refinement):", summary.to_dict(), file=sys.stderr)
        rows = read_results(csv_path)
    if args.refine_seeds:
        _more, more_where, _cells = refine_points(analyse(collect(rows, where)), args.refine_seeds)
        where = {**more_where, **where}
    report(analyse(collect(rows, where)), total, out, docs=not (args.quick or args.out))
    return 0


if __name__ == "__main__":
    sys.exit(main())
