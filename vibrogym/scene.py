"""Scene configuration: the frozen :class:`Scene` dataclass and its TOML files.

This module owns the description of *what* is simulated (particles, contact
laws, trough, boundaries, time-step policy), its validation, and loading scenes
by name from the shipped ``envs/`` folder (package ``vibrogym.scenes``) or from
a path.  It knows nothing about the kernels or the drive; every invalid value
raises ``ValueError`` naming the field, the value and what is allowed.
"""

from __future__ import annotations

import dataclasses
import math
import tomllib
from dataclasses import dataclass
from pathlib import Path

__all__ = ["Scene", "load_scene", "available_scenes", "scenes_dir"]

NORMAL_MODELS = ("linear", "hertz")
FRICTION_MODELS = ("coulomb", "cundall_strack")
RIGHT_ENDS = ("wall", "open", "periodic", "recirculate")
LEFT_ENDS = ("wall", "hopper")
DRIVE_MODELS = ("kinematic", "resonant")
HOPPER_RIGHT_ENDS = ("open", "wall")   # right ends a hopper inlet works with
SLOT_PITCH = 2.04   # least chute size / major_radius: one insertion slot (2 * vibrogym.dem.inlet.SLOT_SPACING)
_NOT_INHERITED = ("name", "description")   # describe one file, never copied by `extends`


