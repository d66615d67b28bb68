"""Pictures of a simulation: the particles and the vessel at one instant.

This module owns drawing only.  :func:`draw_scene` draws the particles of a
:class:`vibrogym.Simulation` as ellipses (trough frame, shown in mm) together
with the vessel floor and walls at the vessel's current displacement (or the
period boundaries of a periodic scene); :func:`save_flow_pattern` writes such a
picture to a PNG with the non-interactive Agg backend.  It reads the
simulation's public state and never changes it.  matplotlib is imported lazily,
so importing :mod:`vibrogym` does not pull it in.
"""
from __future__ import annotations

from pathlib import Path

import numpy as np

__all__ = ["draw_scene", "save_flow_pattern"]

MM = 1e3                      # plot unit: millimetres per metre
COLOR_BY = ("speed", "none")
_FACE = "#4c72b0"             # particle colour when color_by = "none"
_WALL = "#333333"


def _particle_speeds(sim, act: np.ndarray) -> np.ndarray:
    """Speed of each active particle relative to the vessel (m/s)."""
    vel = sim.velocities[act]
    _x, _y, vvx, vvy = sim.vessel
    return np.hypot(vel[:, 0] - vvx, vel[:, 1] - vvy)


def _x_extent(sim, act: np.ndarray) -> tuple[float, float]:
    """x range to show (m): the particles plus a margin, and at least the left wall."""
    sc = sim.scene
    X, _Y, _vx, _vy = sim.vessel
    margin = 3.0 * sc.major_radius
    if sc.is_periodic:
        return -margin, sc.trough_length + margin
    lo, hi = X, X + min(sc.trough_length, sc.fill_width)   # the wall and the initial pile
    if act.any():
        x = sim.positions[act, 0]
        lo, hi = min(lo, float(x.min())), max(hi, float(x.max()))
    hi = min(hi, X + sc.trough_length) if sc.right_end == "wall" else hi
    return lo - margin, hi + margin


