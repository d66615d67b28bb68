"""Pictures of a simulation: the particles and the vessel at one instant.

This module owns the scene's picture: :func:`scene_geometry` is the one geometry
source every drawing uses (the env's numpy frame renderer, :mod:`vibrogym.env.render`,
and the matplotlib pictures here): vessel displacement, floor extent, end walls and
period boundaries, the particles in the trough with their speed relative to the vessel,
and the shifts of their periodic images; and the plant around the trough
(:class:`PlantGeometry`): a hopper inlet's reservoir (a box above the chute, filled to
the level) and gate, the particles discharged over the lip and still falling (on their
ballistic path from the lip, until they land), and the discharge scale under the lip with
its reading.  :func:`draw_scene` draws the particles of a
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

__all__ = ["SceneGeometry", "PlantGeometry", "scene_geometry", "plant_geometry",
           "draw_scene", "save_flow_pattern"]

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

    plant: "PlantGeometry | None" = None   # hopper, gate, falling particles, scale

    def with_images(self):
        """(shift, mask) pairs to draw: the particles themselves, then their images."""
        return ((0.0, np.ones(len(self.positions), dtype=bool)),) + self.images


@dataclass(frozen=True)
class PlantGeometry:
    """The plant parts of a picture (SI units, trough frame; boxes are (x0, x1, y0, y1)).

    ``hopper``: the reservoir drawn as a box above the chute (back wall to gate, from the
    top insertion slot up by ``HOPPER_BOX`` gate heights), ``hopper_fill`` its level /
    capacity in [0, 1]; ``gate``: (x, y of the lower edge, y of the top); ``falling``:
    centres (k, 2) and angles (k,) of the particles discharged and not landed, at
    p0 + v0 t - g t^2 / 2 (lab vertical) from their lip state; ``scale_box``: the scale
    under the lip, its pan ``drop_height`` below the floor at the lip; ``scale_reading``
    and ``scale_full`` (kg): the held reading and the plant's full mass (the bar's top).
    A part the scene lacks is None (``falling`` then empty)."""
    hopper: tuple | None
    hopper_fill: float
    hopper_level: int
    gate: tuple | None
    falling: np.ndarray
    falling_angles: np.ndarray
    scale_box: tuple | None
    scale_reading: float
    scale_full: float


HOPPER_BOX = 2.0      # the reservoir box's height in gate heights (a symbol: its fill is the level)
SCALE_WIDTH = 9.0     # the scale box's width in semi-major axes (from one radius before the lip)


def plant_geometry(sim, scale=None, drop_height: float | None = None) -> PlantGeometry | None:
    """The :class:`PlantGeometry` of ``sim`` now; ``scale``: its
    :class:`vibrogym.plant.DischargeScale` (or None; ``drop_height`` (m) then places a scale
    box without particles falling into it).  None for a scene with neither a hopper nor a
    scale."""
    sc = sim.scene
    if scale is not None:
        drop_height = scale.config.drop_height
    if not sc.has_hopper and drop_height is None:
        return None
    X, Y, _vx, _vy = sim.vessel
    r = sc.major_radius
    hopper = gate = None
    fill, level = 0.0, 0
    if sc.has_hopper:
        y0 = Y + sc.gate_height + sc.hopper_head
        top = y0 + HOPPER_BOX * sc.gate_height
        hopper = (X, X + sc.gate_x, y0, top)
        level = sim.hopper_level
        fill = min(level / sc.reservoir_capacity, 1.0) if sc.reservoir_capacity else 0.0
        gate = (X + sc.gate_x, Y + sc.gate_height, top)
    falling, angles = np.zeros((0, 2)), np.zeros(0)
    box, reading, full = None, 0.0, sc.n_particles * sc.particle_mass
    if drop_height is not None:
        L = sc.trough_length
        box = (L - r, L + (SCALE_WIDTH - 1.0) * r, -drop_height - 6.0 * r, -drop_height)
    if scale is not None:
        reading = scale.reading
        t_out, pos, vel, th = scale.falling_states   # the lip states (slots may be reused)
        ok = np.isfinite(pos).all(axis=1) & (t_out <= sim.time)
        if ok.any():
            a = sc.trough_angle
            up = np.array([np.sin(a), np.cos(a)])            # lab vertical, trough axes
            tau = (sim.time - t_out[ok])[:, None]
            falling = pos[ok] + vel[ok] * tau - 0.5 * sc.gravity * tau ** 2 * up
            angles = th[ok]
    return PlantGeometry(hopper, float(fill), int(level), gate, falling, angles, box,
                         float(reading), float(full))


def scene_geometry(sim, scale=None, drop_height: float | None = None) -> SceneGeometry:
    """The :class:`SceneGeometry` of ``sim`` now.  A periodic trough's particles whose
    centre lies within one semi-major axis of x = 0 or x = L cross the boundary and get
    an image shifted by -/+ L.  ``scale`` / ``drop_height``: see :func:`plant_geometry`
    (its result is the ``plant`` field)."""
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
                         np.hypot(vel[:, 0] - vvx, vel[:, 1] - vvy), images,
                         plant_geometry(sim, scale, drop_height))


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


def draw_scene(sim, ax=None, *, color_by: str = "speed", title: str | None = None,
               scale=None):
    """Draw the particles of ``sim`` and its vessel on ``ax`` (a new figure when None).

    Particles in the trough are ellipses with the scene's semi-axes at
    ``sim.positions`` rotated by ``sim.angles``; ``color_by="speed"`` colours
    them by speed relative to the vessel (colour bar in mm/s), ``"none"``
    draws them in one colour.  The floor is drawn at the vessel's current
    height from its left end to the right end, with a left wall when
    ``scene.left_wall`` and a right wall when ``scene.right_end == "wall"``, and a
    hopper inlet's gate (from its edge at ``gate_height`` up) when ``left_end = "hopper"``;
    a periodic scene shows its period boundaries x = 0 and x = trough_length
    dashed.  With a hopper, the reservoir is a box above the chute filled to its level
    (and the count); with ``scale`` (a :class:`vibrogym.plant.DischargeScale`), the
    particles still falling from the lip are drawn on their path and the scale is a box
    under the lip with its reading (g).  Axes are in mm with equal aspect.  Returns ``ax``.
    """
    V.choice("color_by", color_by, COLOR_BY)
    import matplotlib.pyplot as plt
    from matplotlib.collections import PatchCollection
    from matplotlib.patches import Ellipse, Rectangle

    if ax is None:
        _fig, ax = plt.subplots(figsize=(10, 3))
    sc = sim.scene
    act = sim.active
    geo = scene_geometry(sim, scale)
    plant = geo.plant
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
    y_top, y_bottom = Y_mm + wall_h, None
    if plant is not None:
        y_top, y_bottom = _draw_plant(ax, plant, Y_mm + wall_h)
        if plant.scale_box is not None:
            x_hi = max(x_hi, plant.scale_box[1] * MM + r_mm)
        if len(plant.falling):
            fall = [Ellipse((x * MM, y * MM), width=w, height=h, angle=np.degrees(a))
                    for (x, y), a in zip(plant.falling, plant.falling_angles)]
            ax.add_collection(PatchCollection(fall, facecolor="tab:orange", edgecolor="k",
                                              linewidth=0.4, zorder=2))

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
    if y_bottom is None:
        ax.axhspan(y_lo - 10.0 * r_mm, Y_mm, color="0.85", zorder=0)   # the vessel body
    else:               # a tray 1.5 r thick above the scale
        ax.add_patch(Rectangle((floor[0], Y_mm - 1.5 * r_mm), floor[1] - floor[0],
                               1.5 * r_mm, color="0.85", zorder=0))
        y_lo = y_bottom - r_mm
    ax.set_ylim(y_lo, max(Y_mm + wall_h, y_top) + r_mm)
    ax.set_aspect("equal")
    ax.set_xlabel("x (mm)")
    ax.set_ylabel("y (mm)")
    if title is None:
        title = f"{sc.name}: t = {sim.time:.3f} s, {int(act.sum())} particles in the trough"
    ax.set_title(title, fontsize=9)
    return ax


def _draw_plant(ax, plant: PlantGeometry, wall_top_mm: float) -> tuple:
    """The hopper box, gate and scale of ``plant`` on ``ax`` (mm); returns the drawing's
    top and bottom y (mm; bottom None without a scale)."""
    from matplotlib.patches import Rectangle
    top, bottom = wall_top_mm, None
    if plant.hopper is not None:
        x0, x1, y0, y1 = (v * MM for v in plant.hopper)
        ax.add_patch(Rectangle((x0, y0), x1 - x0, (y1 - y0) * plant.hopper_fill,
                               facecolor="tan", edgecolor="none", zorder=1))
        ax.add_patch(Rectangle((x0, y0), x1 - x0, y1 - y0, facecolor="none",
                               edgecolor=_WALL, lw=1.2, zorder=1))
        ax.plot([x0, x0], [y0, y1], color=_WALL, lw=2.0, zorder=1)      # back wall, up
        ax.text(0.5 * (x0 + x1), y1, f"hopper {plant.hopper_level}", ha="center",
                va="bottom", fontsize=7)
        top = max(top, y1 + 4.0)
    if plant.gate is not None:
        xg, y_edge, y_gate = (v * MM for v in plant.gate)
        ax.plot([xg, xg], [y_edge, y_gate], color=_WALL, lw=2.0, zorder=1)
    if plant.scale_box is not None:
        x0, x1, y0, y1 = (v * MM for v in plant.scale_box)
        ax.add_patch(Rectangle((x0, y0), x1 - x0, y1 - y0, facecolor="0.75",
                               edgecolor=_WALL, lw=1.0, zorder=1))
        frac = min(max(plant.scale_reading / plant.scale_full, 0.0), 1.0)
        ax.add_patch(Rectangle((x1 - 0.15 * (x1 - x0), y0), 0.15 * (x1 - x0),
                               (y1 - y0) * frac, facecolor="tab:blue", zorder=1.2))
        ax.text(0.5 * (x0 + x1), 0.5 * (y0 + y1), f"{plant.scale_reading * 1e3:.1f} g",
                ha="center", va="center", fontsize=7, zorder=3)
        bottom = y0
    return top, bottom


def save_flow_pattern(sim, path, title: str | None = None, *, color_by: str = "speed",
                      dpi: int = 150, scale=None) -> Path:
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
    plant = plant_geometry(sim, scale)
    if plant is not None:          # the hopper box above, the scale below the floor
        top = max([height] + ([plant.hopper[3] - Y] if plant.hopper else []))
        low = plant.scale_box[2] - Y if plant.scale_box else 0.0
        height = top - low + 2.0 * sc.major_radius
        if plant.scale_box:
            x_hi = max(x_hi, plant.scale_box[1] + sc.major_radius)
    aspect = max(height, 1e-9) / max(x_hi - x_lo, 1e-9)
    width_in = 12.0
    height_in = min(max(width_in * aspect + 1.2, 2.0), 8.0)
    fig, ax = plt.subplots(figsize=(width_in, height_in))
    try:
        draw_scene(sim, ax, color_by=color_by, title=title, scale=scale)
        fig.savefig(path, dpi=dpi, bbox_inches="tight", pad_inches=0.05)
    finally:
        plt.close(fig)
    return path
