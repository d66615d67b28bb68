"""The env's default fidelity on a hopper-fed task scene: choke flow at ``fast`` vs ``paper``.

    python benchmarks/scene_fidelity.py                          # feed_rate scene, 3 drives x 3 seeds
    python benchmarks/scene_fidelity.py --scene doser --seeds 2
    python benchmarks/scene_fidelity.py --amplitudes 5e-5 1e-4 2e-4 --markdown docs/speed_accuracy.md
    python benchmarks/scene_fidelity.py --amplitudes 5e-5 1.5e-4 3e-4 --frequencies 40 80 120 \
        --flat-ratios 0.72 0.9 --block box          # the task envs' action box x the split shapes

Issue 13 asks for the default preset's worst cell on every scene an env ships with.  The
operating-box study (``benchmarks/box_frontier.py``) covers the periodic bed; the
hopper-fed task scenes (``feed_rate``, ``doser``, ``surge``: the same paper particles,
p = 0.81, behind a gate) convey a *choke flow*, so the observable here is the steady
discharged mass flow Q (kg/s) of :func:`vibrogym.plant.hopper.measure_choke_flow` (the
trough starts empty and fills from the hopper, which is refilled every window).  For each
drive (amplitude x frequency x angle) and seed the scene runs at the ``fast`` preset (the
envs' default) and at ``paper`` (the reference: paper stiffness, 20 steps per contact);
the error is Q_fast / Q_paper - 1 with the combined standard error of the two means over
seeds (each seed's Q is the mean over its windows), and a cell is flagged like the box
study's: |error| - 2 se > 5 %.

``--frequencies``, ``--angles`` and ``--flat-ratios`` span a box (every combination with
``--amplitudes``); the task envs act on a = 0.02-0.3 mm x f = 40-120 Hz at beta = 30 deg and
their plant splits draw p = 0.72 ... 0.9 (``vibrogym.env.plant_split``), so that box is the
one their default must be right on.  ``--block`` names the docs block (default: one per scene).

Resumable: every (scene, shape, fidelity, drive, seed) run is one JSON line in ``--data``
(``benchmarks/data/scene_fidelity.jsonl``); a rerun skips what is there.  The summary
table goes to the ``scene-fidelity-<scene>`` block of ``--markdown`` when given.
"""
from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
if str(HERE.parent) not in sys.path:
    sys.path.insert(0, str(HERE.parent))

import vibrogym as vg  # noqa: E402
from vibrogym.fidelity import load_fidelity  # noqa: E402
from vibrogym.plant.hopper import measure_choke_flow  # noqa: E402
from vibrogym.studies.docs_blocks import replace_block  # noqa: E402

DATA = HERE / "data" / "scene_fidelity.jsonl"
BLOCK = "scene-fidelity"


def run_one(scene_name: str, fidelity: str, drive, seed: int, transient: float,
            duration: float, windows: int, flat_ratio: float | None = None) -> dict:
    scene = vg.load_scene(scene_name)
    if flat_ratio is not None:
        scene = scene.replace(flat_ratio=flat_ratio)
    scene = load_fidelity(fidelity).apply(scene)
    t0 = time.perf_counter()
    sim = vg.Simulation(scene, seed=seed)
    sim.set_drive(*drive)
    res = measure_choke_flow(sim, transient=transient, duration=duration, n_windows=windows,
                             sub_windows=2)
    return {"scene": scene_name, "flat_ratio": scene.flat_ratio, "fidelity": fidelity,
            "drive": list(drive), "seed": seed, "transient": transient, "duration": duration, "windows": windows,
            "flow_kg_s": res["flow_kg_s"], "flow_stderr": res["flow_stderr"],
            "conveying_velocity": res["conveying_velocity"], "dt": sim.dt,
            "wall_s": time.perf_counter() - t0}


NOMINAL_FLAT_RATIO = 0.81    # the hopper scenes' shape (feeder.toml): rows written before shapes
                             # were swept carry no "flat_ratio" and are all of hopper scenes


def shape_of(row) -> float:
    return float(row.get("flat_ratio", NOMINAL_FLAT_RATIO))


def key(row) -> tuple:
    return (row["scene"], shape_of(row), row["fidelity"], tuple(row["drive"]), row["seed"],
            row["transient"], row["duration"], row["windows"])


def summarise(rows: list, scene: str, drives, seeds, flat_ratio: float = NOMINAL_FLAT_RATIO
              ) -> list[dict]:
    out = []
    for drive in drives:
        q = {}
        wall = {}
        for fid in ("fast", "paper"):
            rs = [r for r in rows if r["scene"] == scene and r["fidelity"] == fid
                  and shape_of(r) == flat_ratio
                  and tuple(r["drive"]) == tuple(drive) and r["seed"] in seeds]
            q[fid] = np.array([r["flow_kg_s"] for r in rs])
            wall[fid] = float(np.mean([r["wall_s"] for r in rs])) if rs else float("nan")
        if q["fast"].size < 2 or q["paper"].size < 2:
            continue
        mf, mp = q["fast"].mean(), q["paper"].mean()
        sf = q["fast"].std(ddof=1) / np.sqrt(q["fast"].size)
        sp = q["paper"].std(ddof=1) / np.sqrt(q["paper"].size)
        if mp <= 0.0 or mf <= 0.0:          # no flow at one fidelity: only the absolute rule
            err, se = (0.0 if mp == mf else float("inf")), float("nan")
        else:
            err = mf / mp - 1.0
            se = abs(mf / mp) * np.sqrt((sf / mf) ** 2 + (sp / mp) ** 2)
        out.append({"drive": list(drive), "flat_ratio": flat_ratio, "seeds": int(min(q["fast"].size, q["paper"].size)),
                    "flow_paper_g_s": 1e3 * mp, "flow_fast_g_s": 1e3 * mf,
                    "error": float(err), "stderr": float(se),
                    "flagged": flagged(err, se, mp, mf, float(np.hypot(sf, sp))),
                    "speedup": wall["paper"] / wall["fast"]})
    return out


