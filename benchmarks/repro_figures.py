"""Figures and CSV helpers of the paper reproduction (``benchmarks/reproduce_paper.py``).

Owns the drawing of Figs. 5-7 and V_m against the drive angle from the sweep CSVs
(throw-number axes, hopping shading, theory overlay) and Fig. 5's flow-pattern run.
"""
from __future__ import annotations

import csv
import math
import sys
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
if str(ROOT) not in sys.path:
    sys.path.insert(0, str(ROOT))

from vibrogym.studies import sweep  # noqa: E402
from vibrogym.theory import throw_number  # noqa: E402

G = 9.81
F0 = 100.0            # Hz, T = 0.01 s
BETA0 = 30.0          # deg, drive angle of Figs. 6 and 7


def write_csv(path: Path, rows: list[dict]) -> None:
    with open(path, "w", newline="") as fh:
        w = csv.DictWriter(fh, fieldnames=list(rows[0]))
        w.writeheader()
        for r in rows:
            w.writerow({k: repr(v) if isinstance(v, float) else v for k, v in r.items()})


def read_csv(path: Path) -> list[dict]:
    with open(path, newline="") as fh:
        rows = list(csv.DictReader(fh))
    out = []
    for r in rows:
        d = {}
        for k, v in r.items():
            try:
                d[k] = float(v)
            except ValueError:
                d[k] = v
        out.append(d)
    return out


def ok_rows(path: Path) -> list[dict]:
    if not path.exists():
        return []
    last = {}
    for r in sweep.read_results(path):          # the last row of a key wins
        last[sweep.row_key(r)] = r
    return [r for r in last.values() if r["status"] == "ok"]


def aggregate(rows: list[dict], by: tuple, x: str, y: str = "conveying_velocity") -> dict:
    """{group: (x values, mean, std over seeds, n)} with x sorted."""
    groups: dict = {}
    for r in rows:
        groups.setdefault(tuple(r[k] for k in by), {}).setdefault(r[x], []).append(r[y])
    out = {}
    for g, d in groups.items():
        xs = np.array(sorted(d))
        vals = [np.asarray(d[v], float) for v in xs]
        out[g] = (xs, np.array([v.mean() for v in vals]),
                  np.array([v.std(ddof=1) if len(v) > 1 else 0.0 for v in vals]),
                  np.array([len(v) for v in vals]))
    return out


def _a_at_gamma(gamma: float, f: float, beta: float = BETA0) -> float:
    w = 2 * math.pi * f
    return gamma * G / (w * w * math.sin(math.radians(beta)))


def _gamma_axis(ax, f: float, beta: float = BETA0):
    w2s = (2 * math.pi * f) ** 2 * math.sin(math.radians(beta)) / G
    sec = ax.secondary_xaxis("top", functions=(lambda a_mm: a_mm * 1e-3 * w2s,
                                               lambda g: g / w2s * 1e3))
    sec.set_xlabel(f"throw number Γ = a ω² sin β / g  (T = {1 / f:g} s, β = {beta:g}°)",
                   fontsize=8)
    return sec


def _shade_hop(ax, f: float, beta: float = BETA0, label=True):
    a1 = _a_at_gamma(1.0, f, beta) * 1e3
    ax.axvspan(a1, 1e3, color="0.85", zorder=0,
               label="hopping (Γ > 1)" if label else None)
    ax.axvline(a1, color="0.5", lw=0.8, ls=":")


