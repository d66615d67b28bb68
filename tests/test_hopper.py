"""Hopper inlet (left_end = "hopper"): scene rules, insertion rule, gate, mass balance, flow.

Scenes are small and soft (contacts 100x softer than Table 1, so dt is 10x larger) to stay
cheap; the rules checked do not depend on the stiffness.
"""
import math

import numpy as np
import pytest

import vibrogym as vg
from vibrogym.batch import BatchSimulation
from vibrogym.dem import layout as L
from vibrogym.plant.hopper import inlet_slots, linear_trend, measure_choke_flow

DRIVE = (5e-4, 50.0, 30.0)    # throw number ~5 at 50 Hz: a fast, hopping flow


def hopper_scene(**changes):
    base = dict(flat_ratio=0.81, stiffness_pp=5.8e4, stiffness_pw=11.5e4, n_particles=30,
                trough_length=0.1, fill_width=0.1, left_end="hopper", right_end="open",
                gate_height=0.021, gate_x=0.021, min_insertion_interval=0.02)
    base.update(changes)
    return vg.load_scene("paper").replace(**base)


# ------------------------------------------------------------------ scene
def test_scene_fields_validate_and_round_trip(tmp_path):
    sc = vg.load_scene("feeder")
    assert sc.has_hopper and sc.right_end == "open" and sc.flat_ratio == 0.81
    assert sc.reservoir_capacity == sc.n_particles == sc.reservoir_fill
    path = tmp_path / "f.toml"
    path.write_text(sc.to_toml())
    assert vg.load_scene(path) == sc                       # "auto" capacity / fill survive
    assert vg.load_scene("paper").left_end == "wall"        # default: the old left end
    bad = {"left_wall": False, "right_end": "periodic", "gate_height": 0.005, "gate_x": 0.005,
           "hopper_capacity": 201, "hopper_fill": -1, "left_end": "funnel",
           "min_insertion_interval": -0.1, "hopper_head": -0.01}
    for key, value in bad.items():
        with pytest.raises(ValueError, match=key):
            sc.replace(**{key: value})
    with pytest.raises(ValueError, match="hopper_fill"):
        sc.replace(hopper_capacity=10, hopper_fill=11)
    with pytest.raises(ValueError, match="fill_width"):   # a pile right of the gate needs room
        sc.replace(hopper_fill=100, fill_width=0.03)
    # every slot lies in the chute below the gate's edge, clear of floor and walls
    r = sc.major_radius
    for head in (0.0, sc.hopper_head):
        slots = inlet_slots(sc.replace(hopper_head=head))
        top = sc.gate_height + head
        assert len(slots) == (9 if head == 0.0 else 15)        # 3 columns; 3 (5) rows
        assert np.all(slots[:, 0] - r > 0) and np.all(slots[:, 0] + r < sc.gate_x)
        assert np.all(slots[:, 1] - r > 0) and np.all(slots[:, 1] + r <= top + 1e-12)
        assert slots[:, 1].max() + r == pytest.approx(top)
        pitch = np.diff(np.unique(slots[:, 1]))
        assert np.all(pitch <= 2.04 * r + 1e-12)              # no gap a particle could hide in


def test_dump_and_refill_errors():
    sim = vg.Simulation(hopper_scene(hopper_capacity=20, hopper_fill=10), seed=0, settle=False)
    assert (sim.hopper_level, sim.n_in_trough, sim.n_outside) == (10, 20, 0)
    assert sim.hopper_mass == pytest.approx(10 * sim.scene.particle_mass)
    with pytest.raises(ValueError, match="free capacity 10"):
        sim.dump_into_hopper(11)
    with pytest.raises(ValueError, match="outside the trough and the hopper"):
        sim.dump_into_hopper(1)            # every particle is in the trough or the hopper
    with pytest.raises(ValueError, match="overflow"):
        sim.dump_into_hopper(0, overflow="drop")
    with pytest.raises(ValueError, match="n = -1"):
        sim.dump_into_hopper(-1)
    assert sim.refill_hopper() == 0
    plain = vg.Simulation(hopper_scene(left_end="wall"), seed=0, settle=False)
    assert plain.hopper_level == 0
    with pytest.raises(ValueError, match="hopper"):
        plain.dump_into_hopper(1)


