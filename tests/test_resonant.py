"""Resonant tray drive (``drive_model = "resonant"``, ``vibrogym.dem.tray``): closed forms.

* the empty tray is a driven damped oscillator: its steady amplitude, lag and drive power
  equal the closed form below, at and above f_n (within 1 %), and its energy ledger closes;
* a bed that rides on the tray (throw number < 1, vertical drive) is a rigid added mass:
  the 90-degree phase crossing sits at f_n sqrt(m_t / (m_t + m_bed)), and the effective
  mass from each frequency's response is m_t + m_bed; on a horizontal drive a row of
  disks rolls and loads the tray with a third of its mass;
* the kinematic drive is unchanged: unset, explicit and with the (ignored) tray fields
  changed give bit-identical trajectories;
* the walls' force sum the tray feels is the bed's net force less gravity (hopper gate
  included), a hopping bed passes the energy guard, and batched worlds match single runs;
* the new fields and calls are validated; the study script runs on a tiny budget.
"""
import math

import numpy as np
import pytest

import vibrogym as vg
from vibrogym.dem import layout as L
from vibrogym.drive_rules import oscillator_response

from conftest import small_scene

F_N, Q, M_T, F0 = 100.0, 20.0, 1.5, 15.0


def empty_tray(**kw):
    """A resonant scene whose one particle is outside the plant (inactive): a bare tray."""
    base = dict(n_particles=1, drive_model="resonant", tray_mass=M_T, tray_natural_frequency=F_N,
                tray_quality_factor=Q, tray_force_gain=F0, dt=1e-5)
    base.update(kw)
    sim = vg.Simulation(small_scene(**base), seed=0, settle=False)
    sim.place([[0.25, 0.05]], active=np.array([False]))
    return sim


@pytest.mark.parametrize("freq", [80.0, 100.0, 120.0])
def test_empty_tray_reaches_the_driven_oscillator_closed_form(freq):
    sim = empty_tray()
    sc = sim.scene
    duty = 0.3
    sim.set_drive_resonant(duty, freq, angle_deg=30.0, ramp_time=0.0)
    sim.advance(0.8)        # 12.6 ring-up times 2 Q / omega_n: the transient is 3e-6 of it
    amp, lag = oscillator_response(M_T, sc.tray_stiffness, sc.tray_damping, F0 * duty, freq)
    assert sim.tray_amplitude == pytest.approx(amp, rel=0.01)
    assert sim.tray_phase == pytest.approx(lag, rel=0.01)
    # the drive's mean power is what the damper takes: c (omega A)^2 / 2
    w = 2 * math.pi * freq
    assert sim.drive_power == pytest.approx(0.5 * sc.tray_damping * (w * amp) ** 2, rel=0.01)
    assert sim.tray_peak == pytest.approx(amp, rel=0.01)
    x, y, vx, vy = sim.vessel
    s = sim.tray_state["displacement"]
    assert (x, y) == pytest.approx((s * math.cos(math.radians(30)), s * math.sin(math.radians(30))))
    assert sim.drive[0] == sim.tray_amplitude
    # the energy ledger (tray energy, drive work, damper loss) closes to the integrator's
    # O((omega dt)^2) = 2.5e-5 (measured 1.6e-6 at 80 Hz); the guard allows 1e-2
    d = sim.world.diag
    excess = sim.energy() - d[L.D_E_START] - d[L.D_WORK_IN] + d[L.D_E_REMOVED]
    assert abs(excess) < 1e-4 * d[L.D_WORK_ABS]


def test_duty_ramp_keeps_the_force_continuous_and_the_response_linear():
    sim = empty_tray()
    sim.set_drive_resonant(0.2, 100.0, 30.0, ramp_time=0.0)
    sim.advance(0.5)
    a1 = sim.tray_amplitude
    f_before = sim.tray_state["force"]
    sim.set_drive_resonant(0.4, 100.0, 30.0, ramp_time=0.02)
    assert sim.tray_state["force"] == pytest.approx(f_before, rel=1e-12, abs=1e-12)  # no jump
    assert sim.duty == 0.2
    sim.advance(0.8)
    assert sim.duty == 0.4
    assert sim.tray_amplitude == pytest.approx(2.0 * a1, rel=1e-3)


def _row_of_disks(n, scene):
    r = scene.major_radius
    x = r * 1.2 + np.arange(n) * 2.4 * r
    return np.column_stack([x, np.full(n, r * 0.9999)])


