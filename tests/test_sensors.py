"""Plant sensors (vibrogym.plant.sensors): the instrument model against its definition and
the bed measurements against placed states with known answers."""
import math

import numpy as np
import pytest

import vibrogym as vg
from vibrogym.plant.sensors import (Sensor, SensorConfig, height_profile, laser_height,
                                    surface_velocity, tray_amplitude)

DT = 0.05


def sensor(seed=0, **kw):
    return Sensor(SensorConfig(**kw), DT, np.random.default_rng(seed))


def test_delay_is_whole_control_intervals():
    s = sensor(delay=0.15)                  # 3 intervals
    assert s.lag == 3 and s.reset(1.0) == 1.0
    out = [s.read(5.0)[0] for _ in range(5)]
    assert out == [1.0, 1.0, 1.0, 5.0, 5.0]


def test_noise_statistics():
    s = sensor(noise_std=0.2)
    s.reset(3.0)
    x = np.array([s.read(3.0)[0] for _ in range(20_000)])
    assert abs(x.mean() - 3.0) < 4 * 0.2 / math.sqrt(x.size)
    assert x.std() == pytest.approx(0.2, rel=0.03)


def test_quantisation_rounds_to_the_nearest_step():
    s = sensor(quantum=0.01)
    s.reset(0.0)
    assert s.read(0.123)[0] == pytest.approx(0.12)
    assert s.read(0.126)[0] == pytest.approx(0.13)


def test_dropout_holds_the_last_value_and_flags_it():
    s = sensor(seed=3, dropout=0.3)
    s.reset(0.0)
    reads = [s.read(float(k)) for k in range(1, 5001)]
    valid = np.array([v for _, v in reads])
    assert valid.mean() == pytest.approx(0.7, abs=0.02)
    for k, (value, ok) in enumerate(reads, start=1):
        if ok:
            assert value == k
        else:                                          # the last delivered value again
            prev = [v for v, good in reads[:k - 1] if good]
            assert value == (prev[-1] if prev else 0.0)


def test_same_seed_same_readings():
    a, b = sensor(seed=7, noise_std=0.1, dropout=0.2), sensor(seed=7, noise_std=0.1, dropout=0.2)
    a.reset(1.0)
    b.reset(1.0)
    assert [a.read(1.0) for _ in range(50)] == [b.read(1.0) for _ in range(50)]


@pytest.mark.parametrize("bad", [dict(noise_std=-1.0), dict(delay=math.nan), dict(dropout=1.0)])
def test_bad_sensor_config_is_refused(bad):
    with pytest.raises(ValueError, match="SensorConfig"):
        SensorConfig(**bad)


@pytest.fixture(scope="module")
def placed():
    """Three disks on the floor of a walled trough, one on top of another, known velocities."""
    sc = vg.load_scene("paper").replace(n_particles=3, trough_length=0.1, fill_width=0.1,
                                        right_end="wall", stiffness_pp=5.8e4,
                                        stiffness_pw=1.15e5)
    r = sc.major_radius
    sim = vg.Simulation(sc, settle=False)
    sim.place(np.array([(0.025, r), (0.065, r), (0.065, 3 * r)]),
              velocities=np.array([(0.01, 0.0), (0.02, 0.0), (0.05, 0.0)]))
    return sim, r


def test_laser_height_and_profile(placed):
    sim, r = placed
    assert laser_height(sim, 0.025) == pytest.approx(2 * r)
    assert laser_height(sim, 0.065) == pytest.approx(4 * r)
    assert laser_height(sim, 0.09) == 0.0
    prof = height_profile(sim, 10)                      # bins of 10 mm
    assert prof[2] == pytest.approx(2 * r) and prof[6] == pytest.approx(4 * r)
    assert np.count_nonzero(prof) == 2


def test_surface_velocity_is_the_top_layer_relative_to_the_tray(placed):
    sim, r = placed
    assert surface_velocity(sim, depth=r) == pytest.approx(0.05)        # only the top disk
    assert surface_velocity(sim, depth=10 * r) == pytest.approx((0.01 + 0.02 + 0.05) / 3)


def test_tray_amplitude_reads_the_drive():
    sc = vg.load_scene("paper").replace(n_particles=2, stiffness_pp=5.8e4, stiffness_pw=1.15e5)
    sim = vg.Simulation(sc, settle=False)
    sim.set_drive(1.5e-4, 100.0, 30.0, ramp_time=0.0)
    assert tray_amplitude(sim) == pytest.approx(1.5e-4)
