"""The env's frame renderer: a small numpy rasteriser of the scene picture.

:class:`FrameRenderer` draws a :class:`vibrogym.Simulation` as an RGB uint8 frame for
``render_mode="rgb_array"``; what it draws comes from the one geometry source,
:func:`vibrogym.picture.scene_geometry` (the CLI's matplotlib picture uses the same):
the trough and its particles and, when the scene has them, the plant parts
(:class:`vibrogym.picture.PlantGeometry`): the hopper reservoir as a box above the
inlet filled to its level, the gate, the particles falling from the lip on their
ballistic path, and the discharge scale under the lip with a bar of its reading.

:class:`HumanViewer` shows such frames in a live matplotlib window for
``render_mode="human"`` (single env: its frame; native vector env: the sub-envs' frames
tiled).  It is headless-safe: with a non-interactive backend (``MPLBACKEND=Agg``, or no
display) the figure is drawn off screen and nothing is shown or warned about.
"""
from __future__ import annotations

import math

import numpy as np

from .. import validation as V
from ..picture import HOPPER_BOX, SCALE_WIDTH, scene_geometry

__all__ = ["FrameRenderer", "HumanViewer", "colormap", "tile_frames"]

VIRIDIS = np.array([[68, 1, 84], [59, 82, 139], [33, 145, 140], [94, 201, 98],
                     [253, 231, 37]], dtype=float)
