"""Environment throughput: env-steps/s and real-time factor (``docs/env.md``).

    python benchmarks/env_speed.py [--seconds 5] [--markdown out.md]
    python benchmarks/env_speed.py --feeder [--seconds 10] [--markdown out.md]
    python benchmarks/env_speed.py --all [--seconds 10]           # every task: docs/speed.md
    python benchmarks/env_speed.py --task VibroFeedRate-v0 [--task ...]

Measured with ``gymnasium.utils.performance`` on ``VibroConveyor-v0`` (the
default periodic bed of 40 paper particles, 0.05 s control interval):
the single env, the native vector env (N = 1, 4, 16 on 2 numba threads) and
SB3's ``SubprocVecEnv`` of single envs (N = 2, one process per core), each at
the ``fast`` (the env's default) and ``paper`` fidelity presets (envs/fidelity/,
docs/speed_accuracy.md).  Real-time factor = simulated seconds per wall second.
Environments are warmed up (numba compile, pile cache) before timing.

``--feeder``: the plant scene instead (``scene="feeder"``: hopper, 3-diameter gate, 0.2 m
trough, open end over the discharge scale, 200 particles of p = 0.81, docs/hopper.md),
single env and native vector env N = 16, in both observation modes, random actions
with the hopper refilled every 20 steps (so it never runs dry), and the kernel alone on
the same bed (``Simulation.step`` after 1 s at the paper drive) at the env's ``fast``
fidelity and at paper stiffness.  Particle-steps count the particles in the trough
(inactive reservoir particles cost next to nothing): for the envs the sum over steps of
``info["n_active"]`` times the DEM steps per interval, so it includes all Python overhead.

``--task ID`` (repeatable) / ``--all`` (every id of ``vibrogym.env.registration.ENV_IDS``):
each task with its defaults (``gymnasium.make(id)``: its scene, fidelity, control
interval, obs mode, difficulty), random actions, as the single env and the native
vector env N = 16 on 2 numba threads (``gymnasium.utils.performance``, after a warm-up
that compiles and settles the piles), against the issue-15 target of >= 100 env-steps/s
in the vector env; also the mean active particles, dt and DEM steps per step.  The
table goes to the ``task-speed`` block of ``docs/speed.md`` (``--markdown`` another file).
"""
from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import gymnasium as gym
import numba as nb
from gymnasium.utils.performance import benchmark_step, benchmark_vector_step

import vibrogym  # noqa: F401
from vibrogym.studies.bench import machine_info

ENV_ID = "vibrogym:VibroConveyor-v0"
ROOT_DOCS = Path(__file__).resolve().parents[1] / "docs"
SETTINGS = {"fast": {"fidelity": "fast"}, "paper": {"fidelity": "paper"}}


def control_interval(kwargs) -> float:
    return gym.make(ENV_ID, **kwargs).unwrapped.cfg.control_interval


def warm(env):
    """Compile the kernels and fill the settled-pile cache before timing."""
    for k in range(env.unwrapped.pile_cache_size if hasattr(env.unwrapped, "pile_cache_size")
                   else env.unwrapped.envs[0].pile_cache_size):
        env.reset(seed=k, options={"pile_index": k})
        env.step(env.action_space.sample())


def single(kwargs, seconds):
    env = gym.make(ENV_ID, **kwargs)
    warm(env)
    return benchmark_step(env, target_duration=seconds, seed=0)


def native(kwargs, n, seconds, threads=2):
    nb.set_num_threads(min(threads, nb.config.NUMBA_NUM_THREADS))
    venv = gym.make_vec(ENV_ID, num_envs=n, **kwargs)
    warm(venv)
    return benchmark_vector_step(venv, target_duration=seconds, seed=0)


def _make(kwargs):
    def thunk():
        return gym.make(ENV_ID, **kwargs)
    return thunk


def subproc(kwargs, n, seconds):
    from stable_baselines3.common.vec_env import SubprocVecEnv
    import numpy as np
    venv = SubprocVecEnv([_make(kwargs) for _ in range(n)])
    for k in range(4):       # fill each worker's pile cache (pile_cache_size = 4)
        venv.set_options({"pile_index": k})
        venv.reset()
        venv.step(np.zeros((n, 2), dtype=np.float32))
    steps, start = 0, time.time()
    while time.time() - start < seconds:
        venv.step(np.random.uniform(-1, 1, size=(n, 2)).astype(np.float32))
        steps += n
    rate = steps / (time.time() - start)
    venv.close()
    return rate


FEEDER_ID = "vibrogym:VibroConveyor-v0"
PAPER_DRIVE = (1e-4, 100.0, 30.0)


