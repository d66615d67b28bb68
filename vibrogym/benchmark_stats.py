"""Statistics of benchmark scores: the interquartile mean and a percentile bootstrap CI.

This module owns the aggregate that learners report over runs x episodes (the
control-task protocol: "IQM +- 95 % CI", as rliable does):

* :func:`iqm` -- the interquartile mean, ``scipy.stats.trim_mean(x, 0.25)``: the mean
  of the values left after dropping ``floor(n / 4)`` of the lowest and as many of the
  highest (n = 8: the middle 4; n = 5: the middle 3).
* :func:`bootstrap_ci` -- the percentile bootstrap: ``n_boot`` resamples of x with
  replacement (same size), ``stat`` of each, and the 2.5 % / 97.5 % percentiles of those
  (``level`` = 0.95), drawn from ``numpy.random.default_rng(seed)``.
* :func:`crossed_bootstrap_ci` -- the interval of a learner's IQM over training seeds x
  evaluation episodes (``scores[i, j]``: seed i, episode j; the episodes are the same
  fixed evaluation conditions for every seed): each resample draws the seeds (rows) and,
  independently, the episodes (columns) with replacement and takes ``stat`` of the
  resampled matrix's entries (the two-way "pigeonhole" bootstrap of Owen 2007, Ann. Appl.
  Stat. 1, 519).  rliable's stratified bootstrap resamples the runs within each task;
  with one training seed (references, one-seed learners) it has zero width, while this
  one then reduces to the percentile bootstrap over episodes, so every controller's
  interval covers both sources of spread.
"""
from __future__ import annotations

from typing import Callable

import numpy as np
from scipy.stats import trim_mean

from .validation import integer, invalid, number

__all__ = ["iqm", "bootstrap_ci", "crossed_bootstrap_ci"]


def _scores(x) -> np.ndarray:
    a = np.asarray(x, dtype=float)
    if a.ndim != 1 or a.size == 0 or not np.all(np.isfinite(a)):
        invalid("x", x, "a non-empty 1-D array of finite numbers")
    return a


def iqm(x) -> float:
    """Interquartile mean of the 1-D scores ``x``: the mean after dropping the lowest and
    the highest ``floor(len(x) / 4)`` values (``scipy.stats.trim_mean(x, 0.25)``)."""
    return float(trim_mean(_scores(x), 0.25))


def bootstrap_ci(x, stat: Callable = iqm, n_boot: int = 2000, seed: int = 0,
                 level: float = 0.95) -> tuple[float, float]:
    """Percentile bootstrap ``level`` confidence interval ``(low, high)`` of ``stat(x)``.

    ``n_boot`` resamples of ``x`` (with replacement, the size of ``x``) are drawn with
    ``numpy.random.default_rng(seed)``; the interval is the ``(1 - level) / 2`` and
    ``(1 + level) / 2`` percentiles (numpy's linear rule) of ``stat`` over them.
    """
    a = _scores(x)
    n_boot = integer("n_boot", n_boot, "an integer >= 1", lambda v: v >= 1)
    seed = integer("seed", seed, "a non-negative integer", lambda v: v >= 0)
    level = number("level", level, "a number in (0, 1)", lambda v: 0.0 < v < 1.0)
    if not callable(stat):
        invalid("stat", stat, "a callable 1-D array -> number")
    rng = np.random.default_rng(seed)
    idx = rng.integers(0, a.size, size=(n_boot, a.size))
    values = np.array([float(stat(a[row])) for row in idx])
    lo, hi = np.percentile(values, [50.0 * (1.0 - level), 50.0 * (1.0 + level)])
    return float(lo), float(hi)


def crossed_bootstrap_ci(scores, stat: Callable = iqm, n_boot: int = 2000, seed: int = 0,
                         level: float = 0.95) -> tuple[float, float]:
    """Two-way percentile bootstrap ``level`` interval of ``stat`` over a seeds x episodes
    matrix ``scores`` (a 2-D array; a 1-D one is one seed): see the module docstring.

    Each of the ``n_boot`` resamples draws ``n_seeds`` row indices and then ``n_episodes``
    column indices with replacement from ``numpy.random.default_rng(seed)``; the interval
    is the ``(1 -+ level) / 2`` percentiles (numpy's linear rule) of ``stat`` of the
    resampled entries, flattened.
    """
    a = np.asarray(scores, dtype=float)
    if a.ndim == 1:
        a = a[None, :]
    if a.ndim != 2 or a.size == 0 or not np.all(np.isfinite(a)):
        invalid("scores", scores, "a non-empty seeds x episodes array of finite numbers")
    n_boot = integer("n_boot", n_boot, "an integer >= 1", lambda v: v >= 1)
    seed = integer("seed", seed, "a non-negative integer", lambda v: v >= 0)
    level = number("level", level, "a number in (0, 1)", lambda v: 0.0 < v < 1.0)
    if not callable(stat):
        invalid("stat", stat, "a callable 1-D array -> number")
    rng = np.random.default_rng(seed)
    rows = rng.integers(0, a.shape[0], size=(n_boot, a.shape[0]))
    cols = rng.integers(0, a.shape[1], size=(n_boot, a.shape[1]))
    if stat is iqm:     # vectorised: sort each resample, mean of the middle (trim_mean's cut)
        flat = np.sort(a[rows[:, :, None], cols[:, None, :]].reshape(n_boot, -1), axis=1)
        k = flat.shape[1] // 4
        values = flat[:, k:flat.shape[1] - k].mean(axis=1)
    else:
        values = np.array([float(stat(a[np.ix_(r, c)].ravel())) for r, c in zip(rows, cols)])
    lo, hi = np.percentile(values, [50.0 * (1.0 - level), 50.0 * (1.0 + level)])
    return float(lo), float(hi)
