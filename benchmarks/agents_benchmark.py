"""The controller benchmark of docs/agents.md: open-loop lookup, PI and PPO on the same tasks.

    python benchmarks/agents_benchmark.py                    # ~10 min on 2 cores; writes docs/agents_*
    python benchmarks/agents_benchmark.py --quick --out /tmp/b   # smoke run (tiny budget)

Environment: ``VibroConveyor-v0`` with its defaults (periodic bed of 40 paper
particles, ``fast`` fidelity, 0.05 s control interval, 100 intervals = 5 s per
episode, drive angle 30 deg).  Controllers:

* **open-loop lookup** (:class:`agents.open_loop.SetpointLookup`) -- for each setpoint the
  constant drive (f = 100 Hz) that an amplitude sweep on the same env says gives that V_m
  (V_m after the first second, averaged over the sweep's seeds; the sweep table is written
  to ``docs/agents_lookup.csv``); on a step schedule it switches to the looked-up drive
  of the new setpoint when the env announces it (scheduled open loop).
* **PI** -- :mod:`agents.pi_controller`, gains from its documented procedure (step
  test -> FOPDT -> SIMC) run on this env, f = 100 Hz.
* **PPO** -- the committed model ``agents/models/ppo_setpoint`` (``agents/ppo.py``),
  deterministic actions, observations normalised with its saved statistics.

Scenarios: constant setpoints 30, 60, 90 mm/s, a step 40 -> 80 mm/s at 2.5 s, and a
plant mismatch (60 mm/s on a trough inclined 3 deg uphill, while the lookup and the PI
gains come from the level trough); seeds 0-4 each
(the env's pile seed; the lookup sweep uses seeds 100-101).  Metrics per episode:
tracking error = mean |V_m - setpoint| / setpoint over the intervals after the first
second; settling time after the step = time from the step until the 3-interval
moving average of V_m enters and stays within +-10 % of the new setpoint (the rest
of the episode if it never does); effort = mean (a f / (a_max f_max))^2.  Throughput
task (``VibroConveyorThroughput-v0``): discharged kg/s and return of the best constant
drive of an amplitude x frequency sweep (by the task's reward, pile seed 100) and of the PPO model for that task if one is committed.  Reported:
mean +- std over the seeds.

Every controller is a :class:`vibrogym.control.Controller` and every episode (sweeps,
step test, scenarios) runs in :func:`vibrogym.control.run_episode`.
"""
from __future__ import annotations

import argparse
import csv
import math
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
ROOT = HERE.parent
if str(ROOT) not in sys.path:
    sys.path.insert(0, str(ROOT))

import gymnasium as gym  # noqa: E402

import vibrogym  # noqa: E402,F401
from agents.open_loop import ConstantDrive, SetpointLookup, env_config  # noqa: E402
from agents.pi_controller import PIController, tune_on_env  # noqa: E402
from vibrogym.control import json_text, run_episode  # noqa: E402
from vibrogym.studies.docs_blocks import replace_block  # noqa: E402

FREQUENCY = 100.0                       # Hz, open-loop and PI
SETPOINTS = (0.03, 0.06, 0.09)          # m/s, constant schedules
STEP = (0.04, 0.08, 2.5)                # m/s before, after; s of the step
SETTLE_BAND = 0.10
WARMUP = 1.0                            # s excluded from the tracking error
MODEL = ROOT / "agents" / "models" / "ppo_setpoint"
MODEL_THROUGHPUT = ROOT / "agents" / "models" / "ppo_throughput"


# --------------------------------------------------------------- episodes
TRACE_KEYS = ("conveying_velocity", "amplitude", "frequency", "effort", "throughput")


def episode(env, ctrl, seed: int, options: dict) -> dict:
    """One episode of ``ctrl`` (:func:`run_episode`) as the arrays the metrics use:
    t (end of each interval, s), v (V_m), sp (setpoint; setpoint task only), a, f, effort,
    thr (discharged kg/s), r (reward)."""
    setpoint_task = "setpoint" in env.unwrapped.obs_names
    ep = run_episode(env, ctrl, seed=seed, options=options,
                     record=TRACE_KEYS + (("setpoint",) if setpoint_task else ()))
    out = {"t": env_config(env).control_interval * np.arange(1, ep.steps + 1), "r": ep.rewards}
    for key, name in (("conveying_velocity", "v"), ("setpoint", "sp"), ("amplitude", "a"),
                      ("frequency", "f"), ("effort", "effort"), ("throughput", "thr")):
        if key in ep.info:
            out[name] = ep.info[key]
    return out


