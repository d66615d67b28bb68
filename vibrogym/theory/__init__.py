"""Classical single-particle theory of vibratory conveying (rigid contact, one block).

:mod:`vibrogym.theory.model` holds the public API and the model's description;
:mod:`vibrogym.theory.solver` the piecewise-analytic event-located solver under it.
"""
from .model import (COMPARISON_POINTS, BlockTrajectory, BouncingOrbit, MultistabilityResult, TheoryResult,
                    bouncing_orbit, conveying_velocity, default_starts, dem_conveying_velocity,
                    multistability_scan, simulate_block, throw_number)

__all__ = ["COMPARISON_POINTS", "TheoryResult", "BlockTrajectory", "MultistabilityResult", "BouncingOrbit",
           "throw_number", "conveying_velocity", "simulate_block", "multistability_scan",
           "bouncing_orbit", "dem_conveying_velocity", "default_starts"]