# -------------------------------------------------------------- insertion
def _driven(scene, seed=0, settle=True):
    sim = vg.Simulation(scene, seed=seed, settle=settle)
    sim.set_drive(*DRIVE)
    return sim


def test_no_insertion_when_reservoir_empty():
    sim = _driven(hopper_scene(n_particles=12, hopper_capacity=12, hopper_fill=0, fill_width=0.07))
    assert sim.n_in_trough == 12 and sim.hopper_level == 0
    sim.advance(1.0)
    assert sim.n_inserted == 0 and np.all(sim.insertion_times == -1.0)
    out = sim.n_outside
    assert out == sim.n_discharged > 0
    sim.dump_into_hopper(min(out, 3))
    sim.advance(0.5)
    assert sim.n_inserted == min(out, 3) and sim.hopper_level == 0   # drained, never below 0


def test_maximum_insertion_rate_is_respected():
    interval = 0.1
    sim = _driven(hopper_scene(min_insertion_interval=interval))
    sim.advance(1.5)
    times = np.sort(sim.insertion_times[sim.insertion_times >= 0.0])
    assert times.size >= 8              # the flow keeps slots free: the rate limit is reached
    assert np.all(np.diff(times) >= interval - 1e-9 * sim.dt)
    assert times.size <= math.floor(sim.time / interval) + 1
    # new particles entered in a slot, at rest relative to the tray (checked at insertion)
    fast = _driven(hopper_scene(min_insertion_interval=0.0), settle=False)
    fast.step(1)
    k = int(np.flatnonzero(fast.insertion_times >= 0.0)[0])
    assert fast.n_inserted == 1                          # one insertion per step at most
    vx, vy = fast.velocities[k]
    ves = fast.vessel
    assert abs(vx - ves[2]) < 1e-3 and abs(vy - ves[3]) < 1e-3   # up to one kick of gravity
    slot = inlet_slots(fast.scene)[0]
    assert fast.positions[k] == pytest.approx(slot + np.array(ves[:2]), abs=1e-6)


def test_same_seed_same_trajectory():
    sims = [_driven(hopper_scene(), seed=s) for s in (3, 3, 4)]
    for s in sims:
        s.advance(0.5)
    a, b, c = (s.world.state for s in sims)
    assert sims[0].n_inserted > 5
    assert np.array_equal(a, b)
    assert not np.array_equal(a[L.P_INSERT_TH], c[L.P_INSERT_TH])


def test_batch_matches_single_world():
    alone = [_driven(hopper_scene(), seed=s) for s in (0, 1)]
    batched = [_driven(hopper_scene(), seed=s) for s in (0, 1)]
    steps = int(round(0.3 / alone[0].dt))
    for s in alone:
        s.step(steps)
    BatchSimulation(batched).step(steps)
    for s, t in zip(alone, batched):
        assert np.array_equal(s.world.state, t.world.state)
        assert s.n_inserted == t.n_inserted > 0


def test_inactive_particles_do_not_interact():
    sc = hopper_scene(n_particles=3, hopper_fill=0, gravity=9.81)
    r = sc.major_radius
    pos = np.array([[0.05, 1.5 * r], [0.05 + 2.1 * r, 1.5 * r], [0.05, 1.5 * r]])
    ref = vg.Simulation(sc, seed=0, settle=False)
    ref.place(pos * [1, 1] + [[0, 0], [0, 0], [0, 5 * r]], active=np.array([True, True, False]))
    sim = vg.Simulation(sc, seed=0, settle=False)
    # particle 2 sits exactly on particle 0: any interaction would blow up
    sim.place(pos, active=np.array([True, True, False]))
    assert sim.n_in_trough == 2 and sim.n_outside == 1
    ref.advance(0.05)
    sim.advance(0.05)
    w = sim.world
    listed = w.pairs[:, :w.istate[L.I_NPAIR]]
    assert not np.any(listed == 2)
    assert np.array_equal(sim.world.state[:, :2], ref.world.state[:, :2])
    with pytest.raises(ValueError, match="overlaps"):
        sim.place(pos)                                    # all active: the overlap is real


