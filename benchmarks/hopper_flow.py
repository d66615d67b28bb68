"""Choke-fed trough: steady mass flow against the estimate rho_bulk * h_g * L * V_m.

    python benchmarks/hopper_flow.py                  # feeder scene (paper stiffness), a few minutes
    python benchmarks/hopper_flow.py --soft           # contacts 100x softer (dt 10x larger), ~30 s
    python benchmarks/hopper_flow.py --gate-diameters 2 3 4 --json out.json
    python benchmarks/hopper_flow.py --head-diameters 0   # slots end at h_g (no head)
    python benchmarks/hopper_flow.py --plot docs/hopper_feeder.png   # + the flow pattern

The ``feeder`` scene (envs/feeder.toml: p = 0.81, hopper and gate h_g = 3 diameters at
the left end with material 2 diameters above the gate's edge, open right end, 0.2 m
trough) is driven at the paper's Fig. 5 drive
(a = 0.1 mm, f = 100 Hz, beta = 30 deg unless changed).  The trough starts empty and
fills from the hopper; the hopper is refilled from the discharged particles after
every window, so the supply never runs dry and the gate sets the flow.  After the
transient, ``vibrogym.plant.hopper.measure_choke_flow`` measures per window the
discharged mass flow, V_m (eq. 15) of the particles downstream of the gate, and the
bed's bulk density rho_bulk = M / (w H L) and mean height H (and the height just after
the gate).  Printed: the steady flow
(kg/s, mean +- standard error over the windows), the estimate rho_bulk h_g L V_m, their
ratio, the continuity value (M/w) V_m = rho_bulk H L V_m, and the count trend per window
(steady when within its standard error).
"""
from __future__ import annotations

import argparse
import sys
import time

import vibrogym as vg
from vibrogym.jsonout import json_text
from vibrogym.plant.hopper import measure_choke_flow


def run(gate_diameters: float, soft: bool, drive, transient: float, duration: float,
        n_windows: int, seed: int, head_diameters: float | None = None,
        plot: str | None = None) -> dict:
    scene = vg.load_scene("feeder")
    d = 2.0 * scene.major_radius
    if head_diameters is None:
        head_diameters = scene.hopper_head / d
    scene = scene.replace(gate_height=gate_diameters * d, hopper_head=head_diameters * d)
    if soft:
        scene = scene.replace(stiffness_pp=scene.stiffness_pp / 100,
                              stiffness_pw=scene.stiffness_pw / 100)
    t0 = time.perf_counter()
    sim = vg.Simulation(scene, seed=seed)
    sim.set_drive(*drive)
    res = measure_choke_flow(sim, transient=transient, duration=duration, n_windows=n_windows)
    if plot:
        from vibrogym.picture import save_flow_pattern
        save_flow_pattern(sim, plot, title=f"feeder, h_g = {gate_diameters:g} d, head "
                          f"{head_diameters:g} d, t = {sim.time:.1f} s (steady choke flow)")
    res.update(gate_diameters=gate_diameters, head_diameters=head_diameters, soft=soft, drive=list(drive), seed=seed,
               dt=sim.dt, wall_s=time.perf_counter() - t0, particle_mass=scene.particle_mass)
    return res


def report(res: dict) -> str:
    return (f"h_g = {res['gate_diameters']:g} d = {1e3 * res['gate_height']:.1f} mm, head "
            f"{res['head_diameters']:g} d"
            f"{' (soft)' if res['soft'] else ''}:\n"
            f"  steady flow  Q = {1e3 * res['flow_kg_s']:.1f} +- {1e3 * res['flow_stderr']:.1f} g/s"
            f"  (counts per {res['window_s']:.2g} s window: {res['counts']}, trend "
            f"{res['count_trend']:+.2f} +- {res['count_trend_stderr']:.2f} per window)\n"
            f"  V_m = {1e3 * res['conveying_velocity']:.1f} +- "
            f"{1e3 * res['conveying_velocity_stderr']:.1f} mm/s,  rho_bulk = "
            f"{res['rho_bulk']:.0f} +- {res['rho_bulk_stderr']:.0f} kg/m^3,  bed height H = "
            f"{1e3 * res['bed_height']:.1f} mm (just after the gate "
            f"{1e3 * res['exit_bed_height']:.1f} mm)\n"
            f"  estimate rho_bulk h_g L V_m = {1e3 * res['estimate_kg_s']:.1f} +- "
            f"{1e3 * res['estimate_stderr']:.1f} g/s,  ratio Q / estimate = {res['ratio']:.2f}\n"
            f"  continuity rho_bulk H L V_m = {1e3 * res['continuity_kg_s']:.1f} g/s,  "
            f"wall {res['wall_s']:.0f} s")


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--gate-diameters", type=float, nargs="+", default=[3.0],
                    help="gate heights h_g in particle diameters (default 3, the feeder scene)")
    ap.add_argument("--head-diameters", type=float, default=None,
                    help="hopper_head in particle diameters (default: the feeder scene's, 2; "
                         "0: the slots end at h_g)")
    ap.add_argument("--soft", action="store_true", help="contacts 100x softer (quick check)")
    ap.add_argument("--amplitude", type=float, default=1e-4, help="m (default 0.1 mm)")
    ap.add_argument("--frequency", type=float, default=100.0, help="Hz (default 100)")
    ap.add_argument("--angle", type=float, default=30.0, help="drive angle, deg (default 30)")
    ap.add_argument("--transient", type=float, default=3.0, help="s before measuring (default 3)")
    ap.add_argument("--duration", type=float, default=8.0, help="s measured (default 8)")
    ap.add_argument("--windows", type=int, default=8, help="windows of the duration (default 8)")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--json", help="write all results to this JSON file")
    ap.add_argument("--plot", help="flow-pattern PNG of the first gate height at the end")
    args = ap.parse_args(argv)
    drive = (args.amplitude, args.frequency, args.angle)
    results = []
    for g in args.gate_diameters:
        res = run(g, args.soft, drive, args.transient, args.duration, args.windows, args.seed,
                  args.head_diameters, plot=args.plot if not results else None)
        print(report(res), flush=True)
        results.append(res)
    if args.json:
        with open(args.json, "w", encoding="utf-8") as fh:
            fh.write(json_text(results, indent=1) + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
