"""Figures of docs/plant.md: the plant parts around the trough (vibrogym.plant).

    python benchmarks/plant_report.py scale --png docs/plant_scale.png     # ~1 min

``scale``: one episode of ``VibroConveyor-v0`` on a short open-ended trough (the paper's
particles, p = 0.81, soft contacts) at a fixed drive, with the default discharge scale
(``ScaleConfig()``: H = 0.1 m, tau = 0.05 s, 0.2 g noise, 0.1 g resolution, 50 Hz) and
one tare.  It plots the mass discharged over the lip, the mass landed on the scale (the
same steps, sqrt(2H/g) later), the noiseless lag output and the transmitted reading
(sample-and-hold), and below it the mass balance.  It also checks the run against the
closed forms: the lag output equals the superposed step responses of the landings, and
the parts of the mass balance sum to the total at every step.  Add a subcommand per
new plant part.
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


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    sub = ap.add_subparsers(dest="cmd", required=True)
    sc = sub.add_parser("scale", help="the discharge-scale chart")
    sc.add_argument("--png", default="docs/plant_scale.png")
    sc.add_argument("--duration", type=float, default=2.0, help="simulated seconds")
    sc.add_argument("--tare-at", type=float, default=1.4, help="time of the tare (s)")
    sc.add_argument("--seed", type=int, default=0)
    args = ap.parse_args(argv)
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