def test_a_bed_that_rides_on_the_tray_is_a_rigid_added_mass():
    """30 disks in one row on a vertical drive at throw number < 1: the tray feels all of
    their mass; the resonance moves from f_n to f_n sqrt(m_t / (m_t + m_bed))."""
    n, q = 30, 5.0
    sc = small_scene(n_particles=n, drive_model="resonant", tray_mass=M_T,
                     tray_natural_frequency=F_N, tray_quality_factor=q, tray_force_gain=F0,
                     right_end="wall", trough_length=0.4, fill_width=0.4)
    sim = vg.Simulation(sc, seed=0, settle=False)
    sim.place(_row_of_disks(n, sc))
    sim.set_drive_resonant(0.0, F_N, angle_deg=90.0, ramp_time=0.0)
    sim.settle(gate=False)
    m_bed = n * sc.particle_mass
    f_pred = F_N * math.sqrt(M_T / (M_T + m_bed))
    k, c = sc.tray_stiffness, sc.tray_damping
    freqs, lags, masses, throws = [], [], [], []
    duty = 0.05
    for f in (0.97 * f_pred, f_pred, 1.03 * f_pred):
        sim.set_drive_resonant(duty, f, ramp_time=0.01)
        sim.advance(0.2)        # 12 ring-up times 2 Q / omega
        w = 2 * math.pi * f
        amp, lag = sim.tray_amplitude, sim.tray_phase
        freqs.append(f)
        lags.append(lag)
        masses.append((k - F0 * duty / amp * math.cos(lag)) / w ** 2)   # first-harmonic mass
        throws.append(amp * w ** 2 / sc.gravity)
    assert max(throws) < 1.0
    assert lags[0] < math.pi / 2 < lags[2]
    f_90 = float(np.interp(math.pi / 2, lags, freqs))
    assert f_90 == pytest.approx(f_pred, rel=1e-3)   # measured: -1.3e-5
    assert f_90 < 0.95 * F_N            # the shift itself is 7 %: far beyond the tolerance
    for m in masses:
        assert m == pytest.approx(M_T + m_bed, rel=1e-3)   # measured: 2e-5


def test_rolling_disks_load_a_horizontal_tray_with_a_third_of_their_mass():
    """A row of disks on a horizontal drive rolls without slipping (floor acceleration
    1 - 2.4 m/s^2 < 3 mu_pw g): each needs the force m a / 3 (I = m r^2 / 2), so the tray
    feels m_bed / 3, measured from the first-harmonic response at two duties."""
    n, q = 30, 5.0
    sc = small_scene(n_particles=n, drive_model="resonant", tray_mass=M_T,
                     tray_natural_frequency=F_N, tray_quality_factor=q, tray_force_gain=F0,
                     right_end="wall", trough_length=0.4, fill_width=0.4)
    sim = vg.Simulation(sc, seed=0, settle=False)
    sim.place(_row_of_disks(n, sc))
    sim.set_drive_resonant(0.0, F_N, angle_deg=0.0, ramp_time=0.0)
    sim.settle(gate=False)
    m_bed = n * sc.particle_mass
    f = F_N * math.sqrt(M_T / (M_T + m_bed / 3.0))
    w = 2 * math.pi * f
    for duty in (0.02, 0.05):
        sim.set_drive_resonant(duty, f, ramp_time=0.01)
        sim.advance(0.2)
        amp, lag = sim.tray_amplitude, sim.tray_phase
        assert amp * w ** 2 < 3 * sc.friction_pw * sc.gravity
        kappa = (sc.tray_stiffness - F0 * duty / amp * math.cos(lag)) / w ** 2 - M_T
        assert kappa / m_bed == pytest.approx(1.0 / 3.0, rel=3e-3)   # measured: 0.3332
        assert lag == pytest.approx(math.pi / 2, abs=2e-3)          # at the shifted resonance


def _trajectory(**kw):
    sc = small_scene(n_particles=12, flat_ratio=0.8, right_end="periodic", left_wall=False,
                     trough_length=0.06, fill_width=0.06, **kw)
    sim = vg.Simulation(sc, seed=2, settle=False)
    sim.set_drive(1e-4, 90.0, 30.0)
    sim.advance(0.02)
    sim.set_drive(2e-4, 70.0, 40.0, ramp_time=0.005)
    sim.advance(0.02)
    return sim


def test_kinematic_drive_is_the_default_and_unchanged():
    a = _trajectory()
    b = _trajectory(drive_model="kinematic")
    c = _trajectory(drive_model="kinematic", tray_mass=0.1, tray_quality_factor=3.0,
                    tray_force_gain=99.0, tray_natural_frequency=40.0)
    assert a.scene.drive_model == "kinematic"
    for other in (b, c):
        assert np.array_equal(a.world.state, other.world.state)
        assert np.array_equal(a.world.diag, other.world.diag)
    assert a.world.diag[L.D_E_TRAY] == 0.0


@pytest.mark.parametrize("field,value", [
    ("drive_model", "electromagnetic"), ("drive_model", 1), ("tray_mass", 0.0),
    ("tray_mass", -1.0), ("tray_natural_frequency", 0.0), ("tray_quality_factor", 0.0),
    ("tray_quality_factor", float("inf")), ("tray_force_gain", -1.0), ("tray_force_gain", True)])
def test_invalid_tray_fields_raise_naming_the_field(field, value):
    with pytest.raises(ValueError, match=field):
        small_scene(**{field: value})


