"""benchmarks/scene_fidelity.py: the error, its standard error and the flagging rule."""
import sys
from pathlib import Path

import numpy as np
import pytest

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "benchmarks"))
import scene_fidelity as SF  # noqa: E402


def _rows(fast, paper, drive=(1e-4, 100.0, 30.0)):
    rows = []
    for fid, qs in (("fast", fast), ("paper", paper)):
        for seed, q in enumerate(qs):
            rows.append({"scene": "s", "fidelity": fid, "drive": list(drive), "seed": seed,
                         "flow_kg_s": q, "wall_s": 1.0 if fid == "fast" else 8.0})
    return rows


def test_error_stderr_and_flag_against_hand_computed_values():
    fast, paper = [0.088, 0.090, 0.089], [0.100, 0.102, 0.098]
    (cell,) = SF.summarise(_rows(fast, paper), "s", [(1e-4, 100.0, 30.0)], [0, 1, 2])
    mf, mp = np.mean(fast), np.mean(paper)
    sf, sp = np.std(fast, ddof=1) / np.sqrt(3), np.std(paper, ddof=1) / np.sqrt(3)
    assert cell["error"] == pytest.approx(mf / mp - 1)                 # -11 %
    assert cell["stderr"] == pytest.approx(mf / mp * np.hypot(sf / mf, sp / mp))
    assert cell["flagged"] is True                      # 11 % - 2 x 1.3 % > 5 %
    assert cell["speedup"] == pytest.approx(8.0)
    (ok,) = SF.summarise(_rows([0.097, 0.099, 0.101], paper), "s", [(1e-4, 100.0, 30.0)],
                         [0, 1, 2])
    assert ok["flagged"] is False


def test_a_cell_needs_two_seeds_of_each_fidelity():
    assert SF.summarise(_rows([0.1], [0.1, 0.1]), "s", [(1e-4, 100.0, 30.0)], [0, 1]) == []


def test_shapes_are_summarised_apart_and_old_rows_are_the_nominal_shape():
    """Rows carry their flat ratio (rows written before shapes were swept have none and are
    at the scenes' p = 0.81): a cell only pools rows of one shape."""
    rows = _rows([0.088, 0.090, 0.089], [0.100, 0.102, 0.098])          # no flat_ratio: 0.81
    other = [dict(r, flat_ratio=0.72, flow_kg_s=0.1) for r in rows]
    (nominal,) = SF.summarise(rows + other, "s", [(1e-4, 100.0, 30.0)], [0, 1, 2])
    (p072,) = SF.summarise(rows + other, "s", [(1e-4, 100.0, 30.0)], [0, 1, 2], flat_ratio=0.72)
    assert nominal["flat_ratio"] == 0.81 and nominal["flagged"] is True
    assert p072["error"] == pytest.approx(0.0) and p072["flagged"] is False


def test_a_trickle_is_judged_by_its_absolute_difference():
    """Below 10 g/s the rule is 1 g/s apart beyond two standard errors, not 5 %: 2.0 vs
    2.6 g/s (+30 %) passes, 2.0 vs 3.5 g/s fails, and no flow at either fidelity is no
    error."""
    paper = [0.0020, 0.0021, 0.0019]
    (near,) = SF.summarise(_rows([0.0026] * 3, paper), "s", [(1e-4, 100.0, 30.0)], [0, 1, 2])
    (far,) = SF.summarise(_rows([0.0035] * 3, paper), "s", [(1e-4, 100.0, 30.0)], [0, 1, 2])
    (none,) = SF.summarise(_rows([0.0] * 3, [0.0] * 3), "s", [(1e-4, 100.0, 30.0)], [0, 1, 2])
    assert near["error"] == pytest.approx(0.3) and near["flagged"] is False
    assert far["flagged"] is True          # 1.5 g/s - 2 x 0.06 g/s > 1 g/s
    assert none["error"] == 0.0 and none["flagged"] is False


def test_a_flow_lost_at_fast_is_flagged():
    """Paper flows 20 g/s, fast nothing: the worst possible cell, flagged."""
    (cell,) = SF.summarise(_rows([0.0] * 3, [0.020, 0.021, 0.019]), "s", [(1e-4, 100.0, 30.0)],
                           [0, 1, 2])
    assert cell["flagged"] is True
