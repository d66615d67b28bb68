"""Where each method breaks: the stability map of docs/stability.md (run by frontier.py).

Four studies, each classifying runs as *stable* (no guard trip, accurate), *inaccurate*
(no trip, but an accuracy bar missed) or *unstable* (``SimulationUnstable`` raised):

1. **Integrator: dt against stiffness and flat ratio.**  The periodic bed (40 paper
   particles) with flat ratio p in {1, 0.8, 0.64, 0.4, 0.2}, paper stiffness, softened
   100x and the ``fast`` preset, dt = m x that configuration's automatic dt for
   m = 0.5 ... 32 (the automatic dt of k/100 is capped by the friction rate, so its
   dt_fraction column is the real dt / contact duration).  Unstable: the guard
   trips while the bed is driven at a = 0.2 mm, f = 100 Hz, beta = 30 deg for 0.2 s.
   Inaccurate: the restitution a head-on pair impact realises at that dt is more than
   2 % off e_pp = 0.62 (an analytic target).
2. **Contact solver down to p = 0.1.**  Random overlapping pairs against the
   brute-force overlap of :mod:`vibrogym.studies.reference`: worst error / minor semi-axis,
   converged fraction, iterations (cold solve) and fallbacks.
3. **High amplitudes / frequencies** at the default dt of paper stiffness, the ``fast``
   preset, /100 and /1000, p = 0.64 bed, a = 0.02 ... 2 mm, f = 20 ... 300 Hz, 0.2 s.
   Inaccurate: the largest overlap exceeds 5 % of the minor semi-axis (linear
   contact laws assume small overlaps; the guard trips at 25 %).
4. **Unregularised Coulomb friction.**  A block (no rotation) resting on a 10 deg
   incline below its friction angle (14 deg), dt fixed at the default for
   gamma_t = 1e4 1/s, gamma_t swept 1e2 ... 1e9 1/s (1e9 ~ the sign function).  The
   regularised law predicts creep at g sin(alpha) / gamma_t; once gamma_t dt > 2 the
   explicit viscous branch overshoots and the friction force flips sign every step
   (chatter).  Recorded: the mean slip velocity, its step-to-step sign flips and the
   cost of the alternative (the automatic dt, which follows gamma_t).
"""
from __future__ import annotations

import math
import time
from pathlib import Path

import numpy as np

import vibrogym as vg
from vibrogym.contact_params import auto_dt, contact_duration
from vibrogym.dem import layout as L

E_TARGET = 0.62
RESTITUTION_BAR = 0.02
OVERLAP_BAR = 0.05
STABLE, INACCURATE, UNSTABLE = 0, 1, 2
LABELS = {STABLE: "stable", INACCURATE: "inaccurate", UNSTABLE: "unstable"}


def _fidelities(names):
    """Fidelity presets by label: "k/1" (paper), "k/100", "k/1000", "fast" (shipped)."""
    from vibrogym.fidelity import Fidelity, load_fidelity
    out = {}
    for name in names:
        out[name] = load_fidelity(name) if name == "fast" else \
            Fidelity(name, stiffness_scale=float(name.split("/")[1]))
    return out


def _bed(p: float, fidelity, n_particles: int = 40):
    sc = vg.load_scene("periodic").replace(flat_ratio=p, n_particles=n_particles)
    return fidelity.apply(sc)


def pair_restitution(scene, dt: float, v: float = 0.3) -> float:
    """Realised e of a head-on impact along the major axes (no gravity) at time step dt."""
    sc = scene.replace(n_particles=2, gravity=0.0, right_end="wall", left_wall=True,
                       trough_length=0.5, fill_width=0.1)
    sim = vg.Simulation(sc, seed=0, settle=False, dt=dt)
    r = sc.major_radius
    sim.place([[0.2, 0.05], [0.2 + 2 * r + 1e-4, 0.05]], angles=[0.0, 0.0],
              velocities=[[v, 0.0], [-v, 0.0]])
    sim.advance(max(0.002, 40 * dt))
    (u1, _), (u2, _) = sim.velocities
    return (u2 - u1) / (2 * v)


def _clone(settled, scene, dt):
    """A new simulation at time step dt starting from a settled pile's state."""
    sim = vg.Simulation(scene, seed=0, settle=False, dt=dt)
    sim.place(settled.positions, settled.angles, settled.velocities,
              settled.angular_velocities)
    return sim


