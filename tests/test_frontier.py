"""Smoke test of benchmarks/frontier.py (speed-accuracy frontier + stability map) on its
--quick budget: every chart, table and JSON is written from real runs.  The study's
numbers are discussed in docs/speed_accuracy.md and docs/stability.md; the stability
guarantees themselves are asserted in test_stability.py."""
import json
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def test_quick_frontier_and_stability_map(tmp_path):
    out = subprocess.run([sys.executable, str(ROOT / "benchmarks" / "frontier.py"), "--quick",
                          "--out", str(tmp_path), "--no-progress"],
                         capture_output=True, text=True, timeout=600)
    assert out.returncode == 0, out.stderr[-2000:]
    for name in ("speed_accuracy.png", "stability.png"):
        assert (tmp_path / name).stat().st_size > 5000, name
    fr = json.loads((tmp_path / "speed_accuracy.json").read_text())
    names = [s["name"] for s in fr["settings"]]
    assert names[0] == "paper" and "k/100" in names
    assert fr["settings"][0]["worst"] == 0.0          # the reference against itself
    k100 = fr["settings"][names.index("k/100")]
    assert k100["mean_speedup"] > 1.5                 # softer contacts -> larger dt -> cheaper
    st = json.loads((tmp_path / "stability.json").read_text())
    assert {"integrator", "solver", "drive", "friction"} <= set(st)
    assert any(r["status"] == 2 for r in st["integrator"])   # 32x dt trips the guard
    assert all(r["converged"] == 1.0 for r in st["solver"])
    md = (tmp_path / "speed_accuracy.md").read_text()
    assert "<!-- frontier:begin -->" in md and "Reference V_m" in md


def test_quick_box_frontier_writes_its_table_and_chart(tmp_path):
    """Smoke run of benchmarks/box_frontier.py: every setting's cell is analysed against the
    reference and the box rule names a setting or says none qualifies yet."""
    out = subprocess.run([sys.executable, str(ROOT / "benchmarks" / "box_frontier.py"),
                          "--quick", "--out", str(tmp_path), "--no-progress"],
                         capture_output=True, text=True, timeout=600)
    assert out.returncode == 0, out.stderr[-2000:]
    assert "Box rule:" in out.stdout and "| dt x8 |" in out.stdout and "| dt x4 |" in out.stdout
    data = json.loads((tmp_path / "box_frontier.json").read_text())
    assert data["paper"]["resolved"] == 1 and data["dt x8"]["cells"][0]["n"] == 2
    assert (tmp_path / "box_frontier.png").stat().st_size > 1000
