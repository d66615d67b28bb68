"""Pictures of a simulation: the particles and the vessel at one instant.

This module owns the scene's picture: :func:`scene_geometry` is the one geometry
source every drawing uses (the env's numpy frame renderer, :mod:`vibrogym.env.render`,
and the matplotlib pictures here): vessel displacement, floor extent, end walls and
period boundaries, the particles in the trough with their speed relative to the vessel,
and the shifts of their periodic images.  :func:`draw_scene` draws the particles of a
:class:`vibrogym.Simulation` as ellipses (trough frame, shown in mm) together
with the vessel floor and walls at the vessel's current displacement (or the
period boundaries of a periodic scene); :func:`save_flow_pattern` writes such a
picture to a PNG with the non-interactive Agg backend.  It reads the
simulation's public state and never changes it.  matplotlib is imported lazily,
so importing :mod:`vibrogym` does not pull it in.
"""
from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from . import validation as V

__all__ = ["SceneGeometry", "scene_geometry", "draw_scene", "save_flow_pattern"]

MM = 1e3                      # plot unit: millimetres per metre
COLOR_BY = ("speed", "none")
_FACE = "#4c72b0"             # particle colour when color_by = "none"
_WALL = "#333333"


@dataclass(frozen=True)
class SceneGeometry:
    """What a picture of a simulation shows at one instant (SI units, trough frame)."""
    vessel_x: float                 # m, vessel displacement along the floor
    vessel_y: float                 # m, vessel displacement normal to the floor (floor height)
    periodic: bool                  # the floor repeats; x = 0 and x = trough_length are marks
    floor: tuple[float, float]      # m, x range of the floor (the period for a periodic trough)
    walls: tuple[float, ...]        # m, x of the end walls (moving with the vessel)
    period_marks: tuple[float, ...]  # m, x of the period boundaries (periodic trough)
    positions: np.ndarray           # m, (n, 2) centres of the particles in the trough
    angles: np.ndarray              # rad, (n,) major-axis orientations
    major_radius: float             # m
    minor_radius: float             # m
    speeds: np.ndarray              # m/s, (n,) speed relative to the vessel
    images: tuple[tuple[float, np.ndarray], ...]   # (x shift in m, mask) of periodic images

    def with_images(self):
        """(shift, mask) pairs to draw: the particles themselves, then their images."""
        return ((0.0, np.ones(len(self.positions), dtype=bool)),) + self.images


def scene_geometry(sim) -> SceneGeometry:
    """The :class:`SceneGeometry` of ``sim`` now.  A periodic trough's particles whose
    centre lies within one semi-major axis of x = 0 or x = L cross the boundary and get
    an image shifted by -/+ L."""
    sc = sim.scene
    X, Y, vvx, vvy = sim.vessel
    act = sim.active
    pos = sim.positions[act]
    vel = sim.velocities[act]
    r, L = sc.major_radius, sc.trough_length
    walls = []
    if sc.left_wall and not sc.is_periodic:
        walls.append(X)
    if sc.right_end == "wall":
        walls.append(X + L)
    images = ((L, pos[:, 0] < r), (-L, pos[:, 0] > L - r)) if sc.is_periodic else ()
    return SceneGeometry(X, Y, sc.is_periodic, (0.0, L) if sc.is_periodic else (X, X + L),
                         tuple(walls), (0.0, L) if sc.is_periodic else (), pos,
                         sim.angles[act], r, sc.minor_radius,
                         np.hypot(vel[:, 0] - vvx, vel[:, 1] - vvy), images)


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
    ``scene.left_wall`` and a right wall when ``scene.right_end == "wall"``, and a
    hopper inlet's gate (from its edge at ``gate_height`` up) when ``left_end = "hopper"``;
    a periodic scene shows its period boundaries x = 0 and x = trough_length
    dashed.  Axes are in mm with equal aspect.  Returns ``ax``.
    """
    V.choice("color_by", color_by, COLOR_BY)
    import matplotlib.pyplot as plt
    from matplotlib.collections import PatchCollection
    from matplotlib.patches import Ellipse

    if ax is None:
        _fig, ax = plt.subplots(figsize=(10, 3))
    sc = sim.scene
    act = sim.active
    geo = scene_geometry(sim)
    pos = geo.positions * MM
    ang = np.degrees(geo.angles)
    w, h = 2.0 * geo.major_radius * MM, 2.0 * geo.minor_radius * MM
    Y_mm = geo.vessel_y * MM
    r_mm = geo.major_radius * MM

    # ---- vessel
    x_lo, x_hi = (v * MM for v in _x_extent(sim, act))
    floor = (x_lo, x_hi) if geo.periodic else tuple(v * MM for v in geo.floor)
    ax.plot(floor, [Y_mm, Y_mm], color=_WALL, lw=1.5, zorder=1)
    top = pos[:, 1].max() + r_mm if len(pos) else Y_mm + 2 * r_mm
    wall_h = max(top - Y_mm + 2.0 * r_mm, 4.0 * r_mm)
    for xw in geo.walls:
        ax.plot([xw * MM] * 2, [Y_mm, Y_mm + wall_h], color=_WALL, lw=2.0, zorder=1)
    for xb in geo.period_marks:
        ax.plot([xb * MM] * 2, [Y_mm, Y_mm + wall_h], color="0.5", lw=1.0, ls="--", zorder=1)
    if sc.has_hopper:   # the inlet's gate: a plate from its edge at gate_height upwards
        xg = (geo.vessel_x + sc.gate_x) * MM
        y_edge = Y_mm + sc.gate_height * MM
        ax.plot([xg, xg], [y_edge, max(Y_mm + wall_h, y_edge + 2.0 * r_mm)], color=_WALL,
                lw=2.0, zorder=1)

    # ---- particles
    patches = [Ellipse((x, y), width=w, height=h, angle=a) for (x, y), a in zip(pos, ang)]
    for shift, near in geo.images:   # faint periodic images of particles crossing x = 0 or L
        ghosts = [Ellipse((x + shift * MM, y), width=w, height=h, angle=a)
                  for (x, y), a in zip(pos[near], ang[near])]
        if ghosts:
            ax.add_collection(PatchCollection(ghosts, facecolor="0.8", edgecolor="0.5",
                                              linewidth=0.4, alpha=0.6, zorder=1.5))
    if color_by == "speed":
        coll = PatchCollection(patches, cmap="viridis", edgecolor="k", linewidth=0.4, zorder=2)
        coll.set_array(geo.speeds * MM)
        ax.add_collection(coll)
        if patches:   # a colour bar as tall as the (equal-aspect) axes
            from mpl_toolkits.axes_grid1 import make_axes_locatable
            cax = make_axes_locatable(ax).append_axes("right", size="1.5%", pad=0.08)
            ax.figure.colorbar(coll, cax=cax, label="speed rel. vessel (mm/s)")
    else:
        coll = PatchCollection(patches, facecolor=_FACE, edgecolor="k", linewidth=0.4, zorder=2)
        ax.add_collection(coll)
    if sc.flat_ratio < 1.0 or sc.rotation:   # a mark along the major axis shows orientation
        th = geo.angles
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