SMALL_FLOW, ABS_LIMIT = 10e-3, 1e-3     # kg/s: below 10 g/s the rule is 1 g/s absolute


def flagged(err: float, se: float, q_paper: float, q_fast: float, abs_se: float) -> bool:
    """The box study's rule (``benchmarks/box_frontier.py``): |error| beyond 5 % by more
    than two standard errors; where the paper flow is below ``SMALL_FLOW`` = 10 g/s (a
    trickle, where a relative error means little; about one particle in 0.6 s) the absolute
    difference beyond ``ABS_LIMIT`` = 1 g/s by more than two standard errors (``abs_se``,
    kg/s), as the box's 1 mm/s below 10 mm/s."""
    if q_paper < SMALL_FLOW:
        return bool(abs(q_fast - q_paper) - 2 * abs_se > ABS_LIMIT)
    if not (np.isfinite(err) and np.isfinite(se)):      # a flow lost at one fidelity
        return True
    return bool(abs(err) - 2 * se > 0.05)


def markdown(scene: str, cells: list, cmd: str) -> str:
    rows = ["| scene | p | a (mm) | f (Hz) | beta (deg) | seeds | Q paper (g/s) | Q fast (g/s) | "
            "error | flagged | speed-up |", "|" + "---|" * 11]
    for c in cells:
        a, f, b = c["drive"]
        rows.append(f"| `{scene}` | {c['flat_ratio']:g} | {1e3 * a:.3g} | {f:g} | {b:g} | "
                    f"{c['seeds']} | "
                    f"{c['flow_paper_g_s']:.1f} | {c['flow_fast_g_s']:.1f} | "
                    f"{100 * c['error']:+.1f} +- {100 * c['stderr']:.1f} % | "
                    f"{'**yes**' if c['flagged'] else 'no'} | {c['speedup']:.1f}x |")
    relative = [c for c in cells if c["flow_paper_g_s"] >= 1e3 * SMALL_FLOW]   # the 5 % rule's
    worst = max(relative, key=lambda c: abs(c["error"])) if relative else None
    count = f"{sum(c['flagged'] for c in cells)} of {len(cells)} cells flagged."
    tail = f"\n\n{count}" if worst is None else (
        f"\n\nWorst cell of `fast` on `{scene}` (of the cells >= 10 g/s): "
        f"{100 * worst['error']:+.1f} +- {100 * worst['stderr']:.1f} % at p = "
        f"{worst['flat_ratio']:g}, a = {1e3 * worst['drive'][0]:.3g} mm, f = "
        f"{worst['drive'][1]:g} Hz; {count}")
    return "\n".join(rows) + tail + f"\n\n`{cmd}` ({time.strftime('%Y-%m-%d')})."


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--scene", default="feed_rate")
    ap.add_argument("--amplitudes", type=float, nargs="+", default=[5e-5, 1e-4, 2e-4])
    ap.add_argument("--frequencies", type=float, nargs="+", default=[100.0])
    ap.add_argument("--angles", type=float, nargs="+", default=[30.0])
    ap.add_argument("--flat-ratios", type=float, nargs="+", default=None,
                    help="particle shapes p (default: the scene's own)")
    ap.add_argument("--block", default=None, help="docs block suffix (default: the scene)")
    ap.add_argument("--seeds", type=int, default=3)
    ap.add_argument("--transient", type=float, default=2.0)
    ap.add_argument("--duration", type=float, default=4.0)
    ap.add_argument("--windows", type=int, default=4)
    ap.add_argument("--data", default=str(DATA))
    ap.add_argument("--markdown", default=None)
    args = ap.parse_args(argv)
    data = Path(args.data)
    data.parent.mkdir(parents=True, exist_ok=True)
    rows = [json.loads(line) for line in data.read_text().splitlines() if line.strip()] \
        if data.exists() else []
    done = {key(r) for r in rows}
    if args.flat_ratios is None:
        args.flat_ratios = [vg.load_scene(args.scene).flat_ratio]
    drives = [(a, f, b) for b in args.angles for f in args.frequencies for a in args.amplitudes]
    seeds = list(range(args.seeds))
    for p in args.flat_ratios:
        for drive in drives:
            for seed in seeds:
                for fid in ("fast", "paper"):
                    probe = {"scene": args.scene, "flat_ratio": p, "fidelity": fid,
                             "drive": list(drive), "seed": seed, "transient": args.transient,
                             "duration": args.duration, "windows": args.windows}
                    if key(probe) in done:
                        continue
                    row = run_one(args.scene, fid, drive, seed, args.transient, args.duration,
                                  args.windows, flat_ratio=p)
                    rows.append(row)
                    with open(data, "a") as fh:
                        fh.write(json.dumps(row) + "\n")
                    print(f"{args.scene} p={p:g} {fid} a={drive[0]:.2g} f={drive[1]:g} "
                          f"beta={drive[2]:g} seed {seed}: Q = {1e3 * row['flow_kg_s']:.1f} g/s "
                          f"({row['wall_s']:.0f} s)", flush=True)
    cells = [c for p in args.flat_ratios for c in summarise(rows, args.scene, drives, seeds, p)]
    text = markdown(args.scene, cells, "python benchmarks/scene_fidelity.py "
                    + " ".join(argv if argv is not None else sys.argv[1:]))
    print(text)
    if args.markdown:
        replace_block(args.markdown, f"{BLOCK}-{args.block or args.scene}", text)
    return 0


if __name__ == "__main__":
    sys.exit(main())