def integrator_map(quick=False):
    flats = (1.0, 0.64) if quick else (1.0, 0.8, 0.64, 0.4, 0.2)
    fids = _fidelities(("k/100",) if quick else ("k/1", "k/100", "fast"))
    mults = (1.0, 32.0) if quick else (0.5, 1.0, 2.0, 3.0, 4.0, 6.0, 8.0, 12.0, 16.0, 20.0, 24.0,
                                        32.0)
    duration = 0.02 if quick else 0.2
    out = []
    for label, fid in fids.items():
        for p in flats:
            sc = _bed(p, fid, 12 if quick else 40)
            dt0 = auto_dt(sc)
            settled = vg.Simulation(sc, seed=0)
            for m in mults:
                dt = m * dt0
                status, err, e_real, t_wall = STABLE, "", math.nan, math.nan
                try:
                    sim = _clone(settled, sc, dt)
                    sim.set_drive(2e-4, 100.0, 30.0)
                    t0 = time.perf_counter()
                    sim.advance(duration)
                    t_wall = (time.perf_counter() - t0) / duration
                    e_real = pair_restitution(sc, dt)
                    if not abs(e_real - E_TARGET) <= RESTITUTION_BAR * E_TARGET:
                        status = INACCURATE
                except vg.SimulationUnstable as exc:
                    status, err = UNSTABLE, exc.reason
                out.append(dict(stiffness_scale=label, flat_ratio=p, dt_multiple=m, dt=dt,
                                dt_fraction=dt / contact_duration(sc), status=status,
                                restitution=e_real, reason=err, wall_per_sim_s=t_wall))
    return out


def solver_map(quick=False):
    from vibrogym.dem.geometry import ellipse_normal
    from vibrogym.studies.reference import brute_overlap, random_overlapping_pairs

    flats = (1.0, 0.2) if quick else (1.0, 0.8, 0.6, 0.4, 0.3, 0.2, 0.15, 0.1)
    n = 5 if quick else 120
    out = []
    for p in flats:
        errs, iters, conv, falls = [], [], 0, 0
        for ci, thi, ri, bi, cj, thj, rj, bj, _phi, _d in random_overlapping_pairs(
                n, seed=11, flat_ratio_range=(p, p)):
            dx, dy = cj[0] - ci[0], cj[1] - ci[1]
            phi, ovl, it, fb, ok = ellipse_normal(dx, dy, thi, ri, bi, thj, rj, bj, 0.0, False,
                                                  1e-6, 20)
            ref, _ = brute_overlap(ci, thi, ri, bi, cj, thj, rj, bj)
            errs.append(abs(ovl - ref) / min(bi, bj))
            iters.append(it)
            conv += bool(ok)
            falls += bool(fb)
        out.append(dict(flat_ratio=p, pairs=n, worst_error=float(max(errs)),
                        mean_error=float(np.mean(errs)), converged=conv / n,
                        mean_iterations=float(np.mean(iters)), max_iterations=int(max(iters)),
                        fallback_fraction=falls / n))
    return out


def drive_map(quick=False):
    fids = _fidelities(("k/100",) if quick else ("k/1", "fast", "k/100", "k/1000"))
    amps = (1e-4, 2e-3) if quick else (2e-5, 5e-5, 1e-4, 2e-4, 3e-4, 5e-4, 1e-3, 2e-3)
    freqs = (100.0,) if quick else (20.0, 40.0, 60.0, 80.0, 100.0, 120.0, 160.0, 200.0, 300.0)
    duration = 0.02 if quick else 0.2
    out = []
    for label, fid in fids.items():
        sc = _bed(0.64, fid, 12 if quick else 40)
        settled = vg.Simulation(sc, seed=0)
        for a in amps:
            for f in freqs:
                status, reason, ovl = STABLE, "", math.nan
                try:
                    sim = _clone(settled, sc, auto_dt(sc))
                    sim.world.diag[L.D_MAX_OVERLAP] = 0.0
                    sim.set_drive(a, f, 30.0)
                    sim.advance(duration)
                    ovl = float(sim.world.diag[L.D_MAX_OVERLAP])
                    if ovl > OVERLAP_BAR:
                        status = INACCURATE
                except vg.SimulationUnstable as exc:
                    status, reason = UNSTABLE, exc.reason
                gamma = a * (2 * math.pi * f) ** 2 * math.sin(math.radians(30.0)) / sc.gravity
                out.append(dict(stiffness_scale=label, amplitude=a, frequency=f,
                                throw_number=gamma, status=status, max_overlap=ovl,
                                reason=reason))
    return out