BACKGROUND = (255, 255, 255)
VESSEL = (200, 200, 200)
WALL = (51, 51, 51)
EDGE = (20, 20, 20)
PERIOD = (150, 150, 150)
HOPPER_FILL = (210, 180, 140)
FALLING = (255, 127, 14)
SCALE_BODY = (190, 190, 190)
SCALE_BAR = (31, 119, 180)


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
    frame has the same size and scale (``RecordVideo`` needs that).  With a hopper or
    a scale (``scale_config``, a :class:`vibrogym.plant.ScaleConfig`) the view is the
    trough, the hopper box above it and the scale below the lip, fitted into the frame.  Particles
    are coloured by their speed relative to the vessel (viridis, 0 .. the
    velocity scale) with a dark rim; the vessel body, floor and end walls move
    with the vessel; a periodic trough shows its period boundaries and the
    periodic images of particles crossing them.
    """

    def __init__(self, scene, size=(640, 320), velocity_scale=0.2, scale_config=None):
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
        self.drop_height = None if scale_config is None else scale_config.drop_height
        self.x_lo = -2.0 * r
        self.scale = width / (scene.trough_length + 4.0 * r)      # px per m
        self.y_lo = -1.5 * r
        if scene.has_hopper or self.drop_height is not None:
            x_hi = scene.trough_length + 2.0 * r
            y_hi = 8.0 * r
            if self.drop_height is not None:
                x_hi = scene.trough_length + (SCALE_WIDTH + 1.0) * r
                self.y_lo = -self.drop_height - 7.0 * r
            if scene.has_hopper:
                y_hi = scene.gate_height + scene.hopper_head + (HOPPER_BOX * scene.gate_height
                                                                + 2.0 * r)
            self.scale = min(width / (x_hi - self.x_lo), height / (y_hi - self.y_lo))
        self.y_hi = self.y_lo + height / self.scale

    def _col(self, x):
        return (x - self.x_lo) * self.scale

    def _row(self, y):
        return (self.y_hi - y) * self.scale

    def frame(self, sim, scale=None) -> np.ndarray:
        """The RGB frame (H, W, 3) of ``sim`` now (geometry from :func:`scene_geometry`);
        ``scale``: the episode's :class:`vibrogym.plant.DischargeScale` (None: a scale box
        without falling particles when the renderer was given a scale config)."""
        geo = scene_geometry(sim, scale, None if scale is not None else self.drop_height)
        img = np.empty((self.height, self.width, 3), dtype=np.uint8)
        img[:] = BACKGROUND
        floor = int(round(self._row(geo.vessel_y)))
        x0, x1 = (self.x_lo, self.x_lo + self.width / self.scale) if geo.periodic else geo.floor
        c0, c1 = (max(0, int(round(self._col(v)))) for v in (x0, x1))
        body = self.height if self.drop_height is None else \
            max(int(round(self._row(geo.vessel_y - 1.5 * geo.major_radius))), 0)  # a tray
        img[max(floor, 0):body, c0:c1] = VESSEL
        img[max(floor - 1, 0):max(floor + 1, 0), c0:c1] = WALL
        wall_top = max(0, int(round(self._row(geo.vessel_y + 6.0 * geo.major_radius))))
        marks = [(x, WALL) for x in geo.walls] + [(x, PERIOD) for x in geo.period_marks]
        for xw, colour in marks:
            c = int(round(self._col(xw)))
            img[wall_top:max(floor, 0), max(c - 1, 0):max(c + 1, 0)] = colour
        r, b = geo.major_radius, geo.minor_radius
        rim = max(0.0, 1.0 - 1.5 / max(b * self.scale, 1e-9)) ** 2
        if geo.plant is not None:
            self._plant(img, geo.plant, floor)
            for (x, y), t in zip(geo.plant.falling, geo.plant.falling_angles):
                self._ellipse(img, x, y, t, r, b, FALLING, rim)
        colours = colormap(geo.speeds / self.velocity_scale).astype(np.uint8)
        for shift, near in geo.with_images():
            for (x, y), t, colour in zip(geo.positions[near], geo.angles[near], colours[near]):
                self._ellipse(img, x + shift, y, t, r, b, colour, rim)
        return img

    def _box(self, img, box, colour, fill=1.0, outline=None):
        """Fill the lower ``fill`` fraction of ``box`` (x0, x1, y0, y1 in m); outline it."""
        x0, x1, y0, y1 = box
        c0, c1 = (min(max(int(round(self._col(v))), 0), self.width) for v in (x0, x1))
        r_top = min(max(int(round(self._row(y0 + fill * (y1 - y0)))), 0), self.height)
        r0, r1 = (min(max(int(round(self._row(v))), 0), self.height) for v in (y1, y0))
        img[r_top:r1, c0:c1] = colour
        if outline is not None:
            img[r0:r1, c0:min(c0 + 1, c1)] = outline
            img[r0:r1, max(c1 - 1, c0):c1] = outline
            img[r0:min(r0 + 1, r1), c0:c1] = outline
            img[max(r1 - 1, r0):r1, c0:c1] = outline

    def _plant(self, img, plant, floor):
        """The hopper box (filled to its level), the gate and the scale with its bar."""
        if plant.hopper is not None:
            x0, x1, y0, y1 = plant.hopper
            self._box(img, plant.hopper, HOPPER_FILL, plant.hopper_fill, WALL)
            c = int(round(self._col(x0)))            # the back wall, up to the box's top
            img[max(int(round(self._row(y1))), 0):max(floor, 0), max(c - 1, 0):max(c + 1, 0)] \
                = WALL
        if plant.gate is not None:
            xg, y_edge, y_top = plant.gate
            c = int(round(self._col(xg)))
            img[max(int(round(self._row(y_top))), 0):max(int(round(self._row(y_edge))), 0),
                max(c - 1, 0):max(c + 1, 0)] = WALL
        if plant.scale_box is not None:
            x0, x1, y0, y1 = plant.scale_box
            self._box(img, plant.scale_box, SCALE_BODY, 1.0, WALL)
            frac = min(max(plant.scale_reading / plant.scale_full, 0.0), 1.0)
            bar = (x1 - 0.15 * (x1 - x0), x1, y0, y1)
            self._box(img, bar, SCALE_BAR, frac, WALL)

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


def tile_frames(frames, columns: int | None = None) -> np.ndarray:
    """The equally sized RGB ``frames`` (each (H, W, 3)) in a grid, row by row
    (``columns`` None: ceil(sqrt(n))), with a 2 px white gap; one frame is returned as is."""
    frames = [np.asarray(f) for f in frames]
    if not frames:
        V.invalid("frames", frames, "a non-empty sequence of (H, W, 3) frames")
    if len(frames) == 1:
        return frames[0]
    h, w, _ = frames[0].shape
    cols = columns or int(math.ceil(math.sqrt(len(frames))))
    rows = int(math.ceil(len(frames) / cols))
    gap = 2
    out = np.full((rows * h + (rows - 1) * gap, cols * w + (cols - 1) * gap, 3), 255, np.uint8)
    for i, f in enumerate(frames):
        r, c = divmod(i, cols)
        out[r * (h + gap):r * (h + gap) + h, c * (w + gap):c * (w + gap) + w] = f
    return out


class HumanViewer:
    """A live matplotlib window showing RGB frames (``render_mode="human"``).

    :meth:`show` puts a frame into the window (created on first use) and waits 1 / fps s
    so that playback runs at about real time (``plt.pause``).  With a non-interactive
    backend (Agg: ``MPLBACKEND=Agg`` or a machine without a display) the figure is only
    drawn on its canvas: no window, no wait, no warning.  :meth:`close` closes the window.
    """

    def __init__(self, fps: float, title: str = "vibrogym"):
        self.fps = float(fps)
        self.title = title
        self.fig = self.image = None

    @property
    def interactive(self) -> bool:
        """Whether the figure's canvas belongs to an interactive backend (False for Agg)."""
        return self.fig is not None and \
            getattr(type(self.fig.canvas), "required_interactive_framework", None) is not None

    def show(self, frame: np.ndarray) -> None:
        import matplotlib.pyplot as plt
        if self.fig is None or not plt.fignum_exists(self.fig.number):
            h, w = frame.shape[:2]
            self.fig = plt.figure(figsize=(w / 100.0, h / 100.0), dpi=100)   # one per viewer
            manager = getattr(self.fig.canvas, "manager", None)
            if manager is not None:
                manager.set_window_title(self.title)
            ax = self.fig.add_axes((0.0, 0.0, 1.0, 1.0))
            ax.set_axis_off()
            self.image = ax.imshow(frame, interpolation="nearest")
            if self.interactive:
                plt.show(block=False)
        else:
            self.image.set_data(frame)
        if self.interactive:
            plt.pause(1.0 / self.fps)
        else:
            self.fig.canvas.draw()

    def close(self) -> None:
        if self.fig is not None:
            import matplotlib.pyplot as plt
            plt.close(self.fig)
        self.fig = self.image = None
