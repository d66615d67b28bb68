"""``vibrogym sweep`` (vibrogym/studies/sweep.py): grid parsing, a real 2-worker Dask cluster, resume.

The cluster is a real ``LocalCluster`` of 2 single-threaded worker processes,
made by the same helper the sweep uses when no ``--address`` is given; the sweep
joins it by address (the ``--address`` path) so the file starts it once.  Tiny
grid: 2 amplitudes x 2 seeds on the 8-particle periodic scene softened 100x,
settle 0.02 s, measure 0.05 s.
"""
import json
import math
import os
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from dask.distributed import Client

from vibrogym.studies import sweep as S
from vibrogym.studies.engine import start_local_cluster
from vibrogym.theory import throw_number

REPO = Path(__file__).resolve().parent.parent
OVR = dict(n_particles=8, stiffness_pp=5.8e4, stiffness_pw=1.15e5)
SET = ["--set", "n_particles=8", "--set", "stiffness_pp=5.8e4", "--set", "stiffness_pw=1.15e5"]


def tiny_grid():
    return S.make_grid("periodic", OVR, amplitudes="5e-5,1.5e-4", frequencies="100",
                       angles="30", seeds="0:1", settle=0.02, duration=0.05)


@pytest.fixture(scope="module")
def cluster():
    before = os.environ.get("NUMBA_NUM_THREADS")
    c = start_local_cluster(2)
    assert os.environ.get("NUMBA_NUM_THREADS") == before    # this process is left alone
    yield c
    c.close()


@pytest.fixture(scope="module")
def swept(cluster, tmp_path_factory):
    """The tiny grid run once on the cluster: (points, csv path, summary, file text)."""
    out = tmp_path_factory.mktemp("sweep") / "tiny.csv"
    pts = tiny_grid()
    summary = S.run_sweep(pts, out, address=cluster.scheduler_address, progress=False)
    return pts, out, summary, out.read_text()


# ------------------------------------------------------------------- grid
def test_value_syntax():
    assert S.parse_values("2e-5:3e-4:8") == pytest.approx(list(np.linspace(2e-5, 3e-4, 8)),
                                                          rel=1e-12)
    assert S.parse_values("2e-5:3e-4:8")[1:3] == [6e-5, 1e-4]               # no 5.9999999e-05
    assert S.parse_values("1e-4, 2e-4,1e-4") == [1e-4, 2e-4]                 # duplicates dropped
    assert S.parse_values("1:100:3:log") == pytest.approx([1.0, 10.0, 100.0])
    assert S.parse_values("0.5,1:2:2") == [0.5, 1.0, 2.0]
    assert S.parse_seeds("0:3") == [0, 1, 2, 3] and S.parse_seeds("4,1") == [4, 1]
    for bad in ("1:2", "1:2:0", "a", "1:2:3:lin", "nan", "-1:2:3:log"):
        with pytest.raises(ValueError, match="amplitude"):
            S.parse_values(bad, "amplitude")
    for bad in ("-1", "3:1", "x"):
        with pytest.raises(ValueError, match="seeds"):
            S.parse_seeds(bad)


def test_grid_order_keys_and_validation():
    pts = S.make_grid("periodic", OVR, amplitudes="1e-4,2e-4", periods="0.01,0.02",
                      angles="20,40", flat_ratios="1,0.64", seeds="0:1", settle=0.1, duration=0.2)
    assert len(pts) == 2 * 2 * 2 * 2 * 2 and len({p.key() for p in pts}) == len(pts)
    assert (pts[0].seed, pts[1].seed, pts[1].amplitude) == (0, 1, 1e-4)      # seeds innermost
    assert {p.frequency for p in pts} == {100.0, 50.0} and {p.period for p in pts} == {0.01, 0.02}
    assert all(p.scene.flat_ratio == p.flat_ratio and p.scene.n_particles == 8 for p in pts)
    for kwargs, word in [(dict(amplitudes="-1e-4"), "amplitude"),
                         (dict(frequencies="0"), "frequency"),
                         (dict(angles="100"), "angle"),
                         (dict(flat_ratios="1.5"), "flat_ratio"),
                         (dict(duration=0.0), "duration"),
                         (dict(frequencies="100", periods="0.01"), "not both")]:
        with pytest.raises(ValueError, match=word):
            S.make_grid("periodic", OVR, **kwargs)
    with pytest.raises(ValueError, match="bogus"):
        S.make_grid("periodic", {"bogus": 1})
    with pytest.raises(ValueError, match="flat_ratio"):
        S.make_grid("periodic", dict(OVR, flat_ratio=0.8), flat_ratios="1")


