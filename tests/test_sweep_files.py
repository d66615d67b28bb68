"""The sweep CSV is safe: a foreign file is refused untouched, one writer per file (a lock
with stale-lock recovery), bad rows are warned about by line, rows are keyed by the content
that produced them (scene hash, drive, seed, settle, duration, windows) and record the
measured window, the settling flag and an ``empty`` status for a trough that emptied.

Most tests replace :func:`run_point` or :class:`Simulation` by stand-ins, so they run no
DEM; the few real points use the 8-particle soft periodic scene of tests/test_sweep.py.
"""
import csv
import json
import math
import os
import socket
import subprocess
import sys
import warnings
from pathlib import Path

import pytest

import vibrogym.simulation as vsim
from vibrogym.studies import sweep as S

REPO = Path(__file__).resolve().parent.parent
OVR = dict(n_particles=8, stiffness_pp=5.8e4, stiffness_pw=1.15e5)


def grid(**kw):
    args = dict(amplitudes="5e-5,1.5e-4", frequencies="100", angles="30", seeds="0",
                settle=0.02, duration=0.05)
    args.update(kw)
    scene = args.pop("scene", "periodic")
    return S.make_grid(scene, args.pop("overrides", OVR), **args)


def fake_point(point):
    """A row as run_point makes it, without running the DEM."""
    row = dict.fromkeys(S.COLUMNS, "")
    row.update(point.coordinates())
    row.update(status="ok", conveying_velocity=1e-3 * point.amplitude * 1e4,
               conveying_velocity_stderr=1e-5, duration=point.duration, settled=True,
               n_measured=8, steps=10, worker="here:1")
    return row


@pytest.fixture
def fake(monkeypatch):
    calls = []

    def run(point):
        calls.append(point)
        return fake_point(point)

    monkeypatch.setattr(S, "run_point", run)
    return calls


def forbid(monkeypatch):
    def boom(*_a, **_k):
        raise AssertionError("nothing may run")
    monkeypatch.setattr(S, "run_point", boom)


# ------------------------------------------------------- foreign files stay untouched
@pytest.mark.parametrize("content", [
    b"precious notes without a newline",
    b"scene,overrides",                         # no newline, even if it looks like ours
    b"a,b,c\n1,2,3\n4,5",                       # a CSV, but not a sweep's, partial tail
    b"amplitude,seed\n1e-4,0\n",                # some sweep columns only
    b"\xff\xfe\x00binary\n\x00\x01",
])
def test_existing_non_sweep_file_is_refused_untouched(tmp_path, monkeypatch, content):
    forbid(monkeypatch)
    out = tmp_path / "notes.csv"
    out.write_bytes(content)
    with pytest.raises(ValueError, match="not a vibrogym sweep CSV"):
        S.run_sweep(grid(), out, workers=0, progress=False)
    assert out.read_bytes() == content
    assert sorted(p.name for p in tmp_path.iterdir()) == ["notes.csv"]   # no lock left


def test_only_the_partial_last_line_of_a_sweep_file_is_repaired(tmp_path, fake):
    pts = grid()
    out = tmp_path / "s.csv"
    S.run_sweep(pts[:1], out, workers=0, progress=False)
    good = out.read_bytes()
    out.write_bytes(good + b"periodic,{},abc,1e-4")          # killed while writing a row
    with pytest.warns(UserWarning, match="partial last line"):
        S.run_sweep(pts, out, workers=0, progress=False)
    assert out.read_bytes().startswith(good) and len(fake) == 2
    assert len(S.read_results(out)) == 2


# ---------------------------------------------------------------- one writer per file
def test_second_writer_gets_a_clear_error_and_changes_nothing(tmp_path, fake):
    pts = grid()
    out = tmp_path / "s.csv"
    S.run_sweep(pts[:1], out, workers=0, progress=False)
    before = out.read_bytes()
    with S.SweepFileLock(out):                 # a sweep running on the file (this process)
        lock = json.loads(Path(str(out) + ".lock").read_text())
        assert lock["pid"] == os.getpid() and lock["host"] == socket.gethostname()
        with pytest.raises(ValueError, match=rf"another sweep \(pid {os.getpid()} on"):
            S.run_sweep(pts, out, workers=0, progress=False)
        assert out.read_bytes() == before and len(fake) == 1
    assert not Path(str(out) + ".lock").exists()              # released on exit
    S.run_sweep(pts, out, workers=0, progress=False)
    text = out.read_text()
    assert text.count("scene,overrides") == 1 and len(S.read_results(out)) == 2


