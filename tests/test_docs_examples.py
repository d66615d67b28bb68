"""Docs that run: every example in README.md and docs/*.md marked runnable is executed.

Convention (for doc writers)
----------------------------
Put an HTML comment starting with ``runnable`` on the line right before a fenced block
whose info string is ``bash``/``sh``/``shell``/``console`` or ``python``/``py``:

    <!-- runnable -->
    ```bash
    vibrogym run --scene single --duration 0.1
    ```

runs the block as written.  A full-size example that would take too long gets a *budget
variant*: the comment lists literal substitutions, one ``OLD => NEW`` per line, applied to
the block before it runs; each ``OLD`` must occur in the block (so the variant follows the
docs when they change):

    <!-- runnable
    --duration 2 => --duration 0.1
    -->

Rules: a shell block runs with ``bash -euo pipefail`` in a fresh temp directory, in which
``vibrogym`` and ``python`` are this interpreter (``python -m vibrogym``) and lines starting
with ``pip `` are skipped (installs are never run); a Python block is written to a file
there and run as a script (so a Dask ``LocalCluster`` needs the ``__main__`` guard, as in
real use).  ``PYTHONPATH`` points at the repository.  Each block has a timeout
(``TIMEOUT``); the whole file stays under about a minute on the 2-core dev machine.
Unmarked blocks (long studies, fragments with ``...``) are not run.
"""
import os
import re
import subprocess
import sys
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parent.parent
DOCS = [REPO / "README.md", *sorted((REPO / "docs").glob("*.md"))]
SHELL, PYTHON = ("bash", "sh", "shell", "console"), ("python", "py")
TIMEOUT = 60          # s per block
MARK = re.compile(r"^(\s*)<!--\s*runnable\b(.*?)(-->)?\s*$")
FENCE = re.compile(r"^(\s*)(```+)\s*([\w+-]*)")


def find_examples(path: Path):
    """[(label, language, code, substitutions)] of the runnable blocks of one file."""
    lines = path.read_text().splitlines()
    out, i = [], 0
    while i < len(lines):
        m = MARK.match(lines[i])
        if not m:
            i += 1
            continue
        start, subs = i + 1, []
        body = m.group(2).strip()
        closed = m.group(3) is not None
        while not closed:                     # a comment over several lines
            i += 1
            text = lines[i].strip()
            closed = text.endswith("-->")
            body += "\n" + (text[:-3] if closed else text)
        for item in body.splitlines():
            if item.strip():
                old, sep, new = item.partition("=>")
                assert sep, f"{path.name}:{start}: runnable marker line {item!r} is not OLD => NEW"
                subs.append((old.strip(), new.strip()))
        i += 1
        fence = FENCE.match(lines[i]) if i < len(lines) else None
        assert fence, f"{path.name}:{start}: runnable marker not right before a code fence"
        indent, ticks, lang = fence.groups()
        assert lang in SHELL + PYTHON, f"{path.name}:{i + 1}: cannot run a {lang!r} block"
        code = []
        i += 1
        while not lines[i].strip().startswith(ticks):
            code.append(lines[i][len(indent):] if lines[i].startswith(indent) else lines[i])
            i += 1
        out.append((f"{path.relative_to(REPO)}:{start}", lang, "\n".join(code) + "\n", subs))
        i += 1
    return out


EXAMPLES = [ex for doc in DOCS for ex in find_examples(doc)]


def prepare(label, lang, code, subs):
    for old, new in subs:
        assert old in code, f"{label}: the budget substitution {old!r} no longer matches"
        code = code.replace(old, new)
    if lang in SHELL:
        kept = [ln for ln in code.splitlines() if not ln.lstrip().startswith("pip ")]
        py = sys.executable
        code = (f'vibrogym() {{ "{py}" -m vibrogym "$@"; }}\npython() {{ "{py}" "$@"; }}\n'
                + "\n".join(kept) + "\n")
    return code


def test_there_are_runnable_examples():
    assert len(EXAMPLES) >= 5
    langs = {lang for _l, lang, _c, _s in EXAMPLES}
    assert langs & set(SHELL) and langs & set(PYTHON)


@pytest.mark.parametrize("label, lang, code, subs", EXAMPLES, ids=[e[0] for e in EXAMPLES])
def test_example_runs(label, lang, code, subs, tmp_path):
    code = prepare(label, lang, code, subs)
    env = dict(os.environ, PYTHONPATH=str(REPO) + os.pathsep + os.environ.get("PYTHONPATH", ""),
               MPLBACKEND="Agg")
    if lang in SHELL:
        cmd = ["bash", "-euo", "pipefail", "-c", code]
    else:
        script = tmp_path / "example.py"
        script.write_text(code)
        cmd = [sys.executable, str(script)]
    proc = subprocess.run(cmd, cwd=tmp_path, env=env, capture_output=True, text=True,
                          timeout=TIMEOUT)
    assert proc.returncode == 0, f"{label} failed ({proc.returncode}):\n{code}\n" \
                                 f"--- stdout\n{proc.stdout[-2000:]}\n--- stderr\n{proc.stderr[-4000:]}"
