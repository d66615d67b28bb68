"""Argument validation: the one rule behind every "``<name> = <value> is invalid: must be …``".

Every public entry point checks its arguments with these helpers before anything runs, so
a bad value raises ``ValueError`` naming the argument, the value and what is allowed.
Numbers may be Python or numpy scalars (``np.float64(0.1)``, ``np.int64(3)``); booleans,
complex numbers, strings and non-finite values are never numbers here.
"""
from __future__ import annotations

import math
import numbers
from typing import Callable, Iterable

import numpy as np

__all__ = ["invalid", "number", "integer", "number_pair", "choice", "is_real_number"]


def invalid(name: str, value, allowed: str):
    """Raise the ``ValueError`` "``name = value is invalid: must be allowed``"."""
    raise ValueError(f"{name} = {value!r} is invalid: must be {allowed}")


def is_real_number(value) -> bool:
    """True for finite real scalars (int, float, numpy integer or floating), not bool."""
    if isinstance(value, (bool, np.bool_)) or not isinstance(value, numbers.Real):
        return False
    return math.isfinite(float(value))


def number(name: str, value, allowed: str, ok: Callable[[float], bool] | None = None,
           none_ok: bool = False) -> float | None:
    """``value`` as a float if it is a finite real number with ``ok(value)``, else raise.

    ``none_ok``: None is allowed and returned as is.
    """
    if value is None and none_ok:
        return None
    if not is_real_number(value) or (ok is not None and not ok(float(value))):
        invalid(name, value, allowed)
    return float(value)


def integer(name: str, value, allowed: str, ok: Callable[[int], bool] | None = None,
            none_ok: bool = False) -> int | None:
    """``value`` as an int if it is an integer (Python or numpy, not bool) with ``ok``."""
    if value is None and none_ok:
        return None
    if isinstance(value, (bool, np.bool_)) or not isinstance(value, numbers.Integral) \
            or (ok is not None and not ok(int(value))):
        invalid(name, value, allowed)
    return int(value)


def number_pair(name: str, value, allowed: str,
                ok: Callable[[float, float], bool] | None = None) -> tuple[float, float]:
    """A ``(low, high)`` pair of finite numbers with low < high and ``ok(low, high)``."""
    try:
        lo, hi = value
    except (TypeError, ValueError):
        invalid(name, value, allowed)
    lo = number(name, lo, allowed)
    hi = number(name, hi, allowed)
    if not lo < hi or (ok is not None and not ok(lo, hi)):
        invalid(name, value, allowed)
    return (lo, hi)


def choice(name: str, value, choices: Iterable):
    """``value`` if it is one of ``choices`` (compared with ==), else raise."""
    choices = tuple(choices)
    if isinstance(value, (str, int, float, type(None))) and value in choices:
        return value
    invalid(name, value, "one of " + ", ".join(map(repr, choices)))
