"""Does the reported V_m uncertainty match the spread of reruns?  (docs/uncertainty.md)

The periodic bed (``load_scene("periodic")``, 40 disks, ``fast`` fidelity), beta = 30 deg,
f = 100 Hz, at three drives: sliding (a = 0.03 mm, Gamma = 0.60), near Gamma = 1.5
(a = 0.075 mm) and hopping (a = 0.2 mm, Gamma = 4.0).  Per drive:

1. **Seed spread vs single-run stderr.**  ``--seeds`` piles (seeds 0..n-1), each settled,
   driven ``--settle`` s, measured ``--duration`` s (``measure_ensemble`` in groups of
   ``--group`` seeds).  Observed: the standard deviation of the per-seed V_m.  Reported:
   the mean over seeds of each run's stderr, old (sd of the 10 sub-window means / sqrt 10,
   recomputed from ``window_velocities``) and new (``measure()``'s: per-period samples,
   Geyer autocorrelation time).
2. **Ensemble stderr vs spread of ensemble means.**  Each group of ``--group`` seeds is
   one ``measure_ensemble``; observed: the sd of the group means; reported: the rms of
   the groups' ``conveying_velocity_stderr`` (sd over seeds / sqrt(group)).
3. **Within-pile check of the new stderr.**  ``--within`` piles measured ``--duration`` s
   and then ``--long`` s more: observed the rms of (V_m first window - V_m next window),
   reported sqrt(mean(stderr_1^2 + stderr_2^2)): does the stderr cover what the same
   pile gives later?

4. **Persistence of the pile's state.**  ``--persist`` piles measured ``--persist-long`` s
   in 10 blocks (one ``measure_ensemble``): the seed spread of the whole-window V_m
   against the first block's, the mean stderr of the long runs, and the correlation of a
   pile's block means 1 and 5 blocks apart (deviations from the ensemble's mean block):
   near 1 means the pile keeps its own V_m for the whole window, which no single run
   can see in its own time series.

Writes ``--out`` (JSON, default docs/uncertainty.json) and prints a markdown table.
Per-drive results are kept in the JSON; a rerun with the same parameters skips the
drives already there (``--force`` reruns them).  Default run: about 8 CPU-min (one core).

    python benchmarks/uncertainty.py            # the table of docs/uncertainty.md
"""
from __future__ import annotations

import argparse
import json
import math
import time
from pathlib import Path

import numpy as np

import vibrogym as vg
from vibrogym.fidelity import load_fidelity
from vibrogym.jsonout import json_text
from vibrogym.theory import throw_number

FREQUENCY, ANGLE = 100.0, 30.0
DRIVES = {"sliding": 3e-5, "Gamma 1.5": 7.5e-5, "hopping": 2e-4}


def old_stderr(res) -> float:
    """The estimator before issue 13 item 5: sd of the sub-window V_m / sqrt(n_windows)."""
    w = np.asarray(res.window_velocities)
    return float(np.std(w, ddof=1) / math.sqrt(w.size)) if w.size > 1 else math.nan


def study_drive(scene, amplitude, args) -> dict:
    t0 = time.perf_counter()
    seeds = list(range(args.seeds))
    groups = [seeds[i:i + args.group] for i in range(0, len(seeds), args.group)]
    ens = [vg.measure_ensemble(scene, g, (amplitude, FREQUENCY, ANGLE), settle=args.settle,
                               duration=args.duration) for g in groups]
    t_ens = time.perf_counter() - t0
    runs = [r for e in ens for r in e.runs]
    v = np.array([r.conveying_velocity for r in runs])
    new = np.array([r.conveying_velocity_stderr for r in runs])
    old = np.array([old_stderr(r) for r in runs])
    spread = float(np.std(v, ddof=1))
    means = np.array([e.conveying_velocity for e in ens])
    ens_se = np.array([e.conveying_velocity_stderr for e in ens])
    out = {"amplitude": amplitude, "throw_number": throw_number(amplitude, FREQUENCY, ANGLE),
           "n_seeds": len(v), "group": args.group, "n_groups": len(ens),
           "mean_velocity": float(v.mean()), "seed_spread": spread,
           # relative sampling error of a sd from n values: ~1/sqrt(2(n-1))
           "seed_spread_rel_error": 1.0 / math.sqrt(2 * (len(v) - 1)),
           "old_stderr_mean": float(old.mean()), "new_stderr_mean": float(new.mean()),
           "old_ratio": float(old.mean() / spread), "new_ratio": float(new.mean() / spread),
           "effective_samples_median": float(np.median([r.effective_samples for r in runs])),
           "autocorrelation_time_median": float(np.median([r.autocorrelation_time
                                                           for r in runs])),
           "pile_spread": float(math.sqrt(max(spread ** 2 - np.mean(new ** 2), 0.0))),
           "ensemble_mean_spread": float(np.std(means, ddof=1)) if len(ens) > 1 else math.nan,
           "ensemble_stderr_rms": float(np.sqrt(np.mean(ens_se ** 2))),
           "velocities": v, "new_stderrs": new, "old_stderrs": old,
           "ensemble_wall_s": t_ens}
    out["ensemble_ratio"] = out["ensemble_stderr_rms"] / out["ensemble_mean_spread"]
    # within-pile: the same pile, a second window
    t1 = time.perf_counter()
    d, expect = [], []
    for seed in range(args.within):
        sim = vg.Simulation(scene, seed=seed)
        sim.set_drive(amplitude, FREQUENCY, ANGLE)
        sim.advance(args.settle)
        first = sim.measure(args.duration)
        second = sim.measure(args.long)
        d.append(first.conveying_velocity - second.conveying_velocity)
        expect.append(first.conveying_velocity_stderr ** 2 + second.conveying_velocity_stderr ** 2)
    if args.within:
        out["within_rms_difference"] = float(np.sqrt(np.mean(np.square(d))))
        out["within_reported"] = float(np.sqrt(np.mean(expect)))
        out["within_ratio"] = out["within_reported"] / out["within_rms_difference"]
    out["within_wall_s"] = time.perf_counter() - t1
    return out


