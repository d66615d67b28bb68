"""Ellipse contact geometry against independent references.

Reference: penetration depth by brute force from densely sampled boundary
points (support values are maxima over 1440 boundary samples, normals over
2880 directions, then refined on a finer local grid) -- it shares no formula
with the closed-form support function of the solver.
Tolerance: overlap error < 1e-3 of the minor semi-axis (the issue's bar).
"""
import math

import numpy as np
import pytest

from vibrogym.dem.geometry import ellipse_normal, line_contact, pair_contact

from vibrogym.studies.reference import boundary, brute_overlap
from vibrogym.studies.reference import random_overlapping_pairs as _pairs


def random_overlapping_pairs(n, seed, flat_ratio_range=(0.3, 1.0)):
    """(ci, thi, ri, bi, cj, thj, rj, bj) of ``n`` random overlapping pairs."""
    return [q[:8] for q in _pairs(n, seed, flat_ratio_range)]


def test_ellipse_overlap_matches_brute_force_reference():
    pairs = random_overlapping_pairs(1000, seed=1)
    worst = 0.0
    for ci, thi, ri, bi, cj, thj, rj, bj in pairs:
        dx, dy = cj[0] - ci[0], cj[1] - ci[1]
        phi, overlap, iters, fallback, converged = ellipse_normal(
            dx, dy, thi, ri, bi, thj, rj, bj, 0.0, False, 1e-12, 30)
        assert converged, "cold-start solve failed to converge"
        ref, ref_phi = brute_overlap(ci, thi, ri, bi, cj, thj, rj, bj)
        err = abs(overlap - ref) / min(bi, bj)
        worst = max(worst, err)
        assert err < 1e-3, (overlap, ref)
        dphi = abs(math.remainder(phi - ref_phi, 2 * math.pi))
        assert dphi < 2e-2
    assert worst < 1e-3


def test_warm_start_converges_quickly_and_to_the_same_normal():
    pairs = random_overlapping_pairs(300, seed=2)
    for ci, thi, ri, bi, cj, thj, rj, bj in pairs:
        dx, dy = cj[0] - ci[0], cj[1] - ci[1]
        phi, overlap, _, _, ok = ellipse_normal(dx, dy, thi, ri, bi, thj, rj, bj, 0.0, False, 1e-12, 30)
        # a slightly moved configuration, warm-started from the old normal
        phi2, overlap2, iters, fallback, ok2 = ellipse_normal(
            dx + 1e-4, dy, thi + 1e-3, ri, bi, thj, rj, bj, phi, True, 1e-12, 30)
        phi3, overlap3, _, _, _ = ellipse_normal(
            dx + 1e-4, dy, thi + 1e-3, ri, bi, thj, rj, bj, 0.0, False, 1e-12, 30)
        assert ok and ok2 and not fallback
        assert iters <= 5
        if overlap3 > 0.0:
            assert abs(overlap2 - overlap3) < 1e-12
            assert abs(math.remainder(phi2 - phi3, 2 * math.pi)) < 1e-8
        else:   # the move separated them: the warm solve must say so too
            assert overlap2 < 0.0


def test_swapping_particles_gives_opposite_normal_and_same_contact_point():
    rng = np.random.default_rng(3)
    for ci, thi, ri, bi, cj, thj, rj, bj in random_overlapping_pairs(200, seed=4):
        dx, dy = cj[0] - ci[0], cj[1] - ci[1]
        a = pair_contact(dx, dy, thi, ri, bi, thj, rj, bj, 0.0, False, 1e-12, 30)
        b = pair_contact(-dx, -dy, thj, rj, bj, thi, ri, bi, 0.0, False, 1e-12, 30)
        assert abs(a[0] - b[0]) < 1e-12                       # same overlap
        assert abs(a[1] + b[1]) < 1e-9 and abs(a[2] + b[2]) < 1e-9   # opposite normal
        # contact point in world coordinates: c_i + a_i  ==  c_j + b_j
        assert abs((ci[0] + a[3]) - (cj[0] + b[3])) < 1e-9
        assert abs((ci[1] + a[4]) - (cj[1] + b[4])) < 1e-9
    del rng


def test_disk_path_is_the_exact_disk_formula():
    rng = np.random.default_rng(5)
    for _ in range(200):
        ri, rj = rng.uniform(0.5, 1.5, size=2)
        phi = rng.uniform(-math.pi, math.pi)
        dist = (ri + rj) * rng.uniform(0.9, 0.999)
        dx, dy = dist * math.cos(phi), dist * math.sin(phi)
        res = pair_contact(dx, dy, 0.3, ri, ri, 1.1, rj, rj, 0.0, False, 1e-12, 30)
        assert res[0] == ri + rj - math.sqrt(dx * dx + dy * dy)
        assert res[6] == 0     # no iterations: closed form
        # the general ellipse solver agrees with the disk formula for p = 1
        phi_e, ovl_e, _, _, ok = ellipse_normal(dx, dy, 0.3, ri, ri, 1.1, rj, rj, 0.0, False, 1e-13, 30)
        assert ok and abs(ovl_e - res[0]) < 1e-12
        assert abs(math.remainder(phi_e - phi, 2 * math.pi)) < 1e-9


def test_line_contact_closed_form():
    r, b = 1.0, 0.5
    for th in np.linspace(0, math.pi, 13):
        # floor y = 0, inward normal (0, 1); centre at height y0
        y0 = 0.6
        overlap, qx, qy = line_contact(0.2, y0, math.cos(th), math.sin(th), r, b, 0.0, 0.0, 0.0, 1.0)
        pts = boundary(0.2, y0, th, r, b, 20000)
        lowest = pts[:, 1].min()
        assert abs(overlap - (-lowest)) < 1e-6
        k = int(np.argmin(pts[:, 1]))
        assert abs(qx - pts[k, 0]) < 1e-3
        assert abs(qy - 0.5 * lowest) < 1e-6


@pytest.mark.parametrize("flat_range", [(0.2, 0.3), (0.1, 0.2)])
def test_very_flat_ellipses_still_match_the_brute_force_reference(flat_range):
    """Flat ratios down to 0.1 (the stability study's low end): cold solves converge and the
    overlap stays within 1e-3 of the minor semi-axis (same bar as above)."""
    for ci, thi, ri, bi, cj, thj, rj, bj in random_overlapping_pairs(150, 7, flat_range):
        dx, dy = cj[0] - ci[0], cj[1] - ci[1]
        phi, overlap, iters, fallback, converged = ellipse_normal(
            dx, dy, thi, ri, bi, thj, rj, bj, 0.0, False, 1e-12, 30)
        assert converged
        ref, _ = brute_overlap(ci, thi, ri, bi, cj, thj, rj, bj)
        assert abs(overlap - ref) < 1e-3 * min(bi, bj), (overlap, ref)
