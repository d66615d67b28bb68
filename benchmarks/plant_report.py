"""Figures of docs/plant.md: the plant parts around the trough (vibrogym.plant).

    python benchmarks/plant_report.py scale --png docs/plant_scale.png     # ~1 min
    python benchmarks/plant_report.py feeder                                # ~1-2 min

``scale``: one episode of ``VibroConveyor-v0`` on a short open-ended trough (the paper's
particles, p = 0.81, soft contacts) at a fixed drive, with the default discharge scale
(``ScaleConfig()``: H = 0.1 m, tau = 0.05 s, 0.2 g noise, 0.1 g resolution, 50 Hz) and
one tare.  It plots the mass discharged over the lip, the mass landed on the scale (the
same steps, sqrt(2H/g) later), the noiseless lag output and the transmitted reading
(sample-and-hold), and below it the mass balance.  It also checks the run against the
closed forms: the lag output equals the superposed step responses of the landings, and
the parts of the mass balance sum to the total at every step.

``feeder``: one episode of ``VibroConveyor-v0`` on the shipped ``feeder`` scene (hopper,
3-diameter gate, 0.2 m trough, open end over the default scale, 200 particles of
p = 0.81, ``fast`` fidelity) with ``obs_mode="sensors"`` at the paper's drive
(a = 0.1 mm, f = 100 Hz), the hopper refilled from the discharged particles every
``--refill-every`` s.  It writes the picture of the plant at the end of the run
(``draw_scene`` with the scale: hopper level, gate, trough, falling particles, scale and
its reading), the env's own ``rgb_array`` frame, and a chart of the sensor observation
against the true values (scale, hopper level, laser, surface velocity).  Add a
subcommand per new plant part.
"""
from __future__ import annotations

import argparse
import math

import gymnasium as gym
import numpy as np

import vibrogym  # noqa: F401  (registers the ids)
from vibrogym.env.task import plant_info
from vibrogym.plant import PARTS, DischargeScale, ScaleConfig

SCENE = dict(scene="paper", stiffness_scale=100.0, flat_ratio=0.81, control_interval=0.02,
             scene_overrides=dict(right_end="open", n_particles=24, trough_length=0.08,
                                  fill_width=0.06))
ACTION = np.array([0.6, 0.0], dtype=np.float32)     # a = 0.23 mm, f = 80 Hz: conveys fast