def persist_params(args) -> dict:
    return {"persist": args.persist, "persist_long": args.persist_long, "settle": args.settle}


def persistence(scene, amplitude, args) -> dict:
    """Part 4 of the module docstring."""
    t0 = time.perf_counter()
    e = vg.measure_ensemble(scene, args.persist, (amplitude, FREQUENCY, ANGLE),
                            settle=args.settle, duration=args.persist_long, n_windows=10)
    blocks = np.array([r.window_velocities for r in e.runs])       # (piles, 10)
    dev = blocks - blocks.mean(axis=0)

    def corr(lag):
        return float(np.corrcoef(dev[:, :-lag].ravel(), dev[:, lag:].ravel())[0, 1])

    return {"params": persist_params(args), "piles": args.persist, "duration": e.duration,
            "block": e.duration / 10,
            "seed_spread_long": e.seed_spread,
            "seed_spread_first_block": float(np.std(blocks[:, 0], ddof=1)),
            "stderr_long_mean": float(np.mean([r.conveying_velocity_stderr for r in e.runs])),
            "block_correlation_lag1": corr(1), "block_correlation_lag5": corr(5),
            "velocities": e.velocities, "blocks": blocks, "wall_s": time.perf_counter() - t0}


def derived(r: dict) -> dict:
    """Coverage figures from the stored per-seed values (no simulation).

    * ``rerun_ratio`` / ``rerun_coverage``: each group's ``rerun_spread``
      (sd over its seeds * sqrt(1 + 1/group)) against the observed seed spread, and the
      share of the runs of the *other* groups within mean +- rerun_spread (nominal 68 %);
    * ``pair_coverage_old`` / ``_new``: the share of pairs of single runs (two seeds) with
      |V_i - V_j| < sqrt(se_i^2 + se_j^2), what a single run's +-1 stderr promises for a
      rerun (nominal 68 %).
    """
    v = np.asarray(r["velocities"])
    g = int(r["group"])
    groups = v[: v.size // g * g].reshape(-1, g)
    rerun, cover = [], []
    for i, grp in enumerate(groups):
        half = float(np.std(grp, ddof=1) * math.sqrt(1.0 + 1.0 / g))
        others = np.delete(groups, i, axis=0).ravel()
        rerun.append(half)
        cover.append(float(np.mean(np.abs(others - grp.mean()) < half)))
    iu = np.triu_indices(v.size, 1)
    diff = np.abs(v[:, None] - v[None, :])[iu]
    out = {"rerun_ratio": float(np.mean(rerun) / r["seed_spread"]),
           "rerun_coverage": float(np.mean(cover))}
    for name in ("old", "new"):
        se = np.asarray(r[f"{name}_stderrs"])
        out[f"pair_coverage_{name}"] = float(np.mean(
            diff < np.sqrt(se[:, None] ** 2 + se[None, :] ** 2)[iu]))
    return out


def table(results: dict) -> str:
    """The two markdown tables of docs/uncertainty.md."""
    mm = 1e3
    one = ["| drive | a (mm) | Gamma | V_m (mm/s) | seed spread (mm/s) | old stderr (mm/s) | "
           "old / spread | new stderr (mm/s) | new / spread | N_eff (median) | "
           "pairs within +-1 se, old / new (nominal 68 %) | within pile: reported / rms diff |",
           "|---|---|---|---|---|---|---|---|---|---|---|---|"]
    ens = ["| drive | Gamma | groups x seeds | spread of group means (mm/s) | reported stderr, "
           "rms (mm/s) | reported / observed | rerun_spread / seed spread | "
           "other runs within mean +- rerun_spread (nominal 68 %) |",
           "|---|---|---|---|---|---|---|---|"]
    for name, r in results.items():
        x = derived(r)
        within = (f"{r['within_reported'] * mm:.3f} / {r['within_rms_difference'] * mm:.3f} "
                  f"= {r['within_ratio']:.2f}") if "within_ratio" in r else "-"
        one.append(
            f"| {name} | {r['amplitude'] * mm:g} | {r['throw_number']:.2f} | "
            f"{r['mean_velocity'] * mm:.2f} | {r['seed_spread'] * mm:.3f} "
            f"(±{r['seed_spread_rel_error']:.0%}) | {r['old_stderr_mean'] * mm:.3f} | "
            f"{r['old_ratio']:.2f} | {r['new_stderr_mean'] * mm:.3f} | {r['new_ratio']:.2f} | "
            f"{r['effective_samples_median']:.0f} | {x['pair_coverage_old']:.0%} / "
            f"{x['pair_coverage_new']:.0%} | {within} |")
        ens.append(
            f"| {name} | {r['throw_number']:.2f} | {r['n_groups']} x {r['group']} | "
            f"{r['ensemble_mean_spread'] * mm:.3f} | {r['ensemble_stderr_rms'] * mm:.3f} | "
            f"{r['ensemble_ratio']:.2f} | {x['rerun_ratio']:.2f} | {x['rerun_coverage']:.0%} |")
    per = ["| drive | Gamma | piles | seed spread, first block (mm/s) | seed spread, whole "
           "window (mm/s) | mean stderr, whole window (mm/s) | block correlation, lag 1 / "
           "lag 5 |", "|---|---|---|---|---|---|---|"]
    for name, r in results.items():
        q = r.get("persistence")
        if q:
            per.append(f"| {name} | {r['throw_number']:.2f} | {q['piles']} x {q['duration']:.3g}"
                       f" s | {q['seed_spread_first_block'] * mm:.3f} ({q['block']:.3g} s) | "
                       f"{q['seed_spread_long'] * mm:.3f} | {q['stderr_long_mean'] * mm:.3f} | "
                       f"{q['block_correlation_lag1']:.2f} / {q['block_correlation_lag5']:.2f} |")
    tail = ("\n\nPersistence of a pile's V_m:\n\n" + "\n".join(per)) if len(per) > 2 else ""
    return "Single runs (`Simulation.measure`):\n\n" + "\n".join(one) + \
        "\n\nEnsembles (`measure_ensemble`):\n\n" + "\n".join(ens) + tail


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--seeds", type=int, default=128, help="piles per drive (default 128)")
    ap.add_argument("--group", type=int, default=8, help="seeds per ensemble (default 8)")
    ap.add_argument("--settle", type=float, default=0.5, help="s of driving before measuring")
    ap.add_argument("--duration", type=float, default=2.0, help="s measured (default 2)")
    ap.add_argument("--within", type=int, default=16, help="piles of the within-pile check")
    ap.add_argument("--long", type=float, default=8.0, help="s of its second window")
    ap.add_argument("--persist", type=int, default=24, help="piles of the persistence part "
                    "(0: skip)")
    ap.add_argument("--persist-long", type=float, default=20.0, help="s they are measured")
    ap.add_argument("--drives", default=",".join(DRIVES), help="comma-separated drive names")
    ap.add_argument("--out", default="docs/uncertainty.json")
    ap.add_argument("--force", action="store_true", help="rerun drives already in --out")
    args = ap.parse_args(argv)
    scene = load_fidelity("fast").apply(vg.load_scene("periodic"))
    params = {k: getattr(args, k) for k in ("seeds", "group", "settle", "duration", "within",
                                            "long")}
    path = Path(args.out)
    data = json.loads(path.read_text()) if path.exists() else {}
    if data.get("params") != params:
        data = {}
    data.update(params=params, scene="periodic", fidelity="fast", frequency=FREQUENCY,
                angle_deg=ANGLE, command="python benchmarks/uncertainty.py " + " ".join(
                    f"--{k.replace('_', '-')} {v}" for k, v in
                    {**params, **persist_params(args)}.items()))
    results = data.setdefault("drives", {})

    def save():                                   # after each part: resumable
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_text(json_text(data, indent=1) + "\n")

    for name in args.drives.split(","):
        if name not in results or args.force:
            results[name] = r = study_drive(scene, DRIVES[name], args)
            print(f"{name}: {r['ensemble_wall_s']:.0f} s ensembles + {r['within_wall_s']:.0f} s "
                  f"within-pile", flush=True)
            save()
        r = results[name]
        if args.persist >= 2 and (args.force or r.get("persistence", {}).get("params")
                                  != persist_params(args)):
            r["persistence"] = persistence(scene, DRIVES[name], args)
            print(f"{name}: {r['persistence']['wall_s']:.0f} s persistence", flush=True)
            save()
    print(table({k: results[k] for k in DRIVES if k in results}))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
