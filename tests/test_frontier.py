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