@dataclass(frozen=True, slots=True)
class Scene:
    """A validated, immutable scene.  SI units; ``Scene()`` is the paper scene.

    Particles (elliptic cylinders):
      n_particles (int, >= 1); major_radius r (m, semi-major axis; the paper's
      major axis is 2r); flat_ratio p = minor/major (in (0, 1], 1 = disk);
      length L (m, cylinder length out of plane); density rho (kg/m^3).
    Contacts (pp = particle-particle, pw = particle-wall/floor):
      stiffness_pp, stiffness_pw (N/m, > 0); friction_pp, friction_pw (>= 0);
      restitution_pp, restitution_pw (in (0, 1]); tangential_damping gamma_t
      (1/s, >= 0, Coulomb regularisation); rolling_resistance mu_r (in [0, 1), default 0 =
      none: a torque mu_r R_r f_n against the relative spin of each contact, model A of Ai
      et al. 2011, ``vibrogym.dem.contacts.rolling_torque``; for disks standing in for
      non-round particles); normal_model ("linear" | "hertz");
      friction_model ("coulomb" | "cundall_strack"); tangential_stiffness_ratio
      k_t/k_n for Cundall-Strack (> 0); rotation (bool; False freezes theta);
      contact_tolerance (rad, > 0, the last accepted Newton step on the contact-normal
      angle); contact_max_iter (int, >= 1).
    Vessel: trough_length (m, > 0); trough_angle_deg (deg, |.| < 60);
      left_wall (bool); right_end ("wall" | "open" | "periodic" |
      "recirculate"); gravity g (m/s^2, >= 0).
    Left end: left_end ("wall" | "hopper").  "wall": the end of ``left_wall``.
      "hopper": a hopper inlet (``vibrogym.dem.inlet``): the left wall is the
      hopper's back wall (left_wall must be true), a gate plate stands at
      x = gate_x (m from the left wall, >= one slot pitch 2.04 r) from
      gate_height h_g (m above the floor, >= 2.04 r) upwards, and particles
      from the reservoir enter the chute between the two, below h_g, whenever
      an insertion slot there is free, the reservoir is not empty and
      min_insertion_interval (s, >= 0; 1/interval is the maximum insertion
      rate) has passed since the last insertion.  hopper_head (m, >= 0): the
      slots reach this far above the gate's edge (material standing in the
      hopper above the opening, held back by the gate, pressing the bed under
      it); 0: the slots end at h_g.  n_particles counts the
      trough and the reservoir together; hopper_capacity (particles, None =
      n_particles) bounds the reservoir and hopper_fill (particles, None =
      hopper_capacity) is its initial content; the other n_particles -
      hopper_fill particles start as a pile right of the gate (fill_width
      then measures from the left wall and must be >= gate_x + 2r).  Needs
      right_end "open" or "wall".  The hopper fields are ignored with
      left_end = "wall".
    Drive: drive_model ("kinematic" | "resonant").  "kinematic": the vessel's motion
      is prescribed, eq. (1) (``Simulation.set_drive``).  "resonant": the vessel is a
      tray of mass tray_mass m_t (kg, > 0) on springs along the drive line, natural
      frequency tray_natural_frequency f_n (Hz, > 0), quality factor
      tray_quality_factor Q (> 0), driven by F0 u sin(2 pi f t) with the force
      gain tray_force_gain F0 (N at duty u = 1, >= 0) and the particles' contact
      forces on it (``vibrogym.dem.tray``; ``Simulation.set_drive_resonant``).
      Defaults (``research/control_tasks.md``, B3 and T3): f_n = 100 Hz, Q = 20;
      m_t = 1.5 kg, so that the T3 load of 40 disks (0.30 kg) is the note's 20 %
      load (f_n falls by about 9 Hz); F0 = 15 N puts the empty tray's stroke at
      resonance and full duty at Q F0 / k = 0.51 mm, beyond the note's striking limit
      A_max = 0.3 mm (operators who "turn the amplitude to full" strike), and
      a = 0.1 mm (the paper's Fig. 5) near duty 0.2.  The tray fields are ignored
      with drive_model = "kinematic".
    Initial pile: fill_width (m, deposition region at the left end, in
      [2r, trough_length]); settle_time_max (s, > 0, longest settling allowed).
    Time step: dt (s, > 0, or None = automatic: dt_fraction * the shortest
      contact duration pi*sqrt(m_eff/k)); dt_fraction (in (0, 0.5]).
    Labels: name, description (str).
    """

    n_particles: int = 105
    major_radius: float = 0.005
    flat_ratio: float = 1.0
    length: float = 0.08
    density: float = 1190.0
    stiffness_pp: float = 5.8e6
    stiffness_pw: float = 11.5e6
    friction_pp: float = 0.52
    friction_pw: float = 0.25
    restitution_pp: float = 0.62
    restitution_pw: float = 0.76
    tangential_damping: float = 1e4
    rolling_resistance: float = 0.0
    normal_model: str = "linear"
    friction_model: str = "coulomb"
    rotation: bool = True
    trough_length: float = 0.5
    trough_angle_deg: float = 0.0
    left_wall: bool = True
    right_end: str = "open"
    gravity: float = 9.81
    dt: float | None = None
    fill_width: float = 0.1
    tangential_stiffness_ratio: float = 2.0 / 7.0
    dt_fraction: float = 0.05
    contact_tolerance: float = 1e-6
    contact_max_iter: int = 20
    settle_time_max: float = 2.0
    left_end: str = "wall"
    gate_height: float = 0.03
    gate_x: float = 0.025
    hopper_capacity: int | None = None
    hopper_fill: int | None = None
    min_insertion_interval: float = 0.01
    hopper_head: float = 0.0
    drive_model: str = "kinematic"
    tray_mass: float = 1.5
    tray_natural_frequency: float = 100.0
    tray_quality_factor: float = 20.0
    tray_force_gain: float = 15.0
    name: str = "custom"
    description: str = ""

    def __post_init__(self) -> None:
        for f in dataclasses.fields(self):
            kind, check, allowed = _RULES[f.name]
            value = getattr(self, f.name)
            value = _coerce(f.name, value, kind, allowed)
            if check is not None and value is not None and not check(value):
                _fail(f.name, value, allowed)
            object.__setattr__(self, f.name, value)
        if self.fill_width > self.trough_length:
            _fail("fill_width", self.fill_width,
                  f"must be <= trough_length ({self.trough_length!r} m)")
        if self.fill_width < 2.0 * self.major_radius:
            _fail("fill_width", self.fill_width,
                  f"must be >= one particle diameter 2*major_radius ({2 * self.major_radius!r} m)")
        if self.has_hopper:
            self._check_hopper()
        if self.rolling_resistance > 0 and not (self.rotation and self.friction_model == "coulomb"):
            # the torque needs spin, and its one-step cap uses the contact counts that only
            # the implicit Coulomb law keeps (vibrogym.dem.contacts.rolling_torque)
            _fail("rolling_resistance", self.rolling_resistance,
                  "must be 0 unless rotation = true and friction_model = 'coulomb' "
                  f"(here rotation = {self.rotation!r}, friction_model = {self.friction_model!r})")
        if self.is_periodic and self.trough_length < 8.0 * self.major_radius:
            _fail("trough_length", self.trough_length,
                  f"must be >= 8*major_radius ({8 * self.major_radius!r} m) when "
                  "right_end = 'periodic'")

    def _check_hopper(self) -> None:
        """Cross-field rules of ``left_end = "hopper"``."""
        r = self.major_radius
        pitch = SLOT_PITCH * r
        if not self.left_wall:
            _fail("left_wall", self.left_wall, "must be true when left_end = 'hopper' (the "
                  "left wall is the hopper's back wall)")
        if self.right_end not in HOPPER_RIGHT_ENDS:
            _fail("right_end", self.right_end, "must be one of "
                  + ", ".join(repr(e) for e in HOPPER_RIGHT_ENDS) + " when left_end = 'hopper'")
        if self.gate_height < pitch:
            _fail("gate_height", self.gate_height, f"must be >= one insertion slot 2.04*major_radius "
                  f"({pitch!r} m) when left_end = 'hopper'")
        if self.gate_x < pitch:
            _fail("gate_x", self.gate_x, f"must be >= one insertion slot 2.04*major_radius "
                  f"({pitch!r} m) when left_end = 'hopper'")
        if self.gate_x + 2.0 * r > self.trough_length:
            _fail("gate_x", self.gate_x, f"must leave one particle diameter of trough after the "
                  f"gate: <= trough_length - 2*major_radius ({self.trough_length - 2 * r!r} m)")
        if self.reservoir_capacity > self.n_particles:
            _fail("hopper_capacity", self.hopper_capacity,
                  f"must be <= n_particles ({self.n_particles}) or None")
        if self.reservoir_fill > self.reservoir_capacity:
            _fail("hopper_fill", self.hopper_fill,
                  f"must be <= hopper_capacity ({self.reservoir_capacity}) or None")
        if self.reservoir_fill < self.n_particles and self.fill_width < self.gate_x + 2.0 * r:
            _fail("fill_width", self.fill_width, f"must be >= gate_x + 2*major_radius "
                  f"({self.gate_x + 2.0 * r!r} m): the initial pile lies right of the gate")

    # ----------------------------------------------------------- derived values
    @property
    def has_hopper(self) -> bool:
        """True when the left end is a hopper inlet (left_end = 'hopper')."""
        return self.left_end == "hopper"

    @property
    def reservoir_capacity(self) -> int:
        """hopper_capacity with None resolved (particles; 0 without a hopper)."""
        if not self.has_hopper:
            return 0
        return self.n_particles if self.hopper_capacity is None else self.hopper_capacity

    @property
    def reservoir_fill(self) -> int:
        """hopper_fill with None resolved: the reservoir's initial content (particles)."""
        if not self.has_hopper:
            return 0
        return self.reservoir_capacity if self.hopper_fill is None else self.hopper_fill

    @property
    def is_resonant(self) -> bool:
        """True when the vessel is a resonant tray (drive_model = 'resonant')."""
        return self.drive_model == "resonant"

    @property
    def tray_stiffness(self) -> float:
        """Tray spring stiffness k = m_t (2 pi f_n)^2 (N/m)."""
        return self.tray_mass * (2.0 * math.pi * self.tray_natural_frequency) ** 2

    @property
    def tray_damping(self) -> float:
        """Tray damper c = 2 pi f_n m_t / Q (N s/m)."""
        return 2.0 * math.pi * self.tray_natural_frequency * self.tray_mass / self.tray_quality_factor

    @property
    def minor_radius(self) -> float:
        """Semi-minor axis p*r (m)."""
        return self.major_radius * self.flat_ratio

    @property
    def particle_mass(self) -> float:
        """Mass rho*pi*r*(p r)*L (kg)."""
        return self.density * math.pi * self.major_radius * self.minor_radius * self.length

    @property
    def particle_inertia(self) -> float:
        """Moment of inertia about the cylinder axis m*(r^2 + (p r)^2)/4 (kg m^2)."""
        return self.particle_mass * (self.major_radius ** 2 + self.minor_radius ** 2) / 4.0

    @property
    def trough_angle(self) -> float:
        """Trough inclination (rad)."""
        return math.radians(self.trough_angle_deg)

    @property
    def is_periodic(self) -> bool:
        """True when the trough repeats (right_end = 'periodic')."""
        return self.right_end == "periodic"

    # ------------------------------------------------------------- conversion
    def replace(self, **changes) -> "Scene":
        """A validated copy with ``changes`` applied; unknown fields raise ValueError."""
        _check_keys(changes, "Scene.replace()")
        return dataclasses.replace(self, **changes)

    def to_dict(self) -> dict:
        """All fields as a plain dict (dt None stays None)."""
        return {f.name: getattr(self, f.name) for f in dataclasses.fields(self)}

    @classmethod
    def from_dict(cls, d: dict, source: str = "dict") -> "Scene":
        """Build a Scene from a mapping of field values; ``dt = "auto"`` means None."""
        d = dict(d)
        _check_keys(d, source)
        try:
            return cls(**d)
        except ValueError as exc:
            raise ValueError(f"{source}: {exc}") from None

    def to_toml(self) -> str:
        """The scene as a loadable TOML text (dt None written as "auto")."""
        lines = []
        for key, value in self.to_dict().items():
            if value is None:
                value = "auto"
            if isinstance(value, bool):
                text = "true" if value else "false"
            elif isinstance(value, str):
                text = '"' + value.replace("\\", "\\\\").replace('"', '\\"') + '"'
            else:
                text = repr(value)
            lines.append(f"{key} = {text}")
        return "\n".join(lines) + "\n"


