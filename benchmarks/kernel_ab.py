"""Interleaved A/B of the DEM step between two commits, with a bit-identity check.

    python benchmarks/kernel_ab.py --base HEAD~1                 # base vs the working tree
    python benchmarks/kernel_ab.py --base 04876fe --rounds 3 --flat-ratios 1 0.81 0.64

Why: on a shared virtual machine the kernels' speed drifts by up to 2x between runs minutes
apart, so one number per build says nothing about a change.  This script checks the base
commit out into a temporary git worktree (its own numba cache), then alternates fresh
processes of the base and of this tree, ``--rounds`` times, each timing the step on the
dense environment bed (``vibrogym.studies.bench.dense_simulation``: the periodic scene, 40
particles, throw number ~1, about 2 contacts per particle) at each flat ratio.  A process
reports the best of 3 timed calls (process time, ns per particle-step) and an MD5
fingerprint of the world's state array after them: equal fingerprints mean the two builds
computed bit-identical trajectories.  The ratio is taken within each round (neighbours in
time), and the table gives every round, so drift shows.

Prints a Markdown table (``--markdown FILE`` writes it too) and exits 1 if any fingerprint
differs and ``--require-identical`` is given.  Compile time is excluded (a warm-up call).
"""
from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent

PROBE = r"""
import hashlib, json, sys, time
import vibrogym
from vibrogym.studies.bench import dense_simulation
out = []
for p in map(float, sys.argv[1].split(",")):
    sim = dense_simulation(p)
    steps = int(float(sys.argv[2]) / sim.scene.n_particles)
    sim.step(2000)                                   # compile and warm
    best = float("inf")
    for _ in range(3):
        t = time.process_time(); sim.step(steps); best = min(best, time.process_time() - t)
    n = sim.scene.n_particles
    out.append({"flat_ratio": p, "ns_per_particle_step": 1e9 * best / (steps * n),
                "fingerprint": hashlib.md5(sim.world.state.tobytes()).hexdigest()[:12]})
print(json.dumps({"module": vibrogym.__file__, "rows": out}))
"""


def _run(tree: Path, cache: Path, flat_ratios, particle_steps: float) -> list[dict]:
    env = dict(os.environ, PYTHONPATH=str(tree), NUMBA_CACHE_DIR=str(cache),
               NUMBA_NUM_THREADS="1")
    res = subprocess.run([sys.executable, "-c", PROBE, ",".join(map(str, flat_ratios)),
                          str(particle_steps)], cwd=tree, env=env, check=True,
                         capture_output=True, text=True)
    got = json.loads(res.stdout.strip().splitlines()[-1])
    if not Path(got["module"]).resolve().is_relative_to(tree.resolve()):
        raise RuntimeError(f"the probe imported vibrogym from {got['module']}, not from {tree}")
    return got["rows"]


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--base", required=True, help="git revision to compare against")
    ap.add_argument("--rounds", type=int, default=2, help="alternations base/new (>= 1)")
    ap.add_argument("--flat-ratios", type=float, nargs="+", default=[1.0, 0.81])
    ap.add_argument("--particle-steps", type=float, default=1.2e7,
                    help="particle-steps per timed call (3 calls per process)")
    ap.add_argument("--markdown", type=Path, help="also write the table here")
    ap.add_argument("--require-identical", action="store_true",
                    help="exit 1 when a fingerprint differs")
    args = ap.parse_args(argv)
    if args.rounds < 1:
        ap.error(f"--rounds must be >= 1, got {args.rounds}")
    bad = [p for p in args.flat_ratios if not 0 < p <= 1]
    if bad:
        ap.error(f"--flat-ratios must lie in (0, 1], got {bad[0]}")
    rev = subprocess.run(["git", "rev-parse", "--short", args.base], cwd=ROOT, text=True,
                         capture_output=True)
    if rev.returncode != 0:
        ap.error(f"--base {args.base!r} is not a revision of {ROOT}")
    base_rev = rev.stdout.strip()
    from tqdm import tqdm
    with tempfile.TemporaryDirectory(prefix="kernel_ab_") as tmp:
        base_tree = Path(tmp) / "base"
        subprocess.run(["git", "worktree", "add", "--detach", "-q", str(base_tree), base_rev],
                       cwd=ROOT, check=True)
        try:
            trees = {"base": (base_tree, Path(tmp) / "cache_base"),
                     "new": (ROOT, Path(tmp) / "cache_new")}
            rows = []
            with tqdm(total=2 * args.rounds, desc="kernel A/B", unit="process") as bar:
                for r in range(args.rounds):
                    got = {}
                    for name, (tree, cache) in trees.items():
                        got[name] = _run(tree, cache, args.flat_ratios, args.particle_steps)
                        bar.update(1)
                    for b, n in zip(got["base"], got["new"]):
                        rows.append((r + 1, b, n))
        finally:
            subprocess.run(["git", "worktree", "remove", "--force", str(base_tree)], cwd=ROOT,
                           check=False)
    lines = [f"Interleaved A/B: base {base_rev} vs this tree (dense environment bed, one core, "
             "best of 3 calls per process; ns per particle-step, lower is faster).", "",
             "| round | p | base ns | new ns | new / base speed | base particle-steps/s | "
             "new particle-steps/s | bit-identical |", "|---|---|---|---|---|---|---|---|"]
    identical = True
    for r, b, n in rows:
        same = b["fingerprint"] == n["fingerprint"]
        identical &= same
        lines.append(f"| {r} | {b['flat_ratio']:g} | {b['ns_per_particle_step']:.1f} | "
                     f"{n['ns_per_particle_step']:.1f} | "
                     f"{b['ns_per_particle_step'] / n['ns_per_particle_step']:.2f}x | "
                     f"{1e9 / b['ns_per_particle_step']:.3g} | "
                     f"{1e9 / n['ns_per_particle_step']:.3g} | {'yes' if same else 'NO'} |")
    text = "\n".join(lines) + "\n"
    print(text)
    if args.markdown:
        args.markdown.write_text(text)
    return 1 if (args.require_identical and not identical) else 0


if __name__ == "__main__":
    sys.exit(main())
