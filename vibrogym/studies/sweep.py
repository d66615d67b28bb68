"""Parameter sweeps: a grid of drive settings, shapes and seeds, run in parallel, resumable.

This module owns ``vibrogym sweep``: the grid (amplitude x frequency or period x
drive angle x flat ratio x seed, on one scene with ``--set`` overrides), the
one-point job and the CSV it appends to; the jobs run on the Dask engine of
:mod:`vibrogym.studies.engine`.

One point is ``Simulation(scene.replace(flat_ratio=p), seed)`` -> ``set_drive(a, f,
beta)`` -> ``advance(settle)`` -> ``measure(duration)`` (:func:`run_point`), giving
one CSV row (:data:`COLUMNS`).  Rows are appended and flushed as points finish;
a rerun skips the points already in the file, keyed by the grid coordinates,
the scene, the overrides and the settle / measure durations (:meth:`SweepPoint.key`).

Engine (:mod:`vibrogym.studies.engine`): by default a Dask ``LocalCluster`` of
``workers`` single-threaded processes (the numba cache on disk means each worker
loads, not compiles, the kernels); with ``address`` the sweep joins a running
scheduler.  ``workers=0`` runs the points in this process without Dask.
See docs/sweep.md.
"""
from __future__ import annotations

import contextlib
import csv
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
from .engine import dask_client, default_workers, limit_numba_threads, map_unordered

__all__ = ["SweepPoint", "SweepSummary", "COLUMNS", "KEY_COLUMNS", "parse_values",
           "parse_seeds", "make_grid", "pending", "run_point", "run_sweep", "read_results", "row_key"]

KEY_COLUMNS = ("scene", "overrides", "amplitude", "frequency", "angle_deg", "flat_ratio", "seed",
               "settle", "duration")
COLUMNS = KEY_COLUMNS[:4] + ("period",) + KEY_COLUMNS[4:] + (
    "status", "conveying_velocity", "conveying_velocity_stderr", "n_measured", "n_discharged",
    "pile_n_active", "pile_centroid_x", "pile_centroid_y", "pile_spread_x", "pile_height",
    "pile_kinetic_energy", "pile_max_speed", "pile_in_flight_fraction", "throw_number",
    "n_particles", "dt", "steps", "build_time_s", "wall_time_s", "worker", "error")
_INT_COLUMNS = ("seed", "n_measured", "n_discharged", "pile_n_active", "n_particles", "steps")
_STR_COLUMNS = ("scene", "overrides", "status", "worker", "error")


# ------------------------------------------------------------------ grid
def _number(text: str, name: str) -> float:
    try:
        value = float(text)
    except ValueError:
        raise ValueError(f"{name} value {text!r} is invalid: must be a number, a comma list "
                         "or START:STOP:N (N evenly spaced, ends included; append :log for "
                         "log spacing)") from None
    if not math.isfinite(value):
        raise ValueError(f"{name} value {text!r} is invalid: must be finite")
    return value


def parse_values(text, name: str = "value") -> list[float]:
    """``"1e-4"``, ``"1e-4,2e-4"``, ``"2e-5:3e-4:8"`` (linspace, ends included) or
    ``"1e-5:1e-3:5:log"`` (geomspace), range values rounded to 12 significant digits;
    comma-separated items may mix.  Duplicates are dropped.
    A list/tuple of numbers is accepted as is."""
    if isinstance(text, (list, tuple, np.ndarray)):
        items = [float(v) for v in text]
    else:
        items = []
        for part in str(text).split(","):
            part = part.strip()
            if not part:
                raise ValueError(f"{name} = {text!r} is invalid: empty item")
            bits = part.split(":")
            if len(bits) == 1:
                items.append(_number(bits[0], name))
                continue
            log = len(bits) == 4 and bits[3].strip().lower() == "log"
            if len(bits) not in (3, 4) or (len(bits) == 4 and not log):
                raise ValueError(f"{name} range {part!r} is invalid: must be START:STOP:N "
                                 "or START:STOP:N:log")
            lo, hi = _number(bits[0], name), _number(bits[1], name)
            try:
                n = int(bits[2])
            except ValueError:
                n = 0
            if n < 1:
                raise ValueError(f"{name} range {part!r} is invalid: N must be an integer >= 1")
            if log and (lo <= 0 or hi <= 0):
                raise ValueError(f"{name} range {part!r} is invalid: log spacing needs "
                                 "START, STOP > 0")
            vals = np.geomspace(lo, hi, n) if log else np.linspace(lo, hi, n)
            # 12 significant digits: 2e-5:3e-4:8 gives 6e-05, not 5.9999999999999995e-05
            items.extend(float(f"{v:.12g}") for v in vals)
    if not items:
        raise ValueError(f"{name} = {text!r} is invalid: no values")
    return list(dict.fromkeys(items))