# --------------------------------------------------------------- validation
def _fail(name: str, value, allowed: str):
    raise ValueError(f"Scene field {name!r} = {value!r} is invalid: {allowed}")


def _coerce(name: str, value, kind: str, allowed: str):
    """Type-check ``value``; ints become floats for float fields. Bools are never numbers."""
    if kind == "dt":
        if value is None or (isinstance(value, str) and value == "auto"):
            return None
        kind = "float"
    if kind == "optint":
        if value is None or (isinstance(value, str) and value == "auto"):
            return None
        kind = "int"
    if kind == "float":
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            _fail(name, value, allowed)
        value = float(value)
        if not math.isfinite(value):
            _fail(name, value, allowed)
        return value
    if kind == "int":
        if isinstance(value, bool) or not isinstance(value, int):
            _fail(name, value, allowed)
        return int(value)
    if kind == "bool":
        if not isinstance(value, bool):
            _fail(name, value, allowed)
        return value
    if not isinstance(value, str):   # "str" and "choice"
        _fail(name, value, allowed)
    return value


def _num(desc: str) -> str:
    return f"must be a finite number {desc}"


def _choice(options: tuple) -> tuple:
    return ("choice", lambda v: v in options,
            "must be one of " + ", ".join(repr(o) for o in options))


_pos = lambda v: v > 0          # noqa: E731
_nonneg = lambda v: v >= 0      # noqa: E731
_unit = lambda v: 0 < v <= 1    # noqa: E731