def draw_scene(sim, ax=None, *, color_by: str = "speed", title: str | None = None):
    """Draw the particles of ``sim`` and its vessel on ``ax`` (a new figure when None).

    Particles in the trough are ellipses with the scene's semi-axes at
    ``sim.positions`` rotated by ``sim.angles``; ``color_by="speed"`` colours
    them by speed relative to the vessel (colour bar in mm/s), ``"none"``
    draws them in one colour.  The floor is drawn at the vessel's current
    height from its left end to the right end, with a left wall when
    ``scene.left_wall`` and a right wall when ``scene.right_end == "wall"``;
    a periodic scene shows its period boundaries x = 0 and x = trough_length
    dashed.  Axes are in mm with equal aspect.  Returns ``ax``.
    """
    if color_by not in COLOR_BY:
        raise ValueError(f"color_by = {color_by!r} is invalid: must be one of "
                         + ", ".join(repr(c) for c in COLOR_BY))
    import matplotlib.pyplot as plt
    from matplotlib.collections import PatchCollection
    from matplotlib.patches import Ellipse

    if ax is None:
        _fig, ax = plt.subplots(figsize=(10, 3))
    sc = sim.scene
    act = sim.active
    pos = sim.positions[act] * MM
    ang = np.degrees(sim.angles[act])
    w, h = 2.0 * sc.major_radius * MM, 2.0 * sc.minor_radius * MM
    X, Y, _vx, _vy = sim.vessel
    X_mm, Y_mm, L_mm = X * MM, Y * MM, sc.trough_length * MM
    r_mm = sc.major_radius * MM

    # ---- vessel
    floor_x0 = 0.0 if sc.is_periodic else X_mm
    x_lo, x_hi = (v * MM for v in _x_extent(sim, act))
    if sc.is_periodic:   # the floor repeats: draw it across the whole view
        ax.plot([x_lo, x_hi], [Y_mm, Y_mm], color=_WALL, lw=1.5, zorder=1)
    else:
        ax.plot([floor_x0, floor_x0 + L_mm], [Y_mm, Y_mm], color=_WALL, lw=1.5, zorder=1)
    top = pos[:, 1].max() + r_mm if len(pos) else Y_mm + 2 * r_mm
    wall_h = max(top - Y_mm + 2.0 * r_mm, 4.0 * r_mm)
    if sc.left_wall and not sc.is_periodic:
        ax.plot([X_mm, X_mm], [Y_mm, Y_mm + wall_h], color=_WALL, lw=2.0, zorder=1)
    if sc.right_end == "wall":
        ax.plot([X_mm + L_mm] * 2, [Y_mm, Y_mm + wall_h], color=_WALL, lw=2.0, zorder=1)
    if sc.is_periodic:
        for xb in (0.0, L_mm):
            ax.plot([xb, xb], [Y_mm, Y_mm + wall_h], color="0.5", lw=1.0, ls="--", zorder=1)

    # ---- particles
    patches = [Ellipse((x, y), width=w, height=h, angle=a) for (x, y), a in zip(pos, ang)]
    if sc.is_periodic and len(pos):   # faint periodic images of particles crossing x = 0 or L
        for shift, near in ((L_mm, pos[:, 0] < r_mm), (-L_mm, pos[:, 0] > L_mm - r_mm)):
            ghosts = [Ellipse((x + shift, y), width=w, height=h, angle=a)
                      for (x, y), a in zip(pos[near], ang[near])]
            if ghosts:
                ax.add_collection(PatchCollection(ghosts, facecolor="0.8", edgecolor="0.5",
                                                  linewidth=0.4, alpha=0.6, zorder=1.5))
    if color_by == "speed":
        coll = PatchCollection(patches, cmap="viridis", edgecolor="k", linewidth=0.4, zorder=2)
        coll.set_array(_particle_speeds(sim, act) * MM)
        ax.add_collection(coll)
        if patches:   # a colour bar as tall as the (equal-aspect) axes
            from mpl_toolkits.axes_grid1 import make_axes_locatable
            cax = make_axes_locatable(ax).append_axes("right", size="1.5%", pad=0.08)
            ax.figure.colorbar(coll, cax=cax, label="speed rel. vessel (mm/s)")
    else:
        coll = PatchCollection(patches, facecolor=_FACE, edgecolor="k", linewidth=0.4, zorder=2)
        ax.add_collection(coll)
    if sc.flat_ratio < 1.0 or sc.rotation:   # a mark along the major axis shows orientation
        th = sim.angles[act]
        dx, dy = 0.8 * (w / 2) * np.cos(th), 0.8 * (w / 2) * np.sin(th)
        segs = np.stack([np.column_stack([pos[:, 0], pos[:, 1]]),
                         np.column_stack([pos[:, 0] + dx, pos[:, 1] + dy])], axis=1)
        from matplotlib.collections import LineCollection
        ax.add_collection(LineCollection(segs, colors="w", linewidths=0.5, zorder=3))

    ax.set_xlim(x_lo, x_hi)
    y_lo = Y_mm - 0.6 * r_mm
    ax.axhspan(y_lo - 10.0 * r_mm, Y_mm, color="0.85", zorder=0)   # the vessel body
    ax.set_ylim(y_lo, Y_mm + wall_h + r_mm)
    ax.set_aspect("equal")
    ax.set_xlabel("x (mm)")
    ax.set_ylabel("y (mm)")
    if title is None:
        title = f"{sc.name}: t = {sim.time:.3f} s, {int(act.sum())} particles in the trough"
    ax.set_title(title, fontsize=9)
    return ax


def save_flow_pattern(sim, path, title: str | None = None, *, color_by: str = "speed",
                      dpi: int = 150) -> Path:
    """Write the picture of :func:`draw_scene` to a PNG at ``path``; returns the path.

    The figure is wide and short (the trough is long, the pile shallow) and is
    cropped in x to the particles plus a margin, always including the left wall.
    """
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    path = Path(path)
    act = sim.active
    x_lo, x_hi = _x_extent(sim, act)
    sc = sim.scene
    pos = sim.positions[act]
    _X, Y, _vx, _vy = sim.vessel
    height = (float(pos[:, 1].max()) - Y if len(pos) else 0.0) + 5.0 * sc.major_radius
    aspect = max(height, 1e-9) / max(x_hi - x_lo, 1e-9)
    width_in = 12.0
    height_in = min(max(width_in * aspect + 1.2, 2.0), 8.0)
    fig, ax = plt.subplots(figsize=(width_in, height_in))
    try:
        draw_scene(sim, ax, color_by=color_by, title=title)
        fig.savefig(path, dpi=dpi, bbox_inches="tight", pad_inches=0.05)
    finally:
        plt.close(fig)
    return path
