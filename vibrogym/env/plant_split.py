"""Plant splits: disjoint sets of plants to train a controller on and to judge it on.

This module owns :data:`SPLITS` and :func:`draw_plant` (issue 15, the "Seeds and plants"
table of ``research/control_tasks.md`` §5).  ``plant_split=`` of a plugin task's env draws,
at every reset, the plant's particle shape ``flat_ratio`` (from a list, so that the
settled piles can be cached), its particle-wall friction ``friction_pw`` and the trough's
incline ``trough_angle_deg`` (added to the nominal scene's), plus the task's own plant
fields (the options class's ``plant_params(split, rng)``, e.g. tray parameters):

| split | flat_ratio p | friction_pw | trough angle (deg, + nominal) |
|---|---|---|---|
| ``train`` | 0.81 or 0.9 | U(0.20, 0.30) | U(-2, 2) |
| ``test_interp`` | 0.85 | U(0.20, 0.30) | U(-2, 2) |
| ``test_extrap`` | 0.72 | 0.35 | -3 or +3 |

``test_interp`` holds a shape between the training shapes with the training ranges of the
continuous parameters; ``test_extrap`` lies outside the training set in every parameter.
The episode's pile is settled with the nominal friction and incline of that shape and
placed onto the drawn plant (the continuous parameters cost no settling); it relaxes
under them in the first steps.  ``None`` (the default) runs the nominal plant.
The env's explicit physical kwargs and ``scene_overrides`` fields, ``randomize`` and reset
options win over the split's draws (in that order of increasing precedence).
"""
from __future__ import annotations

import numpy as np

__all__ = ["SPLITS", "draw_plant"]

SPLITS = {
    "train": {"flat_ratio": [0.81, 0.9], "friction_pw": (0.20, 0.30),
              "trough_angle_offset": (-2.0, 2.0)},
    "test_interp": {"flat_ratio": [0.85], "friction_pw": (0.20, 0.30),
                    "trough_angle_offset": (-2.0, 2.0)},
    "test_extrap": {"flat_ratio": [0.72], "friction_pw": [0.35],
                    "trough_angle_offset": [-3.0, 3.0]},
}


def _draw(spec, rng: np.random.Generator) -> float:
    if isinstance(spec, list):
        return float(spec[int(rng.integers(len(spec)))])
    return float(rng.uniform(*spec))


def draw_plant(split: str, nominal_angle_deg: float, rng: np.random.Generator,
               task_options=None) -> dict:
    """One plant of ``split``: the scene fields to set (``flat_ratio``, ``friction_pw``,
    ``trough_angle_deg`` and the task's ``plant_params``).  Draws in a fixed order."""
    table = SPLITS[split]
    plant = {"flat_ratio": _draw(table["flat_ratio"], rng),
             "friction_pw": _draw(table["friction_pw"], rng),
             "trough_angle_deg": nominal_angle_deg + _draw(table["trough_angle_offset"], rng)}
    if task_options is not None:
        plant.update(task_options.plant_params(split, rng))
    return plant
