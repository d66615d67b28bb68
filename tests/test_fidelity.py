"""Fidelity presets (envs/fidelity/): loading, what they change, and the env's default."""
import pytest

import vibrogym as vg
from vibrogym.contact_params import auto_dt
from vibrogym.fidelity import Fidelity, available_fidelities, load_fidelity


def test_shipped_presets_are_paper_and_fast():
    assert {"paper", "fast"} <= set(available_fidelities())


def test_paper_preset_is_the_scene_itself():
    sc = vg.load_scene("paper")
    assert load_fidelity("paper").apply(sc) == sc


def test_fast_preset_changes_only_numerics_and_is_cheaper():
    sc = vg.load_scene("paper")
    fast = load_fidelity("fast").apply(sc)
    physical = ("n_particles", "major_radius", "flat_ratio", "length", "density", "friction_pp",
                "friction_pw", "restitution_pp", "restitution_pw", "trough_length",
                "normal_model", "friction_model", "rotation", "gravity")
    for name in physical:
        assert getattr(fast, name) == getattr(sc, name), name
    assert auto_dt(fast) > 3 * auto_dt(sc)


def test_fidelity_validation_names_the_field(tmp_path):
    with pytest.raises(ValueError, match="stiffness_scale"):
        Fidelity("x", stiffness_scale=0.0)
    with pytest.raises(ValueError, match="contact_max_iter"):
        Fidelity("x", contact_max_iter=0)
    bad = tmp_path / "bad.toml"
    bad.write_text("stifness_scale = 3.0\n")
    with pytest.raises(ValueError, match="stifness_scale"):
        load_fidelity(str(bad))
    with pytest.raises(ValueError, match="fidelity = 'nope'"):
        load_fidelity("nope")


def test_env_uses_fast_by_default_and_switches_to_paper():
    import gymnasium as gym
    env = gym.make("vibrogym:VibroConveyor-v0", n_particles=8).unwrapped
    assert env.fidelity.name == "fast"
    fast = load_fidelity("fast")
    nominal = vg.load_scene(env.scene.name)
    assert env.scene.stiffness_pp == pytest.approx(nominal.stiffness_pp / fast.stiffness_scale)
    paper = gym.make("vibrogym:VibroConveyor-v0", n_particles=8, fidelity="paper").unwrapped
    assert paper.scene.stiffness_pp == vg.load_scene("paper").stiffness_pp
    assert auto_dt(env.scene) > 3 * auto_dt(paper.scene)
    softer = gym.make("vibrogym:VibroConveyor-v0", n_particles=8, stiffness_scale=1000.0).unwrapped
    assert softer.scene.stiffness_pp == pytest.approx(vg.load_scene("paper").stiffness_pp / 1000)


def test_scene_overrides_win_over_the_preset():
    """A field the user sets in scene_overrides is not rescaled or replaced by the preset;
    the other numerical fields still follow it."""
    import gymnasium as gym
    paper = vg.load_scene("paper")
    env = gym.make("vibrogym:VibroConveyor-v0", n_particles=8,
                   scene_overrides={"dt_fraction": 0.05, "stiffness_pp": 1e6}).unwrapped
    assert env.scene.dt_fraction == 0.05
    assert env.scene.stiffness_pp == 1e6
    fast = load_fidelity("fast")
    assert env.scene.stiffness_pw == pytest.approx(paper.stiffness_pw / fast.stiffness_scale)
    assert env.scene.tangential_damping == pytest.approx(
        paper.tangential_damping / fast.tangential_damping_scale)
    env.reset(seed=0)
    assert env.sim.scene.dt_fraction == 0.05 and env.sim.scene.stiffness_pp == 1e6