# ---------------------------------------------------------------- cluster
def test_cluster_workers_are_single_threaded_processes(cluster):
    with Client(cluster) as client:
        info = client.scheduler_info()["workers"]
        assert len(info) == 2 and all(w["nthreads"] == 1 for w in info.values())

        def probe():
            import numba
            return os.getpid(), os.environ.get("NUMBA_NUM_THREADS"), numba.config.NUMBA_NUM_THREADS

        got = client.run(probe)
    pids = {v[0] for v in got.values()}
    assert len(pids) == 2 and os.getpid() not in pids
    assert all(v[1:] == ("1", 1) for v in got.values())


def test_sweep_writes_one_row_per_point(swept):
    pts, out, summary, text = swept
    assert (summary.total, summary.run, summary.skipped, summary.unstable) == (4, 4, 0, 0)
    header = text.splitlines()[0].split(",")
    assert tuple(header) == S.COLUMNS
    rows = S.read_results(out)
    assert len(rows) == 4
    assert {S.row_key({k: str(v) for k, v in r.items()}) for r in rows} == {p.key() for p in pts}
    for r in rows:
        assert r["status"] == "ok" and r["scene"] == "periodic"
        assert json.loads(r["overrides"]) == OVR and r["n_particles"] == 8
        assert r["frequency"] == 100.0 and r["period"] == 0.01 and r["angle_deg"] == 30.0
        assert r["flat_ratio"] == 1.0 and r["settle"] == 0.02 and r["duration_requested"] == 0.05
        assert abs(r["duration"] - 0.05) <= 10 * r["dt"] and r["windows"] == 10   # whole steps
        assert r["scene_hash"] == pts[0].scene_hash and r["settled"] is True
        assert math.isfinite(r["conveying_velocity"]) and r["conveying_velocity_stderr"] >= 0
        assert r["n_measured"] == 8 and r["n_discharged"] == 0 and r["pile_n_active"] == 8
        assert r["throw_number"] == pytest.approx(throw_number(r["amplitude"], 100.0, 30.0),
                                                  rel=1e-12)
        assert r["wall_time_s"] > 0 and r["steps"] > 0 and r["dt"] > 0
        assert ":" in r["worker"] and int(r["worker"].rsplit(":", 1)[1]) != os.getpid()


def test_rerun_adds_nothing_and_runs_nothing(swept, cluster, monkeypatch):
    pts, out, _summary, text = swept

    def forbidden(*_a, **_k):
        raise AssertionError("a finished sweep must not run or start anything")

    monkeypatch.setattr(S, "run_point", forbidden)
    monkeypatch.setattr(S, "map_unordered", forbidden)
    again = S.run_sweep(pts, out, address=cluster.scheduler_address, progress=False)
    assert (again.run, again.skipped) == (0, 4)
    assert out.read_text() == text


def test_cluster_result_equals_the_same_point_run_in_process(swept):
    pts, out, _summary, _text = swept
    rows = {S.row_key({k: str(v) for k, v in r.items()}): r for r in S.read_results(out)}
    p = pts[3]                                  # a = 1.5e-4, seed 1
    here = S.run_point(p)
    there = rows[p.key()]
    assert here["conveying_velocity"] == there["conveying_velocity"]       # bit for bit
    assert here["conveying_velocity_stderr"] == there["conveying_velocity_stderr"]
    assert here["pile_centroid_y"] == there["pile_centroid_y"] and here["steps"] == there["steps"]


def test_interrupted_file_resumes_in_process(swept, tmp_path):
    """A file cut in the middle of a row (a killed run) loses only that row; the rest is
    computed again, here in-process (workers=0), identical to the cluster's rows."""
    pts, out, _summary, text = swept
    lines = text.splitlines(keepends=True)
    cut = tmp_path / "cut.csv"
    cut.write_text("".join(lines[:3]) + lines[3][:25])        # header, 2 rows, half a row
    with pytest.warns(UserWarning, match="partial last line"):
        summary = S.run_sweep(pts, cut, workers=0, progress=False)
    assert (summary.run, summary.skipped, summary.engine) == (2, 2, "in-process")
    full = S.read_results(cut)
    ref = S.read_results(out)
    assert len(full) == 4
    key = lambda r: (r["amplitude"], r["seed"])               # noqa: E731
    assert {key(r): r["conveying_velocity"] for r in full} == \
        {key(r): r["conveying_velocity"] for r in ref}


