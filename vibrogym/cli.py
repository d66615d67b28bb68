"""Command-line interface: ``vibrogym run | bench | sweep | evaluate ...`` (also ``python -m vibrogym``).

This module owns argument parsing, ``vibrogym run`` and its human-readable and ``--json``
reports; the bench, sweep and evaluate commands are :mod:`vibrogym.cli_commands`, and the
pieces all share (``--set key=value`` overrides, output checks, exit codes)
:mod:`vibrogym.cli_common`.  Exit codes:

* 0 -- success;
* 2 -- bad input (argparse usage errors, an invalid or unknown scene field, an
  unknown scene, a non-positive frequency, ...), reported as ``error: ...`` on
  stderr before any simulation starts;
* 3 -- the simulation became unstable (:class:`vibrogym.SimulationUnstable`);
* 4 -- the result was computed and printed, but an output file (``--plot``,
  ``--markdown``, ``--chart``) could not be written.

Output files are checked before any work (:func:`check_output`: an existing parent
directory, not a directory, writable; plots end in one of :data:`PLOT_SUFFIXES`), and
results are printed before optional files are written, so a failing plot never loses a
computed V_m.

Example::

    vibrogym run --scene paper --amplitude 1e-4 --frequency 100 --angle 30 \\
        --duration 2 --settle 0.5 --set flat_ratio=0.81 --json --plot flow.png
"""
from __future__ import annotations

import argparse
import math
import sys
import time
import warnings


from . import __version__
from .errors import SimulationUnstable
from .jsonout import json_text
from .cli_commands import cmd_bench, cmd_evaluate, cmd_sweep
from .cli_common import (EXIT_OK, EXIT_OUTPUT, EXIT_UNSTABLE, EXIT_USAGE,  # noqa: F401
                         PLOT_SUFFIXES, check_output, parse_overrides, write_outputs)
from .validation import integer, invalid, number

__all__ = ["main", "build_parser", "parse_overrides", "check_output", "PLOT_SUFFIXES"]

