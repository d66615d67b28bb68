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
  :func:`vibrogym.measure_ensemble`);
* :class:`PileStats` / :class:`MeasureResult` and :func:`measure_schedule` /
  :func:`measure_result` -- the results of :meth:`vibrogym.Simulation.measure` and how a
  measuring window is cut into drive periods (shared with the ensemble measurement).

SI units: m, s, m/s.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

__all__ = ["PositionSnapshot", "snapshot", "conveying_velocity", "autocorrelation_time",
           "mean_stderr", "PileStats", "MeasureResult", "measure_schedule", "measure_result",
           "STDERR_METHOD"]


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


# ------------------------------------------------------------- results
@dataclass(frozen=True)
class PileStats:
    """State statistics of the particles in the trough (SI units, trough frame)."""
    n_active: int            # particles still in the trough
    centroid_x: float        # m, mean x relative to the vessel's left end
    centroid_y: float        # m, mean height of centres above the floor
    spread_x: float          # m, standard deviation of x
    height: float            # m, highest particle top above the floor
    kinetic_energy: float    # J, translational + rotational, lab frame
    max_speed: float         # m/s
    in_flight_fraction: float  # share of particles touching nothing (no wall, no particle)


@dataclass(frozen=True)
class MeasureResult:
    """Result of :meth:`Simulation.measure`.

    ``conveying_velocity`` is eq. (15): the mean over the particles in the
    trough for the whole window of their x displacement per second (m/s).

    ``conveying_velocity_stderr`` (m/s) is the standard error of this run's V_m as an
    estimate of the long-run time average of *this pile* (this seed, from the state the
    window starts in): from the series of per-drive-period V_m values
    (``sample_velocities``), whose correlation in time is taken into account by the
    integrated autocorrelation time (Geyer's initial monotone sequence,
    :func:`vibrogym.measurement.mean_stderr`): stderr = sqrt(s^2 tau / n).  It does
    **not** contain the pile-to-pile spread: two piles of the same scene built from
    different seeds can keep different V_m for far longer than a measuring window (on the
    periodic bed, after 2 s the seed spread is 1.8-4.8x this stderr, and it hardly shrinks
    over 20 s while this stderr does; docs/uncertainty.md).
    For an error bar that covers a rerun with another seed, use
    :func:`vibrogym.measure_ensemble` (the spread over seeds).  ``effective_samples`` =
    n / tau; below ~10 the stderr is rough and biased low (the run is short compared with
    its own correlation time).  NaN when fewer than 2 samples were taken.
    """
    conveying_velocity: float            # m/s
    conveying_velocity_stderr: float     # m/s, see the class docstring
    window_velocities: np.ndarray        # m/s, V_m of each of the n_windows sub-windows
    duration: float                      # s
    n_measured: int                      # particles in the trough for the whole window
    n_discharged: int                    # particles discharged during the window
    stats: PileStats                     # at the end of the window
    steps: int
    sample_velocities: np.ndarray = None  # m/s, V_m of each drive period (the stderr's series)
    sample_time: float = math.nan         # s, duration of one sample (one drive period)
    autocorrelation_time: float = math.nan   # s, integrated autocorrelation time of the samples
    effective_samples: float = math.nan      # samples / autocorrelation time (in samples)

    def to_dict(self) -> dict:
        out = {"conveying_velocity": self.conveying_velocity,
               "conveying_velocity_stderr": self.conveying_velocity_stderr,
               "stderr_method": STDERR_METHOD,
               "effective_samples": self.effective_samples,
               "autocorrelation_time": self.autocorrelation_time,
               "window_velocities": [float(v) for v in self.window_velocities],
               "duration": self.duration, "n_measured": self.n_measured,
               "n_discharged": self.n_discharged, "steps": self.steps}
        out.update({f"pile_{k}": v for k, v in self.stats.__dict__.items()})
        return out


STDERR_METHOD = ("per-period V_m series, integrated autocorrelation time (Geyer initial monotone "
                 "sequence); within this pile, pile-to-pile spread not included")


def measure_schedule(duration: float, n_windows: int, frequency: float, dt: float) -> list[int]:
    """Step counts of the samples of a measuring window (one definition for
    :meth:`Simulation.measure` and :func:`vibrogym.measure_ensemble`).

    The window is ``n_windows`` sub-windows of whole drive periods (each rounded to whole
    steps); each sub-window is cut into its periods, boundaries rounded to whole steps, so
    the samples are the drive periods (or the sub-windows, when one is shorter than a
    period or the frequency is 0).  Returns the ``n_windows * k`` step counts; every
    ``k``-th boundary is a sub-window boundary (``k = len(result) // n_windows``).
    """
    sub = duration / n_windows
    periods = 1
    if frequency > 0 and sub * frequency >= 1.0:
        periods = int(round(sub * frequency))
        sub = periods / frequency
    steps_per = max(1, int(round(sub / dt)))
    periods = min(periods, steps_per)
    cuts = [int(round(j * steps_per / periods)) for j in range(periods + 1)]
    chunk = [b - a for a, b in zip(cuts[:-1], cuts[1:])]
    return chunk * n_windows


def measure_result(snaps, n_windows: int, stats: PileStats, steps: int) -> MeasureResult:
    """The :class:`MeasureResult` of the snapshots taken at the boundaries of
    :func:`measure_schedule` (``snaps[0]`` at the start)."""
    per = (len(snaps) - 1) // n_windows
    wsnaps = snaps[::per]
    window_v = np.array([conveying_velocity(a, b) for a, b in zip(wsnaps[:-1], wsnaps[1:])])
    first, last = snaps[0], snaps[-1]
    v_m = conveying_velocity(first, last)
    keep = first.active & last.active
    span = last.time - first.time
    if keep.any():
        samples = np.array([float(np.mean(b.x[keep] - a.x[keep])) / (b.time - a.time)
                            for a, b in zip(snaps[:-1], snaps[1:])])
    else:
        samples = np.full(len(snaps) - 1, math.nan)
    _mean, stderr, tau = mean_stderr(samples)
    sample_time = span / max(len(samples), 1)
    return MeasureResult(v_m, stderr, window_v, span, int(keep.sum()),
                         last.n_discharged - first.n_discharged, stats, steps,
                         sample_velocities=samples, sample_time=sample_time,
                         autocorrelation_time=tau * sample_time,
                         effective_samples=len(samples) / tau if tau > 0 else math.nan)
