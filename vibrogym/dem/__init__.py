"""Kernel layer: numba-compiled geometry, force laws, broad phase, inlet and the fused stepper.

numba's on-disk cache keys each compiled function on its *own* source file, so a cached
``advance_world`` (stepper.py) would silently keep an old inlined ``contact_force``
(contacts.py) after contacts.py changed.  Importing this package therefore points the
kernels' cache at a folder named after a hash of every source file here
(:data:`KERNEL_SOURCE_HASH`), under ``NUMBA_CACHE_DIR`` when set (else numba's default
in-tree ``__pycache__``): a changed kernel source is a new folder, never a stale load.
numba's global setting is restored once the kernels are decorated.
"""
from __future__ import annotations

import hashlib
from pathlib import Path

import numba

__all__ = ["KERNEL_SOURCE_HASH", "KERNEL_CACHE_DIR"]

_HERE = Path(__file__).resolve().parent
KERNEL_SOURCE_HASH = hashlib.sha256(
    b"".join(p.name.encode() + p.read_bytes() for p in sorted(_HERE.glob("*.py")))
).hexdigest()[:16]


def _cache_dir() -> str | None:
    """``<base>/vibrogym-dem-<hash>`` if it can be created, else None (numba's default)."""
    base = Path(numba.config.CACHE_DIR) if numba.config.CACHE_DIR else _HERE / "__pycache__"
    target = base / f"vibrogym-dem-{KERNEL_SOURCE_HASH}"
    try:
        target.mkdir(parents=True, exist_ok=True)
    except OSError:
        return None
    return str(target)


KERNEL_CACHE_DIR = _cache_dir()
_previous = numba.config.CACHE_DIR
if KERNEL_CACHE_DIR is not None:
    numba.config.CACHE_DIR = KERNEL_CACHE_DIR
try:   # decorate every kernel now, while the cache points at the source-keyed folder
    from . import contacts, drive, forces, geometry, inlet, layout, neighbors, stepper, tray  # noqa: F401,E402
finally:
    numba.config.CACHE_DIR = _previous
