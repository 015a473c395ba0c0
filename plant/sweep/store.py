"""The output folder of a sweep: its plan, a file per finished chunk, and resuming from them.

``OUT/plan.json`` holds the plan (:meth:`~plant.sweep.plan.SweepPlan.to_json`), and every
finished chunk is written at once to ``OUT/chunks/chunk_XXXX.json``. :func:`prepare_output`
refuses a folder that holds another sweep (or, without ``resume``, any sweep) and, with
``resume``, returns the chunks already complete, so that only the others run again.
"""

from __future__ import annotations

import json
import os
from pathlib import Path
from typing import Any

from plant.sweep.errors import SweepError
from plant.sweep.plan import SweepPlan

__all__ = ["atomic_write", "chunk_path", "prepare_output"]


def atomic_write(path: Path, text: str) -> None:
    """Write ``text`` to ``path`` through a temporary file renamed over it (never half a file)."""
    tmp = path.with_name(path.name + f".tmp{os.getpid()}")
    tmp.write_text(text, encoding="utf-8")
    os.replace(tmp, path)


def chunk_path(out: Path, chunk: int) -> Path:
    """Where chunk ``chunk`` of the sweep in ``out`` is written."""
    return out / "chunks" / f"chunk_{chunk:04d}.json"


def prepare_output(plan: SweepPlan, out: Path, resume: bool) -> dict[int, dict[str, Any]]:
    """Create ``out`` (or check it holds this sweep) and return the chunks already written.

    Parameters
    ----------
    plan : SweepPlan
    out : Path
        The output folder (created if missing).
    resume : bool
        Continue the sweep of the same plan in ``out``.

    Returns
    -------
    dict
        Chunk index -> its record, for the chunks complete in ``out`` (none without ``resume``).

    Raises
    ------
    SweepError
        ``out`` holds an unreadable plan, a sweep (without ``resume``) or another sweep.
    """
    plan_file = out / "plan.json"
    if plan_file.exists():
        _check_same_sweep(plan, plan_file, resume)
    (out / "chunks").mkdir(parents=True, exist_ok=True)
    atomic_write(plan_file, json.dumps(json.loads(plan.to_json()), indent=1) + "\n")
    return _finished_chunks(plan, out) if resume else {}


def _check_same_sweep(plan: SweepPlan, plan_file: Path, resume: bool) -> None:
    """Refuse the folder of ``plan_file`` unless it holds ``plan`` and ``resume`` is asked."""
    out = plan_file.parent
    try:
        old = SweepPlan.from_json(plan_file.read_text(encoding="utf-8"))
    except (ValueError, KeyError, TypeError) as exc:
        raise SweepError(f"{plan_file}: not a readable sweep plan ({exc})") from None
    if not resume:
        raise SweepError(
            f"{out} already holds a sweep; pass --resume to continue it, or choose another "
            "--out"
        )
    if old.fingerprint() != plan.fingerprint():

        a, b = json.loads(old.to_json()), json.loads(plan.to_json())
        a["source"] = b["source"] = None
        raise SweepError(
            f"{out} holds a different sweep (it differs in {', '.join(_differences(a, b))}); "
            "resume with the same scenario, options and seed, or choose another --out"
        )


def _finished_chunks(plan: SweepPlan, out: Path) -> dict[int, dict[str, Any]]:
    """The complete chunk files of ``plan`` in ``out``; missing or cut-short ones run again."""
    wanted = plan.fingerprint()
    done: dict[int, dict[str, Any]] = {}
    for chunk in range(plan.chunks):
        try:
            record = json.loads(chunk_path(out, chunk).read_text(encoding="utf-8"))
        except (OSError, ValueError):
            continue  # not written (or cut short): run it again
        if not isinstance(record, dict):
            continue
        rows = record.get("rows")
        complete = isinstance(rows, list) and len(rows) == len(plan.chunk_range(chunk))
        if complete and record.get("fingerprint") == wanted and record.get("chunk") == chunk:
            done[chunk] = record
    return done


def _differences(a: Any, b: Any, path: str = "") -> list[str]:
    """Dotted paths at which two JSON-like trees differ."""
    if isinstance(a, dict) and isinstance(b, dict):
        out: list[str] = []
        for key in sorted(set(a) | set(b), key=str):
            out += _differences(a.get(key), b.get(key), f"{path}.{key}" if path else str(key))
        return out
    return [] if a == b else [path or "<root>"]
