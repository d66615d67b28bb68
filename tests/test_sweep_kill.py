"""Fault injection: a sweep killed with SIGKILL at random moments, resumed each time, ends
with exactly the rows of an uninterrupted run.

``python -m vibrogym sweep --workers 0`` (in-process, no Dask) on a 16-point grid of the
soft 40-particle periodic bed (about 0.2 s a point, 3.5 s a run) is started, killed a seeded
random delay after it wrote a new row (the first time: during start-up), and restarted,
several times; every kill leaves a stale lock (and maybe a partial row), which the next run
takes over (and repairs).  The final file must hold each
grid point exactly once, with the same values as an uninterrupted in-process run except the
timing and worker columns, under a single header and with no lock left.  About 20-30 s.
"""
import os
import random
import signal
import subprocess
import sys
import time
import warnings
from pathlib import Path

from vibrogym.studies import sweep as S

REPO = Path(__file__).resolve().parent.parent
OVR = dict(stiffness_pp=5.8e4, stiffness_pw=1.15e5)
GRID = dict(amplitudes="5e-5:2e-4:4", frequencies="100", angles="30", seeds="0:3",
            settle=0.2, duration=1.0, n_windows=4)
ARGS = ["sweep", "--scene", "periodic", "--set", "stiffness_pp=5.8e4", "--set",
        "stiffness_pw=1.15e5", "--amplitude", "5e-5:2e-4:4", "--frequency", "100",
        "--angle", "30", "--seeds", "0:3", "--settle", "0.2", "--duration", "1.0",
        "--windows", "4", "--workers", "0", "--no-progress"]
VOLATILE = ("build_time_s", "wall_time_s", "worker")
KILLS = 7


def start(out):
    env = dict(os.environ, PYTHONPATH=str(REPO) + os.pathsep + os.environ.get("PYTHONPATH", ""))
    return subprocess.Popen([sys.executable, "-m", "vibrogym", *ARGS, "--out", str(out)],
                            cwd=REPO, env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                            text=True)


def rows_in(path) -> int:
    return max(path.read_bytes().count(b"\n") - 1, 0) if path.exists() else 0


def wait_for_new_row(path, proc, rows, timeout=120.0):
    """Until the sweep has written a row beyond ``rows`` (or ended): kill moments are then
    relative to real progress, not to start-up time, which a cold numba cache or a loaded
    machine stretches."""
    end = time.monotonic() + timeout
    while time.monotonic() < end and proc.poll() is None and rows_in(path) <= rows:
        time.sleep(0.02)


def test_sigkill_at_random_moments_then_resume_equals_an_uninterrupted_run(tmp_path):
    rng = random.Random(20261215)
    out = tmp_path / "killed.csv"
    progress = []
    for k in range(KILLS):
        proc = start(out)
        if k > 0:     # the first kill may hit the start-up; later ones a sweep under way
            wait_for_new_row(out, proc, rows_in(out))
        time.sleep(rng.uniform(0.0, 0.25))       # about one point (~0.2 s): the grid outlasts 7 kills
        proc.send_signal(signal.SIGKILL)
        proc.communicate(timeout=60)
        data = out.read_bytes() if out.exists() else b""
        progress.append((proc.returncode, data.count(b"\n") - 1, not data.endswith(b"\n")))
    proc = start(out)
    stdout, stderr = proc.communicate(timeout=300)
    assert proc.returncode == 0, stderr
    if progress[-1][0] == -signal.SIGKILL:                 # its lock was left behind
        assert "taking over the stale lock" in stderr, stderr
    killed = [p for p in progress if p[0] == -signal.SIGKILL]
    assert len(killed) >= 4, progress                   # most kills hit a running sweep
    assert any(0 < rows < 16 for _c, rows, _p in killed), progress   # some mid-grid

    ref = tmp_path / "ref.csv"
    pts = S.make_grid("periodic", OVR, **GRID)
    assert S.run_sweep(pts, ref, workers=0, progress=False).run == 16

    text = out.read_text()
    assert text.count("scene,overrides,scene_hash") == 1 and text.endswith("\n")
    assert len(text.splitlines()) == 1 + 16                 # no duplicate, no partial row
    assert not Path(str(out) + ".lock").exists()
    with warnings.catch_warnings():
        warnings.simplefilter("error")                       # nothing to warn about
        got, want = S.read_results(out), S.read_results(ref)
    strip = lambda rows: {S.row_key(r): {k: v for k, v in r.items() if k not in VOLATILE}  # noqa: E731
                          for r in rows}
    assert set(strip(got)) == {p.key() for p in pts}
    assert strip(got) == strip(want)
