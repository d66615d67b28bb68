"""Speed against accuracy: the frontier study and the stability map (docs/speed_accuracy.md,
docs/stability.md).

    python benchmarks/frontier.py                 # everything: ~40 min on 2 cores, resumable
    python benchmarks/frontier.py --part frontier # only the V_m frontier (sweeps + chart)
    python benchmarks/frontier.py --part stability
    python benchmarks/frontier.py --quick         # smoke run (tiny budget, temp dir), ~20 s

**Frontier.**  Observable: V_m of the paper scene (105 particles piled at the left
wall, open right end), p in {1, 0.64}, a in {0.05, 0.1, 0.2, 0.3} mm, T = 0.01 s,
beta = 30 deg; 0.5 s settle-in + 1.5 s window (the protocol of docs/reproduction.md).
Second observable: the pile's spread along the trough at the end of the window.
Each *setting* is a set of Scene overrides (:data:`SETTINGS`): the time step as a
fraction of the contact duration, contacts softened by 10-1000 (the automatic dt
follows, dt ~ 1/sqrt(k)), the contact solver's tolerance and iteration cap, the
shape model (an equal-area disk for the ellipse) and the particle count.  The
reference is the ``paper`` fidelity preset (paper stiffness, dt = 0.05 contact
durations, Newton tolerance 1e-6 rad); the setting ``dt/2, tol 1e-10`` checks that it
is converged.  Every point runs over many pile seeds (:data:`SEEDS`: the trajectories
are chaotic, so V_m is a random variable; the counts are chosen from the seed-to-seed
spread so that the reference's standard error is below 2 %); all runs go through
``vibrogym sweep``'s engine (local Dask cluster, one single-thread worker per core),
rows land in ``benchmarks/data/frontier.csv`` and a rerun skips finished points.
Runs are submitted in a shuffled order so that the two workers' contention affects
every setting alike.  Cost = wall-clock seconds per simulated second of one worker
(build and pile settling excluded, they are done once per env reset cache).

**Stability map** (:mod:`stability_map`, next to this file): dt against stiffness
and flat ratio for the integrator, the contact solver down to p = 0.1, high
amplitudes / frequencies, and the regularisation of Coulomb friction.
"""
from __future__ import annotations

import argparse
import json
import math
import random
import sys
import tempfile
import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
ROOT = HERE.parent
sys.path.insert(0, str(HERE))

from vibrogym.studies.docs_blocks import replace_block             # noqa: E402
from vibrogym.scene import load_scene                     # noqa: E402
from vibrogym.studies.sweep import make_grid, read_results, run_sweep  # noqa: E402

PAPER = load_scene("paper")
FLAT_RATIOS = (1.0, 0.64)
AMPLITUDES = (5e-5, 1e-4, 2e-4, 3e-4)      # m
FREQUENCY = 100.0                          # Hz (T = 0.01 s)
ANGLE = 30.0                               # deg
SETTLE, DURATION = 0.5, 1.5                # s
# pile seeds per (p, a): the disk pile at a = 0.05 mm is dominated by the random collapse
# of the heap (seed-to-seed spread ~19 %), the rest spread 1-8 % (docs/repro_fig6_paper.csv)
SEEDS = {(1.0, 5e-5): 112, (1.0, 1e-4): 8, (1.0, 2e-4): 6, (1.0, 3e-4): 6,
         (0.64, 5e-5): 24, (0.64, 1e-4): 6, (0.64, 2e-4): 6, (0.64, 3e-4): 6}
TARGET_STDERR = 0.02                       # relative standard error of the reference
FAST_LIMIT = 0.05                          # worst relative V_m error of the `fast` preset


@dataclass(frozen=True)
class Setting:
    """One point of the frontier: Scene overrides relative to the paper scene."""
    name: str
    overrides: dict = field(default_factory=dict)
    knob: str = "reference"                # dt | stiffness | solver | shape | count | combined
    equal_area_disk: bool = False          # replace the ellipse by the disk of equal area
    flat_ratios: tuple = FLAT_RATIOS       # where the setting differs from the reference
    max_seeds: tuple = (48, 24)            # cap on SEEDS for (p = 1, p = 0.64); the reference has none

    def scene_overrides(self, p: float) -> dict:
        ov = dict(self.overrides)
        if self.equal_area_disk:
            # ellipse of semi-axes (r, p r) and the disk of radius r sqrt(p) have equal area
            ov.update(flat_ratio=1.0, major_radius=PAPER.major_radius * math.sqrt(p))
        return ov