def run_scale(duration: float, tare_at: float, seed: int = 0) -> dict:
    """One episode; returns the time series of the chart and the closed-form checks."""
    env = gym.make("VibroConveyor-v0", max_episode_steps=None, **SCENE).unwrapped
    _obs, info = env.reset(seed=seed)
    sim, scale = env.sim, env.scale
    # a noiseless, unquantised, 1 kHz twin fed the same events: the lag output y(t)
    twin = DischargeScale(ScaleConfig(noise_std=0.0, resolution=0.0, sample_rate=1000.0,
                                      drop_height=scale.config.drop_height,
                                      time_constant=scale.config.time_constant),
                          np.random.default_rng(0), sim.scene.gravity, sim.time)
    out = {k: [] for k in ("t", "y_t", "y", "sample_t", "sample_v")}
    steps = {k: [] for k in ("t",) + PARTS}
    steps["t"].append(sim.time)                 # the reset's balance
    for p in PARTS:
        steps[p].append(info["mass_balance"][p])
    events, tared, balance_err = [], None, 0.0
    n_steps = int(round(duration / env.cfg.control_interval))
    for _ in range(n_steps):
        t_before = sim.time
        _obs, _r, term, _tr, info = env.step(ACTION)
        idx, times = sim.discharged_since(t_before)
        events += list(times)
        twin.take_discharges(sim, t_before)
        out["y_t"] += list(twin.last_samples[0])
        out["y"] += list(twin.last_samples[1])
        out["sample_t"] += list(scale.last_samples[0])
        out["sample_v"] += list(scale.last_samples[1])
        mb = info["mass_balance"]
        balance_err = max(balance_err, abs(sum(mb[p] for p in PARTS) - mb["total"]))
        steps["t"].append(sim.time)
        for p in PARTS:
            steps[p].append(mb[p])
        if tared is None and sim.time >= tare_at:
            tared = (sim.time, env.tare_scale())
            twin.tare()
            after = plant_info(env.ledger, sim, scale)["mass_balance"]   # the tare's balance
            steps["t"].append(sim.time)
            for p in PARTS:
                steps[p].append(after[p])
        if term:
            break
    g, h, tau = sim.scene.gravity, scale.config.drop_height, scale.config.time_constant
    t_fall = math.sqrt(2 * h / g)
    m = sim.scene.particle_mass
    land = np.array(events) + t_fall
    yt = np.array(out["y_t"])
    if tared is None:
        ref = (m * np.where(yt[:, None] >= land[None, :],
                            1 - np.exp(-(yt[:, None] - land[None, :]) / tau), 0)).sum(1)
        closed_err = float(np.max(np.abs(np.array(out["y"]) - ref))) if yt.size else 0.0
    else:    # before the tare (y is reset there)
        keep = yt < tared[0]
        ref = (m * np.where(yt[keep, None] >= land[None, :],
                            1 - np.exp(-(yt[keep, None] - land[None, :]) / tau), 0)).sum(1)
        closed_err = float(np.max(np.abs(np.array(out["y"])[keep] - ref)))
    return dict(out, steps=steps, events=np.array(events), t_fall=t_fall, mass=m, tare=tared,
                closed_err=closed_err, balance_err=balance_err, total=info["mass_balance"]["total"],
                config=scale.config)


def plot_scale(res: dict, png: str) -> None:
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    g = 1e3     # kg -> g
    fig, (ax, bx) = plt.subplots(2, 1, figsize=(9, 7), sharex=True,
                                 gridspec_kw=dict(height_ratios=(3, 2)))
    ev, m, tf = res["events"], res["mass"], res["t_fall"]
    t_end = res["steps"]["t"][-1]
    tare_t = res["tare"][0] if res["tare"] else math.inf

    grid = np.linspace(0.0, t_end, 4001)

    def count(times, t_cut=math.inf):
        """m x (events <= t), less those before the tare once it happened (g)."""
        n = np.searchsorted(np.sort(times), grid, side="right")
        if math.isfinite(t_cut):
            n = np.where(grid >= t_cut, n - np.searchsorted(np.sort(times), t_cut, "right"), n)
        return n * m * g

    ax.plot(grid, count(ev), color="0.6", lw=1.2, drawstyle="steps-post",
            label="discharged over the lip (cumulative)")
    ax.plot(grid, count(ev + tf, tare_t), color="tab:blue", lw=1.2, drawstyle="steps-post",
            label=f"landed on the scale, M(t) (fall {tf * 1e3:.0f} ms later)")
    ax.plot(np.array(res["y_t"]), np.array(res["y"]) * g, color="tab:orange", lw=1.5,
            label=f"load cell, first-order lag y(t) (tau = {res['config'].time_constant:g} s)")
    ax.step(np.array(res["sample_t"]), np.array(res["sample_v"]) * g, where="post",
            color="k", lw=0.9, label=f"reading: samples at {res['config'].sample_rate:g} Hz, "
            f"noise {res['config'].noise_std * g:g} g, step {res['config'].resolution * g:g} g")
    if res["tare"]:
        ax.axvline(tare_t, color="tab:red", ls="--", lw=0.8)
        ax.text(tare_t, ax.get_ylim()[1] * 0.95, " tare", color="tab:red", va="top")
    ax.set_ylabel("mass (g)")
    ax.set_title("Discharge scale under the open end (VibroConveyor-v0, 24 particles, "
                 "a = 0.23 mm, f = 80 Hz)", fontsize=10)
    ax.legend(fontsize=8, loc="upper left")
    st = res["steps"]
    colors = {"hopper": "tab:purple", "trough": "tab:green", "falling": "tab:orange",
              "scale": "tab:blue", "removed": "0.5"}
    bx.stackplot(np.array(st["t"]), *[np.array(st[p]) * g for p in PARTS],
                 labels=list(PARTS), colors=[colors[p] for p in PARTS], step="post")
    bx.axhline(res["total"] * g, color="k", lw=0.8, ls=":", label="total")
    bx.set_ylabel("info['mass_balance'] (g)")
    bx.set_xlabel("time (s)")
    bx.legend(fontsize=8, loc="lower center", bbox_to_anchor=(0.5, 1.0), ncol=6, frameon=False)
    bx.set_ylim(0, res["total"] * g * 1.05)
    fig.tight_layout()
    fig.savefig(png, dpi=110)
    plt.close(fig)