def test_cli_second_writer_exits_2(tmp_path):
    out = tmp_path / "s.csv"
    env = dict(os.environ, PYTHONPATH=str(REPO) + os.pathsep + os.environ.get("PYTHONPATH", ""))
    with S.SweepFileLock(out):
        proc = subprocess.run([sys.executable, "-m", "vibrogym", "sweep", "--scene", "periodic",
                               "--set", "n_particles=8", "--settle", "0.02", "--duration",
                               "0.05", "--workers", "0", "--out", str(out)], cwd=REPO, env=env,
                              capture_output=True, text=True, timeout=120)
    assert proc.returncode == 2, proc.stderr
    assert proc.stderr.startswith("error:") and f"pid {os.getpid()}" in proc.stderr
    assert not out.exists() or out.read_bytes() == b""


def test_stale_lock_of_a_dead_process_is_taken_over(tmp_path, fake):
    dead = subprocess.Popen([sys.executable, "-c", "pass"])
    dead.wait()
    out = tmp_path / "s.csv"
    lock = Path(str(out) + ".lock")
    lock.write_text(json.dumps({"pid": dead.pid, "host": socket.gethostname(),
                                "started": "earlier"}))
    with pytest.warns(UserWarning, match="stale lock"):
        summary = S.run_sweep(grid(), out, workers=0, progress=False)
    assert summary.run == 2 and not lock.exists()


# ------------------------------------------------------- bad rows: warnings by line
def test_duplicate_and_unparsable_rows_are_read_with_a_warning_naming_the_line(tmp_path, fake):
    pts = grid()
    out = tmp_path / "s.csv"
    S.run_sweep(pts, out, workers=0, progress=False)
    lines = out.read_text().splitlines(keepends=True)           # header + 2 rows
    bad_int = next(csv.reader([lines[1]]))
    bad_int[S.COLUMNS.index("seed")] = "zero"
    out.write_text("".join(lines) + lines[1] + "just,three,cells\n" +
                   ",".join(f'"{c}"' for c in bad_int) + "\n")
    with warnings.catch_warnings(record=True) as got:
        warnings.simplefilter("always")
        rows = S.read_results(out)
        left = S.pending(pts, out)
    text = " | ".join(str(w.message) for w in got)
    assert f"{out}:4: duplicate row: the point of line 2" in text
    assert f"{out}:5: unparsable row" in text and f"{out}:6: unparsable row" in text
    assert len(rows) == 2 and left == []
    assert {r["amplitude"] for r in rows} == {5e-5, 1.5e-4}


# ------------------------------------------------------------- rows keyed by content
def test_editing_the_scene_file_or_the_windows_never_reuses_rows(tmp_path, fake):
    toml = tmp_path / "bed.toml"
    toml.write_text('extends = "periodic"\nn_particles = 8\nstiffness_pp = 5.8e4\n'
                    'stiffness_pw = 1.15e5\n')
    out = tmp_path / "s.csv"
    pts = grid(scene=str(toml), overrides={})
    assert S.run_sweep(pts, out, workers=0, progress=False).run == 2
    assert S.pending(grid(scene=str(toml), overrides={}), out) == []       # same content
    # the same physics under another name or path is the same content
    assert S.pending(grid(), out) == []
    toml.write_text(toml.read_text() + "friction_pw = 0.4\n")               # edited file
    assert len(S.pending(grid(scene=str(toml), overrides={}), out)) == 2
    toml.write_text(toml.read_text().replace("friction_pw = 0.4\n", ""))
    assert len(S.pending(grid(scene=str(toml), overrides={}, n_windows=5), out)) == 2
    assert len(S.pending(grid(scene=str(toml), overrides={}, duration=0.06), out)) == 2
    assert len(S.pending(grid(scene=str(toml), overrides={}, settle=0.03), out)) == 2
    assert len(S.pending(grid(scene=str(toml), overrides={}, angles="31"), out)) == 2
    assert len(S.pending(grid(scene=str(toml), overrides={}, seeds="1"), out)) == 2
    rows = S.read_results(out)
    assert {r["scene_hash"] for r in rows} == {S.scene_hash(pts[0].scene)}


