"""The conveying velocity V_m of eq. (15): one definition for every measurement.

Eq. (15) of the seed paper: V_m is the mean over the particles of their displacement along
the trough per second over a measuring window.  This module owns that rule, used by
:meth:`vibrogym.Simulation.measure` (a long window in sub-windows) and by the envs (one
control interval):

* :class:`PositionSnapshot` / :func:`snapshot` -- what the rule needs from the state at a
  window's start or end: time, unwrapped x (periodic wraps and re-feeds undone), the
  vessel's x displacement, which particles are in the trough, discharged count;
* :func:`conveying_velocity` -- V_m between two snapshots, averaged over the particles in
  the trough at *both* ends.  ``relative_to_vessel=False`` measures displacements in the
  trough's rest frame (eq. (15) as written; over whole drive periods the vessel's own
  displacement cancels); ``True`` subtracts the vessel's x displacement, which removes its
  oscillation over windows shorter than a period (the env's control intervals);
* :func:`autocorrelation_time` / :func:`mean_stderr` -- the standard error of the mean of
  an autocorrelated series (the per-period V_m values of one run): Geyer's initial
  monotone sequence estimate of the integrated autocorrelation time.  This is the
  uncertainty of one run's V_m as an estimate of the long-run time average *of that
  pile*; it does not contain the pile-to-pile spread (see docs/uncertainty.md and
  :func:`vibrogym.measure_ensemble`).

SI units: m, s, m/s.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

__all__ = ["PositionSnapshot", "snapshot", "conveying_velocity", "autocorrelation_time",
           "mean_stderr"]


@dataclass(frozen=True)
class PositionSnapshot:
    """The state a V_m window needs at one instant (SI units, trough frame)."""
    time: float            # s
    x: np.ndarray          # m, unwrapped x of every particle
    vessel_x: float        # m, the vessel's x displacement
    active: np.ndarray     # bool, particles in the trough
    n_discharged: int      # particles discharged since the start


def snapshot(sim) -> PositionSnapshot:
    """The :class:`PositionSnapshot` of a :class:`vibrogym.Simulation` now (new arrays)."""
    return PositionSnapshot(sim.time, sim.unwrapped_x, sim.vessel[0], sim.active,
                            sim.n_discharged)


def conveying_velocity(before: PositionSnapshot, after: PositionSnapshot,
                       relative_to_vessel: bool = False, empty: float = math.nan) -> float:
    """V_m (m/s) of eq. (15) between two snapshots: the mean over the particles in the
    trough at both ends of their x displacement divided by the elapsed time.

    ``relative_to_vessel``: subtract the vessel's x displacement (see the module docstring).
    ``empty`` is returned when no particle stayed in the trough or no time elapsed.
    """
    span = after.time - before.time
    keep = before.active & after.active
    if span <= 0.0 or not keep.any():
        return float(empty)
    dx = after.x[keep] - before.x[keep]
    if relative_to_vessel:
        dx = dx - (after.vessel_x - before.vessel_x)
    return float(np.mean(dx) / span)


def autocorrelation_time(series) -> float:
    """Integrated autocorrelation time tau = 1 + 2 sum_{k>=1} rho_k (in samples) of a
    stationary series, by Geyer's initial monotone sequence estimator (Geyer 1992,
    "Practical Markov chain Monte Carlo", Statist. Sci. 7, 473).

    The rule, parameter-free: from the (biased, 1/n) autocovariances gamma_k, form the pair
    sums G_m = gamma_{2m} + gamma_{2m+1}; keep the initial run of positive G_m, forced to be
    non-increasing (each G_m replaced by the minimum of G_0..G_m); then
    n Var(mean) = -gamma_0 + 2 sum G_m and tau = n Var(mean) / gamma_0.  Pairing keeps
    anticorrelated (period-2) series right; the truncation at the first non-positive pair
    is conservative.  tau < 1 (anticorrelation) is kept, but not below 1/n.

    Returns NaN for fewer than 2 samples, 1/n for a constant series.  Like every
    single-series estimate it cannot see correlations longer than the series: it needs
    n >> tau (``n / tau`` = effective samples; below ~10 the estimate itself is rough and
    biased low, the subtracted mean absorbing part of the slow fluctuations).
    """
    x = np.asarray(series, dtype=float)
    n = x.size
    if n < 2 or not np.all(np.isfinite(x)):
        return math.nan
    x = x - x.mean()
    g0 = float(np.dot(x, x)) / n
    if g0 <= 0.0:
        return 1.0 / n
    spec = np.fft.rfft(x, 2 * n)                       # zero-padded: no wrap-around
    acov = np.fft.irfft(spec * np.conj(spec), 2 * n)[:n] / n
    pairs = acov[0:n - 1:2] + acov[1:n:2]
    positive = pairs > 0.0
    m = int(np.argmin(positive)) if not positive.all() else pairs.size
    gsum = float(np.minimum.accumulate(pairs[:m]).sum())
    return max((-g0 + 2.0 * gsum) / g0, 1.0 / n)


def mean_stderr(series) -> tuple[float, float, float]:
    """(mean, standard error of the mean, tau) of a stationary, possibly autocorrelated
    series: stderr = sqrt(s^2 tau / n), s^2 the sample variance (ddof 1) and tau of
    :func:`autocorrelation_time`.  For an uncorrelated series (tau = 1) this is the usual
    s / sqrt(n).  NaN stderr and tau for fewer than 2 samples."""
    x = np.asarray(series, dtype=float)
    n = x.size
    if n == 0:
        return math.nan, math.nan, math.nan
    mean = float(x.mean())
    tau = autocorrelation_time(x)
    if not math.isfinite(tau):
        return mean, math.nan, math.nan
    return mean, float(math.sqrt(x.var(ddof=1) * tau / n)), tau