def softened(scale: float, **extra) -> dict:
    return dict(stiffness_pp=PAPER.stiffness_pp / scale, stiffness_pw=PAPER.stiffness_pw / scale,
                **extra)


SETTINGS = (
    Setting("paper"),
    Setting("dt/2, tol 1e-10", dict(dt_fraction=0.025, contact_tolerance=1e-10,
                                    contact_max_iter=50), "dt", max_seeds=(8, 4)),
    Setting("dt x2", dict(dt_fraction=0.1), "dt", max_seeds=(24, 6)),
    Setting("dt x4", dict(dt_fraction=0.2), "dt", max_seeds=(24, 6)),
    # candidates for `fast` get the reference's seed count at the noisy disk point
    Setting("dt x8", dict(dt_fraction=0.4), "dt", max_seeds=(112, 6)),
    Setting("tol 1e-2, 3 iter", dict(contact_tolerance=1e-2, contact_max_iter=3), "solver",
            flat_ratios=(0.64,), max_seeds=(0, 6)),
    Setting("k/10", softened(10.0), "stiffness", max_seeds=(32, 12)),
    Setting("k/100", softened(100.0), "stiffness"),
    Setting("k/1000", softened(1000.0), "stiffness"),
    # beyond ~k/10 the automatic dt is capped by the viscous friction branch
    # (0.5 / (gamma_t (1 + m r^2 / I)), contact_params.auto_dt): a larger dt needs a smaller
    # gamma_t (weaker regularisation: sticking below mu g / gamma_t instead of 0.25 mm/s)
    Setting("k/10, gt/4, dt x2", softened(10.0, tangential_damping=2.5e3, dt_fraction=0.1),
            "combined"),
    Setting("k/10, gt/4, dt x4", softened(10.0, tangential_damping=2.5e3, dt_fraction=0.2),
            "combined", max_seeds=(112, 24)),
    Setting("k/30, gt/4, dt x2", softened(30.0, tangential_damping=2.5e3, dt_fraction=0.1),
            "combined"),
    Setting("k/100, gt/4, dt x2", softened(100.0, tangential_damping=2.5e3, dt_fraction=0.1),
            "combined"),
    Setting("k/100, gt/10, dt x4", softened(100.0, tangential_damping=1e3, dt_fraction=0.2),
            "combined"),
    Setting("k/1000, gt/10", softened(1000.0, tangential_damping=1e3), "combined"),
    Setting("equal-area disk", {}, "shape", equal_area_disk=True, flat_ratios=(0.64,),
            max_seeds=(0, 12)),
    Setting("k/100, equal-area disk", softened(100.0), "combined", equal_area_disk=True,
            flat_ratios=(0.64,)),
    Setting("k/100, n/2", softened(100.0, n_particles=52), "count"),
)
REFERENCE = SETTINGS[0].name
QUICK_SETTINGS = tuple(s for s in SETTINGS if s.name in ("paper", "k/100", "equal-area disk"))


# ------------------------------------------------------------------ the sweep
def frontier_points(quick: bool = False, settings=None):
    """All sweep points, and a map from each point's CSV key to (setting, p, a)."""
    points, where = [], {}
    settings = settings or (QUICK_SETTINGS if quick else SETTINGS)
    amps = AMPLITUDES[1:2] if quick else AMPLITUDES
    for st in settings:
        for p in st.flat_ratios:
            for a in amps:
                cap = 10_000 if st.name == REFERENCE else st.max_seeds[FLAT_RATIOS.index(p)]
                n = 1 if quick else min(SEEDS[(p, a)], cap)
                ov = st.scene_overrides(p)
                if quick:
                    ov.update(n_particles=12)
                grid = make_grid("paper", ov, amplitudes=[a], frequencies=[FREQUENCY],
                                 angles=[ANGLE],
                                 flat_ratios=None if st.equal_area_disk else [p],
                                 seeds=list(range(n)),
                                 settle=0.02 if quick else SETTLE,
                                 duration=0.05 if quick else DURATION)
                for pt in grid:
                    points.append(pt)
                    where[pt.key()] = (st.name, p, a)
    random.Random(12345).shuffle(points)       # contention hits every setting alike
    return points, where


def row_key(row):
    from vibrogym.studies.sweep import row_key as key
    return key(row)


