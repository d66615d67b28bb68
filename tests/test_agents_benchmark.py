"""Smoke test of benchmarks/agents_benchmark.py on its --quick budget (tiny bed, short episodes):
the table, the (strict) JSON and the step-response chart are written from real episodes of
every controller.  The benchmark's numbers are in docs/agents.md."""
import json
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]


def test_quick_benchmark_writes_table_and_chart(tmp_path):
    res = subprocess.run([sys.executable, "benchmarks/agents_benchmark.py", "--quick", "--out", str(tmp_path)],
                         cwd=ROOT, capture_output=True, text=True, timeout=600)
    assert res.returncode == 0, res.stderr[-3000:]
    def refuse(name):
        raise AssertionError(f"{name} in agents_benchmark.json (not JSON)")
    data = json.loads((tmp_path / "agents_benchmark.json").read_text(), parse_constant=refuse)
    names = {r["controller"] for r in data["results"]}
    assert {"open-loop lookup", "PI"} <= names
    for r in data["results"]:
        assert all(0.0 <= e < 5.0 for e in r["tracking_error"]), r
    assert data["pi"]["gain"] > 0
    assert (tmp_path / "agents_step.png").stat().st_size > 5000
    assert "<!-- benchmark:begin -->" in (tmp_path / "agents.md").read_text()


def test_a_model_trained_on_another_env_is_refused(tmp_path):
    """--model pointing at the throughput model: one line on stderr, exit status 2."""
    pytest.importorskip("stable_baselines3")
    res = subprocess.run([sys.executable, "benchmarks/agents_benchmark.py", "--quick", "--out",
                          str(tmp_path), "--model", str(ROOT / "agents/models/ppo_throughput")],
                         cwd=ROOT, capture_output=True, text=True, timeout=600)
    assert res.returncode == 2, res.stderr[-3000:]
    assert res.stderr.strip().splitlines() == [
        f"agents_benchmark.py: error: the model {ROOT / 'agents/models/ppo_throughput'} was "
        "trained on 'VibroConveyorThroughput-v0', not 'VibroConveyor-v0'"]
