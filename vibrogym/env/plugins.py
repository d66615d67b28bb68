"""Task plugins of the conveyor envs: where a task with its own module plugs into the shell.

This module owns the table :data:`TASK_PLUGINS` (task name -> ``"module:ConfigClass"``)
and :func:`plugin_config`, which imports a plugin's options class on first use.  A
plugin task (``VibroFeedRate-v0``'s ``"feed_rate"`` in :mod:`vibrogym.env.feed_rate`, and
the tasks of issue 15 beside it) is the generic single / vector env shell plus:

* an **options class** (frozen dataclass; the env kwarg ``task_options`` -- a dict of its
  fields -- and ``difficulty`` build it through ``from_spec(spec, difficulty)``; it has a
  ``difficulty`` field) with the class attributes

  - ``TASK_CLASS``: the per-episode task object, built as
    ``TASK_CLASS(env_config, options, rng, reset_options)``;
  - ``DEFAULT_SCENE`` (a name in ``envs/``) and ``DEFAULT_OBS_MODE``;
  - ``RESET_OPTIONS``: the task's own reset-option names (tuple);
  - ``PRIVILEGED_NAMES``: names of entries 1 and 2 of the privileged observation;
  - ``SENSOR_NAMES``: names of the task's entries of the sensor observation (after the
    instruments, before the validity flags), e.g. ``("setpoint",)``;

  and the methods ``from_spec(spec, difficulty)`` (usually :func:`options_from_spec`),
  ``scale_config(scale)`` (the env's ``scale`` argument at this difficulty, usually
  :func:`level_scale`), optionally ``sensor_suite(sensors)`` (the env's ``sensors``
  argument at this difficulty, as a :class:`vibrogym.plant.sensors.SensorSuite`; called in
  ``obs_mode="sensors"`` only), ``check_scene(scene)`` (raise ``ValueError`` for a scene
  the task cannot run) and ``plant_params(split, rng)`` (task-specific scene fields of a
  plant drawn for ``plant_split``, see :mod:`vibrogym.env.plant_split`; ``{}`` when none);
* a **task object** with the hooks of :mod:`vibrogym.env.feed_rate` (``start``,
  ``before_step``, ``reward``, ``advance``, ``value``, ``privileged_entries``) and
  ``sensor_entries(cfg)`` (the values of ``SENSOR_NAMES``, scaled to about [-1, 1]); it may
  end the episode with ``terminated`` (bool attribute, read after ``reward``), and
  ``ends_when_empty = False`` (class attribute) keeps an empty plant (no particle in the
  trough nor the hopper) from ending the episode (a task that refills it, e.g. surge).
"""
from __future__ import annotations

from importlib import import_module

from .. import validation as V

__all__ = ["TASK_PLUGINS", "plugin_config", "is_plugin", "merge_difficulty",
           "check_same_difficulty", "options_from_spec", "level_scale"]

TASK_PLUGINS = {
    "feed_rate": "vibrogym.env.feed_rate:FeedRateConfig",
    "surge": "vibrogym.env.surge:SurgeConfig",
    "surge_small_dumps": "vibrogym.env.surge_small_dumps:SmallDumpSurgeConfig",
    "resonant_drive": "vibrogym.env.resonant_drive_task:ResonantDriveConfig",
    "dosing": "vibrogym.env.dosing:DosingConfig",
    "dosing_line": "vibrogym.env.dosing_line:DosingLineConfig",
}


def is_plugin(task: str) -> bool:
    return task in TASK_PLUGINS


def plugin_config(task: str):
    """The options class of plugin task ``task`` (imported on first use)."""
    module, name = TASK_PLUGINS[task].split(":")
    return getattr(import_module(module), name)


def merge_difficulty(where: str, spec: dict, difficulty) -> dict:
    """A task-options dict with the env's ``difficulty`` kwarg (None: the dict's own); a
    dict whose ``difficulty`` names another level is a ``ValueError`` (never a silent mix)."""
    if difficulty is None:
        return spec
    given = spec.get("difficulty")
    if given is not None and given != difficulty:
        V.invalid(f"{where}['difficulty']", given,
                  f"the env's difficulty = {difficulty!r} or left out")
    return dict(spec, difficulty=difficulty)


def check_same_difficulty(where: str, options, difficulty) -> None:
    """An options *instance* already holds its level's disturbance values: the env's
    ``difficulty`` kwarg must be None or that level (``ValueError`` otherwise)."""
    if difficulty is not None and difficulty != options.difficulty:
        V.invalid(where, options, f"options of difficulty {difficulty!r} (this instance is "
                  f"{options.difficulty!r}; pass a dict of fields to re-resolve the level)")


def options_from_spec(cls, where: str, spec, difficulty):
    """A task's options from the env's ``task_options`` value: None (the defaults), an
    instance of ``cls`` (its difficulty must agree, :func:`check_same_difficulty`) or a dict
    of its fields (unknown names and a disagreeing ``difficulty`` are ``ValueError``);
    ``difficulty``: the env's kwarg (None: the options' own)."""
    from dataclasses import fields
    if spec is None:
        spec = {}
    if isinstance(spec, cls):
        check_same_difficulty(where, spec, difficulty)
        return spec
    if not isinstance(spec, dict):
        V.invalid(where, spec, f"None, a {cls.__name__} or a dict of its fields")
    unknown = sorted(set(spec) - {f.name for f in fields(cls)})
    if unknown:
        V.invalid(where, spec, f"a dict of {cls.__name__} fields (unknown: "
                  + ", ".join(map(repr, unknown)) + ")")
    return cls(**merge_difficulty(where, dict(spec), difficulty))


def level_scale(level, scale):
    """The env's ``scale`` argument against a difficulty level's scale ``level`` (a
    :class:`vibrogym.plant.ScaleConfig`): None -> ``level``; a dict -> ``level`` with those
    fields changed (``ValueError`` for an unknown field); anything else (False, a
    ScaleConfig) as given."""
    from dataclasses import replace
    if scale is None:
        return level
    if isinstance(scale, dict):
        try:
            return replace(level, **scale)
        except TypeError as exc:
            raise ValueError(f"scale = {scale!r} is invalid: {exc}") from None
    return scale