def friction_map(quick=False):
    gammas = (1e4, 1e9) if quick else tuple(10.0 ** k for k in np.arange(2.0, 9.01, 0.5))
    base = vg.load_scene("paper").replace(n_particles=1, rotation=False, trough_angle_deg=10.0,
                                          right_end="wall", trough_length=0.5, fill_width=0.1,
                                          restitution_pw=0.3)
    dt_fixed = auto_dt(base)
    alpha = math.radians(10.0)
    out = []
    for gt in gammas:
        sc = base.replace(tangential_damping=float(gt))
        creep = sc.gravity * math.sin(alpha) / gt
        for mode, dt in (("fixed dt", dt_fixed), ("auto dt", auto_dt(sc))):
            sim = vg.Simulation(sc, seed=0, settle=False, dt=dt)
            b = sc.minor_radius
            sink = sc.particle_mass * sc.gravity * math.cos(alpha) / sc.stiffness_pw
            sim.place([[0.3, b - sink]])
            status = STABLE
            try:
                sim.advance(max(0.01, 6.0 / gt))       # past the creep's transient 1/gamma_t
                n = 200 if quick else 2000
                v = np.empty(n)
                for k in range(n):
                    sim.step(1)
                    v[k] = sim.velocities[0, 0]
            except vg.SimulationUnstable:
                status = UNSTABLE
                v = np.full(1, math.nan)
            flips = float(np.mean(np.sign(v[1:]) != np.sign(v[:-1]))) if len(v) > 1 else math.nan
            mean_v = float(-np.mean(v))         # down-slope is -x
            if status == STABLE and (flips > 0.1 or abs(mean_v - creep) > 0.05 * creep):
                status = INACCURATE
            out.append(dict(tangential_damping=gt, mode=mode, dt=dt, rate_dt=gt * dt,
                            creep_theory=creep, creep_measured=mean_v, sign_flips=flips,
                            rms_slip=float(np.sqrt(np.mean(v ** 2))), status=status,
                            steps_per_sim_s=1.0 / dt))
    return out


