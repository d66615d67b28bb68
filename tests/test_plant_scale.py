"""The discharge scale against closed forms: fall delay, first-order lag, sample-and-hold,
quantisation, tare, noise statistics, determinism and interval independence.

Pure Python (no DEM): events are given directly.  Tolerances are stated per test; the
lag is integrated exactly, so the closed forms hold to round-off (1e-12 relative).
"""
import math

import numpy as np
import pytest

from vibrogym.plant import DischargeScale, ScaleConfig

G = 9.81
EXACT = dict(noise_std=0.0, resolution=0.0)


def scale(seed=0, **kw):
    return DischargeScale(ScaleConfig(**kw), np.random.default_rng(seed), gravity=G)


def test_lip_fall_time_is_sqrt_2h_over_g_and_ballistic_adds_the_lip_velocity():
    cfg = ScaleConfig(drop_height=0.15)
    assert cfg.fall_time(G) == pytest.approx(math.sqrt(2 * 0.15 / G), rel=1e-15)
    assert cfg.fall_time(G, v_up=0.7) == cfg.fall_time(G)          # lip model ignores v
    bal = ScaleConfig(drop_height=0.15, fall_model="ballistic")
    assert bal.fall_time(G, 0.0) == pytest.approx(math.sqrt(2 * 0.15 / G), rel=1e-15)
    for v in (-0.5, 0.3):      # y(t) = H + v t - g t^2 / 2 reaches 0 at the fall time
        t = bal.fall_time(G, v)
        assert 0.15 + v * t - 0.5 * G * t * t == pytest.approx(0.0, abs=1e-14)
        assert t > 0


def test_step_response_is_m_times_one_minus_exp_after_the_fall_delay():
    tau, m, t_d = 0.08, 6.06e-3, 0.0137
    s = scale(time_constant=tau, sample_rate=1000.0, **EXACT)
    s.discharge([t_d], m)
    s.advance(0.6)
    t, v = s.last_samples                    # every sample of that call (600)
    assert t.size == 600
    t0 = t_d + math.sqrt(2 * 0.1 / G)
    ref = np.where(t >= t0, m * (1 - np.exp(-(t - t0) / tau)), 0.0)
    np.testing.assert_allclose(v, ref, rtol=0, atol=1e-12 * m)
    assert np.all(v[t < t0] == 0.0) and v[t >= t0][0] < m * 1e-2   # nothing before landing
    assert s.filtered == pytest.approx(m * (1 - math.exp(-(0.6 - t0) / tau)), rel=1e-12)


def test_superposed_landings_inside_intervals_match_the_closed_form_whatever_the_cuts():
    """Random discharges, advanced with random interval cuts, equal the sum of step
    responses sampled at the ticks (1e-12 relative) and one uncut advance exactly."""
    rng = np.random.default_rng(3)
    tau, t_end = 0.05, 1.0
    times = np.sort(rng.uniform(0, 0.8, 25))
    masses = rng.uniform(4e-3, 8e-3, 25)
    cuts = np.sort(np.concatenate([rng.uniform(0, t_end, 40), [t_end]]))
    a, b = scale(time_constant=tau, **EXACT), scale(time_constant=tau, **EXACT)
    a.discharge(times, masses)
    a.advance(t_end)
    t_prev = 0.0
    for c in cuts:            # the env's way: each interval's events, then advance
        sel = (times > t_prev) & (times <= c)
        b.discharge(times[sel], masses[sel])
        b.advance(c)
        t_prev = c
    ta, va = a.history()
    tb, vb = b.history()
    np.testing.assert_array_equal(ta, tb)
    np.testing.assert_allclose(va, vb, rtol=1e-13, atol=1e-16)
    land = times + math.sqrt(2 * 0.1 / G)
    ref = (masses[None, :] * np.where(ta[:, None] >= land[None, :],
                                      1 - np.exp(-(ta[:, None] - land[None, :]) / tau), 0)).sum(1)
    np.testing.assert_allclose(va, ref, rtol=1e-12, atol=1e-15)
    assert a.n_landed == 25 and a.landed_mass == pytest.approx(masses.sum(), rel=1e-15)


