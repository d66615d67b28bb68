"""A level-model surrogate of ``VibroSurge-v0`` that sized its disturbances (no DEM).

The hopper is an integrator of the dumps (spill above the capacity), the output the
commanded flow times a plant gain U(0.9, 1.1) (the flow map's error on another plant),
0.3 s of transport delay and 1.1 particles/s of 1 s-window noise (what the DEM feeder
shows, docs/tasks.md), the reward the task's.  The random policy draws amplitude and
frequency uniformly and gets the flow map's flow at the amplitude a f / 100 Hz.  The last
table asks what a causal controller can gain over the reference: given the true level,
with a nonlinear gain, with an inflow estimated from the level by mass balance, and with
the upstream rate signal (``supply_rate``) as a feed-forward.  It runs
the gates' controllers on 30 seeds per design in seconds, where the DEM costs about a
CPU-minute per episode; docs/tasks.md quotes its tables.

    python benchmarks/surge_surrogate.py
"""
from __future__ import annotations

import numpy as np

FLOW = np.array([(0.0, 2.0e-5), (0.0071, 3.0e-5), (0.0262, 4.0e-5), (0.0343, 5.0e-5),
                 (0.0485, 6.5e-5), (0.0697, 8.0e-5), (0.0989, 1.0e-4), (0.1332, 1.3e-4),
                 (0.1696, 1.7e-4), (0.1978, 2.2e-4), (0.23, 3e-4)])   # kg/s, m (3e-4: extrapolated)
M = 0.00606          # kg per particle (p = 0.81)


def episode(policy, seed, C=80, size=(10, 40), interval=(2, 4), ratio=2.5, changing=True,
            spread=None, T=30.0, dt=0.1, level_noise=3.0, level_delay=2, gain_sd=0.1,
            strata=0, segment=(8.0, 12.0), supply_max=None):
    """One episode; returns (return, spilt particles, starved s).  ``spread``: the first
    design (a stationary factor U(1 - spread, 1 + spread)) instead of ``ratio``.
    ``strata`` K > 0: the log-range is cut into K equal strata and every K consecutive
    segments visit each stratum once, in a random order (``SurgeConfig.supply_strata``).
    ``segment``: the range (s) of a supply rate's duration before it is redrawn.
    ``supply_max``: a cap on the factor (units of Q_nom; None: none)."""
    rng = np.random.default_rng(seed)
    order = []

    def factor():
        if spread is not None:
            return rng.uniform(1 - spread, 1 + spread)
        u = rng.uniform()
        if strata:
            if not order:
                order.extend(rng.permutation(strata))
            u = (order.pop(0) + u) / strata
        c = float(np.exp((2 * u - 1) * np.log(ratio)))
        return c if supply_max is None else min(c, supply_max)
    seg_t, seg_c = [0.0], [factor()]
    while changing and seg_t[-1] < T + 5:
        seg_t.append(seg_t[-1] + rng.uniform(*segment))
        seg_c.append(factor())

    def c_at(t):
        return seg_c[int(np.searchsorted(seg_t, t, "right")) - 1]
    g = rng.uniform(1 - gain_sd, 1 + gain_sd)
    qn = np.mean(size) / np.mean(interval)            # particles/s
    times, sizes = [], []
    t = rng.uniform() * rng.uniform(*interval) / c_at(0.0)
    while t < T + 5:
        times.append(t)
        sizes.append(int(rng.integers(size[0], size[1] + 1)))
        t += rng.uniform(*interval) / c_at(t)
    L, di, ret, spilt, starved = C / 2, 0, 0.0, 0, 0
    pipe, win, levels, state = [0.0] * 3, [], [C / 2] * (level_delay + 1), {}
    for k in range(int(round(T / dt))):
        tk = k * dt
        qin = c_at(tk) * qn
        d = 0
        while di < len(times) and times[di] <= tk + 1e-12:
            d += sizes[di]
            di += 1
        take = min(d, C - L)
        sp = d - take
        L += take
        measured = levels[-1 - level_delay] + rng.normal(0, level_noise)
        q = policy(tk, measured, L, state, dict(C=C, qn=qn, qin=qin, dt=dt, dmax=size[1], rng=rng))
        out = min(max(q, 0.0) * g * dt, L)
        L -= out
        pipe.append(out)
        win = (win + [pipe.pop(0)])[-10:]
        q1 = sum(win) / (len(win) * dt) + rng.normal(0, 1.1)
        levels.append(L)
        st = L <= 0 and q1 < 0.25 * qn
        ret += -((q1 - qin) / qn) ** 2 - sp / (qn * dt) - float(st)
        spilt += sp
        starved += st
    return ret, spilt, starved * dt


def constant(f):
    return lambda t, lm, L, s, p: f * p["qn"]