# ---------------------------------------------------------------- output
def charts(res, path):
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.colors import ListedColormap

    cmap = ListedColormap(["#4caf50", "#ffb300", "#e53935"])
    fig, axes = plt.subplots(2, 2, figsize=(13, 10))

    ax = axes[0, 0]
    rows = res["integrator"]
    scales = list(dict.fromkeys(r["stiffness_scale"] for r in rows))
    flats = sorted({r["flat_ratio"] for r in rows}, reverse=True)
    mults = sorted({r["dt_multiple"] for r in rows})
    ylab = []
    grid = np.full((len(scales) * len(flats), len(mults)), np.nan)
    for i, (s, p) in enumerate([(s, p) for s in scales for p in flats]):
        ylab.append(f"{s}, p={p:g}")
        for r in rows:
            if r["stiffness_scale"] == s and r["flat_ratio"] == p:
                grid[i, mults.index(r["dt_multiple"])] = r["status"]
    ax.imshow(grid, cmap=cmap, vmin=0, vmax=2, aspect="auto")
    ax.set_xticks(range(len(mults)), [f"{m:g}" for m in mults])
    ax.set_yticks(range(len(ylab)), ylab)
    ax.set_xlabel("dt / automatic dt (k/1: 0.05 contact durations, k/100: 0.036 (friction cap), "
                  "fast: 0.2)", fontsize=8)
    ax.set_title("1. integrator: driven bed (a = 0.2 mm, 100 Hz) + pair restitution")

    ax = axes[0, 1]
    rows = res["solver"]
    ps = [r["flat_ratio"] for r in rows]
    ax.semilogy(ps, [max(r["worst_error"], 1e-9) for r in rows], "o-", label="worst overlap error / b")
    ax.semilogy(ps, [max(r["mean_error"], 1e-9) for r in rows], "s--", label="mean overlap error / b")
    ax.axhline(1e-3, c="tab:red", ls=":", label="accuracy bar 1e-3")
    ax2 = ax.twinx()
    ax2.plot(ps, [r["mean_iterations"] for r in rows], "^-", c="tab:green", label="iterations (cold)")
    ax2.set_ylabel("mean Newton iterations, cold start")
    ax.invert_xaxis()
    ax.set_xlabel("flat ratio p")
    ax.set_ylabel("overlap error vs brute force (minor semi-axes)")
    conv = min(r["converged"] for r in rows)
    ax.set_title(f"2. contact solver vs brute force (cold solves; converged >= {conv:.0%})")
    ax.legend(loc="upper left", fontsize=8)
    ax2.legend(loc="lower right", fontsize=8)

    ax = axes[1, 0]
    rows = res["drive"]
    markers = {"k/1": "o", "fast": "D", "k/100": "s", "k/1000": "^"}
    offs = {"k/1": 0.92, "fast": 0.97, "k/100": 1.03, "k/1000": 1.08}
    for r in rows:
        ax.scatter(r["frequency"] * offs[r["stiffness_scale"]], r["amplitude"] * 1e3,
                   c=[cmap(r["status"])], marker=markers[r["stiffness_scale"]], s=36,
                   edgecolors="k", linewidths=0.3)
    for s, mk in markers.items():
        ax.scatter([], [], c="w", edgecolors="k", marker=mk, label=s)
    from vibrogym.env.task import EnvConfig
    cfg = EnvConfig()
    (alo, ahi), (flo, fhi) = cfg.amplitude_range, cfg.frequency_range
    ax.add_patch(plt.Rectangle((flo, alo * 1e3), fhi - flo, (ahi - alo) * 1e3, fill=False,
                               ls="--", ec="k", label="env action range"))
    ff = np.linspace(15, 330, 100)
    for gam in (1.0, 4.0, 16.0):
        ax.plot(ff, gam * 9.81 / ((2 * np.pi * ff) ** 2 * 0.5) * 1e3, c="0.6", lw=0.8)
        ax.annotate(f"Gamma={gam:g}", (300, gam * 9.81 / ((2 * np.pi * 300) ** 2 * 0.5) * 1e3),
                    fontsize=7, color="0.4")
    ax.set_xscale("log")
    ax.set_yscale("log")
    ax.set_ylim(0.012, 3.0)
    ax.set_xlabel("frequency (Hz)")
    ax.set_ylabel("amplitude (mm)")
    ax.set_title(f"3. drive range at the default dt (inaccurate: overlap > {OVERLAP_BAR:.0%} b)")
    ax.legend(fontsize=8, loc="lower left")

    ax = axes[1, 1]
    rows = [r for r in res["friction"] if r["mode"] == "fixed dt"]
    auto = [r for r in res["friction"] if r["mode"] == "auto dt"]
    g = [r["tangential_damping"] for r in rows]
    ax.loglog(g, [r["creep_theory"] for r in rows], "k-", label="theory g sin(alpha)/gamma_t")
    ax.loglog(g, [max(abs(r["creep_measured"]), 1e-12) for r in rows], "o", c="tab:red",
              label="|mean slip|, dt fixed")
    ax.loglog(g, [max(r["rms_slip"], 1e-12) for r in rows], "x", c="tab:orange",
              label="rms slip (chatter), dt fixed")
    ax.loglog([r["tangential_damping"] for r in auto],
              [max(abs(r["creep_measured"]), 1e-12) for r in auto], "+", c="tab:blue", ms=10,
              label="|mean slip|, automatic dt")
    dt0 = rows[0]["dt"]
    ax.axvline(2.0 / dt0, c="tab:red", ls=":", label="gamma_t dt = 2")
    ax.set_xlabel("gamma_t (1/s)  (1e9 ~ unregularised sign(v))")
    ax.set_ylabel("slip velocity (m/s)")
    ax.set_title("4. Coulomb regularisation: block at rest on a 10 deg incline")
    ax.legend(fontsize=7)
    for a in axes.flat[:1]:
        for k, lab in LABELS.items():
            a.scatter([], [], c=[cmap(k)], marker="s", label=lab)
        a.legend(loc="upper left", fontsize=7, bbox_to_anchor=(1.0, 1.0))
    fig.tight_layout()
    fig.savefig(path, dpi=100)
    plt.close(fig)


