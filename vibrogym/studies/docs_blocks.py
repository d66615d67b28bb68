"""Regenerated blocks inside hand-written Markdown docs.

Benchmarks write their tables between ``<!-- tag:begin -->`` and ``<!-- tag:end -->``
markers, so a rerun refreshes the numbers and leaves the prose around them alone.
"""
from __future__ import annotations

from pathlib import Path

__all__ = ["replace_block"]


def replace_block(md_path, tag: str, text: str) -> None:
    """Replace the text between the ``tag`` markers of ``md_path`` (append the block if the
    file or the markers do not exist yet)."""
    md_path = Path(md_path)
    begin, end = f"<!-- {tag}:begin -->", f"<!-- {tag}:end -->"
    old = md_path.read_text() if md_path.exists() else ""
    block = f"{begin}\n{text}\n{end}"
    if begin in old and end in old:
        new = old[:old.index(begin)] + block + old[old.index(end) + len(end):]
    else:
        new = old + ("\n" if old else "") + block + "\n"
    md_path.write_text(new)
