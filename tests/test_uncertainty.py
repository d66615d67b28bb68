"""The V_m uncertainty: the autocorrelation-time estimator on series with a known variance of
the mean, the measuring schedule, and the seed ensemble (docs/uncertainty.md)."""
import math

import numpy as np
import pytest

import vibrogym as vg
from vibrogym.fidelity import load_fidelity
from vibrogym.measurement import autocorrelation_time, mean_stderr
from vibrogym.simulation import measure_schedule


def ar1(phi: float, n: int, reps: int, rng) -> np.ndarray:
    """``reps`` stationary AR(1) series x_t = phi x_{t-1} + e_t, e ~ N(0, 1)."""
    e = rng.standard_normal((reps, n))
    x = np.empty((reps, n))
    x[:, 0] = e[:, 0] / math.sqrt(1.0 - phi ** 2)
    for t in range(1, n):
        x[:, t] = phi * x[:, t - 1] + e[:, t]
    return x


def exact_sd_of_mean(phi: float, n: int) -> float:
    """Exact standard deviation of the mean of n samples of the stationary AR(1) above."""
    k = np.arange(1, n)
    var_x = 1.0 / (1.0 - phi ** 2)
    return math.sqrt(var_x / n * (1.0 + 2.0 * np.sum((1.0 - k / n) * phi ** k)))


@pytest.mark.parametrize("phi", [0.0, 0.5, 0.9, -0.5])
def test_stderr_matches_the_known_variance_of_the_mean_of_ar1(phi):
    n, reps = 2000, 300
    x = ar1(phi, n, reps, np.random.default_rng(7))
    res = np.array([mean_stderr(s) for s in x])
    exact = exact_sd_of_mean(phi, n)
    # the rms reported stderr is the exact sd of the mean within 10 % (n / tau >= 100;
    # 300 replicates: sampling error of the rms ~2 %)
    assert np.sqrt(np.mean(res[:, 1] ** 2)) == pytest.approx(exact, rel=0.10)
    # tau = (1 + phi) / (1 - phi) in the median within 15 %
    assert np.median(res[:, 2]) == pytest.approx((1 + phi) / (1 - phi), rel=0.15)
    # and the +-1.96 stderr interval covers the true mean (0) about 95 % of the time
    assert 0.90 <= np.mean(np.abs(res[:, 0]) < 1.96 * res[:, 1]) <= 0.99


def test_the_naive_stderr_would_fail_on_ar1():
    """The check above can fail: s / sqrt(n) (tau = 1) is 4.4x too small at phi = 0.9."""
    x = ar1(0.9, 2000, 50, np.random.default_rng(3))
    naive = np.sqrt(np.mean(x.var(axis=1, ddof=1) / 2000))
    assert naive < 0.3 * exact_sd_of_mean(0.9, 2000)


def test_degenerate_series():
    assert autocorrelation_time(np.ones(50)) == pytest.approx(1 / 50)
    assert mean_stderr(np.ones(50))[1] == 0.0
    assert math.isnan(mean_stderr([1.0])[1]) and math.isnan(autocorrelation_time([]))
    assert math.isnan(autocorrelation_time([1.0, math.nan, 2.0]))
    alternating = (-1.0) ** np.arange(200)          # period 2: variance of the mean ~0
    assert mean_stderr(alternating)[1] <= 1.01 / 200     # the floor tau >= 1/n: s / n


def test_schedule_cuts_whole_periods():
    dt, f = 2.9e-5, 100.0
    chunks = measure_schedule(2.0, 10, f, dt)
    assert len(chunks) == 200                          # one sample per drive period
    assert sum(chunks[:20]) == int(round(0.2 / dt))    # sub-windows as before
    assert max(abs(c - 1 / (f * dt)) for c in chunks) <= 1.0
    assert measure_schedule(0.01, 10, f, dt) == [int(round(0.001 / dt))] * 10   # < 1 period
    assert len(measure_schedule(1.0, 4, 0.0, dt)) == 4


@pytest.fixture(scope="module")
def fast_periodic():
    return load_fidelity("fast").apply(vg.load_scene("periodic"))


def test_ensemble_equals_single_runs_and_reports_the_seed_spread(fast_periodic):
    drive = (1e-4, 100.0, 30.0)
    ens = vg.measure_ensemble(fast_periodic, [0, 1], drive, settle=0.05, duration=0.1)
    sim = vg.Simulation(fast_periodic, seed=1)
    sim.set_drive(*drive)
    sim.advance(0.05)
    res = sim.measure(0.1)
    assert ens.velocities[1] == res.conveying_velocity                      # bit-identical
    assert ens.runs[1].conveying_velocity_stderr == res.conveying_velocity_stderr
    assert ens.conveying_velocity == pytest.approx(np.mean(ens.velocities))
    assert ens.seed_spread == pytest.approx(np.std(ens.velocities, ddof=1))
    assert ens.conveying_velocity_stderr == pytest.approx(ens.seed_spread / math.sqrt(2))
    assert ens.rerun_spread == pytest.approx(ens.seed_spread * math.sqrt(1.5))
    # the per-period samples reproduce V_m (periods of equal length within one step)
    assert len(res.sample_velocities) == 10
    assert np.mean(res.sample_velocities) == pytest.approx(res.conveying_velocity, rel=1e-2)
    assert res.effective_samples > 0 and res.autocorrelation_time > 0
    d = ens.to_dict()
    assert d["n_seeds"] == 2 and len(d["velocities"]) == 2


