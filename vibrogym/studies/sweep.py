"""Parameter sweeps: a grid of drive settings, shapes and seeds, run in parallel, resumable.

This module owns ``vibrogym sweep``: the grid (amplitude x frequency or period x
drive angle x flat ratio x seed, on one scene with ``--set`` overrides), the
one-point job and the CSV it appends to; the jobs run on the Dask engine of
:mod:`vibrogym.studies.engine`.

One point is ``Simulation(scene.replace(flat_ratio=p), seed)`` -> ``set_drive(a, f,
beta)`` -> ``advance(settle)`` -> ``measure(duration, n_windows)`` (:func:`run_point`),
giving one CSV row (:data:`COLUMNS`).  Rows are appended and flushed as points finish;
a rerun skips the points already in the file.  A row is keyed by the content of what
produced it (:meth:`SweepPoint.key`): the hash of the resolved scene
(:func:`scene_hash`), the drive, the seed and the measurement parameters (settle,
requested duration, windows), so an edited scene file or another ``--windows``
never reuses old rows.

The CSV (:mod:`vibrogym.studies.sweep` file layer, below): one writer at a time,
enforced by a lock file next to it (``<out>.lock``, :class:`SweepFileLock`); an
existing file that is not a sweep CSV is refused untouched; only the last partial
line of a real sweep CSV is ever repaired; duplicate or unparsable rows are read
with a warning naming the line.

Engine (:mod:`vibrogym.studies.engine`): by default a Dask ``LocalCluster`` of
``workers`` single-threaded processes (the numba cache on disk means each worker
loads, not compiles, the kernels); with ``address`` the sweep joins a running
scheduler.  ``workers=0`` runs the points in this process without Dask.
See docs/sweep.md.
"""
from __future__ import annotations

import contextlib
import csv
import hashlib
import itertools
import json
import math
import os
import socket
import sys
import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from ..errors import SimulationUnstable
from ..scene import Scene
from ..validation import integer, invalid, number
from .sweep_files import (COLUMNS, KEY_COLUMNS, canon, cell_text,  # noqa: F401
                          last_per_key, prepare_for_append, read_file, read_results,
                          row_key)
from .engine import dask_client, default_workers, limit_numba_threads, map_unordered
from .filelock import SweepFileLock, SweepFileLocked

__all__ = ["SweepPoint", "SweepSummary", "SweepFileLock", "SweepFileLocked", "COLUMNS",
           "KEY_COLUMNS", "parse_values", "parse_seeds", "make_grid", "pending", "run_point",
           "run_sweep", "read_results", "row_key", "scene_hash"]

_SCENE_LABELS = ("name", "description")       # labels, not content: not in the scene hash


# ------------------------------------------------------------------ grid
def _number(text: str, name: str) -> float:
    try:
        value = float(text)
    except ValueError:
        invalid(name, text, "a number, a comma list or START:STOP:N (N evenly spaced, ends "
                "included; append :log for log spacing)")
    return number(name, value, "finite")


def parse_values(text, name: str = "value") -> list[float]:
    """``"1e-4"``, ``"1e-4,2e-4"``, ``"2e-5:3e-4:8"`` (linspace, ends included) or
    ``"1e-5:1e-3:5:log"`` (geomspace), range values rounded to 12 significant digits;
    comma-separated items may mix.  Duplicates are dropped.
    A list/tuple of numbers is accepted as is."""
    if isinstance(text, (list, tuple, np.ndarray)):
        items = [number(name, v, "a finite number") for v in text]
    else:
        items = []
        for part in str(text).split(","):
            part = part.strip()
            if not part:
                invalid(name, text, "a comma list without empty items")
            bits = part.split(":")
            if len(bits) == 1:
                items.append(_number(bits[0], name))
                continue
            log = len(bits) == 4 and bits[3].strip().lower() == "log"
            if len(bits) not in (3, 4) or (len(bits) == 4 and not log):
                invalid(f"{name} range", part, "START:STOP:N or START:STOP:N:log")
            lo, hi = _number(bits[0], name), _number(bits[1], name)
            try:
                n = int(bits[2])
            except ValueError:
                n = 0
            if n < 1:
                invalid(f"{name} range", part, "START:STOP:N with N an integer >= 1")
            if log and (lo <= 0 or hi <= 0):
                invalid(f"{name} range", part, "START, STOP > 0 for log spacing")
            vals = np.geomspace(lo, hi, n) if log else np.linspace(lo, hi, n)
            # 12 significant digits: 2e-5:3e-4:8 gives 6e-05, not 5.9999999999999995e-05
            items.extend(float(f"{v:.12g}") for v in vals)
    if not items:
        invalid(name, text, "at least one value")
    return list(dict.fromkeys(items))


