"""Where the commands may write: never over a file the user did not hand over (``--force``).

A command that writes files names them before it runs and passes them to :func:`refuse_existing`:
an existing one is refused (exit code 2, naming it) unless ``--force`` is given. The writes
themselves are atomic (:mod:`fuzzyrled.io.atomic`). Default run folders under ``runs/`` get a
name made of the scenario's name that cannot leave ``runs/`` (:func:`run_folder`).
"""

from __future__ import annotations

import os
import re
import time
from collections.abc import Iterable
from pathlib import Path
from typing import Annotated

import typer

from cli._common import EXIT_USAGE, fail

__all__ = ["Force", "refuse_existing", "run_folder", "safe_name"]

RUNS = Path("runs")
"""The folder under which runs and sweeps get their default folders."""

Force = Annotated[
    bool, typer.Option("--force", "-f", help="Replace output files that already exist.")
]


def safe_name(name: str, fallback: str = "run") -> str:
    """``name`` as one folder name: only letters, digits, ``_ . -``, no leading dot.

    >>> safe_name("../../ESCAPED"), safe_name("/etc/x"), safe_name("paper_case1")
    ('ESCAPED', 'etc_x', 'paper_case1')
    """
    text = re.sub(r"[^A-Za-z0-9_.-]+", "_", name).lstrip("._")[:80]
    return text or fallback


def run_folder(*parts: str) -> Path:
    """A new folder ``runs/<parts>-<stamp>`` (``-2``, ``-3``, ... when taken), inside ``runs/``."""
    stamp = time.strftime("%Y%m%d-%H%M%S")
    base = "-".join(safe_name(p) for p in parts)
    candidate = RUNS / f"{base}-{stamp}"
    suffix = 1
    while os.path.lexists(candidate):
        suffix += 1
        candidate = RUNS / f"{base}-{stamp}-{suffix}"
    if candidate.resolve().parent != RUNS.resolve():  # cannot happen with a safe name
        fail(f"run folder {candidate}: outside {RUNS}/", EXIT_USAGE)
    return candidate


def refuse_existing(paths: Iterable[Path], force: bool) -> None:
    """Exit with a usage error naming the first of ``paths`` that exists, unless ``force``."""
    if force:
        return
    existing = [p for p in paths if os.path.lexists(p)]
    if existing:
        more = f" (and {len(existing) - 1} more)" if len(existing) > 1 else ""
        fail(
            f"{existing[0]}: exists{more}; not replaced (pass --force to replace it)",
            EXIT_USAGE,
        )
