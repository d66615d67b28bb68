"""Brute-force numpy references for the contact geometry (tests and the stability study).

The overlap of two ellipses from densely sampled boundary points, independent of
the Newton solver in :mod:`vibrogym.dem.geometry`: for a direction n, the gap along
n is g(n) = min over boundary points a of i and b of j of (b - a).n; the overlap is
-max_n g(n) (the separating-axis form of the common-normal problem).  Lengths in m,
angles in rad.  Slow (O(points x directions)); not used by the simulation.
"""
from __future__ import annotations

import math

import numpy as np

__all__ = ["boundary", "brute_separation", "brute_overlap", "random_overlapping_pairs"]


def boundary(cx, cy, th, r, b, n=1440):
    """``n`` points on the ellipse with centre (cx, cy), angle th, semi-axes r >= b."""
    t = np.linspace(0.0, 2.0 * math.pi, n, endpoint=False)
    x, y = r * np.cos(t), b * np.sin(t)
    c, s = math.cos(th), math.sin(th)
    return np.stack([cx + c * x - s * y, cy + s * x + c * y], axis=1)


def brute_separation(pi, pj, phis):
    """g(phi) = min over a in i, b in j of (b - a).n(phi), from sampled points."""
    n = np.stack([np.cos(phis), np.sin(phis)], axis=1)        # (m, 2)
    hi = (pi @ n.T).max(axis=0)                                # support of i along n
    hj = (-(pj @ n.T)).max(axis=0)                             # support of j along -n
    return -hi - hj


def brute_overlap(ci, thi, ri, bi, cj, thj, rj, bj):
    """(overlap m, normal angle rad) of two ellipses by a coarse-then-fine angle scan."""
    pi = boundary(ci[0], ci[1], thi, ri, bi)
    pj = boundary(cj[0], cj[1], thj, rj, bj)
    phis = np.linspace(-math.pi, math.pi, 2880, endpoint=False)
    g = brute_separation(pi, pj, phis)
    k = int(np.argmax(g))
    fine = np.linspace(phis[k] - 0.004, phis[k] + 0.004, 801)
    gf = brute_separation(pi, pj, fine)
    kf = int(np.argmax(gf))
    return -gf[kf], fine[kf]


def random_overlapping_pairs(n, seed, flat_ratio_range=(0.3, 1.0), depth_range=(1e-4, 0.1)):
    """``n`` random overlapping pairs (ci, thi, ri, bi, cj, thj, rj, bj, phi, depth).

    Particle i has r = 1; j has r in [0.7, 1.3]; flat ratios uniform in
    ``flat_ratio_range``; j is placed along a random direction phi so that the
    pair just touches and then pushed in by ``depth`` x the smaller minor semi-axis.
    """
    from ..dem.geometry import support_point

    rng = np.random.default_rng(seed)
    out = []
    while len(out) < n:
        ri, rj = 1.0, rng.uniform(0.7, 1.3)
        pi_, pj_ = rng.uniform(*flat_ratio_range, size=2)
        bi, bj = pi_ * ri, pj_ * rj
        thi, thj = rng.uniform(0, 2 * math.pi, size=2)
        phi = rng.uniform(0, 2 * math.pi)
        nx, ny = math.cos(phi), math.sin(phi)
        hi, _, _ = support_point(nx, ny, math.cos(thi), math.sin(thi), ri, bi)
        hj, _, _ = support_point(nx, ny, math.cos(thj), math.sin(thj), rj, bj)
        depth = rng.uniform(*depth_range) * min(bi, bj)
        dist = hi + hj - depth
        out.append(((0.0, 0.0), thi, ri, bi, (dist * nx, dist * ny), thj, rj, bj, phi, depth))
    return out
