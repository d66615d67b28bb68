"""What every ``vibrogym`` subcommand shares: exit codes, input errors, ``--set`` parsing,
output-path checks and writing optional outputs after the result (see :mod:`vibrogym.cli`).
"""
from __future__ import annotations

import os
import sys
import tomllib
from pathlib import Path

from .validation import invalid

__all__ = ["EXIT_OK", "EXIT_USAGE", "EXIT_UNSTABLE", "EXIT_OUTPUT", "PLOT_SUFFIXES",
           "InputError", "parse_overrides", "check_output", "write_outputs"]

EXIT_OK, EXIT_USAGE, EXIT_UNSTABLE, EXIT_OUTPUT = 0, 2, 3, 4
# picture formats of --plot / --chart: the ones the non-interactive Agg setup writes
# (raster PNG and the vector SVG and PDF backends); the format follows the suffix
PLOT_SUFFIXES = (".png", ".svg", ".pdf")


class InputError(ValueError):
    """Bad command-line input found before the simulation starts."""



def parse_overrides(items: list[str] | None) -> dict:
    """``["key=value", ...]`` -> dict; values are read as TOML (``0.8``, ``true``, ``"hertz"``).

    A value that is not valid TOML is kept as the raw string, so
    ``--set normal_model=hertz`` works without quotes.
    """
    out: dict = {}
    for item in items or []:
        key, sep, raw = item.partition("=")
        key, raw = key.strip(), raw.strip()
        if not sep or not key:
            raise InputError(f"--set {item!r} is invalid: must be KEY=VALUE, e.g. flat_ratio=0.81")
        try:
            value = tomllib.loads(f"v = {raw}")["v"]
        except tomllib.TOMLDecodeError:
            value = raw
        out[key] = value
    return out


def check_output(option: str, path, suffixes: tuple[str, ...] | None = None) -> Path:
    """``path`` as a Path if a file can be written there, else ValueError naming ``option``:
    the suffix is one of ``suffixes`` (case-insensitive; None: any), the path is not a
    directory, its parent directory exists, and the file (if it exists) or the directory
    (if not) is writable -- tried, not guessed from permission bits.  Nothing is left
    behind: an existing file is opened for appending and closed unchanged, a new one is
    created and removed."""
    p = Path(path)
    if suffixes is not None and p.suffix.lower() not in suffixes:
        invalid(option, str(path), "a file name ending in " + ", ".join(suffixes))
    if p.is_dir() or str(path).endswith(os.sep):
        invalid(option, str(path), "a file, not a directory")
    parent = p.parent
    if not parent.is_dir():
        invalid(option, str(path), f"a file in an existing directory ({parent} "
                f"{'is not a directory' if parent.exists() else 'does not exist'})")
    try:
        if p.exists():
            with open(p, "ab"):
                pass
        else:
            os.close(os.open(p, os.O_WRONLY | os.O_CREAT | os.O_EXCL, 0o644))
            os.unlink(p)
    except OSError as exc:
        invalid(option, str(path), f"a writable file ({exc.strerror or exc})")
    return p


def write_outputs(writers) -> int:
    """Run each (what, write) after the result was printed; an error line per failure."""
    code = EXIT_OK
    for what, write in writers:
        try:
            write()
        except Exception as exc:             # noqa: BLE001 -- the result is printed already
            print(f"error: could not write {what}: {type(exc).__name__}: {exc} "
                  "(the result above is complete)",
                  file=sys.stderr)
            code = EXIT_OUTPUT
    return code