def feeder_env(n, seconds, obs_mode, threads=2, env_id=FEEDER_ID, **kw):
    """env-steps/s and particle-steps/s of the feeder env (n = 1: single env, else the
    native vector env with n sub-envs on ``threads`` numba threads); ``kw``: gym.make
    keywords (default: the feeder scene in ``obs_mode``)."""
    import numpy as np
    nb.set_num_threads(min(threads, nb.config.NUMBA_NUM_THREADS))
    kw = kw or dict(scene="feeder", obs_mode=obs_mode)
    env = gym.make(env_id, **kw) if n == 1 else gym.make_vec(env_id, num_envs=n, **kw)
    subs = [env.unwrapped] if n == 1 else env.unwrapped.envs
    warm(env)
    env.reset(seed=0)
    rng = np.random.default_rng(0)
    steps, p_steps, k = 0, 0.0, 0
    start = time.perf_counter()
    while time.perf_counter() - start < seconds:
        act = rng.uniform(-1, 1, size=env.action_space.shape).astype(np.float32)
        _o, _r, term, trunc, info = env.step(act)
        k += 1
        if n == 1:
            p_steps += info["n_active"] * subs[0].steps_per_interval
            if term or trunc:
                env.reset()
        else:
            p_steps += float(np.sum(info["n_active"])) * subs[0].steps_per_interval
        if k % 20 == 0:
            for e in subs:
                e.refill_hopper()
        steps += n
    wall = time.perf_counter() - start
    dt = subs[0].sim.dt
    return steps / wall, p_steps / wall, dt, subs[0].steps_per_interval


def feeder_kernel(fidelity, particle_steps=1e7, warmup=1.0):
    """particle-steps/s of ``Simulation.step`` (one core) on the feeder bed after ``warmup``
    s at the paper drive: the env's pile at ``fast`` fidelity, or ``fidelity="paper"``: the
    scene itself (paper stiffness) settled from scratch and driven ``warmup`` / 2 s."""
    from vibrogym.simulation import Simulation
    if fidelity == "paper":
        sim = Simulation(vibrogym.load_scene("feeder"), seed=0)
        warmup = 0.5 * warmup
    else:
        env = gym.make(FEEDER_ID, scene="feeder").unwrapped
        env.reset(seed=0, options={"pile_index": 0})
        sim = env.sim
    sim.set_drive(*PAPER_DRIVE)
    sim.advance(warmup)
    sim.refill_hopper()
    n0 = sim.n_in_trough
    steps = max(200, int(particle_steps / max(n0, 1)))
    t0 = time.perf_counter()
    sim.step(steps)
    wall = time.perf_counter() - t0
    n_act = 0.5 * (n0 + sim.n_in_trough)
    return n_act * steps / wall, steps / wall, sim.dt, n_act


def main_feeder(args):
    import os
    from vibrogym.studies.bench import measure_single
    ref = measure_single(0.81, 105, 1e7)      # the `vibrogym bench` row, under the same load
    rows = [("reference: `vibrogym bench` periodic bed p = 0.81, n = 105, paper stiffness",
             "105", "-", ref["particle_steps_per_s"])]
    print(rows[-1], flush=True)
    for fid in ("fast", "paper"):
        ps, st, dt, n_act = feeder_kernel(fid)
        rows.append((f"kernel `Simulation.step`, {fid} fidelity (dt = {dt:.3g} s)",
                     f"{n_act:.0f} active", "-", ps))
        print(rows[-1], flush=True)
    for mode in ("privileged", "sensors"):
        for n in (1, 16):
            rate, ps, dt, k = feeder_env(n, args.seconds, mode)
            name = "single env" if n == 1 else f"native vector env N={n} (2 threads)"
            rows.append((f"{name}, obs_mode={mode} (fast, dt = {dt:.3g} s, {k} DEM steps/step)",
                         "mean over the run", rate, ps))
            print(rows[-1], flush=True)
    load = os.getloadavg()
    table = ["| case | particles | env-steps/s | particle-steps/s |", "|---|---|---|---|"]
    table += [f"| {a} | {b} | {c if isinstance(c, str) else f'{c:.1f}'} | {d:.3g} |"
              for a, b, c, d in rows]
    text = "\n".join(table) + f"\n\nLoad average at the end: {load[0]:.2f} / {load[1]:.2f} / " \
        f"{load[2]:.2f} (1 / 5 / 15 min) on {os.cpu_count()} cores.\n"
    if args.markdown:
        with open(args.markdown, "w") as fh:
            fh.write(text)
    print(text)
    return 0