def parse_seeds(text) -> list[int]:
    """``"0"``, ``"0,3,7"`` or ``"0:4"`` (0, 1, 2, 3, 4: ends included); non-negative."""
    if isinstance(text, (list, tuple, range, np.ndarray)):
        seeds = [integer("seeds", v, "non-negative integers") for v in text]
    else:
        seeds = []
        for part in str(text).split(","):
            bits = part.strip().split(":")
            try:
                nums = [int(b) for b in bits]
            except ValueError:
                nums = None
            if nums is None or len(nums) not in (1, 2) or (len(nums) == 2 and nums[1] < nums[0]):
                invalid("seeds", text, "integers, a comma list or FIRST:LAST (inclusive)")
            seeds.extend(range(nums[0], nums[-1] + 1))
    if not seeds or min(seeds) < 0:
        invalid("seeds", text, "non-negative integers")
    return list(dict.fromkeys(seeds))


def scene_hash(scene: Scene) -> str:
    """The content hash of a resolved scene: 16 hex digits of the SHA-256 of its fields
    (``Scene.to_dict()`` as canonical JSON, floats by ``repr``), labels (name,
    description) left out, and fields at the Scene class's default value left out, so a
    new Scene field whose default keeps the old behaviour does not change every hash.
    Equal for equal physics and numerics, whatever the file."""
    defaults = Scene().to_dict()
    fields = {k: v for k, v in scene.to_dict().items()
              if k not in _SCENE_LABELS and v != defaults.get(k, object())}
    blob = json.dumps(fields, sort_keys=True, separators=(",", ":"), allow_nan=False)
    return hashlib.sha256(("vibrogym-scene/2\n" + blob).encode()).hexdigest()[:16]


@dataclass(frozen=True)
class SweepPoint:
    """One grid point: everything :func:`run_point` needs (the resolved scene included)."""
    scene_name: str
    overrides: str                 # canonical JSON of the --set overrides
    amplitude: float               # m
    frequency: float               # Hz
    period: float                  # s (as given with --period, else 1/frequency)
    angle_deg: float
    flat_ratio: float
    seed: int
    settle: float                  # s of driving before measuring
    duration: float                # s, requested measuring window
    n_windows: int = 10
    scene: Scene | None = field(default=None, compare=False, repr=False)

    @property
    def scene_hash(self) -> str:
        if self.scene is None:
            raise ValueError("SweepPoint.scene is None: build points with make_grid()")
        return scene_hash(self.scene)

    def key(self) -> tuple:
        """Identity in the CSV: what produced the row (:data:`KEY_COLUMNS`): the resolved
        scene's hash, the drive, the seed, settle, requested duration and windows."""
        return (self.scene_hash, canon(self.amplitude), canon(self.frequency),
                canon(self.angle_deg), canon(self.flat_ratio), str(int(self.seed)),
                canon(self.settle), canon(self.duration), str(int(self.n_windows)))

    def coordinates(self) -> dict:
        return {"scene": self.scene_name, "overrides": self.overrides,
                "scene_hash": self.scene_hash, "amplitude": self.amplitude,
                "frequency": self.frequency, "period": self.period,
                "angle_deg": self.angle_deg, "flat_ratio": self.flat_ratio, "seed": self.seed,
                "settle": self.settle, "duration_requested": self.duration,
                "windows": self.n_windows}


def _check(name, values, allowed, ok):
    for v in values:
        number(name, v, allowed, ok)