@pytest.mark.parametrize("kw,word", [(dict(seeds=[0, 0]), "seeds"), (dict(seeds=[-1]), "seeds"),
                                     (dict(drive=(1e-4, 100.0)), "drive"),
                                     (dict(duration=0.0), "duration")])
def test_ensemble_rejects_bad_input_before_simulating(fast_periodic, kw, word):
    args = dict(seeds=[0, 1], drive=(1e-4, 100.0, 30.0), settle=0.0, duration=0.1)
    args.update(kw)
    with pytest.raises(ValueError, match=word):
        vg.measure_ensemble(fast_periodic, **args)


def _cli(*args):
    import os
    import subprocess
    import sys
    from pathlib import Path
    repo = Path(__file__).resolve().parent.parent
    env = dict(os.environ)
    env["PYTHONPATH"] = str(repo) + os.pathsep + env.get("PYTHONPATH", "")
    return subprocess.run([sys.executable, "-m", "vibrogym", "run", "--scene", "periodic",
                           "--fidelity", "fast", "--amplitude", "2e-4", "--duration", "0.1",
                           "--settle", "0.05", *args], cwd=repo, env=env, capture_output=True,
                          text=True, timeout=300)


def test_cli_reports_the_new_stderr_and_the_ensemble():
    import json
    one = _cli("--json")
    assert one.returncode == 0, one.stderr
    single = json.loads(one.stdout)
    assert single["effective_samples"] > 0 and "autocorrelation" in single["stderr_method"]
    two = _cli("--json", "--seeds", "2")
    assert two.returncode == 0, two.stderr
    ens = json.loads(two.stdout)
    assert ens["seeds"] == [0, 1] and ens["velocities"][0] == single["conveying_velocity"]
    assert ens["conveying_velocity_stderr"] == pytest.approx(
        abs(ens["velocities"][0] - ens["velocities"][1]) / 2)   # sd / sqrt(2) of two values
    bad = _cli("--seeds", "2", "--plot", "x.png")
    assert bad.returncode == 2 and "--plot" in bad.stderr


def test_uncertainty_study_smoke(tmp_path):
    """benchmarks/uncertainty.py on a tiny budget: every part runs, the table prints."""
    import importlib.util
    import json
    from pathlib import Path
    path = Path(__file__).resolve().parent.parent / "benchmarks" / "uncertainty.py"
    spec = importlib.util.spec_from_file_location("uncertainty_study", path)
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    out = tmp_path / "u.json"
    args = ["--seeds", "4", "--group", "2", "--settle", "0.02", "--duration", "0.05",
            "--within", "1", "--long", "0.05", "--persist", "2", "--persist-long", "0.1",
            "--drives", "hopping", "--out", str(out)]
    assert mod.main(args) == 0
    r = json.loads(out.read_text())["drives"]["hopping"]
    assert r["n_seeds"] == 4 and r["n_groups"] == 2 and "persistence" in r
    assert set(mod.derived(r)) == {"rerun_ratio", "rerun_coverage", "pair_coverage_old",
                                   "pair_coverage_new"}
    assert mod.main(args) == 0              # resumes: nothing left to run


def test_sweep_rows_carry_effective_samples_and_old_files_are_flagged(tmp_path):
    """A real sweep row has the new stderr with its effective_samples; a file written before
    the column existed is upgraded with a warning that names what its rows carry."""
    import csv
    import warnings
    from vibrogym.studies import sweep as S
    pts = S.make_grid("periodic", dict(n_particles=8, stiffness_pp=5.8e4, stiffness_pw=1.15e5),
                      amplitudes="5e-5,1.5e-4", frequencies="100", angles="30", seeds="0",
                      settle=0.02, duration=0.05)
    row = S.run_point(pts[1])
    assert row["status"] == "ok" and row["effective_samples"] > 0
    assert row["conveying_velocity_stderr"] >= 0
    out = tmp_path / "old.csv"
    old_cols = [c for c in S.COLUMNS if c != "effective_samples"]
    with open(out, "w", newline="") as fh:
        w = csv.DictWriter(fh, fieldnames=old_cols, extrasaction="ignore")
        w.writeheader()
        w.writerow({k: S.cell_text(v) for k, v in row.items()})
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        assert S.run_sweep(pts, out, workers=0, progress=False).run == 1
    text = " ".join(str(c.message) for c in caught)
    assert "effective_samples" in text and "no scene hash" not in text
    rows = S.read_results(out)
    assert sorted(isinstance(r["effective_samples"], float) and r["effective_samples"] > 0
                  for r in rows) == [False, True]          # the old row keeps an empty cell
