"""Command-line flags from a dataclass's fields (``agents/train.py``, ``agents/ppo.py``).

Each field becomes ``--field-name`` (underscores to dashes) without a default, so the
parsed namespace holds only what was given and the dataclass fills in the rest: booleans
as ``--x / --no-x``, dicts as JSON objects, ints / floats / strings by their type.  A
field with ``metadata={"cli": False}`` gets no flag.
"""
from __future__ import annotations

import argparse
import dataclasses
import json

__all__ = ["add_dataclass_flags"]


def add_dataclass_flags(parser: argparse.ArgumentParser, cls, skip=()) -> None:
    """Add one flag per field of dataclass ``cls`` (except ``skip`` and non-CLI fields)."""
    for f in dataclasses.fields(cls):
        if f.name in skip or not f.metadata.get("cli", True):
            continue
        flag = "--" + f.name.replace("_", "-")
        if f.type in ("bool", bool):
            parser.add_argument(flag, action=argparse.BooleanOptionalAction,
                                default=argparse.SUPPRESS)
        elif f.type in ("dict", dict):
            parser.add_argument(flag, type=json.loads, default=argparse.SUPPRESS,
                                help="JSON object")
        else:
            kind = {"int": int, "float": float, "str": str}[f.type if isinstance(f.type, str)
                                                          else f.type.__name__]
            parser.add_argument(flag, type=kind, default=argparse.SUPPRESS)