# ------------------------------------------------------------------ parsing
def build_parser() -> argparse.ArgumentParser:
    """The argument parser of the ``vibrogym`` command."""
    parser = argparse.ArgumentParser(
        prog="vibrogym",
        description="2D DEM of elliptic particles on a vibratory conveyor.")
    parser.add_argument("--version", action="version", version=f"vibrogym {__version__}")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")
    sub.required = True

    run = sub.add_parser(
        "run", help="simulate one drive setting and measure the conveying velocity V_m",
        description="Build and settle the pile of a scene, switch the drive on, let it run "
                    "--settle seconds, then measure the conveying velocity V_m (eq. 15) over "
                    "--duration seconds.")
    run.add_argument("--scene", default="paper",
                     help="shipped scene name or path to a TOML file (default: paper)")
    run.add_argument("--amplitude", type=float, default=1e-4,
                     help="vibration amplitude A in m (default: 1e-4)")
    freq = run.add_mutually_exclusive_group()
    freq.add_argument("--frequency", type=float, default=None,
                      help="vibration frequency f in Hz (default: 100)")
    freq.add_argument("--period", type=float, default=None,
                      help="vibration period T = 1/f in s (instead of --frequency)")
    run.add_argument("--angle", type=float, default=30.0,
                     help="drive angle beta to the floor in degrees (default: 30)")
    run.add_argument("--duration", type=float, default=2.0,
                     help="measuring window in simulated s (default: 2)")
    run.add_argument("--fidelity", default="paper",
                     help="numerical preset applied to the scene: paper (the reference, "
                          "default) or fast (see docs/speed_accuracy.md), or a TOML path")
    run.add_argument("--settle", type=float, default=0.5,
                     help="simulated s of driving before measuring (default: 0.5)")
    run.add_argument("--seed", type=int, default=0, help="random seed of the pile (default: 0)")
    run.add_argument("--seeds", type=int, default=1, metavar="N",
                     help="measure N piles (seeds --seed ... --seed+N-1) in one batched run and "
                          "report their mean +- the standard error over seeds, the error bar "
                          "that covers reruns with other seeds (default: 1, a single run, "
                          "whose +- covers only its own pile; docs/uncertainty.md)")
    run.add_argument("--set", dest="overrides", action="append", default=[],
                     metavar="KEY=VALUE",
                     help="override a scene field (TOML value), repeatable, "
                          "e.g. --set flat_ratio=0.81 --set normal_model=hertz")
    run.add_argument("--json", action="store_true", help="print one JSON object")
    run.add_argument("--plot", metavar="FILE", default=None,
                     help="write the final flow pattern to this file (.png, .svg or .pdf), "
                          "after the result is printed")
    run.add_argument("--progress", action="store_true", help="show progress bars on stderr")
    run.set_defaults(func=_cmd_run)

    bench = sub.add_parser(
        "bench", help="measure kernel speed (particle-steps/s) and compile time",
        description="Speed benchmark of the DEM kernels on a periodic bed at the paper's "
                    "contact parameters; see vibrogym/studies/bench.py.")
    bench.add_argument("--quick", action="store_true",
                       help="n in {105, 420}, p in {1, 0.64}, B in {1, 2}, no compile probe")
    bench.add_argument("--markdown", metavar="MD", default=None,
                       help="write the result table (markdown) to this file")
    bench.add_argument("--chart", metavar="FILE", default=None,
                       help="write the particle-steps/s against n chart to this file "
                            "(.png, .svg or .pdf)")
    bench.add_argument("--json", action="store_true", help="print the raw result as JSON")
    bench.set_defaults(func=cmd_bench)

    sweep = sub.add_parser(
        "sweep", help="run a grid of drive settings, shapes and seeds in parallel into a CSV",
        description="Grid over amplitude x frequency (or period) x drive angle x flat ratio x "
                    "seed on one scene. Each point builds the pile, drives it --settle s and "
                    "measures V_m over --duration s; rows are appended to --out as points "
                    "finish, and a rerun skips the points already there. Runs on a local Dask "
                    "cluster (--workers, default all cores) or joins one (--address). Values: "
                    "a number, a comma list, or START:STOP:N (N evenly spaced, ends included; "
                    "START:STOP:N:log for log spacing). See docs/sweep.md.")
    sweep.add_argument("--scene", default="paper",
                       help="shipped scene name or path to a TOML file (default: paper)")
    sweep.add_argument("--amplitude", default="1e-4",
                       help="amplitudes in m, e.g. 2e-5:3e-4:8 (default: 1e-4)")
    sfreq = sweep.add_mutually_exclusive_group()
    sfreq.add_argument("--frequency", default=None, help="frequencies in Hz (default: 100)")
    sfreq.add_argument("--period", default=None,
                       help="periods T = 1/f in s, instead of --frequency, e.g. 0.01,0.02")
    sweep.add_argument("--angle", default="30", help="drive angles in degrees (default: 30)")
    sweep.add_argument("--flat-ratio", dest="flat_ratio", default=None,
                       help="flat ratios p, e.g. 1,0.81,0.64 (default: the scene's)")
    sweep.add_argument("--seeds", default="0",
                       help="pile seeds: 0,1,2 or FIRST:LAST inclusive, e.g. 0:4 (default: 0)")
    sweep.add_argument("--settle", type=float, default=0.5,
                       help="simulated s of driving before measuring (default: 0.5)")
    sweep.add_argument("--duration", type=float, default=2.0,
                       help="measuring window in simulated s (default: 2)")
    sweep.add_argument("--windows", type=int, default=10,
                       help="sub-windows of the V_m standard error (default: 10)")
    sweep.add_argument("--set", dest="overrides", action="append", default=[],
                       metavar="KEY=VALUE", help="override a scene field (TOML value), repeatable")
    sweep.add_argument("--out", default="sweep.csv",
                       help="CSV file to append rows to, in an existing directory "
                            "(default: sweep.csv); locked while the sweep runs")
    sweep.add_argument("--workers", type=int, default=None,
                       help="local cluster worker processes (default: all cores; "
                            "0 = run in this process without Dask)")
    sweep.add_argument("--address", default=None, metavar="tcp://HOST:PORT",
                       help="join this running Dask scheduler instead of starting a local cluster")
    sweep.add_argument("--retry-failed", action="store_true",
                       help="also rerun points whose row is not status=ok")
    sweep.add_argument("--dry-run", action="store_true",
                       help="print how many points there are and how many are left; run nothing")
    sweep.add_argument("--no-progress", dest="progress", action="store_false",
                       help="no progress bar")
    sweep.add_argument("--json", action="store_true", help="print the summary as one JSON object")
    sweep.set_defaults(func=cmd_sweep)

    ev = sub.add_parser(
        "evaluate", help="evaluate a policy on a task: return, physical metrics, score",
        description="Run --episodes episodes of ENV_ID under a policy on the fixed evaluation "
                    "seeds 10000 + 1000*SEED + k (vibrogym.benchmark.evaluate) and report the "
                    "mean return, the task's physical metrics and, where the task has "
                    "registered reference returns, the score 100 (J - J_random) / "
                    "(J_ref - J_random). See docs/evaluate.md.")
    ev.add_argument("env_id", metavar="ENV_ID", help="a registered env id, e.g. VibroConveyor-v0")
    ev.add_argument("--policy", required=True,
                    help="random | constant:U0,U1 (a fixed action) | a directory holding an "
                         "SB3 PPO model.zip (and vecnormalize.pkl, train.json if present)")
    ev.add_argument("--episodes", type=int, default=10, help="episodes (default: 10)")
    ev.add_argument("--seed", type=int, default=0,
                    help="evaluation seed S: episodes use seeds 10000 + 1000*S + k (default: 0)")
    ev.add_argument("--difficulty", default=None, help="easy | medium | hard (tasks that have it)")
    ev.add_argument("--plant-split", dest="plant_split", default=None,
                    help="train | test_interp | test_extrap (tasks that have it)")
    ev.add_argument("--set", dest="overrides", action="append", default=[], metavar="KEY=VALUE",
                    help="env keyword for gymnasium.make (TOML value), repeatable, e.g. "
                         "--set n_particles=8 --set max_episode_steps=20")
    ev.add_argument("--json", action="store_true", help="print one JSON object")
    ev.add_argument("--progress", action="store_true", help="show a progress bar on stderr")
    ev.set_defaults(func=cmd_evaluate)
    return parser