def random_drive(t, lm, L, s, p):
    a, f = p["rng"].uniform(2e-5, 3e-4), p["rng"].uniform(40, 120)
    return np.interp(a * f / 100, FLOW[:, 1], FLOW[:, 0]) / M


def reference(t, lm, L, s, p):          # SurgeLevelP: filtered measured level, gain Q_nom / D_max
    lf = s.get("lf", lm) + (1 - np.exp(-p["dt"] / 0.5)) * (lm - s.get("lf", lm))
    s["lf"] = lf
    return p["qn"] * (1 + (lf - p["C"] / 2) / p["dmax"])


def oracle(t, lm, L, s, p):             # SurgeOracle: true level, true supply rate
    return p["qin"] + (L - p["C"] / 2) / 10.0


def true_level(t, lm, L, s, p):         # the reference given the true level (no sensor, no filter)
    return p["qn"] * (1 + (L - p["C"] / 2) / p["dmax"])


def asymmetric(t, lm, L, s, p):         # the reference with a 1.4x gain above the set level
    lf = s.get("lf", lm) + (1 - np.exp(-p["dt"] / 0.5)) * (lm - s.get("lf", lm))
    s["lf"] = lf
    e = lf - p["C"] / 2
    return p["qn"] * (1 + e / (p["dmax"] * (0.7 if e > 0 else 1.0)))


def mass_balance_ff(window_s=5.0, weight=0.5):
    """The reference plus a feed-forward of the inflow estimated from the measured level
    by mass balance over ``window_s`` (dL/dt + the commanded outflow), ``weight`` of it."""
    def pol(t, lm, L, s, p):
        q_ref = reference(t, lm, L, s, p)
        hist = s.setdefault("h", [])
        hist.append((lm, s.get("q", p["qn"])))
        n = int(round(window_s / p["dt"]))
        del hist[:-n]
        est = ((hist[-1][0] - hist[0][0]) / (len(hist) * p["dt"]) + np.mean([h[1] for h in hist])
               if len(hist) == n else p["qn"])
        s["q"] = q = max(q_ref + weight * (est - p["qn"]), 0.0)
        return q
    return pol


def signal_ff(noise=0.1, delay_s=1.0):
    """The reference plus a feed-forward of the upstream rate signal (SurgeConfig.supply_*):
    the supply-rate factor ``delay_s`` late with additive noise ``noise`` (units of Q_nom)."""
    def pol(t, lm, L, s, p):
        q_ref = reference(t, lm, L, s, p)
        hist = s.setdefault("c", [])
        hist.append(p["qin"] / p["qn"])
        c = hist[max(0, len(hist) - 1 - int(round(delay_s / p["dt"])))] + p["rng"].normal(0, noise)
        return q_ref + (c - 1.0) * p["qn"]
    return pol


POLICIES = [("random", random_drive), ("constant 1.0", constant(1.0)),
            ("constant 1.15", constant(1.15)), ("constant 1.3", constant(1.3)),
            ("reference", reference), ("oracle", oracle)]


CAUSAL = [("random", random_drive), ("reference", reference), ("oracle", oracle),
          ("true level", true_level), ("asymmetric gain", asymmetric),
          ("mass-balance ff 5 s x0.5", mass_balance_ff(5.0, 0.5)),
          ("mass-balance ff 5 s x1", mass_balance_ff(5.0, 1.0)),
          ("signal ff (easy: 0.05, 0.5 s)", signal_ff(0.05, 0.5)),
          ("signal ff (medium: 0.1, 1 s)", signal_ff(0.1, 1.0)),
          ("signal ff (hard: 0.2, 2 s)", signal_ff(0.2, 2.0))]


def gates(n=30, policies=None, **design):
    res = {name: np.array([episode(pol, s, **design) for s in range(n)])
           for name, pol in (policies or POLICIES)}
    jr, jref = res["random"][:, 0].mean(), res["reference"][:, 0].mean()
    ref = res["reference"][:, 0]
    cells = [f"{name} {v[:, 0].mean():.0f} +- {v[:, 0].std():.0f} (S {100 * (v[:, 0].mean() - jr) / (jref - jr):.0f}"
             f"; paired {np.mean(v[:, 0] - ref):+.0f} +- {np.std(v[:, 0] - ref) / np.sqrt(n):.0f})"
             for name, v in res.items()]
    print(design, "; ".join(cells), flush=True)


if __name__ == "__main__":
    gates(spread=0.3, changing=False)          # first design: stationary supply +-30 %
    gates(ratio=2.0)
    gates(ratio=2.5)                           # shipped medium
    gates(ratio=3.0)
    gates(ratio=2.5, strata=3)                 # each episode visits low, middle and high rates
    gates(ratio=3.0, strata=3)
    # what a causal controller can gain over the reference, without and with the upstream
    # rate signal (the shipped medium; "paired": mean return difference from the reference
    # on the same episodes +- its standard error)
    gates(ratio=2.5, policies=CAUSAL)
