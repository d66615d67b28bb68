"""The env's frame renderer: a small numpy rasteriser of the scene picture.

:class:`FrameRenderer` draws a :class:`vibrogym.Simulation` as an RGB uint8 frame for
``render_mode="rgb_array"``; what it draws comes from the one geometry source,
:func:`vibrogym.picture.scene_geometry` (the CLI's matplotlib picture uses the same).
"""
from __future__ import annotations

import math

import numpy as np

from .. import validation as V
from ..picture import scene_geometry

__all__ = ["FrameRenderer", "colormap"]

VIRIDIS = np.array([[68, 1, 84], [59, 82, 139], [33, 145, 140], [94, 201, 98],
                     [253, 231, 37]], dtype=float)
BACKGROUND = (255, 255, 255)
VESSEL = (200, 200, 200)
WALL = (51, 51, 51)
EDGE = (20, 20, 20)
PERIOD = (150, 150, 150)


def colormap(t: np.ndarray) -> np.ndarray:
    """Viridis-like colours (n, 3) for t in [0, 1]."""
    t = np.clip(t, 0.0, 1.0) * (len(VIRIDIS) - 1)
    lo = np.minimum(t.astype(int), len(VIRIDIS) - 2)
    frac = (t - lo)[:, None]
    return VIRIDIS[lo] * (1.0 - frac) + VIRIDIS[lo + 1] * frac


class FrameRenderer:
    """Draw a Simulation as an RGB uint8 frame (H, W, 3): particles as ellipses.

    The view is fixed for the renderer's lifetime (the whole trough plus two
    radii either side, the floor 1.5 radii above the bottom edge), so every
    frame has the same size and scale (``RecordVideo`` needs that).  Particles
    are coloured by their speed relative to the vessel (viridis, 0 .. the
    velocity scale) with a dark rim; the vessel body, floor and end walls move
    with the vessel; a periodic trough shows its period boundaries and the
    periodic images of particles crossing them.
    """

    def __init__(self, scene, size=(640, 320), velocity_scale=0.2):
        try:
            width, height = (int(v) for v in size)
        except (TypeError, ValueError):
            V.invalid("render_size", size, "(width, height) in pixels")
        if width < 16 or height < 16:
            V.invalid("render_size", size, "(width, height) with both sides >= 16 px")
        self.width, self.height = width, height
        self.scene = scene
        self.velocity_scale = velocity_scale
        r = scene.major_radius
        self.x_lo = -2.0 * r
        self.scale = width / (scene.trough_length + 4.0 * r)      # px per m
        self.y_lo = -1.5 * r
        self.y_hi = self.y_lo + height / self.scale

    def _col(self, x):
        return (x - self.x_lo) * self.scale

    def _row(self, y):
        return (self.y_hi - y) * self.scale

    def frame(self, sim) -> np.ndarray:
        """The RGB frame (H, W, 3) of ``sim`` now (geometry from :func:`scene_geometry`)."""
        geo = scene_geometry(sim)
        img = np.empty((self.height, self.width, 3), dtype=np.uint8)
        img[:] = BACKGROUND
        floor = int(round(self._row(geo.vessel_y)))
        x0, x1 = (self.x_lo, self.x_lo + self.width / self.scale) if geo.periodic else geo.floor
        c0, c1 = (max(0, int(round(self._col(v)))) for v in (x0, x1))
        img[max(floor, 0):, c0:c1] = VESSEL
        img[max(floor - 1, 0):max(floor + 1, 0), c0:c1] = WALL
        wall_top = max(0, int(round(self._row(geo.vessel_y + 6.0 * geo.major_radius))))
        marks = [(x, WALL) for x in geo.walls] + [(x, PERIOD) for x in geo.period_marks]
        for xw, colour in marks:
            c = int(round(self._col(xw)))
            img[wall_top:max(floor, 0), max(c - 1, 0):max(c + 1, 0)] = colour
        colours = colormap(geo.speeds / self.velocity_scale).astype(np.uint8)
        r, b = geo.major_radius, geo.minor_radius
        rim = max(0.0, 1.0 - 1.5 / max(b * self.scale, 1e-9)) ** 2
        for shift, near in geo.with_images():
            for (x, y), t, colour in zip(geo.positions[near], geo.angles[near], colours[near]):
                self._ellipse(img, x + shift, y, t, r, b, colour, rim)
        return img

    def _ellipse(self, img, x, y, theta, r, b, colour, rim):
        c, s = math.cos(theta), math.sin(theta)
        hx, hy = math.hypot(r * c, b * s), math.hypot(r * s, b * c)
        col0 = max(int(math.floor(self._col(x - hx))), 0)
        col1 = min(int(math.ceil(self._col(x + hx))), self.width)
        row0 = max(int(math.floor(self._row(y + hy))), 0)
        row1 = min(int(math.ceil(self._row(y - hy))), self.height)
        if col0 >= col1 or row0 >= row1:
            return
        px = self.x_lo + (np.arange(col0, col1) + 0.5) / self.scale - x
        py = self.y_hi - (np.arange(row0, row1) + 0.5) / self.scale - y
        u = (px[None, :] * c + py[:, None] * s) / r
        v = (-px[None, :] * s + py[:, None] * c) / b
        q = u * u + v * v
        patch = img[row0:row1, col0:col1]
        patch[q <= 1.0] = EDGE
        patch[q <= rim] = colour