FEEDER = dict(scene="feeder", obs_mode="sensors", render_mode="rgb_array",
              max_episode_steps=None)
PAPER_DRIVE = np.array([2 * (1e-4 - 2e-5) / (3e-4 - 2e-5) - 1, 0.5], dtype=np.float32)


def run_feeder(duration: float, refill_every: float, seed: int = 0) -> dict:
    """One feeder episode (see the module docstring); returns the series and the env."""
    from vibrogym.plant.sensors import laser_height, surface_velocity
    env = gym.make("VibroConveyor-v0", **FEEDER).unwrapped
    obs, info = env.reset(seed=seed)
    names = env.obs_names
    sim = env.sim
    cols = {"t": [], "obs": [], "reading": [], "filtered": [], "level": [], "laser": [],
            "v_surf": [], "refills": [], "balance_err": 0.0}
    every = max(1, int(round(refill_every / env.cfg.control_interval)))
    n_steps = int(round(duration / env.cfg.control_interval))
    for k in range(1, n_steps + 1):
        obs, _r, term, _tr, info = env.step(PAPER_DRIVE)
        if k % every == 0:
            cols["refills"].append((sim.time, env.refill_hopper()))
        mb = env.plant_info()["mass_balance"]
        cols["balance_err"] = max(cols["balance_err"], abs(sum(mb[p] for p in PARTS)
                                                           - mb["total"]))
        cols["t"].append(sim.time)
        cols["obs"].append(obs)
        cols["reading"].append(env.scale.reading)
        cols["filtered"].append(env.scale.filtered)
        cols["level"].append(sim.hopper_level)
        cols["laser"].append(laser_height(sim, env.observer.laser_x))
        cols["v_surf"].append(surface_velocity(sim))
    while env.scale.n_falling == 0 and not term:      # end on a frame with particles falling
        obs, _r, term, _tr, info = env.step(PAPER_DRIVE)
    return dict(cols, env=env, names=names, info=info)