def test_old_rows_without_the_hash_are_recomputed_and_kept(tmp_path, fake):
    pts = grid()
    old_cols = [c for c in S.COLUMNS if c not in ("scene_hash", "duration_requested",
                                                    "windows", "settled")]
    out = tmp_path / "old.csv"
    with open(out, "w", newline="") as fh:
        w = csv.DictWriter(fh, fieldnames=old_cols, extrasaction="ignore")
        w.writeheader()
        for p in pts:
            w.writerow({k: S.cell_text(v) for k, v in fake_point(p).items()})
    old = out.read_bytes()
    assert len(S.pending(pts, out)) == 2
    with pytest.warns(UserWarning, match="older vibrogym"):
        assert S.run_sweep(pts, out, workers=0, progress=False).run == 2
    assert Path(str(out) + ".bak").read_bytes() == old
    with open(out, newline="") as fh:
        assert tuple(next(csv.reader(fh))) == S.COLUMNS
    rows = S.read_results(out)
    assert len(rows) == 4 and sum(not r["scene_hash"] for r in rows) == 2
    assert S.pending(pts, out) == []


# ------------------------------------------------------- what a real row records
def test_row_records_scene_hash_measured_window_and_settled(tmp_path, monkeypatch):
    """2 windows of 0.025 s at 100 Hz are rounded to whole periods: 0.02 s each, so the
    measured window is 0.04 s, not the requested 0.05 s."""
    class Unsettled(vsim.Simulation):
        settled = property(lambda self: False, lambda self, value: None)

    pts = grid(amplitudes="1e-4", n_windows=2)
    out = tmp_path / "s.csv"
    S.run_sweep(pts, out, workers=0, progress=False)
    monkeypatch.setattr(vsim, "Simulation", Unsettled)
    S.run_sweep(grid(amplitudes="1e-4", n_windows=2, seeds="1"), out, workers=0,
                progress=False)
    first, second = S.read_results(out)
    assert first["scene_hash"] == S.scene_hash(pts[0].scene) and len(first["scene_hash"]) == 16
    assert first["duration_requested"] == 0.05 and first["windows"] == 2
    assert abs(first["duration"] - 0.04) <= 2 * first["dt"]          # 2 windows of whole steps
    assert abs(first["steps"] * first["dt"] - (0.02 + 0.04)) <= 3 * first["dt"]
    assert first["settled"] is True and second["settled"] is False
    assert first["status"] == "ok" and math.isfinite(first["conveying_velocity"])


def test_emptied_trough_is_not_ok(tmp_path, monkeypatch):
    class Emptied(vsim.Simulation):
        def measure(self, duration, n_windows=10, progress=False):
            res = super().measure(duration, n_windows=n_windows, progress=progress)
            import dataclasses
            return dataclasses.replace(res, conveying_velocity=math.nan,
                                       conveying_velocity_stderr=math.nan, n_measured=0)

    monkeypatch.setattr(vsim, "Simulation", Emptied)
    out = tmp_path / "s.csv"
    summary = S.run_sweep(grid(amplitudes="1e-4"), out, workers=0, progress=False)
    (row,) = S.read_results(out)
    assert row["status"] == "empty" and "n_measured = 0" in row["error"]
    assert math.isnan(row["conveying_velocity"]) and summary.empty == 1
    assert len(S.pending(grid(amplitudes="1e-4"), out, retry_failed=True)) == 1


def test_scene_hash_ignores_fields_at_their_defaults_and_sees_every_change():
    """A new Scene field whose default keeps the old behaviour must not invalidate every
    stored row: fields at the class default are left out of the hash; any other value
    changes it."""
    import vibrogym as vg
    sc = vg.load_scene("periodic")
    assert S.scene_hash(sc) == S.scene_hash(sc.replace(left_end="wall", name="other"))
    assert S.scene_hash(sc) != S.scene_hash(sc.replace(friction_pw=0.26))
    assert S.scene_hash(vg.load_scene("paper")) == S.scene_hash(vg.Scene())