# ------------------------------------------------------------------- gate
@pytest.mark.parametrize("flat_ratio", [1.0, 0.81])
def test_gate_holds_above_its_edge_passes_below_and_deflects_at_it(flat_ratio):
    sc = hopper_scene(n_particles=1, hopper_fill=0, gravity=0.0, flat_ratio=flat_ratio)
    r, b, h, xg = sc.major_radius, sc.minor_radius, sc.gate_height, sc.gate_x
    v = 0.2

    def run(y, duration=0.035):
        # 5 mm from the plate: contact after 25 ms, over (< 1 ms) well before the end
        sim = vg.Simulation(sc, seed=0, settle=False)
        sim.place([[xg - 2.0 * r, y]], angles=[0.0], velocities=[[v, 0.0]])
        sim.advance(duration)
        return sim

    above = run(h + 2.0 * r)
    assert above.positions[0, 0] < xg - r and above.velocities[0, 0] < 0.0
    assert above.velocities[0, 0] == pytest.approx(-sc.restitution_pw * v, rel=0.05)
    below = run(h - b - 0.2 * r, duration=0.1)
    assert below.positions[0, 0] > xg + r and below.velocities[0, 0] == pytest.approx(v)
    edge = run(h - 0.5 * b)                               # the top strikes the lower edge
    u = edge.velocities[0]
    assert u[1] < -1e-3                                   # pushed down, away from the edge
    assert float(np.hypot(*u)) <= v * (1.0 + 1e-6)        # no energy created
    with pytest.raises(ValueError, match="gate"):         # straddling the plate above the edge
        vg.Simulation(sc, seed=0, settle=False).place([[xg, h + 2.0 * r]])


# ---------------------------------------------------------- mass balance
def test_mass_conservation_at_all_times():
    sim = _driven(hopper_scene())
    n = sim.scene.n_particles
    m = sim.scene.particle_mass
    refilled = 0
    for k in range(30):
        sim.advance(0.1)
        assert sim.hopper_level + sim.n_in_trough + sim.n_outside == n
        assert sim.n_outside == sim.n_discharged - refilled
        mb = sim.mass_balance()
        assert mb["hopper"] + mb["trough"] + mb["outside"] == pytest.approx(mb["total"])
        assert mb["total"] == pytest.approx(n * m)
        if k == 20:
            refilled += sim.refill_hopper()
    assert sim.n_discharged > 10 and refilled > 0


# ------------------------------------------------------------ choke flow
def test_linear_trend():
    slope, err = linear_trend([1.0, 3.0, 5.0, 7.0])
    assert slope == pytest.approx(2.0) and err == pytest.approx(0.0, abs=1e-12)


def test_choke_fed_flow_becomes_steady():
    sim = _driven(hopper_scene(n_particles=40, min_insertion_interval=0.005))
    res = measure_choke_flow(sim, transient=1.5, duration=4.0, n_windows=8, sub_windows=2)
    counts = np.array(res["counts"])
    assert counts.mean() > 4
    # no trend: the count drift over the whole run is within noise and small
    assert abs(res["count_trend"]) <= 3.0 * res["count_trend_stderr"] + 0.02 * counts.mean()
    assert abs(res["count_trend"]) * len(counts) < 0.3 * counts.mean()
    # the gate, not the inlet's rate limit, sets the flow
    assert res["flow_kg_s"] < 0.5 * res["max_insertion_rate_kg_s"]
    assert res["conveying_velocity"] > 0 and res["rho_bulk"] > 0
    assert 0.3 < res["ratio"] < 3.0