def make_grid(scene: str = "paper", overrides: dict | None = None, amplitudes=(1e-4,),
              frequencies=None, periods=None, angles=(30.0,), flat_ratios=None, seeds=(0,),
              settle: float = 0.5, duration: float = 2.0, n_windows: int = 10) -> list[SweepPoint]:
    """The grid's points, all inputs validated (ValueError) before anything runs.

    ``scene``: a shipped scene name or a TOML path; ``overrides``: Scene fields
    (like ``--set``); ``frequencies`` (Hz) or ``periods`` (s), default 100 Hz;
    ``flat_ratios`` default: the scene's.  Order: flat ratio, angle, frequency,
    amplitude, seed (seeds innermost).
    """
    from ..scene import load_scene

    overrides = dict(overrides or {})
    if flat_ratios is not None and "flat_ratio" in overrides:
        raise ValueError("flat_ratio is given both as a grid axis and in the overrides: "
                         "use one of them")
    base = load_scene(scene)
    if overrides:
        base = base.replace(**overrides)
    if frequencies is not None and periods is not None:
        raise ValueError("give frequencies or periods, not both")
    amplitudes = parse_values(amplitudes, "amplitude")
    _check("amplitude", amplitudes, "a finite number >= 0 (m)", lambda v: v >= 0)
    if periods is not None:
        periods = parse_values(periods, "period")
        _check("period", periods, "a finite number > 0 (s)", lambda v: v > 0)
        drives = [(1.0 / t, t) for t in periods]
    else:
        frequencies = parse_values(100.0 if frequencies is None else frequencies, "frequency")
        _check("frequency", frequencies, "a finite number > 0 (Hz)", lambda v: v > 0)
        drives = [(f, 1.0 / f) for f in frequencies]
    angles = parse_values(angles, "angle")
    _check("angle", angles, "in [-90, 90] degrees", lambda v: -90.0 <= v <= 90.0)
    flats = [base.flat_ratio] if flat_ratios is None else parse_values(flat_ratios, "flat_ratio")
    scenes = {p: base.replace(flat_ratio=p) for p in flats}      # validates p
    seeds = parse_seeds(seeds)
    settle = number("settle", settle, "a finite number >= 0 (s)", lambda v: v >= 0)
    duration = number("duration", duration, "a finite number > 0 (s)", lambda v: v > 0)
    n_windows = integer("n_windows", n_windows, "an integer >= 1", lambda v: v >= 1)
    ov = json.dumps(overrides, sort_keys=True, separators=(",", ":"))
    return [SweepPoint(str(scene), ov, a, f, t, b, p, s, settle, duration, n_windows, scenes[p])
            for p, b, (f, t), a, s in itertools.product(flats, angles, drives, amplitudes, seeds)]


# ------------------------------------------------------------ one point
def run_point(point: SweepPoint) -> dict:
    """Run one grid point and return its CSV row (a dict over :data:`COLUMNS`).

    ``status``: ``ok``; ``empty`` when no particle stayed in the trough for the whole
    window (V_m is NaN: nothing to average); ``unstable`` for a
    :class:`SimulationUnstable` point (the message in ``error``, NaN results) instead of
    stopping the sweep; any other exception propagates.  ``duration`` is the window
    actually measured (sub-windows are rounded to whole drive periods);
    ``settled`` whether the initial pile came to rest within ``settle_time_max``.
    ``conveying_velocity_stderr`` is :meth:`Simulation.measure`'s: the standard error of the
    row's V_m within its own pile (per-period samples with their autocorrelation time;
    ``effective_samples`` = samples / autocorrelation time).  It does not contain the
    pile-to-pile spread, which on a shallow bed can be several times larger: that is the
    scatter of the rows over ``seed`` (docs/uncertainty.md).
    """
    from ..simulation import Simulation
    from ..theory import throw_number

    limit_numba_threads()
    t0 = time.perf_counter()
    sc = point.scene
    row = dict.fromkeys(COLUMNS, "")
    row.update(point.coordinates())
    row.update(duration="", n_particles=sc.n_particles,
               worker=f"{socket.gethostname()}:{os.getpid()}",
               throw_number=throw_number(point.amplitude, point.frequency, point.angle_deg,
                                         sc.trough_angle_deg, sc.gravity))
    build = math.nan
    try:
        sim = Simulation(sc, seed=point.seed)
        build = time.perf_counter() - t0
        row.update(dt=sim.dt, settled=bool(getattr(sim, "settled", True)))
        sim.set_drive(point.amplitude, point.frequency, point.angle_deg)
        steps = sim.advance(point.settle)
        res = sim.measure(point.duration, n_windows=point.n_windows)
        d = res.to_dict()
        row.update({k: d[k] for k in ("conveying_velocity", "conveying_velocity_stderr",
                                      "effective_samples", "n_measured", "n_discharged",
                                      "duration")})
        row.update({k: v for k, v in d.items() if k.startswith("pile_")})
        row.update(status="ok", steps=steps + res.steps)
        if not math.isfinite(res.conveying_velocity):
            row.update(status="empty", error="no particle stayed in the trough for the whole "
                       f"measuring window (n_measured = {res.n_measured}): V_m undefined")
    except SimulationUnstable as exc:
        row.update(status="unstable", error=str(exc).replace("\n", " "),
                   conveying_velocity=math.nan, conveying_velocity_stderr=math.nan,
                   effective_samples=math.nan)
    row.update(build_time_s=build, wall_time_s=time.perf_counter() - t0)
    return row