def parse_seeds(text) -> list[int]:
    """``"0"``, ``"0,3,7"`` or ``"0:4"`` (0, 1, 2, 3, 4: ends included); non-negative."""
    if isinstance(text, (list, tuple, range, np.ndarray)):
        seeds = [int(v) for v in text]
    else:
        seeds = []
        for part in str(text).split(","):
            bits = part.strip().split(":")
            try:
                nums = [int(b) for b in bits]
            except ValueError:
                nums = None
            if nums is None or len(nums) not in (1, 2) or (len(nums) == 2 and nums[1] < nums[0]):
                raise ValueError(f"seeds = {text!r} is invalid: must be integers, a comma list "
                                 "or FIRST:LAST (inclusive)")
            seeds.extend(range(nums[0], nums[-1] + 1))
    if not seeds or min(seeds) < 0:
        raise ValueError(f"seeds = {text!r} is invalid: must be non-negative integers")
    return list(dict.fromkeys(seeds))


def _canon(value) -> str:
    return repr(float(value))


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
    duration: float                # s, measuring window
    n_windows: int = 10
    scene: Scene | None = field(default=None, compare=False, repr=False)

    def key(self) -> tuple:
        """Identity in the CSV: grid coordinates + scene + overrides + settle/measure times."""
        return (self.scene_name, self.overrides, _canon(self.amplitude), _canon(self.frequency),
                _canon(self.angle_deg), _canon(self.flat_ratio), str(int(self.seed)),
                _canon(self.settle), _canon(self.duration))

    def coordinates(self) -> dict:
        return {"scene": self.scene_name, "overrides": self.overrides,
                "amplitude": self.amplitude, "frequency": self.frequency, "period": self.period,
                "angle_deg": self.angle_deg, "flat_ratio": self.flat_ratio, "seed": self.seed,
                "settle": self.settle, "duration": self.duration}


def row_key(row: dict) -> tuple:
    """The key of a CSV row (as read back): equal to :meth:`SweepPoint.key` of its point."""
    return (row["scene"], row["overrides"], _canon(row["amplitude"]), _canon(row["frequency"]),
            _canon(row["angle_deg"]), _canon(row["flat_ratio"]), str(int(row["seed"])),
            _canon(row["settle"]), _canon(row["duration"]))


def _check(name, values, allowed, ok):
    for v in values:
        if not (math.isfinite(v) and ok(v)):
            raise ValueError(f"{name} = {v!r} is invalid: must be {allowed}")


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
    _check("settle", [settle], "a finite number >= 0 (s)", lambda v: v >= 0)
    _check("duration", [duration], "a finite number > 0 (s)", lambda v: v > 0)
    if isinstance(n_windows, bool) or not isinstance(n_windows, int) or n_windows < 1:
        raise ValueError(f"n_windows = {n_windows!r} is invalid: must be an integer >= 1")
    ov = json.dumps(overrides, sort_keys=True, separators=(",", ":"))
    return [SweepPoint(str(scene), ov, a, f, t, b, p, s, float(settle), float(duration),
                       n_windows, scenes[p])
            for p, b, (f, t), a, s in itertools.product(flats, angles, drives, amplitudes, seeds)]


# ------------------------------------------------------------ one point
def run_point(point: SweepPoint) -> dict:
    """Run one grid point and return its CSV row (a dict over :data:`COLUMNS`).

    A :class:`SimulationUnstable` point gives a row with ``status = "unstable"``
    and the message in ``error`` (NaN results) instead of stopping the sweep;
    any other exception propagates.
    """
    from ..simulation import Simulation
    from ..theory import throw_number

    limit_numba_threads()
    t0 = time.perf_counter()
    sc = point.scene
    row = dict.fromkeys(COLUMNS, "")
    row.update(point.coordinates())
    row.update(n_particles=sc.n_particles, worker=f"{socket.gethostname()}:{os.getpid()}",
               throw_number=throw_number(point.amplitude, point.frequency, point.angle_deg,
                                         sc.trough_angle_deg, sc.gravity))
    build = math.nan
    try:
        sim = Simulation(sc, seed=point.seed)
        build = time.perf_counter() - t0
        row["dt"] = sim.dt
        sim.set_drive(point.amplitude, point.frequency, point.angle_deg)
        steps = sim.advance(point.settle)
        res = sim.measure(point.duration, n_windows=point.n_windows)
        d = res.to_dict()
        row.update({k: d[k] for k in ("conveying_velocity", "conveying_velocity_stderr",
                                      "n_measured", "n_discharged")})
        row.update({k: v for k, v in d.items() if k.startswith("pile_")})
        row.update(status="ok", steps=steps + res.steps)
    except SimulationUnstable as exc:
        row.update(status="unstable", error=str(exc).replace("\n", " "),
                   conveying_velocity=math.nan, conveying_velocity_stderr=math.nan)
    row.update(build_time_s=build, wall_time_s=time.perf_counter() - t0)
    return row


# ------------------------------------------------------------------ CSV
def _cell(value) -> str:
    if isinstance(value, (bool, np.bool_)):
        return str(bool(value))
    if isinstance(value, (int, np.integer)):
        return str(int(value))
    if isinstance(value, (float, np.floating)):
        return repr(float(value))
    return "" if value is None else str(value)