# field -> (kind, check or None, allowed-description)
_RULES = {
    "n_particles": ("int", lambda v: v >= 1, "must be an integer >= 1"),
    "major_radius": ("float", _pos, _num("> 0 (m)")),
    "flat_ratio": ("float", _unit, _num("in (0, 1]")),
    "length": ("float", _pos, _num("> 0 (m)")),
    "density": ("float", _pos, _num("> 0 (kg/m^3)")),
    "stiffness_pp": ("float", _pos, _num("> 0 (N/m)")),
    "stiffness_pw": ("float", _pos, _num("> 0 (N/m)")),
    "friction_pp": ("float", _nonneg, _num(">= 0")),
    "friction_pw": ("float", _nonneg, _num(">= 0")),
    "restitution_pp": ("float", _unit, _num("in (0, 1]")),
    "restitution_pw": ("float", _unit, _num("in (0, 1]")),
    "tangential_damping": ("float", _nonneg, _num(">= 0 (1/s)")),
    "rolling_resistance": ("float", lambda v: 0 <= v < 1, _num("in [0, 1)")),
    "normal_model": _choice(NORMAL_MODELS),
    "friction_model": _choice(FRICTION_MODELS),
    "rotation": ("bool", None, "must be a boolean (true or false)"),
    "trough_length": ("float", _pos, _num("> 0 (m)")),
    "trough_angle_deg": ("float", lambda v: abs(v) < 60, _num("with |angle| < 60 (deg)")),
    "left_wall": ("bool", None, "must be a boolean (true or false)"),
    "right_end": _choice(RIGHT_ENDS),
    "gravity": ("float", _nonneg, _num(">= 0 (m/s^2)")),
    "dt": ("dt", _pos, 'must be "auto" (None) or a finite number > 0 (s)'),
    "fill_width": ("float", _pos, _num("> 0 and <= trough_length (m)")),
    "tangential_stiffness_ratio": ("float", _pos, _num("> 0")),
    "dt_fraction": ("float", lambda v: 0 < v <= 0.5, _num("in (0, 0.5]")),
    "contact_tolerance": ("float", _pos, _num("> 0 (rad)")),
    "contact_max_iter": ("int", lambda v: v >= 1, "must be an integer >= 1"),
    "settle_time_max": ("float", _pos, _num("> 0 (s)")),
    "left_end": _choice(LEFT_ENDS),
    "gate_height": ("float", _pos, _num("> 0 (m)")),
    "gate_x": ("float", _pos, _num("> 0 (m)")),
    "hopper_capacity": ("optint", _nonneg, 'must be "auto" (None = n_particles) or an integer >= 0'),
    "hopper_fill": ("optint", _nonneg, 'must be "auto" (None = hopper_capacity) or an integer >= 0'),
    "min_insertion_interval": ("float", _nonneg, _num(">= 0 (s)")),
    "hopper_head": ("float", _nonneg, _num(">= 0 (m)")),
    "drive_model": _choice(DRIVE_MODELS),
    "tray_mass": ("float", _pos, _num("> 0 (kg)")),
    "tray_natural_frequency": ("float", _pos, _num("> 0 (Hz)")),
    "tray_quality_factor": ("float", _pos, _num("> 0")),
    "tray_force_gain": ("float", _nonneg, _num(">= 0 (N at duty 1)")),
    "name": ("str", None, "must be a string"),
    "description": ("str", None, "must be a string"),
}
FIELD_NAMES = tuple(f.name for f in dataclasses.fields(Scene))
assert set(_RULES) == set(FIELD_NAMES)