def tracking_error(ep) -> float:
    late = ep["t"] > WARMUP + 1e-9
    return float(np.mean(np.abs(ep["v"][late] - ep["sp"][late]) / ep["sp"][late]))


def settling_time(ep, t_step: float, target: float) -> float:
    """s from the step until the 3-interval moving average stays within the band
    (NaN if it never does before the episode ends)."""
    t, v = ep["t"], ep["v"]
    ma = np.convolve(v, np.ones(3) / 3, mode="full")[:len(v)]
    inside = np.abs(ma - target) <= SETTLE_BAND * target
    after = np.nonzero(t > t_step + 1e-9)[0]
    for k in after:
        if inside[k:].all():
            return float(t[k] - t_step)
    return math.nan


def lookup_sweep(env, amplitudes, seeds, frequencies=(FREQUENCY,)) -> list[dict]:
    """Constant drives on ``env``: one episode per (amplitude, frequency, seed); V_m,
    throughput and return per interval averaged after the first second."""
    rows = []
    cfg = env_config(env)
    for f in frequencies:
        for a in amplitudes:
            drive = ConstantDrive(a, f, angle_deg=cfg.angle_deg)
            for s in seeds:
                ep = episode(env, drive, s, None)
                # after the first second (the second half of a shorter episode)
                k0 = min(int(round(WARMUP / cfg.control_interval)), len(ep["v"]) // 2)
                rows.append(dict(amplitude=a, frequency=f, seed=s, v_m=float(np.mean(ep["v"][k0:])),
                                 throughput=float(np.mean(ep["thr"][k0:])),
                                 reward=float(np.mean(ep["r"][k0:]))))
    return rows


def write_csv(path, rows) -> None:
    with open(path, "w", newline="") as fh:
        w = csv.DictWriter(fh, fieldnames=list(rows[0]))
        w.writeheader()
        w.writerows(rows)


def _avg(rows, key):
    out = {}
    for r in rows:
        out.setdefault(r["amplitude"], []).append(r[key])
    amps = sorted(out)
    return np.array(amps), np.array([np.mean(out[a]) for a in amps])


def ms(x, scale=1.0, fmt="{:.1f}"):
    x = np.asarray(x, float) * scale
    return (fmt + " ± " + fmt).format(np.mean(x), np.std(x))


# ------------------------------------------------------------------- main
def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--seeds", type=int, default=5)
    ap.add_argument("--out", default=None, help="docs folder (default: docs/, temp with --quick)")
    ap.add_argument("--model", default=str(MODEL))
    ap.add_argument("--quick", action="store_true")
    args = ap.parse_args(argv)
    out = Path(args.out or (Path(tempfile.gettempdir()) / "vibrogym_bench_quick" if args.quick
                            else ROOT / "docs"))
    out.mkdir(parents=True, exist_ok=True)
    t0 = time.perf_counter()
    env_kw = dict(n_particles=10) if args.quick else {}
    if args.quick:
        env_kw["max_episode_steps"] = 30
    env = gym.make("vibrogym:VibroConveyor-v0", **env_kw)
    seeds = list(range(1 if args.quick else args.seeds))
    amps = np.linspace(2e-5, 3e-4, 4 if args.quick else 15)

    # 1. lookup sweep (open-loop baseline)
    # pile seeds of the lookup sweep differ from the evaluation seeds (no peeking)
    sweep = lookup_sweep(env, amps, [100, 101] if not args.quick else [100])
    write_csv(out / "agents_lookup.csv", sweep)
    a_tab, v_tab = _avg(sweep, "v_m")
    lookup = SetpointLookup(a_tab, v_tab, FREQUENCY)
    print(f"lookup sweep: {len(sweep)} episodes, {time.perf_counter() - t0:.0f} s", flush=True)

    # 2. PI tuned by its procedure on this env
    model, kc, tau_i = tune_on_env(env, 6e-5, 1.2e-4, FREQUENCY,
                                   k_step=10 if args.quick else 30,
                                   n_intervals=25 if args.quick else 80)
    controllers = [("open-loop lookup", lookup), ("PI", PIController(kc, tau_i, FREQUENCY))]
    model_dir = Path(args.model)
    try:
        import stable_baselines3  # noqa: F401
        have_sb3 = True
    except ImportError:
        have_sb3 = False
        print("stable-baselines3 not installed (pip install -e '.[rl]'): PPO left out", flush=True)
    if have_sb3 and (model_dir / "model.zip").exists():
        controllers.append(("PPO", trained_policy(model_dir, "VibroConveyor-v0")))
    elif have_sb3:
        print(f"no PPO model at {model_dir}: PPO left out", flush=True)

    # 3. scenarios
    step_time = 0.6 if args.quick else STEP[2]
    scenarios = [(f"constant {sp * 1e3:g} mm/s", dict(schedule="constant", setpoint=sp))
                 for sp in (SETPOINTS[:1] if args.quick else SETPOINTS)]
    scenarios.append((f"step {STEP[0] * 1e3:g} -> {STEP[1] * 1e3:g} mm/s at {step_time:g} s",
                      dict(schedule="step", setpoint=STEP[0], setpoint_step=STEP[1],
                           setpoint_step_time=step_time)))
    # plant mismatch: the lookup and the PI gains were built on the level trough; here the
    # trough rises 3 deg in the conveying direction (the value of feedback when the plant
    # is not as modelled; the same drive conveys ~25 % slower)
    scenarios.append(("constant 60 mm/s, trough inclined 3 deg uphill",
                      dict(schedule="constant", setpoint=0.06, trough_angle_deg=3.0)))
    results, traces = [], {}
    for sc_name, opts in scenarios:
        for name, ctrl in controllers:
            eps = [episode(env, ctrl, s, opts) for s in seeds]
            res = dict(scenario=sc_name, controller=name,
                       tracking_error=[tracking_error(e) for e in eps],
                       effort=[float(np.mean(e["effort"])) for e in eps],
                       ret=[float(np.sum(e["r"])) for e in eps])
            if opts["schedule"] == "step":
                res["settling_time"] = [settling_time(e, step_time, STEP[1]) for e in eps]
                traces[name] = eps[0]
            results.append(res)
            print(f"{sc_name:32s} {name:18s} error {ms(res['tracking_error'], 100)} %",
                  flush=True)

    # 4. throughput task
    thr_rows = []
    tenv = gym.make("vibrogym:VibroConveyorThroughput-v0",
                    **({"n_particles": 20, "max_episode_steps": 20} if args.quick else {}))
    # the best constant drive of the box: amplitude x frequency sweep, by the task's reward
    tsweep = lookup_sweep(tenv, amps[::2] if not args.quick else amps[-2:], [100],
                          frequencies=(60.0, 90.0, 120.0) if not args.quick else (120.0,))
    best = max(tsweep, key=lambda r: r["reward"])
    best_a, best_f = best["amplitude"], best["frequency"]
    write_csv(out / "agents_throughput_sweep.csv", tsweep)

    tctrls = [(f"open-loop best constant (a = {best_a * 1e3:.2f} mm, {best_f:g} Hz)",
               ConstantDrive(best_a, best_f, angle_deg=env_config(tenv).angle_deg))]
    if have_sb3 and (MODEL_THROUGHPUT / "model.zip").exists() and not args.quick:
        tctrls.append(("PPO", trained_policy(MODEL_THROUGHPUT, "VibroConveyorThroughput-v0")))
    for name, ctrl in tctrls:
        eps = [episode(tenv, ctrl, s, None) for s in seeds]
        thr_rows.append(dict(controller=name,
                             throughput=[float(np.mean(e["thr"][e["t"] > min(WARMUP, e["t"][-2])]))
                                         for e in eps],
                             effort=[float(np.mean(e["effort"])) for e in eps],
                             ret=[float(np.sum(e["r"])) for e in eps]))

    # 5. report
    L = ["| scenario | controller | tracking error (%) | settling time after step (s) | "
         "effort | return |", "|---|---|---|---|---|---|"]
    for r in results:
        st = "–"
        if "settling_time" in r:
            ok = [x for x in r["settling_time"] if math.isfinite(x)]
            n = len(r["settling_time"])
            st = (ms(ok, 1.0, "{:.2f}") if ok else "never") + (
                f" ({len(ok)}/{n} settled)" if len(ok) < n else "")
        L.append(f"| {r['scenario']} | {r['controller']} | {ms(r['tracking_error'], 100)} | "
                 f"{st} | {ms(r['effort'], 1.0, '{:.3f}')} | {ms(r['ret'])} |")
    L += ["", "| throughput task | discharged (kg/s) | effort | return |", "|---|---|---|---|"]
    for r in thr_rows:
        L.append(f"| {r['controller']} | {ms(r['throughput'], 1.0, '{:.3f}')} | "
                 f"{ms(r['effort'], 1.0, '{:.3f}')} | {ms(r['ret'])} |")
    L += ["", f"PI gains from the step test: K = {model.gain:.0f} (m/s)/m, tau = "
          f"{model.time_constant:.3f} s, theta = {model.dead_time:.3f} s -> Kc = {kc:.2e} m/(m/s), "
          f"tau_I = {tau_i:.3f} s.  Seeds: {len(seeds)} per row; ± = std over seeds.  "
          f"Wall time of the benchmark: {time.perf_counter() - t0:.0f} s."]
    text = "\n".join(L)
    replace_block(out / "agents.md", "benchmark", text)
    (out / "agents_benchmark.json").write_text(json_text(
        dict(results=results, throughput=thr_rows, pi=dict(gain=model.gain, tau=model.time_constant,
                                                            theta=model.dead_time, kc=kc,
                                                            tau_i=tau_i)), indent=1))
    plot_traces(traces, step_time, out / "agents_step.png")
    if (model_dir / "monitor.csv").exists():
        plot_learning_curve(model_dir / "monitor.csv", out / "agents_ppo_learning.png")
    print(text)
    return 0


def trained_policy(model_dir: Path, env_id: str):
    """The committed PPO model as a Controller; its training record must name ``env_id``.
    A missing or unreadable model, or one trained on another env, ends the program with one
    line on stderr and exit status 2."""
    from agents.ppo import ModelError, load_model
    try:
        policy, record = load_model(model_dir)
    except ModelError as exc:
        policy, record = None, {"error": str(exc)}
    if policy is None or record is None or record["env_id"].split(":")[-1] != env_id:
        why = record["error"] if policy is None else (
            f"the model {model_dir} was trained on "
            f"{None if record is None else record['env_id']!r}, not {env_id!r}")
        print(f"agents_benchmark.py: error: {why}", file=sys.stderr)
        raise SystemExit(2)
    return policy


def plot_traces(traces, step_time, path):
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    fig, (ax, ax2, ax3) = plt.subplots(3, 1, figsize=(8, 7.5), sharex=True,
                                       gridspec_kw=dict(height_ratios=(2, 1, 1)))
    for name, ep in traces.items():
        ax.plot(ep["t"], ep["v"] * 1e3, label=name, lw=1.3)
        ax2.plot(ep["t"], ep["a"] * 1e3, label=name, lw=1.3)
        ax3.plot(ep["t"], ep["f"], label=name, lw=1.3)
    if traces:
        ep = next(iter(traces.values()))
        ax.step(ep["t"], ep["sp"] * 1e3, "k--", where="pre", lw=1, label="setpoint")
    ax.axvline(WARMUP, c="0.7", lw=0.8)
    ax.set_ylabel("V_m per interval (mm/s)")
    ax.legend(fontsize=8)
    ax.set_title(f"Setpoint step at {step_time:g} s (seed 0, fast preset, 40-particle bed)")
    ax2.set_ylabel("amplitude (mm)")
    ax3.set_ylabel("frequency (Hz)")
    ax3.set_xlabel("time (s)")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def plot_learning_curve(monitor_csv, path):
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    rows = list(csv.DictReader(l for l in open(monitor_csv) if not l.startswith("#")))
    if not rows:
        return
    r = np.array([float(x["r"]) for x in rows])
    n = np.cumsum([int(x["l"]) for x in rows])
    t = np.array([float(x["t"]) for x in rows])
    k = max(1, len(r) // 30)
    smooth = np.convolve(r, np.ones(k) / k, mode="valid")
    fig, (a1, a2) = plt.subplots(1, 2, figsize=(10, 3.8), sharey=True)
    a1.plot(n, r, ".", ms=2, c="0.7")
    a1.plot(n[k - 1:], smooth, c="tab:blue")
    a1.set_xlabel("env steps")
    a1.set_ylabel("episode return")
    a2.plot(t / 60, r, ".", ms=2, c="0.7")
    a2.plot(t[k - 1:] / 60, smooth, c="tab:blue")
    a2.set_xlabel("wall time (min)")
    fig.suptitle("PPO learning curve (VibroConveyor-v0, random setpoints)")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


if __name__ == "__main__":
    sys.exit(main())