def test_gate_edge_depth_is_the_point_to_boundary_distance():
    """The edge contact (ellipse vs a 1 nm disk) gives the depth of an interior point:
    its distance to the ellipse boundary (brute force over 20000 boundary points)."""
    from vibrogym.dem.geometry import pair_contact_cs
    from vibrogym.dem.inlet import EDGE_RADIUS
    rng = np.random.default_rng(1)
    r, b = 0.005, 0.005 * 0.64
    s = np.linspace(0.0, 2.0 * np.pi, 20000, endpoint=False)
    for _ in range(20):
        th = rng.uniform(0.0, np.pi)
        c, si = np.cos(th), np.sin(th)
        # an interior point near the boundary (depth up to ~0.2 b), as in a contact
        u = rng.uniform(0.0, 2.0 * np.pi)
        k = rng.uniform(0.8, 1.0)
        px, py = k * r * np.cos(u), k * b * np.sin(u)
        dx, dy = c * px - si * py, si * px + c * py
        bx = c * r * np.cos(s) - si * b * np.sin(s)
        by = si * r * np.cos(s) + c * b * np.sin(s)
        depth = np.min(np.hypot(bx - dx, by - dy))
        overlap, nx, ny, ax, ay, _it, _fb, conv = pair_contact_cs(
            dx, dy, c, si, r, b, 1.0, 0.0, EDGE_RADIUS, EDGE_RADIUS, 1.0, 0.0, False, 1e-9, 20)
        assert conv
        assert overlap == pytest.approx(depth + EDGE_RADIUS, abs=1e-8)
        # the contact point lies between the point and the boundary along the normal
        assert np.hypot(ax - dx, ay - dy) == pytest.approx(0.5 * overlap, abs=1e-8)


def test_free_slot_margin_bounds_when_a_slot_can_come_free():
    """The stepper skips the inlet's slot scan while every active particle has moved less
    than half the scan's clearance margin (``inlet_scan_due``): no displacement that small
    can free a slot, and moving a slot's blockers away by just over it does."""
    from vibrogym.dem.inlet import free_slot, inlet_scan_due
    sim = vg.Simulation(hopper_scene(n_particles=60, min_insertion_interval=0.002), seed=1,
                        settle=False)
    sim.set_drive(*DRIVE)
    st, prm = sim.world.state, sim.world.prm
    for _ in range(200):                                 # until the chute is choked
        sim.advance(0.01)
        ves_x, ves_y = sim.vessel[:2]
        r = float(st[L.P_R, np.flatnonzero(st[L.P_RESERVOIR])[0]])
        k, margin = free_slot(st, prm, ves_x, ves_y, r)
        if k == -1:
            break
    assert k == -1 and margin > 0.0                     # choked: every slot blocked
    assert not inlet_scan_due(margin, 0.49 * margin) and inlet_scan_due(margin, 0.5 * margin)
    assert inlet_scan_due(-1.0, 0.0)
    act = np.flatnonzero(st[L.P_ACTIVE])
    rng = np.random.default_rng(0)
    for _ in range(200):                                 # random moves shorter than the margin
        moved = st.copy()
        ang = rng.uniform(0.0, 2.0 * np.pi, act.size)
        step = 0.999 * margin * rng.uniform(0.0, 1.0, act.size)
        moved[L.P_X, act] += step * np.cos(ang)
        moved[L.P_Y, act] += step * np.sin(ang)
        assert free_slot(moved, prm, ves_x, ves_y, r)[0] == -1
    # the critical slot: its blockers pushed radially out by just over the margin free it
    slots = inlet_slots(sim.scene)
    freed = 0
    for s in range(len(slots)):
        moved = st.copy()
        sx, sy = ves_x + slots[s, 0], ves_y + slots[s, 1]
        dx, dy = moved[L.P_X, act] - sx, moved[L.P_Y, act] - sy
        dist = np.hypot(dx, dy)
        depth = st[L.P_R, act] + r - dist
        blockers = depth > 0
        if not blockers.any() or depth[blockers].max() > margin * (1 + 1e-9):
            continue
        for factor in (0.99, 1.01):       # the margin is tight: just under stays blocked
            trial = moved.copy()
            push = margin * factor / dist[blockers]
            trial[L.P_X, act[blockers]] += dx[blockers] * push
            trial[L.P_Y, act[blockers]] += dy[blockers] * push
            k2, _ = free_slot(trial, prm, ves_x, ves_y, r)
            if factor < 1.0:
                assert k2 == -1
            else:
                freed += k2 >= 0
    assert freed >= 1
