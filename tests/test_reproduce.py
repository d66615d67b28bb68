"""Smoke test of benchmarks/reproduce_paper.py: the whole pipeline on its --quick budget.

Asserts that every figure and table is written and that the sweep CSVs hold real,
finite, resumable rows (a rerun runs nothing).  The physics of the figures is not
asserted here (docs/reproduction.md discusses it); the sweep, theory and plotting
modules have their own tests.
"""
import csv
import importlib.util
import math
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def _load():
    spec = importlib.util.spec_from_file_location("reproduce_paper",
                                                  ROOT / "benchmarks" / "reproduce_paper.py")
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


def test_quick_reproduction_writes_every_figure(tmp_path, capsys):
    rp = _load()
    assert rp.main(["--quick", "--workers", "0", "--out", str(tmp_path), "--no-progress"]) == 0
    for name in ("repro_fig5.png", "repro_fig5_p1_beta20.png", "repro_fig5_p1_beta45.png",
                 "repro_fig5.gif", "repro_fig6.png", "repro_fig7.png", "repro_beta.png"):
        assert (tmp_path / name).stat().st_size > 1000, name
    rows = list(csv.DictReader(open(tmp_path / "repro_fig6_paper.csv")))
    assert len(rows) == 2 and all(r["status"] == "ok" for r in rows)
    assert all(math.isfinite(float(r["conveying_velocity"])) for r in rows)
    rot = list(csv.DictReader(open(tmp_path / "repro_rotation.csv")))
    assert {r["scene"] for r in rot} == {"paper", "periodic"}
    assert all(float(r["mean_abs_omega"]) >= 0 for r in rot)
    out = capsys.readouterr().out
    assert "Fig. 6, paper" in out and "rotation probe" in out
    # resumable: a second run finds every point done and only redraws
    before = (tmp_path / "repro_fig6_paper.csv").read_text()
    rp.run_sweeps(tmp_path, rp.budgets(True), 0, False)
    assert (tmp_path / "repro_fig6_paper.csv").read_text() == before