def fig5(out: Path, b: dict) -> list[dict]:
    """Flow patterns at beta = 20 and 45 deg after the same drive time (for each flat ratio
    of ``b["fig5_flats"]``), the same pile with the vessel at rest as the reference, and a
    GIF of p = 1, beta = 20 deg."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.animation import PillowWriter

    import vibrogym as vg
    from vibrogym.picture import draw_scene, save_flow_pattern

    angles = (20.0, 45.0)
    flats = b["fig5_flats"]
    n, every = b["fig5_frames"], b["fig5_every"]
    fig, axes = plt.subplots(len(angles) * len(flats), 1,
                             figsize=(11, 2.3 * len(angles) * len(flats)))
    axes = np.atleast_1d(axes)
    rows = []
    k = 0
    for p in flats:
        scene = vg.load_scene("paper").replace(flat_ratio=p)
        for beta in angles:
            sim = vg.Simulation(scene, seed=0)
            sim.set_drive(1e-4, F0, beta)
            x0 = sim.unwrapped_x.copy()
            t0 = sim.time
            gif = None
            if k == 0:
                gfig, gax = plt.subplots(figsize=(7, 2.4))
                gif = PillowWriter(fps=8)
                gif.setup(gfig, out / "repro_fig5.gif", dpi=55)
            for i in range(n):
                sim.advance(every)
                if gif is not None:
                    gax.clear()
                    draw_scene(sim, gax, color_by="none",
                               title=f"paper scene, p = {p:g}, a = 0.1 mm, T = 0.01 s, "
                                     f"β = {beta:g}°, t = {sim.time - t0:.2f} s")
                    gax.set_xlim(-5, 500)
                    gax.set_ylim(-5, 110)
                    gif.grab_frame()
            if gif is not None:
                gif.finish()
                plt.close(gfig)
            t = sim.time - t0
            act = sim.active
            dist = float(np.mean(sim.unwrapped_x[act] - x0[act]))
            st = sim.stats()
            rows.append(dict(flat_ratio=p, angle_deg=beta, amplitude=1e-4, drive_time=t,
                             mean_displacement=dist, centroid_x=st.centroid_x,
                             spread_x=st.spread_x,
                             front_x=float(sim.positions[act, 0].max() - sim.vessel[0]),
                             n_discharged=sim.n_discharged,
                             throw_number=throw_number(1e-4, F0, beta)))
            title = (f"p = {p:g}, β = {beta:g}° (Γ = {rows[-1]['throw_number']:.2f}), "
                     f"t = {t:.2f} s of drive: mean displacement {dist * 1e3:.1f} mm")
            save_flow_pattern(sim, out / f"repro_fig5_p{p:g}_beta{beta:g}.png", title=title)
            draw_scene(sim, axes[k], title=title)
            k += 1
        # reference: the same pile and time with the vessel at rest (the pile's own collapse)
        sim = vg.Simulation(scene, seed=0)
        x0 = sim.unwrapped_x.copy()
        sim.advance(n * every)
        act = sim.active
        st = sim.stats()
        rows.append(dict(flat_ratio=p, angle_deg=0.0, amplitude=0.0, drive_time=n * every,
                         mean_displacement=float(np.mean(sim.unwrapped_x[act] - x0[act])),
                         centroid_x=st.centroid_x, spread_x=st.spread_x,
                         front_x=float(sim.positions[act, 0].max() - sim.vessel[0]),
                         n_discharged=sim.n_discharged, throw_number=0.0))
    x_hi = max(r["front_x"] for r in rows) * 1e3 + 15.0
    for ax in axes:
        ax.set_xlim(-5, x_hi)
    fig.tight_layout()
    fig.savefig(out / "repro_fig5.png", dpi=110)
    plt.close(fig)
    write_csv(out / "repro_fig5.csv", rows)
    return rows


def fig6(out: Path, theory: list[dict]) -> dict:
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    th = sorted((r["amplitude"], r["conveying_velocity"]) for r in theory
                if r["series"] == "amplitude" and abs(r["frequency"] - F0) < 1e-9)
    fig, axes = plt.subplots(1, 2, figsize=(12, 4.6))
    res = {}
    for ax, scene, label in zip(axes, ("paper", "periodic"),
                                ("paper pile (105 particles at the left wall)",
                                 "periodic bed (40 particles, 10 diameters)")):
        agg = aggregate(ok_rows(out / f"repro_fig6_{scene}.csv"), ("flat_ratio",), "amplitude")
        res[scene] = agg
        _shade_hop(ax, F0)
        for (p,), (xs, m, s, n) in sorted(agg.items(), reverse=True):
            ax.errorbar(xs * 1e3, m * 1e3, yerr=s * 1e3, marker="o", ms=4, capsize=3,
                        label=f"DEM p = {p:g} (n = {n.max()} seeds)")
        if th:
            ax.plot([a * 1e3 for a, _ in th], [v * 1e3 for _, v in th], "k--", lw=1,
                    label="single-particle theory (μ = 0.25, e = 0.76)")
        ax.set_xlim(-0.005, 0.21)
        ax.set_xlabel("amplitude a (mm)")
        ax.set_ylabel("conveying velocity V_m (mm/s)")
        ax.set_title(f"{label}\nT = 0.01 s, β = {BETA0:g}°; mean ± std over seeds", fontsize=9)
        _gamma_axis(ax, F0)
        ax.legend(fontsize=7, loc="upper left")
    fig.tight_layout()
    fig.savefig(out / "repro_fig6.png", dpi=120)
    plt.close(fig)
    return res


def fig7(out: Path, theory: list[dict]) -> dict:
    """V_m(a) for several T at p = 1: paper pile (top) and periodic bed (bottom)."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(2, 2, figsize=(12, 8.4))
    res = {}
    for row, scene in enumerate(("paper", "periodic")):
        rows = [r for r in ok_rows(out / f"repro_fig6_{scene}.csv")
                if r["flat_ratio"] == 1.0 and r["amplitude"] > 0]
        rows += ok_rows(out / ("repro_fig7.csv" if scene == "paper" else "repro_fig7_periodic.csv"))
        agg = aggregate(rows, ("period",), "amplitude")
        res[scene] = agg
        ax_a, ax_g = axes[row]
        for (T,), (xs, m, s, n) in sorted(agg.items()):
            f = 1.0 / T
            line = ax_a.errorbar(xs * 1e3, m * 1e3, yerr=s * 1e3, marker="o", ms=4, capsize=3,
                                 label=f"DEM T = {T:g} s (n = {n.max()})")
            c = line[0].get_color()
            ax_a.axvline(_a_at_gamma(1.0, f) * 1e3, color=c, ls=":", lw=1)
            g = np.array([throw_number(a, f, BETA0) for a in xs])
            ax_g.errorbar(g, m * 1e3, yerr=s * 1e3, marker="o", ms=4, capsize=3, color=c,
                          label=f"DEM T = {T:g} s")
            th = sorted((r["amplitude"], r["conveying_velocity"]) for r in theory
                        if r["series"] == "amplitude" and abs(r["frequency"] - f) < 1e-6 * f)
            if th:
                ax_a.plot([a * 1e3 for a, _ in th], [v * 1e3 for _, v in th], "--", color=c,
                          lw=0.8)
                ax_g.plot([throw_number(a, f, BETA0) for a, _ in th],
                          [v * 1e3 for _, v in th], "--", color=c, lw=0.8)
        ax_a.set_xlabel("amplitude a (mm)   (dotted: a at Γ = 1 for each T)")
        ax_g.set_xlabel("throw number Γ = a ω² sin β / g")
        ax_g.axvspan(1.0, 10, color="0.85", zorder=0, label="hopping (Γ > 1)")
        g_max = max((throw_number(r["amplitude"], r["frequency"], BETA0) for r in rows),
                    default=3.0)
        ax_g.set_xlim(0, 1.05 * max(g_max, 1.5))
        name = "paper pile" if scene == "paper" else "periodic bed (40 particles)"
        ax_a.set_title(f"{name}, p = 1, β = 30°; mean ± std over seeds; dashed: "
                       "single-particle theory", fontsize=9)
        ax_g.set_title(f"{name}: the same against the throw number", fontsize=9)
        for ax in (ax_a, ax_g):
            ax.set_ylabel("V_m (mm/s)")
            ax.legend(fontsize=7, loc="upper left")
    fig.tight_layout()
    fig.savefig(out / "repro_fig7.png", dpi=110)
    plt.close(fig)
    return res