def test_zero_order_hold_changes_only_at_sample_ticks():
    fs = 50.0
    s = scale(time_constant=0.02, sample_rate=fs, **EXACT)
    s.discharge([0.0], 0.01)
    held = []
    for t in np.arange(1, 301) * 1e-3:       # query every 1 ms for 0.3 s
        held.append(s.advance(t))
    t_q = np.arange(1, 301) * 1e-3
    ticks, values = s.history()
    np.testing.assert_allclose(np.diff(ticks), 1 / fs, rtol=1e-9)     # k / fs
    # the reading at t is the sample of the last tick <= t (ticks include the start, t=0)
    last = np.searchsorted(ticks, t_q + 1e-12, side="right") - 1
    np.testing.assert_array_equal(np.array(held), values[last])
    assert len(set(held)) <= int(0.3 * fs) + 1


def test_quantisation_rounds_each_sample_to_the_resolution():
    q = 1e-4
    s = scale(time_constant=0.1, resolution=q, noise_std=0.0, sample_rate=200.0)
    s.discharge(np.linspace(0, 0.3, 7), 6.06e-3)
    s.advance(0.8)
    _t, v = s.history()
    exact = scale(time_constant=0.1, sample_rate=200.0, **EXACT)
    exact.discharge(np.linspace(0, 0.3, 7), 6.06e-3)
    exact.advance(0.8)
    _t2, y = exact.history()
    np.testing.assert_allclose(v / q, np.round(v / q), atol=1e-9)    # multiples of q
    assert np.max(np.abs(v - y)) <= q / 2 + 1e-15                      # nearest multiple
    np.testing.assert_allclose(v, q * np.round(y / q), rtol=0, atol=1e-15)


def test_tare_empties_the_container_into_removed_and_zeroes_the_reading():
    s = scale(time_constant=0.05, **EXACT)
    s.discharge([0.0, 0.01, 0.3], 5e-3)      # the third is still falling at the tare
    s.advance(0.35)
    assert (s.n_landed, s.n_falling) == (2, 1)
    removed = s.tare()
    assert removed == pytest.approx(1e-2, rel=1e-15)
    assert (s.n_landed, s.n_removed, s.landed_mass, s.reading, s.filtered) == (0, 2, 0.0, 0.0, 0.0)
    assert s.removed_mass == pytest.approx(1e-2, rel=1e-15)
    s.advance(1.0)                            # the falling particle lands after the tare
    t_land = 0.3 + math.sqrt(2 * 0.1 / G)
    assert s.n_landed == 1 and s.n_falling == 0
    assert s.filtered == pytest.approx(5e-3 * (1 - math.exp(-(1.0 - t_land) / 0.05)), rel=1e-12)


def test_noise_is_gaussian_with_the_configured_std_and_deterministic_per_generator():
    """20 000 samples of an empty scale: mean within 4 sigma/sqrt(N), std within 3 %."""
    sigma = 5e-4
    s = scale(seed=11, noise_std=sigma, resolution=0.0, sample_rate=1000.0)
    s.advance(20.0)
    _t, v = s.history()                      # only the last 256 are kept
    assert v.size == 256
    n = 20000
    s2 = scale(seed=11, noise_std=sigma, resolution=0.0, sample_rate=1000.0)
    vals = [s2.advance((k + 1) / 1000.0) for k in range(n)]
    vals = np.array(vals)
    assert abs(vals.mean()) < 4 * sigma / math.sqrt(n)
    assert vals.std(ddof=1) == pytest.approx(sigma, rel=0.03)
    np.testing.assert_array_equal(vals[-256:], v)         # same generator, same samples
    other = scale(seed=12, noise_std=sigma, resolution=0.0, sample_rate=1000.0)
    other.advance(0.1)
    assert not np.array_equal(other.history()[1], vals[:101])


def test_invalid_config_and_events_raise_value_errors_naming_the_field():
    for kw, name in ((dict(drop_height=0.0), "drop_height"), (dict(time_constant=-1.0), "time_constant"),
                     (dict(noise_std=math.nan), "noise_std"), (dict(resolution=-1e-4), "resolution"),
                     (dict(sample_rate=0), "sample_rate"), (dict(fall_model="drag"), "fall_model")):
        with pytest.raises(ValueError, match=name):
            ScaleConfig(**kw)
    with pytest.raises(ValueError, match="difficulty"):
        ScaleConfig.for_difficulty("brutal")
    assert ScaleConfig.for_difficulty("medium").time_constant == 0.2
    s = scale()
    s.advance(0.5)
    with pytest.raises(ValueError, match="times"):
        s.discharge([0.2], 1e-3)              # in the past of the scale
    with pytest.raises(ValueError, match="t_end"):
        s.advance(0.4)
    with pytest.raises(ValueError, match="gravity"):
        DischargeScale(ScaleConfig(), np.random.default_rng(0), gravity=0.0)
