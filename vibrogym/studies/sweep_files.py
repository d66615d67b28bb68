"""The sweep CSV file: its columns, row keys, reading, repair and upgrade.

This module owns the on-disk format of ``vibrogym sweep``: :data:`COLUMNS` and the
content key of a row (:data:`KEY_COLUMNS`, :func:`row_key`), typed reading with a warning
naming each unparsable or duplicate line (:func:`read_results`, :func:`read_file`), and
preparing a file for appending (:func:`prepare_for_append`: a file that is not a sweep CSV
is refused untouched; only a real sweep file's partial last line is repaired; a file of an
older layout is rewritten with the current columns, its original kept as ``.bak``).
"""
from __future__ import annotations

import csv
import io
import os
import shutil
import warnings
from pathlib import Path

import numpy as np

__all__ = ["COLUMNS", "KEY_COLUMNS", "SWEEP_FILE_COLUMNS", "row_key", "read_results",
           "read_file", "prepare_for_append", "cell_text", "typed_row", "canon"]


# what a row is keyed by (content, not labels); flat_ratio is also inside the scene hash
KEY_COLUMNS = ("scene_hash", "amplitude", "frequency", "angle_deg", "flat_ratio", "seed",
               "settle", "duration_requested", "windows")
COLUMNS = ("scene", "overrides", "scene_hash", "amplitude", "frequency", "period", "angle_deg",
           "flat_ratio", "seed", "settle", "duration_requested", "windows", "duration",
           "status", "settled", "conveying_velocity", "conveying_velocity_stderr",
           "effective_samples", "n_measured",
           "n_discharged", "pile_n_active", "pile_centroid_x", "pile_centroid_y",
           "pile_spread_x", "pile_height", "pile_kinetic_energy", "pile_max_speed",
           "pile_in_flight_fraction", "throw_number", "n_particles", "dt", "steps",
           "build_time_s", "wall_time_s", "worker", "error")
# the columns every sweep CSV has had (files written before the scene hash included):
# a file without them is not a sweep CSV and is never touched
SWEEP_FILE_COLUMNS = ("scene", "overrides", "amplitude", "frequency", "angle_deg", "flat_ratio",
                      "seed", "settle", "duration")
INT_COLUMNS = ("seed", "windows", "n_measured", "n_discharged", "pile_n_active", "n_particles",
                "steps")
BOOL_COLUMNS = ("settled",)
STR_COLUMNS = ("scene", "overrides", "scene_hash", "status", "worker", "error")

def canon(value) -> str:
    return repr(float(value))


def row_key(row: dict) -> tuple:
    """The key of a CSV row (as read back, typed or not): equal to :meth:`SweepPoint.key`
    of its point.  A row without a scene hash (a file from before the hash) gets a key
    starting with ``"legacy"`` that no point has, so it is never reused."""
    h = row.get("scene_hash")
    if not h:
        return ("legacy", row["scene"], row["overrides"], canon(row["amplitude"]),
                canon(row["frequency"]), canon(row["angle_deg"]), canon(row["flat_ratio"]),
                str(int(row["seed"])), canon(row["settle"]), canon(row["duration"]))
    return (str(h), canon(row["amplitude"]), canon(row["frequency"]), canon(row["angle_deg"]),
            canon(row["flat_ratio"]), str(int(row["seed"])), canon(row["settle"]),
            canon(row["duration_requested"]), str(int(float(row["windows"]))))


def cell_text(value) -> str:
    if isinstance(value, (bool, np.bool_)):
        return str(bool(value))
    if isinstance(value, (int, np.integer)):
        return str(int(value))
    if isinstance(value, (float, np.floating)):
        return repr(float(value))
    return "" if value is None else str(value)


def typed_row(row: dict) -> dict:
    """Cells as int / float / bool, empty cells as None; ValueError on a bad number."""
    out = {}
    for k, v in row.items():
        if k in STR_COLUMNS or v is None:
            out[k] = v
        elif v == "":
            out[k] = None
        elif k in BOOL_COLUMNS:
            if v not in ("True", "False"):
                raise ValueError(f"{k} = {v!r} is not True or False")
            out[k] = v == "True"
        elif k in INT_COLUMNS:
            out[k] = int(float(v))
        else:
            out[k] = float(v)
    return out


def not_a_sweep_file(path: Path, why: str) -> ValueError:
    return ValueError(f"{path} is not a vibrogym sweep CSV ({why}); it was left untouched: "
                      "write to a new file")


def check_header(path: Path, first: bytes) -> list[str]:
    """The header of ``path`` from its first line, or ValueError if it is not a sweep CSV."""
    try:
        header = next(csv.reader([first.decode("utf-8").rstrip("\r\n")]))
    except (UnicodeDecodeError, csv.Error, StopIteration):
        raise not_a_sweep_file(path, "its first line is not a CSV header") from None
    missing = [c for c in SWEEP_FILE_COLUMNS if c not in header]
    if missing:
        raise not_a_sweep_file(path, f"columns {missing} missing from its header")
    return header