@dataclass
class SweepSummary:
    """What :func:`run_sweep` did."""
    path: str
    total: int            # grid points
    skipped: int          # already in the file
    run: int              # computed now
    unstable: int         # of those, status "unstable"
    wall_time_s: float
    engine: str           # "in-process", "local cluster (N workers)" or the scheduler address
    empty: int = 0        # of those, status "empty" (no particle stayed for the whole window)

    def to_dict(self) -> dict:
        return dict(self.__dict__)


def _todo(points: list[SweepPoint], path: Path, rows: list[dict], retry_failed: bool):
    last = last_per_key(path, rows)
    seen = {k for k, r in last.items() if not retry_failed or r.get("status") == "ok"}
    todo = []
    for p in points:
        if p.key() not in seen:
            seen.add(p.key())
            todo.append(p)
    return todo


def pending(points: list[SweepPoint], path, retry_failed: bool = False) -> list[SweepPoint]:
    """The points not yet in the CSV at ``path`` (with ``retry_failed``: not yet ``ok``),
    in grid order, duplicates dropped.  Reads only."""
    path = Path(path)
    _header, rows, _partial = read_file(path)
    return _todo(points, path, rows, retry_failed)


def run_sweep(points: list[SweepPoint], path, workers: int | None = None,
              address: str | None = None, progress: bool = True,
              retry_failed: bool = False) -> SweepSummary:
    """Run the points not yet in the CSV at ``path``, appending one row per finished point.

    ``address``: join the Dask scheduler there (``tcp://host:port``); otherwise a
    local cluster of ``workers`` processes (default: all cores; 0 = run in this
    process without Dask).  ``retry_failed``: also rerun points whose row has a
    status other than ``ok`` (the new row is appended; :func:`read_results` keeps the
    last row of a key).  The file is locked (:class:`SweepFileLock`), validated and
    repaired before anything starts; nothing is started when every point is done.
    Missing parent directories are created.
    """
    from tqdm import tqdm

    t0 = time.perf_counter()
    path = Path(path)
    n_workers = default_workers() if workers is None else \
        integer("workers", workers, "an integer >= 0", lambda v: v >= 0)
    if path.is_dir():
        raise ValueError(f"{path} is a directory: give a CSV file path")
    path.parent.mkdir(parents=True, exist_ok=True)
    with contextlib.ExitStack() as stack:
        stack.enter_context(SweepFileLock(path))
        header, rows = prepare_for_append(path)
        todo = _todo(points, path, rows, retry_failed)
        skipped = len(points) - len(todo)
        if not todo:
            return SweepSummary(str(path), len(points), skipped, 0, 0,
                                time.perf_counter() - t0, "none (nothing left to run)")
        use_dask = bool(address) or n_workers > 0
        engine = address if address else "in-process" if n_workers == 0 else \
            f"local cluster ({min(n_workers, len(todo))} workers)"
        fh = stack.enter_context(open(path, "a", newline=""))
        writer = csv.DictWriter(fh, fieldnames=header or list(COLUMNS), extrasaction="ignore",
                                restval="")
        if header is None:
            writer.writeheader()
            fh.flush()
            os.fsync(fh.fileno())
        client = stack.enter_context(dask_client(min(n_workers, len(todo)), address)) \
            if use_dask else None
        bar = stack.enter_context(tqdm(total=len(todo), desc="sweep", unit="point",
                                       disable=not progress, file=sys.stderr))
        counts = {"unstable": 0, "empty": 0}
        rows_in = map_unordered(client, run_point, todo) if use_dask else map(run_point, todo)
        for row in rows_in:
            writer.writerow({k: cell_text(v) for k, v in row.items()})
            fh.flush()
            os.fsync(fh.fileno())
            if row["status"] != "ok":
                counts[row["status"]] = counts.get(row["status"], 0) + 1
                bar.write(f"{row['status']}: a = {row['amplitude']:g} m, f = "
                          f"{row['frequency']:g} Hz, beta = {row['angle_deg']:g} deg, p = "
                          f"{row['flat_ratio']:g}, seed {row['seed']}: {row['error']}",
                          file=sys.stderr)
            bar.set_postfix_str(f"V_m = {row['conveying_velocity'] * 1e3:.2f} mm/s",
                                refresh=False)
            bar.update(1)
    return SweepSummary(str(path), len(points), skipped, len(todo), counts["unstable"],
                        time.perf_counter() - t0, engine, counts["empty"])
