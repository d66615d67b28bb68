"""The ``vibrogym bench``, ``sweep`` and ``evaluate`` subcommands (the parser and ``run`` are
:mod:`vibrogym.cli`; shared pieces :mod:`vibrogym.cli_common`)."""
from __future__ import annotations

import json
import math
import sys
from pathlib import Path

from .cli_common import EXIT_OK, PLOT_SUFFIXES, check_output, parse_overrides, write_outputs
from .jsonout import json_text
from .validation import integer, invalid

__all__ = ["cmd_bench", "cmd_sweep", "cmd_evaluate"]


def cmd_bench(args) -> int:
    from .studies import bench as B
    markdown = args.markdown and check_output("--markdown", args.markdown)
    chart = args.chart and check_output("--chart", args.chart, PLOT_SUFFIXES)
    if args.quick:
        result = B.run_benchmark(flat_ratios=(1.0, 0.64), counts=(105, 420), batch_worlds=(1, 2),
                                 compile_time=False, particle_steps=2e6)
    else:
        result = B.run_benchmark()
    table = B.format_markdown(result)
    print(json_text(result, indent=1) if args.json else table, flush=True)
    writers = []
    if markdown:
        writers.append((f"--markdown {markdown}", lambda: markdown.write_text(table)))
    if chart:
        writers.append((f"--chart {chart}", lambda: B.plot_chart(result, str(chart))))
    return write_outputs(writers)


# ------------------------------------------------------------------- sweep
def cmd_sweep(args) -> int:
    from .studies import sweep as S

    integer("workers", args.workers, "an integer >= 0", lambda v: v >= 0, none_ok=True)
    if not args.dry_run:
        check_output("--out", args.out)
    points = S.make_grid(scene=args.scene, overrides=parse_overrides(args.overrides),
                         amplitudes=args.amplitude, frequencies=args.frequency,
                         periods=args.period, angles=args.angle, flat_ratios=args.flat_ratio,
                         seeds=args.seeds, settle=args.settle, duration=args.duration,
                         n_windows=args.windows)
    if args.dry_run:
        left = len(S.pending(points, args.out, retry_failed=args.retry_failed))
        summary = {"path": args.out, "total": len(points), "left": left}
        print(json.dumps(summary) if args.json else
              f"{len(points)} points, {left} not yet in {args.out}")
        return EXIT_OK
    try:
        summary = S.run_sweep(points, args.out, workers=args.workers, address=args.address,
                              progress=args.progress, retry_failed=args.retry_failed)
    except KeyboardInterrupt:
        print(f"interrupted: finished points are kept in {args.out}; run the same command "
              "again to resume", file=sys.stderr)
        return 130
    if args.json:
        print(json_text(summary.to_dict()))
    else:
        print(f"{summary.total} points: {summary.run} run, {summary.skipped} already in "
              f"{summary.path}; {summary.unstable} unstable, {summary.empty} empty; "
              f"{summary.wall_time_s:.1f} s "
              f"on {summary.engine}")
    return EXIT_OK


# ---------------------------------------------------------------- evaluate
def _policy_spec(spec: str):
    """``--policy``: (policy, env kwargs from the model's training record)."""
    from . import benchmark as B
    allowed = "random, constant:U0,U1 (numbers) or a directory with an SB3 model.zip"
    if spec == "random":
        return None, {}              # made once the seed is checked
    if spec.startswith("constant:"):
        try:
            action = [float(v) for v in spec[len("constant:"):].split(",")]
        except ValueError:
            invalid("--policy", spec, allowed)
        if not action or not all(math.isfinite(v) for v in action):
            invalid("--policy", spec, allowed)
        return B.constant_policy(action), {}
    path = Path(spec)
    if not (path / "model.zip").is_file():
        invalid("--policy", spec, allowed + f" ({path / 'model.zip'} is not a file)")
    try:
        from stable_baselines3 import PPO
    except ImportError:
        invalid("--policy", spec, "random or constant:U0,U1 here: an SB3 model needs the rl "
                "extra (pip install -e .[rl])")
    from .control import SB3Policy
    record = {}
    if (path / "train.json").is_file():
        record = json.loads((path / "train.json").read_text())
    try:
        model = PPO.load(path / "model.zip", device="cpu")
        norm = path / "vecnormalize.pkl"
        policy = SB3Policy(model, norm if norm.exists() else None)
    except Exception as exc:    # noqa: BLE001 - SB3 / pickle raise anything on a bad file
        invalid("--policy", spec, f"a loadable SB3 PPO model ({type(exc).__name__}: {exc})")
    kwargs = record.get("env_kwargs", {}) if isinstance(record, dict) else {}
    return policy, dict(kwargs) if isinstance(kwargs, dict) else {}


def cmd_evaluate(args) -> int:
    import gymnasium as gym
    from . import benchmark as B
    # --- all input checks before any episode runs
    B.evaluation_seeds(args.seed, args.episodes)
    env_id = args.env_id.split(":", 1)[-1]
    if env_id not in gym.registry:
        invalid("ENV_ID", args.env_id, "a registered env id (vibrogym's: "
                + ", ".join(k for k in gym.registry if k.startswith("Vibro")) + ")")
    if args.difficulty is not None:
        from .validation import choice
        choice("--difficulty", args.difficulty, B.DIFFICULTIES)
    if args.plant_split is not None:
        from .validation import choice
        choice("--plant-split", args.plant_split, B.PLANT_SPLITS)
    overrides = parse_overrides(args.overrides)
    policy, model_kwargs = _policy_spec(args.policy)
    if policy is None:
        policy = B.random_policy(seed=args.seed)
    kwargs = {**model_kwargs, **overrides}         # --set wins over the model's record
    res = B.evaluate(args.env_id, policy, difficulty=args.difficulty,
                     plant_split=args.plant_split, episodes=args.episodes, seed=args.seed,
                     env_kwargs=kwargs, progress=args.progress)
    if args.json:
        print(json_text(res.to_dict()), flush=True)
        return EXIT_OK
    lines = [
        f"env                    {res.env_id}  (difficulty {res.difficulty}, plant split "
        f"{res.plant_split})",
        f"policy                 {res.policy}",
        f"episodes               {res.episodes} on seeds {res.seeds[0]} .. {res.seeds[-1]}, "
        f"{sum(res.lengths)} steps, wall time {res.wall_time_s:.1f} s",
        f"return                 {res.mean_return:.4g} ± {res.std_return:.3g} (mean ± sd over "
        "episodes)"]
    lines += [f"{k:<22} {v:.4g}" for k, v in res.metrics.items()]
    lines.append("score                  " + ("n/a (no reference returns for this env and configuration)"
                                        if res.score is None else
                                        f"{res.score:.1f}  (J_ref = {res.reference[0]:.4g}, "
                                        f"J_random = {res.reference[1]:.4g})"))
    print("\n".join(lines), flush=True)
    return EXIT_OK


# --------------------------------------------------------------------- run