def test_tray_fields_round_trip_through_toml(tmp_path):
    sc = small_scene(drive_model="resonant", tray_mass=2.5, tray_quality_factor=15.0)
    path = tmp_path / "tray.toml"
    path.write_text(sc.to_toml())
    assert vg.load_scene(path) == sc
    assert sc.tray_stiffness == pytest.approx(2.5 * (2 * math.pi * 100.0) ** 2)
    assert sc.tray_damping == pytest.approx(2 * math.pi * 100.0 * 2.5 / 15.0)


def test_drive_calls_match_the_drive_model():
    kin = vg.Simulation(small_scene(n_particles=1), seed=0, settle=False)
    with pytest.raises(ValueError, match="resonant"):
        kin.set_drive_resonant(0.5, 100.0)
    with pytest.raises(ValueError, match="resonant"):
        kin.tray_amplitude
    res = empty_tray()
    with pytest.raises(ValueError, match="set_drive_resonant"):
        res.set_drive(1e-4, 100.0)
    for duty in (-0.1, 1.5, math.nan):
        with pytest.raises(ValueError, match="duty"):
            res.set_drive_resonant(duty, 100.0)
    with pytest.raises(ValueError, match="frequency"):
        res.set_drive_resonant(0.5, 0.0)
    assert math.isnan(res.tray_amplitude)        # no whole period yet
    with pytest.raises(ValueError, match="tray_natural_frequency"):
        vg.Simulation(small_scene(n_particles=1, drive_model="resonant",
                                  tray_natural_frequency=2e4, dt=1e-5), settle=False)


def test_the_reaction_is_every_tray_force_and_a_hopping_bed_passes_the_guard():
    """On the feeder (hopper gate, back wall, floor) in the hopping regime: the walls' force
    sum the tray feels equals the particles' net force less gravity (pair forces cancel),
    gate included; the energy guard (tray energy, drive work, damper) raises nothing and the
    ledger shows no gain beyond a tenth of its 1 % allowance (contacts dissipate: the excess
    is negative)."""
    sc = vg.load_scene("feeder").replace(drive_model="resonant", n_particles=60,
                                         hopper_fill=20)
    sim = vg.Simulation(sc, seed=1)
    sim.set_drive_resonant(0.3, 95.0, angle_deg=30.0)
    gate_seen = False
    for _ in range(10):
        sim.advance(0.01)
        st, d = sim.world.state, sim.world.diag
        act = st[L.P_ACTIVE] != 0.0
        m = st[L.P_M, act]
        net_x = np.sum(st[L.P_FX, act]) - np.sum(m) * sim.world.prm[L.K_GX]
        net_y = np.sum(st[L.P_FY, act]) - np.sum(m) * sim.world.prm[L.K_GY]
        scale = np.sum(m) * sc.gravity
        assert d[L.D_WALL_FX] == pytest.approx(net_x, abs=1e-9 * scale)
        assert d[L.D_WALL_FY] == pytest.approx(net_y, abs=1e-9 * scale)
        gate_seen |= bool(np.any(st[L.P_XI_GATE] != 0.0))
    assert gate_seen
    assert sim.tray_amplitude * (2 * math.pi * 95.0) ** 2 * 0.5 > sc.gravity   # Gamma > 1
    d = sim.world.diag
    excess = sim.energy() - d[L.D_E_START] - d[L.D_WORK_IN] + d[L.D_E_REMOVED]
    assert excess < 1e-3 * d[L.D_WORK_ABS]


def test_batched_resonant_worlds_match_single_runs():
    """advance_batch runs the tray too: a resonant and a kinematic world stepped together give
    the trajectories of stepping each alone, bit for bit."""
    from vibrogym.batch import BatchSimulation

    def pair():
        res = vg.Simulation(small_scene(n_particles=12, drive_model="resonant", right_end="periodic",
                                        left_wall=False, trough_length=0.06, fill_width=0.06),
                            seed=4, settle=False)
        res.set_drive_resonant(0.4, 95.0, 30.0)
        kin = vg.Simulation(small_scene(n_particles=12, right_end="periodic", left_wall=False,
                                        trough_length=0.06, fill_width=0.06), seed=4, settle=False)
        kin.set_drive(1e-4, 95.0, 30.0)
        return res, kin

    alone = pair()
    for sim in alone:
        sim.step(3000)
    together = pair()
    BatchSimulation(together).step(3000)
    for a, b in zip(alone, together):
        assert np.array_equal(a.world.state, b.world.state)
        assert np.array_equal(a.world.drive, b.world.drive)
    assert together[0].tray_state["displacement"] != 0.0


def test_resonance_study_smoke(tmp_path):
    """benchmarks/resonance.py on a tiny budget: it runs, prints its tables and the figure."""
    import subprocess
    import sys
    from pathlib import Path
    root = Path(__file__).resolve().parents[1]
    png = tmp_path / "res.png"
    out = subprocess.run([sys.executable, str(root / "benchmarks" / "resonance.py"), "--quick",
                          "--transient", "0.01", "--periods", "1", "--png", str(png)],
                         capture_output=True, text=True, timeout=600, cwd=root)
    assert out.returncode == 0, out.stderr
    assert "90-deg crossing" in out.stdout and "duty scan, ellipses" in out.stdout
    assert png.stat().st_size > 10_000