def tables(res) -> str:
    L_ = ["#### 1. Integrator (largest dt multiple per class)", "",
          "| contacts | p | automatic dt (s) | stable & accurate up to | unstable from | e_pp at 1x / 4x / 8x |",
          "|---|---|---|---|---|---|"]
    rows = res["integrator"]
    for s in dict.fromkeys(r["stiffness_scale"] for r in rows):
        for p in sorted({r["flat_ratio"] for r in rows}, reverse=True):
            sel = sorted((r for r in rows if r["stiffness_scale"] == s and r["flat_ratio"] == p),
                         key=lambda r: r["dt_multiple"])
            good = [r["dt_multiple"] for r in sel if r["status"] == STABLE]
            bad = [r["dt_multiple"] for r in sel if r["status"] == UNSTABLE]
            e = {r["dt_multiple"]: r["restitution"] for r in sel}
            dt1 = next(r["dt"] for r in sel if r["dt_multiple"] == 1.0) if 1.0 in e else math.nan
            L_.append(f"| {s} | {p:g} | {dt1:.3g} | {max(good) if good else '–'}x | "
                      f"{min(bad) if bad else '> ' + str(sel[-1]['dt_multiple'])}x | "
                      + " / ".join(f"{e.get(m, math.nan):.3f}" for m in (1.0, 4.0, 8.0)) + " |")
    L_ += ["", "#### 2. Contact solver against brute force (cold solves, tol 1e-6 rad)", "",
           "| p | pairs | worst error / b | mean error / b | converged | mean / max iterations | fallback |",
           "|---|---|---|---|---|---|---|"]
    for r in res["solver"]:
        L_.append(f"| {r['flat_ratio']:g} | {r['pairs']} | {r['worst_error']:.1e} | "
                  f"{r['mean_error']:.1e} | {r['converged']:.0%} | {r['mean_iterations']:.1f} / "
                  f"{r['max_iterations']} | {r['fallback_fraction']:.0%} |")
    L_ += ["", "#### 3. Drive range (p = 0.64 bed, default dt)", "",
           "| contacts | stable | inaccurate (overlap > 5 % b) | unstable | largest overlap / b inside the env's action range |",
           "|---|---|---|---|---|"]
    from vibrogym.env.task import EnvConfig
    cfg = EnvConfig()
    (alo, ahi), (flo, fhi) = cfg.amplitude_range, cfg.frequency_range
    rows = res["drive"]
    for s in dict.fromkeys(r["stiffness_scale"] for r in rows):
        sel = [r for r in rows if r["stiffness_scale"] == s]
        inside = [r["max_overlap"] for r in sel if alo <= r["amplitude"] <= ahi
                  and flo <= r["frequency"] <= fhi and not math.isnan(r["max_overlap"])]
        cnt = [sum(r["status"] == k for r in sel) for k in (STABLE, INACCURATE, UNSTABLE)]
        first_bad = sorted((r for r in sel if r["status"] != STABLE),
                           key=lambda r: r["throw_number"])
        worst_txt = f"{max(inside):.3f}" if inside else "–"
        fb = (f" (first non-stable at Gamma = {first_bad[0]['throw_number']:.1f}: "
              f"a = {first_bad[0]['amplitude'] * 1e3:g} mm, f = {first_bad[0]['frequency']:g} Hz)"
              if first_bad else "")
        L_.append(f"| {s} | {cnt[0]} | {cnt[1]} | {cnt[2]} | {worst_txt}{fb} |")
    L_ += ["", "#### 4. Coulomb regularisation (block on a 10 deg incline, mu = 0.25)", "",
           "| gamma_t (1/s) | dt (s) | gamma_t dt | creep theory (m/s) | mean slip, fixed dt | sign flips | class | automatic dt (s) | mean slip, automatic dt |",
           "|---|---|---|---|---|---|---|---|---|"]
    fr = res["friction"]
    for r in (x for x in fr if x["mode"] == "fixed dt"):
        a = next(x for x in fr if x["mode"] == "auto dt"
                 and x["tangential_damping"] == r["tangential_damping"])
        L_.append(f"| {r['tangential_damping']:.3g} | {r['dt']:.3g} | {r['rate_dt']:.3g} | "
                  f"{r['creep_theory']:.3g} | {r['creep_measured']:.3g} | {r['sign_flips']:.0%} | "
                  f"{LABELS[r['status']]} | {a['dt']:.3g} | {a['creep_measured']:.3g} |")
    return "\n".join(L_)


def run(args) -> dict:
    import json
    from vibrogym.studies.docs_blocks import replace_block

    quick = args.quick
    res = {}
    for name, fn in (("integrator", integrator_map), ("solver", solver_map),
                     ("drive", drive_map), ("friction", friction_map)):
        t0 = time.perf_counter()
        res[name] = fn(quick)
        print(f"stability: {name} map in {time.perf_counter() - t0:.0f} s")
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    charts(res, out / "stability.png")
    text = tables(res)
    replace_block(out / "stability.md", "stability", text)
    (out / "stability.json").write_text(json.dumps(res, indent=1, default=float))
    print(text)
    return res
