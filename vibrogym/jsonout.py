"""JSON output that is always valid JSON: numpy values as plain numbers, null for NaN/inf.

Every ``--json`` of the CLI and the agents' programs, and the benchmark files, go through
:func:`json_text`, so no output ever holds ``NaN`` (which strict parsers refuse).
"""
from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import numpy as np

__all__ = ["json_text"]


def _plain(value: Any):
    if isinstance(value, np.ndarray):
        return value.tolist()
    if isinstance(value, np.generic):
        return value.item()
    if isinstance(value, (set, frozenset)):
        return sorted(value)
    if isinstance(value, Path):
        return str(value)
    raise TypeError(f"{type(value).__name__} is not JSON serialisable")


def json_text(obj, **kwargs) -> str:
    """JSON text of ``obj`` (numpy values as plain numbers) with null, never NaN or Infinity,
    for non-finite floats; ``kwargs`` go to ``json.dumps`` (e.g. ``indent``)."""
    plain = json.loads(json.dumps(obj, default=_plain), parse_constant=lambda _name: None)
    return json.dumps(plain, allow_nan=False, **kwargs)
