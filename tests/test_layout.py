"""Layout rules of the code base, checked by reading the source with ``ast``.

* No private names across modules: nothing imports ``_name`` from another module, and no
  code reaches into another object's ``_attributes`` (only ``self._x`` / ``cls._x``).
  Gymnasium's own conventions that name public API with a leading underscore are listed
  in ``ALLOWED`` with the reason.
* Every module says what it owns: a module docstring.
"""
import ast
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
SCANNED = ("vibrogym", "agents", "benchmarks")
# (attribute, why it is not a private reach) -- third-party names that are public API
ALLOWED = {
    "_np_random": "gymnasium.Env's documented seeding attribute",
    "_get_indices": "SB3 VecEnv's helper for subclasses",
    "_seeds": "SB3 VecEnv's per-env seed list for subclasses (reset protocol)",
    "_options": "SB3 VecEnv's per-env reset options for subclasses (reset protocol)",
    "_reset_seeds": "SB3 VecEnv's method for subclasses (reset protocol)",
    "_reset_options": "SB3 VecEnv's method for subclasses (reset protocol)",
    "_asdict": "namedtuple's public API",
    "_fields": "namedtuple's public API",
    "_replace": "namedtuple's public API",
}


def _private(name: str) -> bool:
    return name.startswith("_") and not (name.startswith("__") and name.endswith("__"))


def _sources():
    for top in SCANNED:
        yield from sorted((ROOT / top).rglob("*.py"))


def private_reaches(path: Path) -> list[str]:
    """'file:line: what' for each private import or attribute reach in ``path``."""
    tree = ast.parse(path.read_text(encoding="utf-8"), filename=str(path))
    rel = path.relative_to(ROOT)
    found = []
    for node in ast.walk(tree):
        if isinstance(node, ast.ImportFrom):
            mod = node.module or ""
            if any(_private(part) for part in mod.split(".")):
                found.append(f"{rel}:{node.lineno}: from {mod} import ...")
            found += [f"{rel}:{node.lineno}: imports {a.name} from {mod or '.'}"
                      for a in node.names if _private(a.name)]
        elif isinstance(node, ast.Import):
            found += [f"{rel}:{node.lineno}: import {a.name}" for a in node.names
                      if any(_private(p) for p in a.name.split("."))]
        elif isinstance(node, ast.Attribute) and _private(node.attr) and node.attr not in ALLOWED:
            owner = node.value
            if not (isinstance(owner, ast.Name) and owner.id in ("self", "cls")):
                found.append(f"{rel}:{node.lineno}: reaches into .{node.attr}")
    return found


def test_the_scan_finds_what_it_must():
    """The checker itself: a private import and a private reach are found."""
    bad = ROOT / "tests" / "_layout_probe.py"
    try:
        bad.write_text("from vibrogym.simulation import _hidden\nx = obj._secret\n"
                       "y = self._own\n")
        hits = private_reaches(bad)
    finally:
        bad.unlink()
    assert len(hits) == 2 and "_hidden" in hits[0] and "_secret" in hits[1]


def test_no_private_names_across_modules():
    hits = [h for p in _sources() for h in private_reaches(p)]
    assert not hits, "private names used across modules:\n" + "\n".join(hits)


@pytest.mark.parametrize("path", list(_sources()), ids=lambda p: str(p.relative_to(ROOT)))
def test_every_module_says_what_it_owns(path):
    tree = ast.parse(path.read_text(encoding="utf-8"))
    assert ast.get_docstring(tree), f"{path.relative_to(ROOT)} has no module docstring"


def test_kernel_cache_is_keyed_on_every_kernel_source():
    """numba keys a cache on the function's own file only; the kernels' cache folder is
    named after a hash of all of vibrogym/dem/*.py, so editing contacts.py cannot leave a
    stale advance_world (stepper.py) in the cache."""
    import hashlib

    import vibrogym.dem as dem
    from vibrogym.dem.stepper import advance_world
    src = sorted((ROOT / "vibrogym" / "dem").glob("*.py"))
    digest = hashlib.sha256(b"".join(p.name.encode() + p.read_bytes() for p in src))
    assert dem.KERNEL_SOURCE_HASH == digest.hexdigest()[:16]
    if dem.KERNEL_CACHE_DIR is not None:
        assert dem.KERNEL_SOURCE_HASH in advance_world._cache._cache_path
