"""Checks of a pile's geometry and of whether it can rest, before anything runs.

This module owns the rules behind ``Simulation.place`` and ``Simulation.settle`` refusing
impossible input with a ``ValueError``: a centre below the floor, an overlap with the floor,
an end wall or another particle beyond ``OVERLAP_LIMIT`` (25 %) of the minor semi-axis
(settled piles overlap by far less), and a trough steeper than the wall friction angle with
nothing holding the pile at its downhill end.  SI units, trough frame.
"""
from __future__ import annotations

import math

import numpy as np

from . import validation as V
from .dem import layout as L
from .dem.stepper import advance_world
from .world import OVERLAP_LIMIT

__all__ = ["check_walls", "check_overlaps", "check_can_rest"]


def check_walls(sim, pos: np.ndarray, ang: np.ndarray, index: np.ndarray) -> None:
    """``ValueError`` for a placed particle (centres ``pos``, angles ``ang``; ``index``: the
    particle numbers of the rows) below the floor of ``sim`` or into one of its end walls
    beyond ``OVERLAP_LIMIT``."""
    sc = sim.scene
    X, Y, _vx, _vy = sim.vessel
    r, b = sc.major_radius, sc.minor_radius
    c, s = np.cos(ang), np.sin(ang)
    half_h = np.sqrt((r * s) ** 2 + (b * c) ** 2)     # support distances along y and x
    half_w = np.sqrt((r * c) ** 2 + (b * s) ** 2)
    limit = OVERLAP_LIMIT * b
    where = {"the floor": (Y + half_h) - pos[:, 1]}
    if not sc.is_periodic and sc.left_wall:
        where["the left wall"] = (X + half_w) - pos[:, 0]
    if not sc.is_periodic and sc.right_end == "wall":
        where["the right wall"] = pos[:, 0] + half_w - (X + sc.trough_length)
    below = np.flatnonzero(pos[:, 1] < Y)
    if below.size:
        k = int(below[0])
        i = int(index[k])
        V.invalid(f"positions[{i}]", tuple(pos[k]), f"above the floor (y > {Y:.3g} m): "
                  f"particle {i}'s centre is below it")
    for name, depth in where.items():
        bad = np.flatnonzero(depth > limit)
        if bad.size:
            k = int(bad[0])
            i = int(index[k])
            V.invalid(f"positions[{i}]", tuple(pos[k]),
                      f"clear of {name}: particle {i} overlaps it by {depth[k]:.3g} m, more "
                      f"than {OVERLAP_LIMIT:.0%} of its minor semi-axis ({limit:.3g} m)")


def check_overlaps(sim) -> None:
    """``ValueError`` when two particles placed in ``sim`` overlap beyond ``OVERLAP_LIMIT``
    (the kernel computes the forces of the placed state and flags such overlaps)."""
    w = sim.world
    while True:       # forces of the placed state: the kernel flags excessive overlaps
        advance_world(0, *w.kernel_args())
        if w.istate[L.I_OVERFLOW] == 0:
            break
        w.grow_pairs(int(w.istate[L.I_OVERFLOW]))
    if w.istate[L.I_ERR] == L.ERR_OVERLAP:
        i, ratio = int(w.istate[L.I_ERR_PARTICLE]), float(w.diag[L.D_ERR_VALUE])
        w.istate[L.I_ERR] = 0
        w.reset_history()
        V.invalid("positions", f"<particle {i} at {tuple(sim.positions[i])}>",
                  f"a state without deep overlaps: particle {i} overlaps another particle"
                  + (" or the gate" if sim.scene.has_hopper else "") + " "
                  f"by {ratio:.3g} of the minor semi-axis (at most {OVERLAP_LIMIT:g})")
    w.istate[L.I_ERR] = 0


def check_can_rest(sc) -> None:
    """``ValueError`` when the scene's trough is steeper than the wall friction angle and
    nothing holds the pile at its downhill end (it would slide forever)."""
    alpha = sc.trough_angle
    if abs(math.tan(alpha)) <= sc.friction_pw:
        return
    held = (not sc.is_periodic) and (sc.left_wall if alpha > 0 else sc.right_end == "wall")
    if not held:
        V.invalid("trough_angle_deg", sc.trough_angle_deg,
                  f"within the wall friction angle atan(friction_pw) = "
                  f"{math.degrees(math.atan(sc.friction_pw)):.3g} deg for scene "
                  f"'{sc.name}' to come to rest (or a wall at its downhill end)")