def _drive(args) -> tuple[float, float, float]:
    a = number("amplitude", args.amplitude, "a finite number >= 0 (m)", lambda v: v >= 0)
    if args.period is not None:
        t = number("period", args.period, "a finite number > 0 (s)", lambda v: v > 0)
        f = 1.0 / t
    else:
        f = 100.0 if args.frequency is None else args.frequency
        f = number("frequency", f, "a finite number > 0 (Hz)", lambda v: v > 0)
    b = number("angle", args.angle, "in [-90, 90] degrees", lambda v: -90.0 <= v <= 90.0)
    return a, f, b


def _cmd_run(args) -> int:
    from .scene import load_scene
    from .simulation import Simulation

    # --- all input checks before any simulation starts
    amplitude, frequency, angle = _drive(args)
    duration = number("duration", args.duration, "a finite number > 0 (s)", lambda v: v > 0)
    settle = number("settle", args.settle, "a finite number >= 0 (s)", lambda v: v >= 0)
    integer("seed", args.seed, "a non-negative integer", lambda v: v >= 0)
    n_seeds = integer("seeds", args.seeds, "an integer >= 1", lambda v: v >= 1)
    if n_seeds > 1 and args.plot:
        invalid("--plot", args.plot, "left out with --seeds > 1 (it draws one pile: use "
                "--seed)")
    plot = args.plot and check_output("--plot", args.plot, PLOT_SUFFIXES)
    overrides = parse_overrides(args.overrides)
    from .fidelity import load_fidelity
    scene = load_scene(args.scene)
    scene = load_fidelity(args.fidelity).apply(scene)     # explicit --set values win
    if overrides:
        scene = scene.replace(**overrides)

    if n_seeds > 1:
        return _run_ensemble(args, scene, (amplitude, frequency, angle), settle, duration,
                             overrides)

    # --- simulate
    t0 = time.perf_counter()
    sim = Simulation(scene, seed=args.seed)          # builds and settles the pile
    build_s = time.perf_counter() - t0
    sim.set_drive(amplitude=amplitude, frequency=frequency, angle_deg=angle)
    t1 = time.perf_counter()
    settle_steps = sim.advance(settle, progress=args.progress)
    res = sim.measure(duration, progress=args.progress)
    wall = time.perf_counter() - t1
    steps = settle_steps + res.steps
    pps = scene.n_particles * steps / wall if wall > 0 else math.nan

    plot_path = str(plot) if plot else None
    report = dict(res.to_dict())
    report.update({
        "scene": scene.name, "fidelity": args.fidelity, "flat_ratio": scene.flat_ratio,
        "n_particles": scene.n_particles,
        "amplitude": amplitude, "frequency": frequency, "period": 1.0 / frequency,
        "angle_deg": angle, "seed": args.seed, "overrides": overrides,
        "settle": settle, "dt": sim.dt, "safe_dt": sim.safe_dt,
        "steps": steps, "measure_steps": res.steps, "settle_steps": settle_steps,
        "sim_time": sim.time, "build_time_s": build_s, "wall_time_s": wall,
        "particle_steps_per_s": pps, "plot": plot_path,
        "solver": sim.solver_stats(), "scene_params": scene.to_dict(),
    })
    if args.json:
        print(json_text(report), flush=True)
    else:
        _print_human(report, res)
        sys.stdout.flush()
    if not plot:
        return EXIT_OK

    def write_plot():                        # after the report: a failure loses no V_m
        from .picture import save_flow_pattern
        title = (f"{scene.name}: p = {scene.flat_ratio:g}, A = {amplitude * 1e3:g} mm, "
                 f"f = {frequency:g} Hz, beta = {angle:g} deg, t = {sim.time:.3f} s, "
                 f"V_m = {res.conveying_velocity * 1e3:.2f} mm/s")
        save_flow_pattern(sim, plot, title=title)

    return write_outputs([(f"--plot {plot}", write_plot)])


