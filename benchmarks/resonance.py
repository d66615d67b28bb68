"""How much of the bed a resonant tray feels: resonance curves and the added-mass fraction.

    python benchmarks/resonance.py --png docs/plant_resonance.png     # about 2 minutes
    python benchmarks/resonance.py --quick                            # fewer points, ~1 min

Plant: the ``periodic`` scene (40 disks of 7.48 g = 0.30 kg, about 4 layers, periodic
0.1 m segment, paper contacts) with ``drive_model = "resonant"`` and the default tray
(m_t = 1.5 kg, f_n = 100 Hz, Q = 20, F0 = 15 N; ``vibrogym.scene``), drive angle 30 deg.
The bed is deposited and settled on the free tray, then:

Two beds of about 0.3 kg (20 % of m_t): 40 disks, and 60 ellipses p = 0.64 (the
duty scan only).

1. resonance curves (disks): the frequency is stepped upwards through 82-108 Hz at a low and a
   high duty; after each step the tray rings in for ``--transient`` s (4 ring-up times
   2 Q / omega_n) and the first-harmonic response is read over ``--periods`` whole drive
   periods.  The empty tray is the closed form of the driven damped oscillator
   (``vibrogym.drive_rules.oscillator_response``, checked against the kernel to 2e-5 in
   ``tests/test_resonant.py``); the rigid added-mass curve is the same closed form with
   m_t + m_bed;
2. the effective mass at the loaded (rigid) resonance frequency over a range of duties:
   from each period's amplitude A and lag delta the dynamic stiffness
   (F0 u / A) e^{i delta} = k - M_eff omega^2 + i c_eff omega gives the mass the tray feels
   M_eff and the damping c_eff (averaged over the periods as a complex number); the added
   mass fraction is kappa = (M_eff - m_t) / m_bed and the bed's damping c_eff - c.  The
   throw number is Gamma = A omega^2 sin(beta) / g (the tray's normal acceleration over g).

Printed: one row per point; the figure has the curves (left), kappa against Gamma
(middle) and the bed's damping against Gamma (right).
"""
from __future__ import annotations

import argparse
import cmath
import math
import time

import numpy as np

import vibrogym as vg
from vibrogym.drive_rules import oscillator_response

ANGLE_DEG = 30.0


BEDS = {   # name -> scene changes on the periodic scene; both beds weigh about 0.29-0.30 kg
    "disks": {},
    "ellipses p=0.64": {"flat_ratio": 0.64, "n_particles": 60},
}
# low-throw limit of a monolayer that rolls (disk, I = m r^2/2: 1/3) or rocks on its flat
# side (ellipse p: I / (I + m b^2)) without slipping: kappa = sin^2 beta + cos^2 beta * that
ROLL_FRACTION = {"disks": 1.0 / 3.0,
                 "ellipses p=0.64": (1 + 0.64 ** 2) / 4 / ((1 + 0.64 ** 2) / 4 + 0.64 ** 2)}


def plant(seed: int = 0, bed: str = "disks") -> vg.Simulation:
    """A periodic bed on the default resonant tray, settled."""
    scene = vg.load_scene("periodic").replace(drive_model="resonant", name="periodic-resonant",
                                              **BEDS[bed])
    sim = vg.Simulation(scene, seed=seed)
    sim.set_drive_resonant(0.0, scene.tray_natural_frequency, ANGLE_DEG, ramp_time=0.0)
    return sim


def collect(sim: vg.Simulation, frequency: float, n_periods: int) -> dict:
    """Advance until ``n_periods`` more whole periods are demodulated; their mean response."""
    sc = sim.scene
    force = sc.tray_force_gain * sim.duty
    w = 2.0 * math.pi * frequency
    start = sim.tray_state["periods"]
    seen = start
    dyn, amps, powers = [], [], []
    while seen < start + n_periods:
        sim.advance(0.25 / frequency)
        count = sim.tray_state["periods"]
        if count > seen:
            seen = count
            amps.append(sim.tray_amplitude)
            powers.append(sim.drive_power)
            dyn.append(force / sim.tray_amplitude * cmath.exp(1j * sim.tray_phase))
    d = complex(np.mean(dyn))
    m_eff = (sc.tray_stiffness - d.real) / w ** 2
    c_eff = d.imag / w
    amp = float(np.mean(amps))
    return {"frequency": frequency, "duty": sim.duty, "amplitude": amp,
            "amplitude_spread": float(np.std(amps)), "lag": cmath.phase(force / d) * -1.0,
            "power": float(np.mean(powers)), "m_eff": m_eff, "c_eff": c_eff,
            "throw": amp * w ** 2 * math.sin(math.radians(ANGLE_DEG)) / sc.gravity}