def task_speed(env_id, seconds, n=16, threads=2):
    """(single env-steps/s, vector N=n env-steps/s, mean active particles, dt, DEM steps per
    env step) of ``env_id`` with its defaults, random actions."""
    import numpy as np
    nb.set_num_threads(min(threads, nb.config.NUMBA_NUM_THREADS))
    env = gym.make(env_id)
    warm(env)
    single_rate = benchmark_step(env, target_duration=seconds, seed=0)
    active = []
    env.reset(seed=0)
    for _ in range(5):
        *_, term, trunc, info = env.step(env.action_space.sample())
        active.append(info["n_active"])
        if term or trunc:
            env.reset()
    u = env.unwrapped
    dt, k = u.sim.dt, u.steps_per_interval
    env.close()
    venv = gym.make_vec(env_id, num_envs=n)
    warm(venv)
    vector_rate = benchmark_vector_step(venv, target_duration=seconds, seed=0)
    venv.close()
    return single_rate, vector_rate, float(np.mean(active)), dt, k


def main_tasks(args):
    import os
    from vibrogym.env.registration import ENV_IDS
    from vibrogym.studies.docs_blocks import replace_block
    ids = list(ENV_IDS) if args.all else args.task
    unknown = [i for i in ids if i not in ENV_IDS]
    if unknown:
        raise SystemExit(f"env_speed.py: error: --task {unknown[0]!r} is not one of "
                         + ", ".join(ENV_IDS))
    rows = []
    for env_id in ids:
        t0 = time.perf_counter()
        single_rate, vec_rate, active, dt, k = task_speed(env_id, args.seconds)
        rows.append((env_id, single_rate, vec_rate, active, dt, k))
        print(f"{env_id:28s} single {single_rate:7.1f}  vector N=16 {vec_rate:7.1f} env-steps/s "
              f"({active:.0f} active, dt {dt:.3g} s, {k} DEM steps/step; "
              f"{time.perf_counter() - t0:.0f} s)", flush=True)
    load = os.getloadavg()
    table = ["| task | single env (env-steps/s) | native vector env N=16, 2 threads (env-steps/s) "
             "| >= 100 | active particles (first 5 steps) | dt (s) | DEM steps per env step |",
             "|---|---|---|---|---|---|---|"]
    table += [f"| `{a}` | {b:.1f} | {c:.1f} | {'yes' if c >= 100 else 'no'} | {d:.0f} | "
              f"{e:.3g} | {f} |" for a, b, c, d, e, f in rows]
    text = "\n".join(table) + (
        f"\n\n`python benchmarks/env_speed.py {' '.join(args.argv)}` "
        f"({time.strftime('%Y-%m-%d', time.gmtime())}; {args.seconds:g} s timing window per "
        f"case; load average at the end {load[0]:.2f} / {load[1]:.2f} / {load[2]:.2f} "
        f"(1 / 5 / 15 min) on {os.cpu_count()} cores of an {machine_info()['cpu']}: the "
        "machine is shared, so these are lower bounds).")
    replace_block(args.markdown or ROOT_DOCS / "speed.md", "task-speed", text)
    print(text)
    return 0


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seconds", type=float, default=5.0, help="timing window per case (s)")
    parser.add_argument("--markdown", default=None, help="write the table to this file")
    parser.add_argument("--feeder", action="store_true", help="the feeder plant scene")
    parser.add_argument("--task", action="append", default=None,
                        help="a registered task id (repeatable): single and vector N=16")
    parser.add_argument("--all", action="store_true", help="every registered task")
    args = parser.parse_args(argv)
    args.argv = sys.argv[1:] if argv is None else list(argv)
    if args.task or args.all:
        return main_tasks(args)
    if args.feeder:
        return main_feeder(args)
    rows = []
    for label, kwargs in SETTINGS.items():
        ci = control_interval(kwargs)
        cases = [("single env", lambda: single(kwargs, args.seconds))]
        cases += [(f"native vector env N={n} (2 threads)",
                   lambda n=n: native(kwargs, n, args.seconds)) for n in (1, 4, 16)]
        try:
            import stable_baselines3  # noqa: F401
            cases.append(("SB3 SubprocVecEnv N=2", lambda: subproc(kwargs, 2, args.seconds)))
        except ImportError:
            pass
        for name, fn in cases:
            rate = fn()
            rows.append((label, name, rate, rate * ci))
            print(f"{label:14s} {name:36s} {rate:8.1f} env-steps/s  real-time x{rate * ci:6.2f}",
                  flush=True)
    table = ["| fidelity | environment | env-steps/s | real-time factor (all envs) |",
             "|---|---|---|---|"]
    table += [f"| {a} | {b} | {c:.1f} | {d:.2f} |" for a, b, c, d in rows]
    text = "\n".join(table) + "\n"
    if args.markdown:
        with open(args.markdown, "w") as fh:
            fh.write(text)
    print(text)
    return 0


if __name__ == "__main__":
    sys.exit(main())
