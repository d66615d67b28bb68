"""benchmarks/confirm_learner.py: the summary of a learner's confirmation episodes against
a hand-computed example, and its refusals."""
from pathlib import Path

import numpy as np
import pytest

from benchmarks.confirm_learner import main, summarise


def test_summary_matches_a_hand_computed_example():
    # J_ref = 0, J_random = -100: a score is the return + 100
    learner = np.array([[-10.0, -20.0, -30.0, -40.0],
                        [-50.0, -5.0, -25.0, -15.0]])
    reference = np.array([-20.0, -10.0, -40.0, -50.0])
    s = summarise(learner, reference, j_ref=0.0, j_rand=-100.0)
    # the 8 scores sorted: 50 60 70 75 80 85 90 95; drop floor(8/4) = 2 on each side
    assert s["score_iqm"] == pytest.approx((70 + 75 + 80 + 85) / 4)
    # paired per seed: (+10 -10 +10 +10) / 4 = +5 and (-30 +5 +15 +35) / 4 = +6.25
    assert [p["paired_mean"] for p in s["per_seed"]] == pytest.approx([5.0, 6.25])
    assert s["paired_mean"] == pytest.approx(5.625)
    assert [p["score_mean"] for p in s["per_seed"]] == pytest.approx([75.0, 76.25])
    assert [p["episodes_won"] for p in s["per_seed"]] == [3, 3]
    assert s["reference_score_mean"] == pytest.approx(70.0)
    lo, hi = s["ci"]
    assert lo <= s["score_iqm"] <= hi
    lo, hi = s["paired_ci"]
    assert lo <= s["paired_mean"] <= hi and hi - lo > 0


def test_summary_rescales_with_the_normaliser():
    learner = np.array([[-10.0, -30.0]])
    reference = np.array([-20.0, -20.0])
    a = summarise(learner, reference, j_ref=0.0, j_rand=-100.0)
    b = summarise(learner, reference, j_ref=0.0, j_rand=-50.0)      # D halved: twice the points
    assert b["per_seed"][0]["score_mean"] == pytest.approx(2 * a["per_seed"][0]["score_mean"] - 100)
    assert b["paired_mean"] == pytest.approx(2 * a["paired_mean"])


def test_summary_refuses_mismatched_episodes():
    with pytest.raises(ValueError, match="seeds x 3 episodes"):
        summarise(np.zeros((2, 4)), np.zeros(3), 0.0, -1.0)


def test_cli_refuses_benchmark_episodes_and_unknown_entries():
    with pytest.raises(ValueError, match="--start"):
        main(["--task", "VibroSurge-v0", "--entry", "sac_residual_lin", "--start", "2"])
    with pytest.raises(ValueError, match="--entry"):
        main(["--task", "VibroSurge-v0", "--entry", "no_such_learner"])


def test_cli_names_a_missing_training_run(tmp_path):
    with pytest.raises(ValueError, match="no trained model of sac_residual_lin seed 0"):
        main(["--task", "VibroSurge-v0", "--entry", "sac_residual_lin", "--runs", str(tmp_path),
              "--reference-file",
              str(Path(__file__).resolve().parents[1] / "benchmarks" / "data"
                  / "surge_gates50_reference.json")])