def plot_feeder(res: dict, png: str, frame_png: str, sensors_png: str) -> None:
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from vibrogym.picture import save_flow_pattern
    env = res["env"]
    sim = env.sim
    save_flow_pattern(sim, png, scale=env.scale, title=(
        f"feeder (VibroConveyor-v0, scene='feeder'): t = {sim.time:.2f} s, "
        f"hopper {sim.hopper_level}, trough {sim.n_in_trough}, falling {env.scale.n_falling}, "
        f"scale {env.scale.reading * 1e3:.1f} g"))
    plt.imsave(frame_png, env.render())
    names, obs = res["names"], np.array(res["obs"])
    t = np.array(res["t"])
    sc = sim.scene
    fig, axes = plt.subplots(4, 1, figsize=(9, 9), sharex=True)
    m_f = env.observer.mass_scale
    newest = names.index(f"scale_history_{env.sensor_suite.scale_history - 1}")
    axes[0].plot(t, np.array(res["filtered"]) * 1e3, color="tab:orange", label="load cell lag y(t)")
    axes[0].plot(t, obs[:, newest] * m_f * 1e3, "k.", ms=2, label="observed: newest scale sample")
    axes[0].set_ylabel("scale (g)")
    cap = sc.reservoir_capacity
    axes[1].plot(t, res["level"], color="tab:purple", label="hopper level (true)")
    axes[1].plot(t, obs[:, names.index("hopper_level")] * cap, "k.", ms=2, label="observed")
    for tr, n in res["refills"]:
        axes[1].axvline(tr, color="0.8", lw=0.6)
    axes[1].set_ylabel("hopper (particles)")
    h = 10 * sc.major_radius * 1e3
    axes[2].plot(t, np.array(res["laser"]) * 1e3, color="tab:green", label="laser height (true)")
    axes[2].plot(t, obs[:, names.index("laser_height")] * h, "k.", ms=2, label="observed")
    axes[2].set_ylabel("bed at 2/3 L (mm)")
    vs = env.cfg.velocity_scale * 1e3
    axes[3].plot(t, np.array(res["v_surf"]) * 1e3, color="tab:blue", label="surface velocity (true)")
    axes[3].plot(t, obs[:, names.index("surface_velocity")] * vs, "k.", ms=2, label="observed")
    axes[3].set_ylabel("surface v (mm/s)")
    axes[3].set_xlabel("time (s)")
    for ax in axes:
        ax.legend(fontsize=7, loc="upper left")
    axes[0].set_title("feeder, obs_mode='sensors' (default SensorSuite): observation vs true value",
                      fontsize=10)
    fig.tight_layout()
    fig.savefig(sensors_png, dpi=110)
    plt.close(fig)


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    sub = ap.add_subparsers(dest="cmd", required=True)
    sc = sub.add_parser("scale", help="the discharge-scale chart")
    sc.add_argument("--png", default="docs/plant_scale.png")
    sc.add_argument("--duration", type=float, default=2.0, help="simulated seconds")
    sc.add_argument("--tare-at", type=float, default=1.4, help="time of the tare (s)")
    sc.add_argument("--seed", type=int, default=0)
    fd = sub.add_parser("feeder", help="a feeder run: plant picture, frame, sensor chart")
    fd.add_argument("--png", default="docs/plant_feeder.png")
    fd.add_argument("--frame-png", default="docs/plant_feeder_frame.png")
    fd.add_argument("--sensors-png", default="docs/plant_sensors.png")
    fd.add_argument("--duration", type=float, default=6.0, help="simulated seconds")
    fd.add_argument("--refill-every", type=float, default=1.0, help="s between refills")
    fd.add_argument("--seed", type=int, default=0)
    args = ap.parse_args(argv)
    if args.cmd == "feeder":
        import time
        t0 = time.perf_counter()
        res = run_feeder(args.duration, args.refill_every, args.seed)
        plot_feeder(res, args.png, args.frame_png, args.sensors_png)
        env = res["env"]
        out = env.sim.n_discharged * env.sim.scene.particle_mass
        print(f"{env.sim.time:.2f} s simulated in {time.perf_counter() - t0:.0f} s wall; "
              f"discharged {env.sim.n_discharged} particles ({out * 1e3:.0f} g, "
              f"{out / env.sim.time * 1e3:.0f} g/s); refills {sum(n for _t, n in res['refills'])}"
              f" particles; max |sum of parts - total| = {res['balance_err']:.3g} kg")
        print(f"wrote {args.png}, {args.frame_png}, {args.sensors_png}")
        return
    res = run_scale(args.duration, args.tare_at, args.seed)
    plot_scale(res, args.png)
    print(f"discharged {res['events'].size} particles of {res['mass'] * 1e3:.3f} g; fall "
          f"time {res['t_fall'] * 1e3:.1f} ms; tare at {res['tare'][0] if res['tare'] else '-'} s")
    print(f"max |lag output - closed form (superposed step responses)| = "
          f"{res['closed_err']:.3g} kg")
    print(f"max |sum of mass-balance parts - total| = {res['balance_err']:.3g} kg "
          f"(total {res['total'] * 1e3:.3f} g)")
    print(f"wrote {args.png}")


if __name__ == "__main__":
    main()
