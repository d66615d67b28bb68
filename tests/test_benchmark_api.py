"""vibrogym.benchmark: evaluate(), its metrics and score, the statistics, `vibrogym evaluate`."""
import json

import numpy as np
import pytest

from vibrogym.benchmark import (REFERENCES, EvaluationResult, constant_policy, drive_metrics, evaluate,
                                evaluation_seeds, random_policy, score, setpoint_metrics)
from vibrogym.benchmark_stats import bootstrap_ci, iqm
from vibrogym.cli import main
from vibrogym.control import Episode

# a tiny soft scene: 8 particles, stiffness / 100, 4 intervals of 0.02 s
TINY = dict(n_particles=8, stiffness_scale=100, control_interval=0.02, max_episode_steps=4)
TINY_SET = [a for k, v in TINY.items() for a in ("--set", f"{k}={v}")]


# ------------------------------------------------------------------- statistics
def test_iqm_is_the_mean_of_the_middle_half():
    assert iqm(np.arange(1, 9)) == pytest.approx(4.5)          # mean of 3, 4, 5, 6
    assert iqm([1, 2, 3, 4, 100]) == pytest.approx(3.0)        # floor(5/4) = 1 cut each end
    assert iqm([7.0]) == 7.0
    with pytest.raises(ValueError, match="x = "):
        iqm([])
    with pytest.raises(ValueError):
        iqm([1.0, np.nan])


def test_bootstrap_ci_matches_the_exact_bootstrap_distribution():
    # resampling [0, 1, 2] three times: the sum s has counts 1,3,6,7,6,3,1 / 27 for s = 0..6,
    # so the 25 % / 75 % quantiles of the mean are s = 2 and s = 4 (CDF 4/27 < .25 < 10/27,
    # 17/27 < .75 < 23/27) and the 2.5 % / 97.5 % ones s = 0 and s = 6 (1/27 = 3.7 % each)
    lo, hi = bootstrap_ci([0, 1, 2], stat=np.mean, n_boot=20000, seed=0, level=0.5)
    assert (lo, hi) == pytest.approx((2 / 3, 4 / 3), abs=1e-12)
    assert bootstrap_ci([0, 1, 2], stat=np.mean, n_boot=20000) == pytest.approx((0.0, 2.0))
    assert bootstrap_ci([3.0] * 6) == (3.0, 3.0)
    assert bootstrap_ci([1, 5, 2, 8], seed=3) == bootstrap_ci([1, 5, 2, 8], seed=3)
    lo, hi = bootstrap_ci(np.arange(20.0))
    assert lo < iqm(np.arange(20.0)) < hi
    with pytest.raises(ValueError, match="n_boot"):
        bootstrap_ci([1, 2], n_boot=0)


# ---------------------------------------------------------------- metrics, score
def _episode(actions, v=None, sp=None):
    n = len(actions)
    info = {} if v is None else {"conveying_velocity": np.asarray(v), "setpoint": np.asarray(sp)}
    return Episode(0.0, n, np.zeros(n), np.asarray(actions, float), np.zeros((n + 1, 1)), info,
                   {}, False, True)


def test_drive_and_tracking_metrics_by_hand():
    ep = _episode([[0, 0], [0.5, -0.5], [2.0, -0.5]], v=[0.01, 0.05, 0.04], sp=[0.04] * 3)
    m = setpoint_metrics(ep)
    # clipped actions (0,0), (.5,-.5), (1,-.5): |du| sums 1.0 then 0.5; one interval at a bound
    assert m["drive_total_variation"] == pytest.approx(1.5)
    assert m["share_at_bounds"] == pytest.approx(1 / 3)
    assert m["tracking_error"] == pytest.approx((0.03 + 0.01 + 0.0) / 3)
    assert drive_metrics(_episode([[1, -1]]))["drive_total_variation"] == 0.0


def test_score_formula_and_seeds():
    assert score(-2.0, (0.0, -4.0)) == pytest.approx(50.0)
    assert score(1.0, (0.0, -4.0)) == pytest.approx(125.0)
    for bad in [(1.0, 1.0), (1.0,), None, (np.nan, 0.0)]:
        with pytest.raises(ValueError, match="reference"):
            score(0.0, bad)
    assert evaluation_seeds(0, 3) == [10000, 10001, 10002]
    assert evaluation_seeds(2, 2) == [12000, 12001]
    for s, n in [(-1, 3), (0, 0), (0, 1001)]:
        with pytest.raises(ValueError):
            evaluation_seeds(s, n)


# --------------------------------------------------------------------- evaluate
def test_evaluate_random_policy_is_deterministic():
    pol = random_policy(seed=1)
    a = evaluate("VibroConveyor-v0", pol, episodes=2, seed=0, env_kwargs=TINY)
    b = evaluate("VibroConveyor-v0", pol, episodes=2, seed=0, env_kwargs=TINY)   # same object
    c = evaluate("VibroConveyor-v0", random_policy(seed=1), episodes=2, seed=0, env_kwargs=TINY)
    assert isinstance(a, EvaluationResult)
    assert a.returns == b.returns == c.returns and a.metrics == c.metrics
    assert a.episodes == 2 and a.lengths == (4, 4) and a.seeds == (10000, 10001)
    assert a.mean_return == pytest.approx(np.mean(a.returns))
    assert a.std_return == pytest.approx(np.std(a.returns))
    assert set(a.metrics) == {"tracking_error", "drive_total_variation", "share_at_bounds"}
    assert len(a.episode_metrics) == 2 and all(np.isfinite(v) for v in a.metrics.values())
    assert a.metrics["drive_total_variation"] > 0          # random actions move
    assert a.score is None and a.reference is None
    d = evaluate("VibroConveyor-v0", random_policy(seed=1), episodes=1, seed=1, env_kwargs=TINY)
    assert d.seeds == (11000,)
    json.dumps(a.to_dict(), allow_nan=False)