def collect(rows, where):
    """{setting: {(p, a): dict(v, spread, cost, n, unstable)}} from the sweep rows."""
    out = {}
    for r in rows:
        k = row_key(r)
        if k not in where:
            continue
        name, p, a = where[k]
        cell = out.setdefault(name, {}).setdefault((p, a), dict(v=[], spread=[], wall=[],
                                                                 sim=[], unstable=0))
        if r["status"] != "ok":
            cell["unstable"] += 1
            continue
        cell["v"].append(r["conveying_velocity"])
        cell["spread"].append(r["pile_spread_x"])
        cell["wall"].append(r["wall_time_s"] - r["build_time_s"])
        cell["sim"].append(r["settle"] + r["duration"])
    return out


def mean_se(x):
    """(mean, standard error of the mean) of the samples x (nan where undefined)."""
    x = np.asarray(x, float)
    if len(x) == 0:
        return math.nan, math.nan
    se = x.std(ddof=1) / math.sqrt(len(x)) if len(x) > 1 else math.nan
    return float(x.mean()), float(se)


def _cell_cost(c) -> float:
    """Wall s per simulated s of one (setting, p, a) cell (nan without finished runs)."""
    sim = sum(c["sim"])
    return sum(c["wall"]) / sim if sim > 0 else math.nan


def _geo_mean(values) -> float:
    v = [x for x in values if x > 0 and math.isfinite(x)]
    return float(np.exp(np.mean(np.log(v)))) if v else math.nan


def analyse(data):
    """Per setting: cost, speed-up, V_m / spread errors against the reference (with their
    standard uncertainties), worst errors.  Returns (reference table, setting rows).

    Cost and speed-up are taken per (p, a) cell and then averaged (cost: arithmetic mean
    over the amplitudes; speed-up: geometric mean of the cells' ratios), so settings
    with fewer seeds at the expensive low-amplitude points are not favoured.
    """
    if REFERENCE not in data or not any(c["v"] for c in data[REFERENCE].values()):
        raise ValueError(f"no finished runs of the reference setting {REFERENCE!r} in the "
                         "frontier CSV: run `python benchmarks/frontier.py --part frontier`")
    ref = data[REFERENCE]
    ref_tab = {}
    for key, c in ref.items():
        v, se = mean_se(c["v"])
        s, sse = mean_se(c["spread"])
        ref_tab[key] = dict(v=v, se=se, rel_se=se / abs(v) if v else math.nan, n=len(c["v"]),
                            spread=s, spread_se=sse)
    ref_cell = {key: _cell_cost(c) for key, c in ref.items()}
    rows = []
    for st in SETTINGS:
        if st.name not in data:
            continue
        cells = data[st.name]
        errs, sp_errs, unc, unstable = {}, {}, {}, 0
        cell_cost = {key: _cell_cost(c) for key, c in cells.items()}
        cost, speedup = {}, {}
        for p in st.flat_ratios:
            mine = [k for k in cell_cost if k[0] == p and math.isfinite(cell_cost[k])]
            if not mine:
                continue
            cost[p] = float(np.mean([cell_cost[k] for k in mine]))
            speedup[p] = _geo_mean(ref_cell.get(k, math.nan) / cell_cost[k] for k in mine)
        for key, c in cells.items():
            unstable += c["unstable"]
            if key not in ref_tab or not c["v"]:
                continue
            v, se = mean_se(c["v"])
            s, _ = mean_se(c["spread"])
            r = ref_tab[key]
            errs[key] = (v - r["v"]) / r["v"]
            se = 0.0 if math.isnan(se) else se
            # the reference against itself: only its own standard error
            unc[key] = (r["se"] if st.name == REFERENCE else math.hypot(se, r["se"])) / abs(r["v"])
            sp_errs[key] = (s - r["spread"]) / r["spread"]
        all_cells = [ref_cell.get(k, math.nan) / cell_cost[k] for k in cell_cost
                     if math.isfinite(cell_cost[k]) and cell_cost[k] > 0]
        worst = max(errs, key=lambda k: abs(errs[k])) if errs else None
        rows.append(dict(name=st.name, knob=st.knob, flat_ratios=list(st.flat_ratios),
                         cost=cost, speedup=speedup, errors=errs, uncertainty=unc,
                         spread_errors=sp_errs, unstable=unstable,
                         worst=abs(errs[worst]) if worst else math.nan,
                         worst_unc=unc[worst] if worst else math.nan,
                         worst_at=worst,
                         worst_spread=max((abs(e) for e in sp_errs.values()), default=math.nan),
                         mean_speedup=_geo_mean(all_cells)))
    return ref_tab, rows