def sweep(duty: float, freqs, transient: float, n_periods: int, seed: int) -> list[dict]:
    sim = plant(seed)
    rows = []
    for f in freqs:
        sim.set_drive_resonant(duty, f, ANGLE_DEG)
        sim.advance(transient)
        rows.append(collect(sim, f, n_periods))
    return rows


def duty_scan(duties, frequency: float, transient: float, n_periods: int, seed: int,
              bed: str) -> list[dict]:
    sim = plant(seed, bed)
    rows = []
    for u in duties:
        sim.set_drive_resonant(u, frequency, ANGLE_DEG)
        sim.advance(transient)
        rows.append(collect(sim, frequency, n_periods))
    return rows


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--png", default=None, help="write the figure here")
    ap.add_argument("--quick", action="store_true", help="fewer frequencies and duties")
    ap.add_argument("--transient", type=float, default=0.25, help="ring-in per point (s)")
    ap.add_argument("--periods", type=int, default=16, help="periods averaged per point")
    ap.add_argument("--low-duty", type=float, default=0.03)
    ap.add_argument("--high-duty", type=float, default=0.5)
    ap.add_argument("--seed", type=int, default=0)
    args = ap.parse_args(argv)
    t0 = time.perf_counter()
    probe = plant(args.seed)
    sc = probe.scene
    m_t, k, c = sc.tray_mass, sc.tray_stiffness, sc.tray_damping
    m_bed = sc.n_particles * sc.particle_mass
    f_n = sc.tray_natural_frequency
    f_rigid = f_n * math.sqrt(m_t / (m_t + m_bed))
    print(f"tray m_t = {m_t} kg, f_n = {f_n} Hz, Q = {sc.tray_quality_factor}, F0 = "
          f"{sc.tray_force_gain} N; bed {sc.n_particles} disks, m_bed = {m_bed:.4f} kg "
          f"({m_bed / m_t:.1%} of m_t); rigid added-mass resonance f_n sqrt(m_t/(m_t+m_bed)) = "
          f"{f_rigid:.2f} Hz; dt = {probe.dt:.3g} s")
    freqs = np.arange(82.0, 108.1, 4.0 if args.quick else 2.0)
    duties = ([0.01, 0.05, 0.1, 0.2, 0.4] if args.quick else
              [0.01, 0.02, 0.04, 0.07, 0.1, 0.15, 0.2, 0.3, 0.45, 0.6, 0.8, 1.0])
    curves = {}
    for duty in (args.low_duty, args.high_duty):
        curves[duty] = sweep(duty, freqs, args.transient, args.periods, args.seed)
        print(f"\nsweep at duty {duty}:  f (Hz)  A (um)  lag (deg)  Gamma  kappa  P (W)")
        for r in curves[duty]:
            print(f"   {r['frequency']:7.1f} {1e6 * r['amplitude']:8.2f} {math.degrees(r['lag']):8.1f}"
                  f" {r['throw']:6.2f} {(r['m_eff'] - m_t) / m_bed:6.3f} {r['power']:8.4f}")
        rows = curves[duty]
        i = int(np.argmax([r["amplitude"] for r in rows]))
        lags = [r["lag"] for r in rows]
        f90 = float(np.interp(math.pi / 2, lags, freqs)) if lags[0] < math.pi / 2 < lags[-1] \
            else math.nan
        print(f"  peak amplitude at {rows[i]['frequency']:.0f} Hz ({1e6 * rows[i]['amplitude']:.1f} um); "
              f"90-deg crossing at {f90:.2f} Hz (rigid added mass: {f_rigid:.2f} Hz, empty {f_n:g} Hz)")
    scans = {}
    beta = math.radians(ANGLE_DEG)
    for bed in BEDS:
        bsc = plant(args.seed, bed).scene
        mb = bsc.n_particles * bsc.particle_mass
        limit = math.sin(beta) ** 2 + math.cos(beta) ** 2 * ROLL_FRACTION[bed]
        scans[bed] = (mb, duty_scan(duties, f_rigid, args.transient, args.periods, args.seed, bed))
        print(f"\nduty scan, {bed} ({bsc.n_particles}, m_bed = {mb:.4f} kg; monolayer "
              f"rolling limit kappa = {limit:.3f}) at {f_rigid:.2f} Hz:\n"
              "   duty  A (um)  Gamma  kappa  (c_eff - c)/c  P (W)")
        for r in scans[bed][1]:
            print(f"   {r['duty']:5.2f} {1e6 * r['amplitude']:8.2f} {r['throw']:6.2f} "
                  f"{(r['m_eff'] - m_t) / mb:6.3f} {(r['c_eff'] - c) / c:7.3f} {r['power']:8.4f}")
    print(f"\nwall time {time.perf_counter() - t0:.0f} s")
    if args.png:
        plot(args.png, sc, curves, scans, f_rigid, m_bed)
        print(f"wrote {args.png}")


