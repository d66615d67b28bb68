"""VibroDosing-v1: the first gate reading's episode returns against each episode's draws.

    python benchmarks/dosing_line_draws.py

Resets the env on the 10 evaluation episodes of docs/tasks.md's first reading (seeds
10000 + k, piles 100 + k % 4, medium, test_interp) and prints each episode's plant and
task draws (wall and particle friction, incline, drop height, the lot change's time and
factor, the mean target and supply noise over the first 45 fills) beside the reference's
and the oracle's returns (copied from benchmarks/data/tasks_report.jsonl), then the
correlation of each draw with the returns.  Resets only: about a minute.
"""
import numpy as np, gymnasium as gym, vibrogym
ref = [25, 32, 27, 15, 18, 33, 31, 20, 5, 29]; orc = [36, 32, 36, 26, 37, 37, 40, 35, 23, 34]
env = gym.make("VibroDosing-v1", difficulty="medium", plant_split="test_interp")
rows = []
for k in range(10):
    obs, info = env.reset(seed=10000 + k, options={"pile_index": 100 + k % 4})
    t = env.unwrapped.task
    sc = env.unwrapped.sim.scene
    lot = t.lot_times[0] if t.lot_times else (None, 1.0)
    rows.append(dict(k=k, ref=ref[k], orc=orc[k], mu_pw=round(sc.friction_pw, 3), mu_pp=round(sc.friction_pp, 3),
                     angle=round(getattr(sc, "trough_angle_deg", 0.0), 2), drop=round(t.drop_height, 3),
                     lot_t=None if lot[0] is None else round(lot[0], 1), lot_f=round(lot[1], 2),
                     tmean=round(1e3 * np.mean(t.targets[:45]), 1), supply=round(float(np.mean(t.supply[:45])), 3)))
    print(rows[-1], flush=True)
for name in ("mu_pw", "mu_pp", "angle", "drop", "lot_f", "tmean", "supply"):
    x = np.array([r[name] for r in rows], float)
    if x.std() > 0:
        print(name, "r(ref) %.2f r(orc) %.2f" % (np.corrcoef(x, ref)[0, 1], np.corrcoef(x, orc)[0, 1]))