def test_unstable_point_is_recorded_skipped_on_rerun_and_retried_on_request(tmp_path):
    """dt = 2e-4 s is ~100x the safe step: the point raises SimulationUnstable, which the
    sweep records as a row (status unstable, the message naming dt) instead of stopping."""
    pts = S.make_grid("periodic", dict(n_particles=8, dt=2e-4), amplitudes="1e-4",
                      seeds="0", settle=0.02, duration=0.05)
    pts += tiny_grid()[:1]
    out = tmp_path / "u.csv"
    summary = S.run_sweep(pts, out, workers=0, progress=False)
    assert (summary.run, summary.unstable) == (2, 1)
    rows = S.read_results(out)
    bad = [r for r in rows if r["status"] != "ok"]
    assert len(bad) == 1 and bad[0]["status"] == "unstable" and "dt" in bad[0]["error"]
    assert math.isnan(bad[0]["conveying_velocity"])
    assert S.run_sweep(pts, out, workers=0, progress=False).run == 0
    again = S.run_sweep(pts, out, workers=0, progress=False, retry_failed=True)
    assert (again.run, again.unstable, len(S.read_results(out))) == (1, 1, 2)   # last row wins
    assert len(out.read_text().splitlines()) == 1 + 3


# -------------------------------------------------------------------- CLI
def vibrogym(*args, timeout=300):
    env = dict(os.environ)
    env["PYTHONPATH"] = str(REPO) + os.pathsep + env.get("PYTHONPATH", "")
    return subprocess.run([sys.executable, "-m", "vibrogym", *args], cwd=REPO, env=env,
                          capture_output=True, text=True, timeout=timeout)


def test_cli_sweep_joins_the_cluster_and_shares_keys_with_the_api(swept, cluster, tmp_path):
    _pts, out, _summary, text = swept
    cli_out = tmp_path / "cli.csv"
    shutil.copy(out, cli_out)
    grid = ["sweep", "--scene", "periodic", *SET, "--amplitude", "5e-5,1.5e-4", "--period",
            "0.01", "--angle", "30", "--seeds", "0:1", "--settle", "0.02", "--duration", "0.05",
            "--out", str(cli_out), "--address", cluster.scheduler_address, "--no-progress"]
    # the same grid from the command line (--period 0.01 = 100 Hz, --set as TOML): all done
    proc = vibrogym(*grid, "--json")
    assert proc.returncode == 0, proc.stderr
    summary = json.loads(proc.stdout)
    assert (summary["total"], summary["run"], summary["skipped"]) == (4, 0, 4)
    # one more amplitude: only its 2 points run, on the cluster
    proc = vibrogym(*[("5e-5,1e-4,1.5e-4" if g == "5e-5,1.5e-4" else g) for g in grid], "--json")
    assert proc.returncode == 0, proc.stderr
    summary = json.loads(proc.stdout)
    assert (summary["total"], summary["run"], summary["skipped"]) == (6, 2, 4)
    assert summary["engine"] == cluster.scheduler_address
    rows = S.read_results(cli_out)
    assert len(rows) == 6 and cli_out.read_text().startswith(text)
    assert sorted({r["amplitude"] for r in rows}) == [5e-5, 1e-4, 1.5e-4]
    proc = vibrogym(*grid[:-3], "--dry-run", "--json")
    assert proc.returncode == 0 and json.loads(proc.stdout)["left"] == 0


@pytest.mark.parametrize("args, word", [(["--amplitude", "1:2:0"], "amplitude"),
                                        (["--seeds", "-1"], "seeds"),
                                        (["--set", "flat_ratio=2"], "flat_ratio"),
                                        (["--workers", "-1"], "workers")])
def test_cli_sweep_bad_input_exits_2(args, word, tmp_path):
    proc = vibrogym("sweep", "--scene", "periodic", *args, "--out", str(tmp_path / "x.csv"))
    assert proc.returncode == 2, proc.stderr
    assert proc.stderr.startswith("error:") and word in proc.stderr
    assert not (tmp_path / "x.csv").exists()