def pareto(rows):
    """Names of the settings no other setting beats in both cost and worst V_m error."""
    front = []
    for r in rows:
        if r["unstable"] or math.isnan(r["worst"]):
            continue
        dominated = any(o is not r and not o["unstable"] and o["mean_speedup"] >= r["mean_speedup"]
                        and o["worst"] <= r["worst"]
                        and (o["mean_speedup"] > r["mean_speedup"] or o["worst"] < r["worst"])
                        and set(o["flat_ratios"]) >= set(r["flat_ratios"])
                        for o in rows)
        if not dominated:
            front.append(r["name"])
    return front


def choose_fast(rows):
    """The cheapest setting (largest speed-up over both shapes) whose V_m error stays
    under FAST_LIMIT at every point, with no unstable run."""
    ok = [r for r in rows if r["name"] != REFERENCE and not r["unstable"]
          and set(r["flat_ratios"]) == set(FLAT_RATIOS) and r["worst"] < FAST_LIMIT]
    return max(ok, key=lambda r: r["mean_speedup"]) if ok else None


# ---------------------------------------------------------------- reporting
def _fmt_pct(x, u=None):
    if x is None or math.isnan(x):
        return "–"
    return f"{100 * x:+.1f}" + (f" ± {100 * u:.1f}" if u is not None and not math.isnan(u) else "")


def tables(ref_tab, rows, front, fast) -> str:
    L = ["#### Reference V_m (`paper` preset)", "",
         "| p | a (mm) | Gamma | V_m (mm/s) | std. error | seeds | spread (mm) |",
         "|---|---|---|---|---|---|---|"]
    from vibrogym.theory import throw_number
    for (p, a), r in sorted(ref_tab.items(), key=lambda kv: (-kv[0][0], kv[0][1])):
        gam = throw_number(a, FREQUENCY, ANGLE, 0.0, PAPER.gravity)
        L.append(f"| {p:g} | {a * 1e3:g} | {gam:.2f} | {r['v'] * 1e3:.2f} | "
                 f"{r['se'] * 1e3:.2f} ({100 * r['rel_se']:.1f} %) | {r['n']} | "
                 f"{r['spread'] * 1e3:.0f} |")
    L += ["", "#### Settings against the reference", "",
          "Error = (V_m − V_m,ref) / V_m,ref in %, ± its standard uncertainty (both standard "
          "errors combined). Cost = wall s per simulated s (one worker), mean over the amplitudes; "
          "speed-up = geometric mean over the (p, a) cells of reference cost / cost.", ""]
    head = "| setting | knob | cost p=1 | cost p=0.64 | speed-up (geo. mean) | " + " | ".join(
        f"p={p:g} a={a * 1e3:g}" for p in FLAT_RATIOS for a in AMPLITUDES) + \
        " | worst V_m | worst spread | Pareto |"
    L += [head, "|" + "---|" * (head.count("|") - 1)]
    for r in rows:
        cells = []
        for p in FLAT_RATIOS:
            for a in AMPLITUDES:
                e = r["errors"].get((p, a))
                cells.append(_fmt_pct(e, r["uncertainty"].get((p, a))) if e is not None
                             else "=" if p not in r["flat_ratios"] else "–")
        c1 = r["cost"].get(1.0, math.nan)
        c2 = r["cost"].get(0.64, math.nan)
        tag = ("**fast**" if fast and r["name"] == fast["name"] else "") + (
            " front" if r["name"] in front else "")
        unst = f" ({r['unstable']} unstable)" if r["unstable"] else ""
        L.append(f"| {r['name']}{unst} | {r['knob']} | "
                 + ("–" if math.isnan(c1) else f"{c1:.2f}") + " | "
                 + ("–" if math.isnan(c2) else f"{c2:.2f}") + " | "
                 + f"{r['mean_speedup']:.1f}x | " + " | ".join(cells)
                 + f" | {100 * r['worst']:.1f} % | {100 * r['worst_spread']:.1f} % | {tag} |")
    L += ["", "`=`: identical to the reference for that shape (disks use the exact contact "
          "formula, so solver tolerance and the equal-area disk change nothing); not run."]
    return "\n".join(L)