def _check_keys(d: dict, source: str) -> None:
    for key in d:
        if key not in _RULES:
            raise ValueError(f"{source}: unknown scene field {key!r}; allowed fields: "
                             + ", ".join(FIELD_NAMES))


# ------------------------------------------------------------------ loading
def scenes_dir() -> Path:
    """Folder of the shipped scene files: the ``envs/`` beside this package in a source
    checkout (so a checkout's scenes match its code even when another checkout is the
    installed one), else the installed package ``vibrogym.scenes``."""
    beside = Path(__file__).resolve().parent.parent / "envs"
    if (beside / "paper.toml").is_file() and (beside.parent / "pyproject.toml").is_file():
        return beside
    try:
        from importlib.resources import files
        folder = files("vibrogym.scenes")
        if isinstance(folder, Path) and any(folder.glob("*.toml")):
            return folder
    except (ImportError, TypeError, ValueError):
        pass
    return Path(__file__).resolve().parent.parent / "envs"


def available_scenes() -> list[str]:
    """Sorted names of the shipped scenes (file stems in :func:`scenes_dir`)."""
    return sorted(p.stem for p in scenes_dir().glob("*.toml"))


def _named(name: str) -> Path:
    path = scenes_dir() / f"{name}.toml"
    if not path.is_file():
        raise ValueError(f"unknown scene name {name!r}; available scenes: "
                         + ", ".join(available_scenes())
                         + " (or give a path to a .toml file)")
    return path


def _looks_like_path(s: str) -> bool:
    return s.endswith(".toml") or "/" in s or "\\" in s


def _read_flat(path: Path, chain: tuple) -> dict:
    """Values of one file with its ``extends`` chain merged in (base first)."""
    key = str(path.resolve())
    if key in chain:
        raise ValueError(f"scene file {path}: 'extends' cycle: "
                         + " -> ".join(chain + (key,)))
    if not path.is_file():
        raise ValueError(f"scene file {path} does not exist")
    try:
        data = tomllib.loads(path.read_text(encoding="utf-8"))
    except tomllib.TOMLDecodeError as exc:
        raise ValueError(f"scene file {path} is not valid TOML: {exc}") from None
    except (OSError, UnicodeDecodeError) as exc:
        raise ValueError(f"scene file {path} cannot be read: {exc}") from None
    for k, v in data.items():
        if isinstance(v, (dict, list)) or not isinstance(v, (str, int, float, bool)):
            raise ValueError(f"scene file {path}: key {k!r} holds a {type(v).__name__}; "
                             "a scene file must be a flat table of scalar values "
                             "(numbers, strings, booleans)")
    base = data.pop("extends", None)
    if base is None:
        return data
    if not isinstance(base, str):
        raise ValueError(f"scene file {path}: 'extends' = {base!r} must be a scene name or path")
    base_path = path.parent / base if _looks_like_path(base) else _named(base)
    merged = {k: v for k, v in _read_flat(base_path, chain + (key,)).items()
              if k not in _NOT_INHERITED}
    merged.update(data)
    return merged


def load_scene(name_or_path: str | Path) -> Scene:
    """Load a shipped scene by name (see :func:`available_scenes`) or a TOML file by path.

    A file may say ``extends = "paper"`` (a scene name, or a path relative to the
    file): the base values load first and the file's values override them
    (``name`` and ``description`` are not inherited; ``name`` defaults to the
    file stem).  ``dt = "auto"`` selects the automatic time step.
    """
    if isinstance(name_or_path, Path):
        path = name_or_path
    elif isinstance(name_or_path, str):
        s = name_or_path
        path = Path(s) if (_looks_like_path(s) or Path(s).is_file()) else _named(s)
    else:
        raise ValueError(f"load_scene() needs a scene name or a path, got {name_or_path!r}")
    data = _read_flat(path, ())
    data.setdefault("name", path.stem)
    return Scene.from_dict(data, source=f"scene file {path}")