def plot(path, sc, curves, scans, f_rigid, m_bed) -> None:
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    m_t, k, c, f0 = sc.tray_mass, sc.tray_stiffness, sc.tray_damping, sc.tray_force_gain
    fig, axes = plt.subplots(1, 3, figsize=(17, 5.2))
    ax = axes[0]
    fine = np.linspace(80, 110, 301)
    colours = {0: "tab:blue", 1: "tab:red"}
    # amplitude per unit duty (um): the closed forms are linear in u, one curve each
    empty = [oscillator_response(m_t, k, c, f0, f)[0] for f in fine]
    rigid = [oscillator_response(m_t + m_bed, k, c, f0, f)[0] for f in fine]
    ax.plot(fine, np.array(empty) * 1e6, color="k", lw=1, ls=":", label="empty tray (closed form)")
    ax.plot(fine, np.array(rigid) * 1e6, color="k", lw=1, ls="--",
            label="rigid added mass m_t + m_bed (closed form)")
    for j, (duty, rows) in enumerate(curves.items()):
        col = colours[j]
        scale = 1e6 / duty
        ax.plot([r["frequency"] for r in rows], [r["amplitude"] * scale for r in rows], "o-",
                color=col, ms=4, label=f"loaded (DEM), u = {duty:g}, "
                f"Gamma up to {max(r['throw'] for r in rows):.1f}")
    ax.set_xlabel("drive frequency f (Hz)")
    ax.set_ylabel("tray amplitude / duty (um)")
    ax.set_title(f"resonance, empty vs loaded (40 disks, {m_bed / m_t:.0%} of m_t)", fontsize=10)
    ax.legend(fontsize=7)
    ax = axes[1]
    for j, rows in enumerate(curves.values()):
        ax.plot([r["throw"] for r in rows], [(r["m_eff"] - m_t) / m_bed for r in rows], "o",
                color=colours[j], ms=3, alpha=0.6, label="frequency sweeps" if j == 0 else None)
    beta = math.radians(ANGLE_DEG)
    marks = {"disks": ("k", "s"), "ellipses p=0.64": ("tab:green", "^")}
    for bed, (mb, scan) in scans.items():
        col, mk = marks[bed]
        ax.plot([r["throw"] for r in scan], [(r["m_eff"] - m_t) / mb for r in scan], "-",
                color=col, marker=mk, ms=4, label=f"{bed}: duty scan at {f_rigid:.1f} Hz")
        ax.axhline(math.sin(beta) ** 2 + math.cos(beta) ** 2 * ROLL_FRACTION[bed], color=col,
                   lw=0.8, ls=":")
    ax.axhline(1.0, color="grey", lw=0.8, ls="--")
    ax.axvline(1.0, color="grey", lw=0.8, ls=":")
    ax.set_xlabel("throw number Gamma = A omega^2 sin(beta) / g")
    ax.set_ylabel("added mass fraction kappa = (M_eff - m_t) / m_bed")
    ax.set_title("bed mass the tray feels (dotted: monolayer rolling limit)", fontsize=10)
    ax.legend(fontsize=7)
    ax = axes[2]
    for bed, (mb, scan) in scans.items():
        col, mk = marks[bed]
        ax.plot([r["throw"] for r in scan], [(r["c_eff"] - c) / c for r in scan], "-",
                color=col, marker=mk, ms=4, label=bed)
    ax.legend(fontsize=7)
    ax.axvline(1.0, color="grey", lw=0.8, ls=":")
    ax.set_xlabel("throw number Gamma")
    ax.set_ylabel("bed damping (c_eff - c) / c")
    ax.set_title("damping the bed adds (first harmonic)", fontsize=10)
    fig.suptitle("Resonant tray (m_t 1.5 kg, f_n 100 Hz, Q 20, F0 15 N, beta 30 deg) under the "
                 "periodic bed; regenerate: python benchmarks/resonance.py --png "
                 "docs/plant_resonance.png", fontsize=9)
    fig.tight_layout()
    fig.savefig(path, dpi=120)


if __name__ == "__main__":
    main()