def test_evaluate_constant_policy_metrics_and_score():
    ref = (0.5, -1.5)
    r = evaluate("VibroConveyorThroughput-v0", constant_policy([1.0, 1.0]), episodes=2,
                 env_kwargs=TINY, reference=ref)
    assert r.metrics["share_at_bounds"] == 1.0 and r.metrics["drive_total_variation"] == 0.0
    assert r.metrics["mean_throughput"] >= 0.0
    assert r.reference == ref
    assert r.score == pytest.approx(100 * (r.mean_return - ref[1]) / (ref[0] - ref[1]))
    s = evaluate("VibroConveyor-v0", lambda obs: np.array([0.0, 0.5], np.float32), episodes=1,
                 env_kwargs=TINY)
    assert s.metrics["drive_total_variation"] == 0.0 and s.metrics["share_at_bounds"] == 0.0
    assert s.metrics["tracking_error"] >= 0.0 and "CallablePolicy" in s.policy


def test_registered_reference_scores_the_default_configuration_only():
    j_ref, j_rand = REFERENCES[("VibroConveyor-v0", None, None)]
    assert j_ref > j_rand
    pol = constant_policy([-0.43, 0.5])          # a = 0.1 mm, f = 100 Hz
    r = evaluate("VibroConveyor-v0", pol, episodes=1, env_kwargs={"max_episode_steps": 100})
    assert r.score is None and r.reference is None              # kwargs: not the default
    d = evaluate("VibroConveyor-v0", pol, episodes=1)
    assert d.reference == (j_ref, j_rand)
    assert d.score == pytest.approx(100 * (d.mean_return - j_rand) / (j_ref - j_rand))


def test_evaluate_refuses_bad_input_loudly():
    pol = constant_policy([0.0, 0.0])
    with pytest.raises(ValueError, match="does not take difficulty='easy'"):
        evaluate("VibroConveyor-v0", pol, difficulty="easy", episodes=1, env_kwargs=TINY)
    with pytest.raises(ValueError, match="plant_split"):
        evaluate("VibroConveyor-v0", pol, plant_split="test", episodes=1, env_kwargs=TINY)
    with pytest.raises(ValueError, match="env_id"):
        evaluate("NoSuchEnv-v0", pol)
    with pytest.raises(ValueError, match="constant action"):
        evaluate("VibroConveyor-v0", constant_policy([0.0]), episodes=1, env_kwargs=TINY)
    with pytest.raises(ValueError, match="reference"):
        evaluate("VibroConveyor-v0", pol, reference=(1.0, 1.0), env_kwargs=TINY)


# -------------------------------------------------------------------------- CLI
def test_cli_evaluate_json(capsys):
    code = main(["evaluate", "VibroConveyor-v0", "--policy", "constant:0,0.5",
                 "--episodes", "2", "--seed", "3", "--json", *TINY_SET])
    out = capsys.readouterr().out
    assert code == 0
    rec = json.loads(out)
    assert rec["seeds"] == [13000, 13001] and len(rec["returns"]) == 2
    assert rec["score"] is None and "tracking_error" in rec["metrics"]
    assert main(["evaluate", "VibroConveyor-v0", "--policy", "random", "--episodes", "1",
                 *TINY_SET]) == 0
    assert "tracking_error" in capsys.readouterr().out


def test_cli_evaluate_sb3_model_dir(capsys):
    pytest.importorskip("stable_baselines3")
    from pathlib import Path
    model = Path(__file__).resolve().parent.parent / "agents" / "models" / "ppo_setpoint"
    assert main(["evaluate", "VibroConveyor-v0", "--policy", str(model), "--episodes", "1",
                 "--json", *TINY_SET]) == 0
    rec = json.loads(capsys.readouterr().out)
    assert rec["policy"] == "SB3Policy(PPO)" and rec["lengths"] == [4]
    assert rec["env_kwargs"]["setpoint_schedule"] == "random"     # from its train.json


@pytest.mark.parametrize("args, word", [
    (["--policy", "nonsense"], "--policy"),
    (["--policy", "constant:1,x"], "--policy"),
    (["--policy", "constant:0,0,0"], "constant action"),
    (["--policy", "random", "--episodes", "0"], "episodes"),
    (["--policy", "random", "--difficulty", "impossible"], "--difficulty"),
    (["--policy", "random", "--set", "nope"], "--set"),
])
def test_cli_evaluate_bad_input_exits_2(capsys, args, word):
    assert main(["evaluate", "VibroConveyor-v0", *args, *TINY_SET]) == 2
    cap = capsys.readouterr()
    assert cap.out == "" and cap.err.startswith("error:") and word in cap.err
    assert main(["evaluate", "NoSuchEnv-v0", "--policy", "random"]) == 2
