"""Steady flow of envs/surge.toml at constant amplitudes (100 Hz): the FLOW_MAP of
agents/surge_reference.py.  Runs VibroFeedRate-v0 on the surge scene (its refill keeps the
hopper topped up), disturbances off; prints Q (mean after 4 s), the sd of 1 s windows and
the bed.  Usage: python benchmarks/surge_flow_map.py 0.03,0.04,0.05,0.08 10
(amplitudes in mm, duration in s)."""
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

import sys, time, numpy as np, gymnasium as gym, vibrogym
from agents.open_loop import drive_to_action
amps = [float(a) for a in sys.argv[1].split(",")]
T = float(sys.argv[2]) if len(sys.argv) > 2 else 12.0
for a_mm in amps:
    env = gym.make("VibroFeedRate-v0", scene="envs/surge.toml", difficulty="easy",
                   max_episode_steps=10000)
    u = env.unwrapped
    t0 = time.time()
    obs, info = env.reset(seed=0, options={"disturbances": False, "schedule": "constant", "setpoint": 0.05})
    n0 = info["mass_balance_counts"]
    act, _ = drive_to_action(a_mm * 1e-3, 100.0, u.cfg.amplitude_range, u.cfg.frequency_range)
    out = []; act_n = []
    n = int(round(T / u.cfg.control_interval))
    for k in range(n):
        obs, r, term, trunc, info = env.step(act)
        out.append(info["throughput"]); act_n.append(info["n_active"])
    out = np.array(out); act_n = np.array(act_n)
    k0 = int(4 / u.cfg.control_interval)
    w = int(round(1 / u.cfg.control_interval))
    q1 = np.convolve(out, np.ones(w) / w, "valid")[k0:]
    print(f"a={a_mm:.3f}mm Q={1e3*out[k0:].mean():.1f} g/s sd1s={1e3*q1.std():.1f} bed={act_n[k0:].mean():.1f} "
          f"(min {act_n[k0:].min()} max {act_n.max()}) start_bed={act_n[0]} first_out_step={np.argmax(out>0)} "
          f"wall={time.time()-t0:.1f}s dt={info.get('dt', u.sim.dt):.3g}", flush=True)