def fig_beta(out: Path, theory: list[dict]) -> dict:
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    rows = ok_rows(out / "repro_beta.csv") + ok_rows(out / "repro_beta_p064.csv")
    agg = aggregate(rows, ("flat_ratio",), "angle_deg")
    fig, ax = plt.subplots(figsize=(7.5, 4.6))
    w2 = (2 * math.pi * F0) ** 2 * 1e-4 / G
    b1 = math.degrees(math.asin(min(1.0, 1.0 / w2)))
    ax.axvspan(b1, 90, color="0.85", zorder=0, label="hopping (Γ > 1)")
    for (p,), (xs, m, s, n) in sorted(agg.items(), reverse=True):
        ax.errorbar(xs, m * 1e3, yerr=s * 1e3, marker="o", ms=4, capsize=3,
                    label=f"DEM paper pile, p = {p:g} (n = {n.max()} seeds)")
    th = sorted((r["angle_deg"], r["conveying_velocity"]) for r in theory
                if r["series"] == "angle")
    if th:
        ax.plot([t for t, _ in th], [v * 1e3 for _, v in th], "k--", lw=1,
                label="single-particle theory (μ = 0.25, e = 0.76)")
    ax.set_xlim(5, 65)
    ax.set_xlabel("drive angle β (deg)")
    ax.set_ylabel("V_m (mm/s)")
    sec = ax.secondary_xaxis("top", functions=(
        lambda bt: w2 * np.sin(np.radians(bt)),
        lambda g: np.degrees(np.arcsin(np.clip(g / w2, -1, 1)))))
    sec.set_xlabel("throw number Γ (a = 0.1 mm, T = 0.01 s)", fontsize=8)
    ax.set_title("V_m against drive angle, a = 0.1 mm, T = 0.01 s; mean ± std over seeds",
                 fontsize=9)
    ax.legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(out / "repro_beta.png", dpi=120)
    plt.close(fig)
    return agg