def _run_ensemble(args, scene, drive, settle, duration, overrides) -> int:
    """``vibrogym run --seeds N``: :func:`vibrogym.measure_ensemble` over N seeds."""
    from .batch import measure_ensemble
    seeds = list(range(args.seed, args.seed + args.seeds))
    ens = measure_ensemble(scene, seeds, drive, settle=settle, duration=duration)
    amplitude, frequency, angle = drive
    report = ens.to_dict()
    report.update({"scene": scene.name, "fidelity": args.fidelity,
                   "flat_ratio": scene.flat_ratio, "n_particles": scene.n_particles,
                   "amplitude": amplitude, "frequency": frequency, "period": 1.0 / frequency,
                   "angle_deg": angle, "seed": args.seed, "overrides": overrides,
                   "n_measured": [r.n_measured for r in ens.runs],
                   "n_discharged": [r.n_discharged for r in ens.runs],
                   "dt": ens.dt, "steps": ens.runs[0].steps,
                   "scene_params": scene.to_dict()})
    if args.json:
        print(json_text(report), flush=True)
        return EXIT_OK
    mm = 1e3
    print("\n".join([
        f"scene            {scene.name}  (n = {scene.n_particles}, flat ratio p = "
        f"{scene.flat_ratio:g})",
        f"drive            A = {amplitude * mm:g} mm, f = {frequency:g} Hz, beta = {angle:g} deg",
        f"seeds            {seeds[0]} ... {seeds[-1]} ({len(seeds)} piles, {ens.duration:.3g} s "
        f"each after {settle:g} s), wall time {ens.wall_time_s:.2f} s",
        f"V_m              {ens.conveying_velocity * mm:.2f} ± "
        f"{ens.conveying_velocity_stderr * mm:.2f} mm/s  (mean ± standard error over seeds)",
        f"seed spread      {ens.seed_spread * mm:.2f} mm/s (sd of one run; a rerun with a new "
        f"seed: ± {ens.rerun_spread * mm:.2f} mm/s)",
        "per seed         " + ", ".join(f"{v * mm:.2f}" for v in ens.velocities) + " mm/s"]))
    sys.stdout.flush()
    return EXIT_OK


def _print_human(r: dict, res) -> None:
    st = res.stats
    mm = 1e3
    lines = [
        f"scene            {r['scene']}  (n = {r['n_particles']}, flat ratio p = {r['flat_ratio']:g})",
        f"drive            A = {r['amplitude'] * mm:g} mm, f = {r['frequency']:g} Hz, "
        f"beta = {r['angle_deg']:g} deg",
        f"dt               {r['dt']:.3g} s  (safe {r['safe_dt']:.3g} s)",
        f"steps            {r['steps']}  ({r['settle_steps']} settling + {r['measure_steps']} measuring)",
        f"wall time        {r['wall_time_s']:.2f} s  (+ {r['build_time_s']:.2f} s build/settle pile)",
        f"throughput       {r['particle_steps_per_s']:.3g} particle-steps/s",
        f"V_m              {res.conveying_velocity * mm:.2f} ± "
        f"{res.conveying_velocity_stderr * mm:.2f} mm/s  "
        f"({res.n_measured} particles over {res.duration:.3g} s)",
        f"                 ± is this pile's: per-period samples, {res.effective_samples:.0f} "
        f"effective; other seeds can differ more (--seeds N: the spread over piles)",
        f"discharged       {res.n_discharged}",
        f"pile             {st.n_active} in trough, centroid x = {st.centroid_x * mm:.1f} mm, "
        f"y = {st.centroid_y * mm:.1f} mm, spread = {st.spread_x * mm:.1f} mm, "
        f"height = {st.height * mm:.1f} mm",
        f"                 KE = {st.kinetic_energy:.3g} J, max speed = {st.max_speed * mm:.1f} mm/s",
    ]
    if r.get("plot"):
        lines.append(f"plot             {r['plot']}")
    print("\n".join(lines))


# -------------------------------------------------------------------- main
def _show_warning(message, category, filename, lineno, file=None, line=None) -> None:
    print(f"warning: {message}", file=sys.stderr if file is None else file)


def main(argv: list[str] | None = None) -> int:
    """Entry point of the ``vibrogym`` command; returns the exit code."""
    parser = build_parser()
    args = parser.parse_args(argv)            # usage errors exit 2 via argparse
    try:
        with warnings.catch_warnings():       # "warning: ..." lines, not source excerpts
            warnings.showwarning = _show_warning
            return args.func(args)
    except ValueError as exc:                 # bad input: scene fields, names, drive
        print(f"error: {exc}", file=sys.stderr)
        return EXIT_USAGE
    except SimulationUnstable as exc:
        print(f"error: {exc}", file=sys.stderr)
        return EXIT_UNSTABLE


if __name__ == "__main__":   # pragma: no cover
    sys.exit(main())
