"""Tables and the multistability figure of docs/theory.md (single block: theory vs DEM).

    python benchmarks/theory_report.py compare                 # comparison table
    python benchmarks/theory_report.py compare --group sensitive
    python benchmarks/theory_report.py map --png docs/theory_multistability.png   # ~5.5 min
    python benchmarks/theory_report.py chaotic

The model and the DEM runner are in ``vibrogym/theory/model.py``.
"""
import math

import numpy as np

from vibrogym.theory import (COMPARISON_POINTS, SENSITIVE_POINTS, bouncing_orbit,
                             conveying_velocity, default_starts, dem_conveying_velocity,
                             multistability_scan, throw_number)


def compare_table(points, **dem):
    rows = ["| regime | a (mm) | f (Hz) | beta (deg) | mu | e | alpha (deg) | Gamma | V_m theory (mm/s)"
            " | V_m DEM (mm/s) | error |", "|" + "---|" * 11]
    for label, pts in points.items():
        for a, f, b, mu, e, al in pts:
            th = conveying_velocity(a, f, b, mu, e, al)
            v, se = dem_conveying_velocity(a, f, b, mu, e, al, **dem)
            rows.append(f"| {th.regime} | {a * 1e3:.4g} | {f:g} | {b:g} | {mu:g} | {e:g} | {al:g} | "
                        f"{th.throw_number:.3f} | {th.velocity * 1e3:.3f} | {v * 1e3:.3f} +- "
                        f"{se * 1e3:.3f} | {(v - th.velocity) / th.velocity * 100:+.2f} % |")
    return "\n".join(rows)


def multistability_map(amplitudes, frequency=100.0, angle_deg=30.0, mu=0.25, restitution=0.3, png=None):
    rows = ["| a (mm) | Gamma | theory orbits V_m (mm/s) | starts converged | DEM from rest (mm/s)"
            " | DEM on bouncing orbit (mm/s) |", "|" + "---|" * 6]
    data = []
    for a in amplitudes:
        ms = multistability_scan(a, frequency, angle_deg, mu, restitution)
        rest = dem_conveying_velocity(a, frequency, angle_deg, mu, restitution)[0]
        orb = bouncing_orbit(a, frequency, angle_deg, mu, restitution)
        kick = (dem_conveying_velocity(a, frequency, angle_deg, mu, restitution,
                                       launch=(orb.launch_phase, 0.0, orb.launch_velocity))[0]
                if orb else math.nan)
        data.append((a, ms, rest, kick, orb))
        rows.append(f"| {a * 1e3:.4f} | {ms.throw_number:.3f} | "
                    f"{', '.join(f'{o * 1e3:.2f}' for o in ms.orbits) or '-'} | "
                    f"{int(ms.converged.sum())}/{len(ms.converged)} | {rest * 1e3:.2f} | "
                    f"{kick * 1e3:.2f} |")
    if png:
        import matplotlib
        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
        fig, ax = plt.subplots(figsize=(9, 5.2))
        for i, (a, ms, rest, kick, orb) in enumerate(data):
            x = np.full(len(ms.velocities), a * 1e3)
            c = ms.converged
            ax.plot(x[c], ms.velocities[c] * 1e3, "k.", ms=4,
                    label="theory, periodic (12 starts)" if i == 0 else None)
            ax.plot(x[~c], ms.velocities[~c] * 1e3, "x", color="0.6", ms=4,
                    label="theory, not periodic in 100 T" if i == 0 else None)
        amp = np.array([d[0] for d in data]) * 1e3
        ax.plot(amp, [d[2] * 1e3 for d in data], "r-o", ms=3, lw=1, label="DEM, block settled at rest")
        ax.plot(amp, [d[3] * 1e3 for d in data], "b-s", ms=3, lw=1,
                label="DEM, launched on the bouncing orbit")
        ax.plot(amp, [d[4].velocity * 1e3 if d[4] else math.nan for d in data], "c--", lw=1,
                label="closed-form bouncing orbit")
        ax.set_xlabel("amplitude a (mm)")
        ax.set_ylabel("V_m (mm/s)")
        ax.set_title(f"one block, f = {frequency:g} Hz, beta = {angle_deg:g} deg, mu = {mu:g}, "
                     f"e = {restitution:g}")
        g_of_a = throw_number(1.0, frequency, angle_deg)
        top = ax.secondary_xaxis("top", functions=(lambda x: x * 1e-3 * g_of_a,
                                                   lambda g: g / g_of_a * 1e3))
        top.set_xlabel("throw number Gamma")
        ax.grid(alpha=0.3)
        ax.legend(fontsize=8, loc="upper left")
        fig.tight_layout()
        fig.savefig(png, dpi=120)
    return "\n".join(rows)


def chaotic_table(restitutions=(0.76, 0.9), a=1e-4, f=100.0, beta=30.0, mu=0.25):
    rows = ["| e | theory V_m over 100 T, 12 starts (mm/s) | theory over 1000 T, 4 starts | "
            "DEM 1 s, seeds 0-2 | DEM 5 s, seeds 0-2 |", "|" + "---|" * 5]
    for e in restitutions:
        s100 = multistability_scan(a, f, beta, mu, e).velocities * 1e3
        s1000 = multistability_scan(a, f, beta, mu, e, periods_average=1000,
                                    starts=default_starts(a, f)[4:8]).velocities * 1e3
        d1 = [dem_conveying_velocity(a, f, beta, mu, e, seed=s) for s in range(3)]
        d5 = [dem_conveying_velocity(a, f, beta, mu, e, seed=s, duration=5.0) for s in range(3)]
        rows.append(f"| {e:g} | {s100.min():.1f} - {s100.max():.1f} | "
                    f"{', '.join(f'{v:.1f}' for v in s1000)} | "
                    f"{', '.join(f'{v * 1e3:.1f}+-{s * 1e3:.1f}' for v, s in d1)} | "
                    f"{', '.join(f'{v * 1e3:.1f}+-{s * 1e3:.1f}' for v, s in d5)} |")
    return "\n".join(rows)


def main(argv=None):
    """``python benchmarks/theory_report.py {compare,map,chaotic}``: the tables of docs/theory.md."""
    import argparse
    ap = argparse.ArgumentParser(prog="benchmarks/theory_report.py", description=main.__doc__)
    ap.add_argument("what", choices=("compare", "map", "chaotic"))
    ap.add_argument("--png", default=None, help="map: also write this figure")
    ap.add_argument("--amin", type=float, default=4e-5)
    ap.add_argument("--amax", type=float, default=1.2e-4)
    ap.add_argument("--n", type=int, default=81)
    ap.add_argument("--group", choices=("comparison", "sensitive"), default="comparison",
                    help="compare: the comparison points or the sensitive Gamma 1.6-1.8 points")
    ap.add_argument("--set", action="append", default=[], metavar="KEY=VALUE",
                    help="compare: DEM scene override, e.g. --set tangential_damping=1e4")
    args = ap.parse_args(argv)
    if args.what == "compare":
        dem = {}
        for item in args.set:
            key, _, val = item.partition("=")
            try:
                dem[key] = float(val)
            except ValueError:
                dem[key] = val
        points = COMPARISON_POINTS if args.group == "comparison" else SENSITIVE_POINTS
        print(compare_table(points, **dem))
    elif args.what == "map":
        print(multistability_map(np.linspace(args.amin, args.amax, args.n), png=args.png))
    else:
        print(chaotic_table())


if __name__ == "__main__":
    main()
