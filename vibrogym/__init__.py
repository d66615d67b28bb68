"""vibrogym: 2D DEM of elliptic particles on a vibratory conveyor, and a Gymnasium benchmark.

Public API (see DESIGN.md, "Public contract")::

    import vibrogym as vg
    scene = vg.load_scene("paper")
    sim = vg.Simulation(scene, seed=0)
    sim.set_drive(amplitude=1e-4, frequency=100.0, angle_deg=30.0)
    res = sim.measure(2.0)
"""
from .errors import PileNotSettledWarning, SimulationUnstable
from .scene import Scene, available_scenes, load_scene
from .measurement import MeasureResult, PileStats
from .simulation import Simulation
from .batch import EnsembleResult, measure_ensemble

__all__ = ["Scene", "load_scene", "available_scenes", "Simulation", "MeasureResult", "PileStats",
           "SimulationUnstable", "PileNotSettledWarning",
           "measure_ensemble", "EnsembleResult"]
__version__ = "0.1.0"
from .env import registration as _registration  # noqa: F401,E402  (registers the Gymnasium envs)
