"""Fidelity presets: how much numerical resolution a scene is simulated with.

A *scene* (:mod:`vibrogym.scene`) says what is simulated (particles, materials,
vessel); a *fidelity preset* says how finely: contact stiffness softened by a factor
(the automatic dt follows, dt ~ 1/sqrt(k)), the time step as a fraction of the contact
duration, the friction regularisation gamma_t (it caps the automatic dt, see
:func:`vibrogym.contact_params.auto_dt`) and the contact solver's tolerance and
iteration cap.  Presets ship as TOML files in ``envs/fidelity/`` (package
``vibrogym.scenes``, folder ``fidelity``):

* ``paper`` -- the reference: the scene's own (paper) values, nothing changed.
* ``fast``  -- the cheapest setting of the speed-accuracy study whose V_m point
  estimates stay within 5 % of ``paper`` over the study's range (worst +4.8 +- 2.3 %;
  benchmarks/frontier.py, docs/speed_accuracy.md gives its error and speed-up).

``apply(scene)`` returns the scene with the preset's changes; every field left out of
a preset file keeps the scene's value.  The environments take ``fidelity=`` by name
(default ``fast``: control work wants speed); ``vibrogym run --fidelity`` applies one to
a single run (default ``paper``: the CLI reports V_m, so it defaults to the reference).
"""
from __future__ import annotations

import tomllib
from dataclasses import dataclass, fields
from pathlib import Path

from . import validation as V
from .scene import Scene, scenes_dir

__all__ = ["Fidelity", "load_fidelity", "available_fidelities", "fidelity_dir"]

_NUMERIC = ("stiffness_scale", "dt_fraction", "tangential_damping_scale", "contact_tolerance",
            "contact_max_iter")


@dataclass(frozen=True)
class Fidelity:
    """A fidelity preset (see the module docstring).  ``None`` keeps the scene's value."""
    name: str
    description: str = ""
    stiffness_scale: float = 1.0              # stiffness_pp and stiffness_pw are divided by it
    dt_fraction: float | None = None          # time step / shortest contact duration
    tangential_damping_scale: float = 1.0     # gamma_t (1/s) is divided by it
    contact_tolerance: float | None = None    # rad, last accepted Newton step
    contact_max_iter: int | None = None       # Newton iterations before the robust fallback
    measured: str = ""                        # the study's figures for this preset (text)

    def __post_init__(self):
        where = f"fidelity {self.name!r}: "
        for name in ("stiffness_scale", "tangential_damping_scale"):
            V.number(where + name, getattr(self, name), "a finite number > 0", lambda v: v > 0)
        for name in ("dt_fraction", "contact_tolerance"):
            V.number(where + name, getattr(self, name), "a finite number > 0 or left out",
                     lambda v: v > 0, none_ok=True)
        V.integer(where + "contact_max_iter", self.contact_max_iter,
                  "an integer >= 1 or left out", lambda v: v >= 1, none_ok=True)

    def changes(self, scene: Scene) -> dict:
        """The Scene fields this preset changes, with their new values."""
        out = {}
        if self.stiffness_scale != 1.0:
            out["stiffness_pp"] = scene.stiffness_pp / self.stiffness_scale
            out["stiffness_pw"] = scene.stiffness_pw / self.stiffness_scale
        if self.tangential_damping_scale != 1.0:
            out["tangential_damping"] = scene.tangential_damping / self.tangential_damping_scale
        for name in ("dt_fraction", "contact_tolerance", "contact_max_iter"):
            if getattr(self, name) is not None:
                out[name] = getattr(self, name)
        return out

    def apply(self, scene: Scene) -> Scene:
        """``scene`` simulated at this fidelity (validated like any Scene)."""
        ch = self.changes(scene)
        return scene.replace(**ch) if ch else scene


def fidelity_dir() -> Path:
    """Folder of the shipped presets."""
    return scenes_dir() / "fidelity"


def available_fidelities() -> list[str]:
    """Sorted names of the shipped presets."""
    return sorted(p.stem for p in fidelity_dir().glob("*.toml"))


def load_fidelity(name_or_path) -> Fidelity:
    """A shipped preset by name, a TOML file by path, or a :class:`Fidelity` as is."""
    if isinstance(name_or_path, Fidelity):
        return name_or_path
    if not isinstance(name_or_path, (str, Path)):
        V.invalid("fidelity", name_or_path, "a preset name ("
                  + ", ".join(map(repr, available_fidelities()))
                  + "), a path to a TOML file or a vibrogym.Fidelity")
    s = str(name_or_path)
    path = Path(s) if (s.endswith(".toml") or "/" in s) else fidelity_dir() / f"{s}.toml"
    if not path.is_file():
        V.invalid("fidelity", name_or_path, "one of " + ", ".join(map(repr, available_fidelities()))
                  + " or a path to a TOML file")
    try:
        data = tomllib.loads(path.read_text(encoding="utf-8"))
    except tomllib.TOMLDecodeError as exc:
        raise ValueError(f"fidelity file {path} is not valid TOML: {exc}") from None
    allowed = {f.name for f in fields(Fidelity)}
    unknown = sorted(set(data) - allowed)
    if unknown:
        raise ValueError(f"fidelity file {path}: unknown key(s) {', '.join(unknown)}; allowed: "
                         + ", ".join(sorted(allowed)))
    data.setdefault("name", path.stem)
    for k in ("stiffness_scale", "dt_fraction", "tangential_damping_scale", "contact_tolerance"):
        if isinstance(data.get(k), int) and not isinstance(data.get(k), bool):
            data[k] = float(data[k])
    return Fidelity(**data)