def _typed(row: dict) -> dict:
    out = {}
    for k, v in row.items():
        if k in _STR_COLUMNS or v is None:
            out[k] = v
        elif v == "":
            out[k] = None
        elif k in _INT_COLUMNS:
            out[k] = int(float(v))
        else:
            try:
                out[k] = float(v)
            except ValueError:
                out[k] = v
    return out


def _repair_tail(path: Path) -> None:
    """Drop a partial last line (a run killed while writing a row)."""
    with open(path, "rb+") as fh:
        fh.seek(0, os.SEEK_END)
        size = fh.tell()
        if size == 0:
            return
        fh.seek(size - 1)
        if fh.read(1) == b"\n":
            return
        fh.seek(0)
        data = fh.read()
        fh.truncate(data.rfind(b"\n") + 1)


def _read_raw(path: Path) -> tuple[list[str] | None, list[dict]]:
    if not path.exists() or path.stat().st_size == 0:
        return None, []
    with open(path, newline="") as fh:
        reader = csv.DictReader(fh)
        header = list(reader.fieldnames or [])
        missing = [c for c in KEY_COLUMNS if c not in header]
        if missing:
            raise ValueError(f"{path} is not a vibrogym sweep CSV: columns {missing} missing; "
                             "write to a new file")
        rows = [r for r in reader if None not in r.values() and None not in r]
    return header, rows


def read_results(path) -> list[dict]:
    """The rows of a sweep CSV, numbers as int / float, empty cells as None."""
    _header, rows = _read_raw(Path(path))
    return [_typed(r) for r in rows]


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

    def to_dict(self) -> dict:
        return dict(self.__dict__)


def pending(points: list[SweepPoint], path, retry_failed: bool = False) -> list[SweepPoint]:
    """The points not yet in the CSV at ``path`` (with ``retry_failed``: not yet ``ok``),
    in grid order, duplicates dropped."""
    _header, rows = _read_raw(Path(path))
    seen = {row_key(r) for r in rows if not retry_failed or r.get("status") == "ok"}
    todo = []
    for p in points:
        if p.key() not in seen:
            seen.add(p.key())
            todo.append(p)
    return todo


def run_sweep(points: list[SweepPoint], path, workers: int | None = None,
              address: str | None = None, progress: bool = True,
              retry_failed: bool = False) -> SweepSummary:
    """Run the points not yet in the CSV at ``path``, appending one row per finished point.

    ``address``: join the Dask scheduler there (``tcp://host:port``); otherwise a
    local cluster of ``workers`` processes (default: all cores; 0 = run in this
    process without Dask).  ``retry_failed``: also rerun points whose row has a
    status other than ``ok`` (the new row is appended; readers should take the last
    row of a key).  Nothing is started when every point is done already.
    """
    from tqdm import tqdm

    t0 = time.perf_counter()
    path = Path(path)
    if path.exists():
        _repair_tail(path)
    header, _rows = _read_raw(path)
    todo = pending(points, path, retry_failed)
    skipped = len(points) - len(todo)
    n_workers = default_workers() if workers is None else int(workers)
    if n_workers < 0:
        raise ValueError(f"workers = {workers!r} is invalid: must be an integer >= 0")
    if not todo:
        engine = "none (nothing left to run)"
    elif address:
        engine = address
    else:
        engine = "in-process" if n_workers == 0 else \
            f"local cluster ({min(n_workers, len(todo))} workers)"
    unstable = 0
    if not todo:
        return SweepSummary(str(path), len(points), skipped, 0, 0,
                            time.perf_counter() - t0, engine)
    use_dask = bool(address) or n_workers > 0
    with contextlib.ExitStack() as stack:
        client = stack.enter_context(dask_client(min(n_workers, len(todo)), address)) \
            if use_dask else None
        path.parent.mkdir(parents=True, exist_ok=True)
        bar = stack.enter_context(tqdm(total=len(todo), desc="sweep", unit="point",
                                       disable=not progress, file=sys.stderr))
        with open(path, "a", newline="") as fh:
            writer = csv.DictWriter(fh, fieldnames=header or list(COLUMNS),
                                    extrasaction="ignore", restval="")
            if header is None:
                writer.writeheader()
                fh.flush()

            def write(row):
                nonlocal unstable
                writer.writerow({k: _cell(v) for k, v in row.items()})
                fh.flush()
                os.fsync(fh.fileno())
                if row["status"] != "ok":
                    unstable += 1
                    bar.write(f"unstable: a = {row['amplitude']:g} m, f = {row['frequency']:g} Hz,"
                              f" beta = {row['angle_deg']:g} deg, p = {row['flat_ratio']:g}, "
                              f"seed {row['seed']}: {row['error']}", file=sys.stderr)
                bar.set_postfix_str(f"V_m = {row['conveying_velocity'] * 1e3:.2f} mm/s",
                                    refresh=False)
                bar.update(1)

            rows = map_unordered(client, run_point, todo) if use_dask else map(run_point, todo)
            for row in rows:
                write(row)
    return SweepSummary(str(path), len(points), skipped, len(todo), unstable,
                        time.perf_counter() - t0, engine)