def chart(rows, front, fast, path):
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, 2, figsize=(13, 5.2))
    colors = {"reference": "k", "dt": "tab:blue", "stiffness": "tab:red", "solver": "tab:green",
              "shape": "tab:purple", "count": "tab:brown", "combined": "tab:orange"}
    for ax, obs in zip(axes, ("worst", "worst_spread")):
        pts = []
        for r in rows:
            if math.isnan(r[obs]):
                continue
            x = max(100 * r[obs], 0.05)
            y = 1.0 / r["mean_speedup"]
            pts.append((x, y, r))
            is_fast = bool(fast) and r["name"] == fast["name"]
            ax.scatter([x], [y], s=180 if is_fast else 60 if r["name"] in front else 30,
                       c=colors[r["knob"]],
                       marker="*" if is_fast else "o",
                       edgecolors="k" if r["name"] in front else "none", zorder=3)
            ax.annotate(r["name"] + (" = fast" if is_fast else ""), (x, y), fontsize=7,
                        xytext=(4, -9 if is_fast else 3), textcoords="offset points")
        if obs == "worst":
            fr = sorted((p for p in pts if p[2]["name"] in front), key=lambda p: p[0])
            ax.step([p[0] for p in fr], [p[1] for p in fr], where="post", c="0.4", lw=1,
                    label="Pareto front")
            ax.axvline(100 * FAST_LIMIT, ls="--", c="tab:red", lw=1, label="5 % (fast preset)")
            ax.set_xlabel("worst |V_m error| over p x a (%)")
            ax.set_title("V_m: cost against accuracy")
        else:
            ax.set_xlabel("worst |pile spread error| (%)")
            ax.set_title("pile spread: cost against accuracy")
        ax.set_xscale("log")
        ax.set_yscale("log")
        ax.set_ylabel("relative cost (wall time per simulated s, paper = 1)")
        ax.grid(True, which="both", alpha=0.3)
    for k, c in colors.items():
        axes[1].scatter([], [], c=c, label=k)
    axes[0].legend(fontsize=8, loc="lower left")
    axes[1].legend(fontsize=8, loc="lower left")
    fig.suptitle("Paper scene, T = 0.01 s, beta = 30 deg, a = 0.05–0.3 mm, p = 1 and 0.64")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def run_frontier(args) -> dict:
    points, where = frontier_points(args.quick)
    csv_path = Path(args.data) / "frontier.csv"
    summary = run_sweep(points, csv_path, workers=args.workers, progress=not args.no_progress)
    print(f"frontier: {summary.to_dict()}", file=sys.stderr)
    data = collect(read_results(csv_path), where)
    ref_tab, rows = analyse(data)
    front = pareto(rows)
    fast = choose_fast(rows)
    text = tables(ref_tab, rows, front, fast)
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    chart(rows, front, fast, out / "speed_accuracy.png")
    replace_block(out / "speed_accuracy.md", "frontier", text)
    result = dict(reference={f"p={p:g},a={a:g}": r for (p, a), r in ref_tab.items()},
                  settings=[{**r, "errors": {f"p={p:g},a={a:g}": e for (p, a), e in
                                             r["errors"].items()},
                             "uncertainty": {f"p={p:g},a={a:g}": e for (p, a), e in
                                             r["uncertainty"].items()},
                             "spread_errors": {f"p={p:g},a={a:g}": e for (p, a), e in
                                               r["spread_errors"].items()},
                             "worst_at": list(r["worst_at"]) if r["worst_at"] else None,
                             "cost": {str(k): v for k, v in r["cost"].items()},
                             "speedup": {str(k): v for k, v in r["speedup"].items()}}
                            for r in rows],
                  pareto=front, fast=fast["name"] if fast else None,
                  max_reference_stderr=max(r["rel_se"] for r in ref_tab.values()))
    (out / "speed_accuracy.json").write_text(json.dumps(result, indent=1, default=float))
    print(text)
    return result


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--part", choices=("all", "frontier", "stability"), default="all")
    ap.add_argument("--quick", action="store_true", help="smoke budget in a temp dir")
    ap.add_argument("--out", default=None, help="folder of the docs (default: docs/, or a "
                    "temp dir with --quick)")
    ap.add_argument("--data", default=None, help="folder of the sweep CSV (default: "
                    "benchmarks/data/, or the --out dir with --quick)")
    ap.add_argument("--workers", type=int, default=None, help="Dask workers (default: all "
                    "cores; --quick: 0 = in process)")
    ap.add_argument("--no-progress", action="store_true")
    args = ap.parse_args(argv)
    if args.quick:
        base = Path(tempfile.gettempdir()) / "vibrogym_frontier_quick"
        args.out = args.out or str(base)
        args.data = args.data or args.out
        args.workers = 0 if args.workers is None else args.workers
    args.out = args.out or str(ROOT / "docs")
    args.data = args.data or str(HERE / "data")
    t0 = time.perf_counter()
    if args.part in ("all", "frontier"):
        run_frontier(args)
    if args.part in ("all", "stability"):
        import stability_map
        stability_map.run(args)
    print(f"frontier.py done in {time.perf_counter() - t0:.0f} s", file=sys.stderr)
    return 0


if __name__ == "__main__":
    sys.exit(main())