def read_file(path: Path) -> tuple[list[str] | None, list[dict], bool]:
    """(header, rows, partial): the header (None for a missing or empty file), the typed
    rows with their line number in ``"_line"``, and whether the last line is partial
    (no newline: a run killed while writing it; that line is not among the rows).
    Unparsable rows are skipped with a warning naming the line; ValueError if the file
    is not a sweep CSV.  Reading never changes the file."""
    if not path.exists():
        return None, [], False
    if path.is_dir():
        raise ValueError(f"{path} is a directory, not a sweep CSV file")
    data = path.read_bytes()
    if not data:
        return None, [], False
    nl = data.find(b"\n")
    if nl < 0:              # the header goes out in one write: never ours, never touched
        raise not_a_sweep_file(path, "it has no complete first line")
    header = check_header(path, data[:nl + 1])
    partial = not data.endswith(b"\n")
    body = data[nl + 1:data.rfind(b"\n") + 1].decode("utf-8", errors="replace")
    rows = []
    reader = csv.reader(io.StringIO(body, newline=""))
    while True:
        try:
            cells = next(reader)
        except StopIteration:
            break
        except csv.Error as exc:
            line = reader.line_num + 1
            warnings.warn(f"{path}:{line}: unparsable row skipped ({exc})", stacklevel=3)
            continue
        line = 1 + reader.line_num
        if not cells:
            continue
        if len(cells) != len(header):
            warnings.warn(f"{path}:{line}: unparsable row skipped ({len(cells)} cells, the "
                          f"header has {len(header)})", stacklevel=3)
            continue
        try:
            row = typed_row(dict(zip(header, cells)))
            row_key(row)
        except (ValueError, TypeError, KeyError) as exc:
            warnings.warn(f"{path}:{line}: unparsable row skipped ({exc})", stacklevel=3)
            continue
        row["_line"] = line
        rows.append(row)
    return header, rows, partial


def last_per_key(path: Path, rows: list[dict]) -> dict:
    """{key: row}, the last row of a key winning; a key repeated after an ``ok`` row is a
    duplicate (warned, naming both lines), after any other status a retry (silent)."""
    last: dict = {}
    for r in rows:
        k = row_key(r)
        prev = last.get(k)
        if prev is not None and prev["status"] == "ok":
            warnings.warn(f"{path}:{r['_line']}: duplicate row: the point of line "
                          f"{prev['_line']} again; the later row is used", stacklevel=3)
        last[k] = r
    return last


def read_results(path) -> list[dict]:
    """The rows of a sweep CSV, one per key (the last row of a key wins: a retried point's
    new row replaces the failed one), in file order; numbers as int / float, ``settled``
    as bool, empty cells as None.  Unparsable or duplicate rows give a warning naming the
    line; a partial last line is ignored."""
    path = Path(path)
    _header, rows, _partial = read_file(path)
    keep = {id(r) for r in last_per_key(path, rows).values()}
    return [{k: v for k, v in r.items() if k != "_line"} for r in rows if id(r) in keep]


def prepare_for_append(path: Path) -> tuple[list[str] | None, list[dict]]:
    """Under the lock: validate ``path`` (refusing a non-sweep file untouched), drop only a
    partial last line, and bring a file of an older layout to :data:`COLUMNS` (a copy
    of the original is kept as ``<csv>.bak``).  Returns (header to append with, or None
    for a new file; the rows)."""
    header, rows, partial = read_file(path)
    if partial:
        data = path.read_bytes()
        cut = data.rfind(b"\n") + 1
        with open(path, "rb+") as fh:
            fh.truncate(cut)
        warnings.warn(f"{path}: dropped a partial last line (a run killed while writing "
                      f"it): {data[cut:cut + 60]!r}; its point is not in the file", stacklevel=3)
    if header is None or set(COLUMNS) <= set(header):
        return header, rows
    extra = [c for c in header if c not in COLUMNS]
    new_header = list(COLUMNS) + extra
    backup = Path(str(path) + ".bak")
    shutil.copy2(path, backup)
    tmp = Path(str(path) + ".tmp")
    with open(path, newline="") as src, open(tmp, "w", newline="") as dst:
        reader = csv.reader(src)
        next(reader)
        writer = csv.writer(dst)
        writer.writerow(new_header)
        for cells in reader:
            if len(cells) == len(header):
                d = dict(zip(header, cells))
                writer.writerow([d.get(c, "") for c in new_header])
        dst.flush()
        os.fsync(dst.fileno())
    os.replace(tmp, path)
    missing = set(COLUMNS) - set(header)
    notes = []
    if "scene_hash" in missing:
        notes.append("its rows have no scene hash and are not reused")
    if "effective_samples" in missing:
        notes.append("rows without effective_samples carry the older sub-window "
                     "conveying_velocity_stderr (no autocorrelation correction); delete them "
                     "to remeasure")
    warnings.warn(f"{path}: written by an older vibrogym (no {sorted(missing)}"
                  f" columns); rewritten with the current columns, the original kept as "
                  f"{backup}; " + "; ".join(notes), stacklevel=3)
    return new_header, rows
