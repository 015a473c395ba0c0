"""The output folder of a sweep: its plan, a file per finished chunk, and resuming from them.

``OUT/plan.json`` holds the plan (:meth:`~plant.sweep.plan.SweepPlan.to_json`), and every
finished chunk is written at once to ``OUT/chunks/chunk_XXXX.json``. :func:`prepare_output`
refuses a folder that holds another sweep (or, without ``resume``, any sweep) and, with
``resume``, returns the chunks already complete, so that only the others run again.

A chunk is resumed only when it is this plan's chunk, whole and unchanged: its record names the
plan's fingerprint and its own index, its rows are those of its samples (indices, chunk, drawn
values) with a known status, and the SHA-256 of its rows (:func:`plant.sweep.run.rows_digest`)
is the one written with them. Any other chunk file (copied from another chunk, edited, cut
short) is run again, with a note saying why (:attr:`Prepared.notes`).
"""

from __future__ import annotations

import json
import math
from pathlib import Path
from typing import Any, NamedTuple

from fuzzyrled.types import FloatArray
from plant.sweep.errors import SweepError
from plant.sweep.plan import SweepPlan
from plant.sweep.run import STATUSES, rows_digest

__all__ = ["Prepared", "atomic_write", "chunk_path", "prepare_output"]


class Prepared(NamedTuple):
    """The chunks found complete in an output folder, and why others are run again."""

    records: dict[int, dict[str, Any]]
    notes: list[str]


def atomic_write(path: Path, text: str) -> None:
    """Write ``text`` to ``path`` through a temporary file renamed over it (never half a file)."""
    from fuzzyrled.io.atomic import write_text

    write_text(path, text)


def chunk_path(out: Path, chunk: int) -> Path:
    """Where chunk ``chunk`` of the sweep in ``out`` is written."""
    return out / "chunks" / f"chunk_{chunk:04d}.json"


def prepare_output(plan: SweepPlan, out: Path, resume: bool) -> Prepared:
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
    Prepared
        Chunk index -> its record, for the chunks complete in ``out`` (none without ``resume``),
        and a note per chunk file found but not trusted.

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
    return _finished_chunks(plan, out) if resume else Prepared({}, [])


def _check_same_sweep(plan: SweepPlan, plan_file: Path, resume: bool) -> None:
    """Refuse the folder of ``plan_file`` unless it holds ``plan`` and ``resume`` is asked."""
    out = plan_file.parent
    try:
        old = SweepPlan.from_json(plan_file.read_text(encoding="utf-8"))
        old_fingerprint = old.fingerprint()
    except (ValueError, OSError) as exc:  # SweepError, a NaN, an undecodable byte, a folder
        raise SweepError(f"{plan_file}: not a readable sweep plan ({exc})") from None
    if not resume:
        raise SweepError(
            f"{out} already holds a sweep; pass --resume to continue it, or choose another "
            "--out"
        )
    if old_fingerprint != plan.fingerprint():

        a, b = json.loads(old.to_json()), json.loads(plan.to_json())
        a["source"] = b["source"] = None
        raise SweepError(
            f"{out} holds a different sweep (it differs in {', '.join(_differences(a, b))}); "
            "resume with the same scenario, options and seed, or choose another --out"
        )


def _finished_chunks(plan: SweepPlan, out: Path) -> Prepared:
    """The trusted chunk files of ``plan`` in ``out``; missing or doubtful ones run again."""
    wanted = plan.fingerprint()
    values, columns = plan.values(), plan.columns()
    done: dict[int, dict[str, Any]] = {}
    notes: list[str] = []
    for chunk in range(plan.chunks):
        path = chunk_path(out, chunk)
        if not path.exists():
            continue
        try:
            record = json.loads(path.read_text(encoding="utf-8"))
        except (OSError, ValueError) as exc:
            problem: str | None = f"unreadable ({exc})"
        else:
            problem = chunk_problem(record, plan, chunk, wanted, values, columns)
        if problem is None:
            done[chunk] = record
        else:
            notes.append(f"{path}: {problem}; running chunk {chunk} again")
    return Prepared(done, notes)


def chunk_problem(
    record: Any,
    plan: SweepPlan,
    chunk: int,
    fingerprint: str,
    values: FloatArray,
    columns: list[str],
) -> str | None:
    """Why ``record`` is not chunk ``chunk`` of ``plan`` as it was written (None: it is)."""
    if not isinstance(record, dict):
        return f"expected a chunk record (a JSON object), got {type(record).__name__}"
    if record.get("fingerprint") != fingerprint:
        return "written for another plan (its fingerprint differs)"
    if record.get("chunk") != chunk:
        return f"holds chunk {record.get('chunk')!r}, not chunk {chunk}"
    rows = record.get("rows")
    indices = plan.chunk_range(chunk)
    if not isinstance(rows, list) or len(rows) != len(indices):
        return f"expected {len(indices)} rows"
    wall = record.get("wall_time_s")
    if not (isinstance(wall, int | float) and math.isfinite(wall) and wall >= 0):
        return f"wall_time_s: expected a time >= 0, got {wall!r}"
    try:
        digest = rows_digest(rows)
    except ValueError as exc:  # a NaN or an infinity
        return f"its rows hold a number JSON cannot carry ({exc})"
    if digest != record.get("rows_sha256"):
        return "its rows do not match their checksum (rows_sha256): edited or cut"
    for row, i in zip(rows, indices, strict=True):
        problem = _row_problem(row, i, chunk, values[i], columns)
        if problem is not None:
            return f"row of sample {i}: {problem}"
    return None


def _row_problem(
    row: Any, index: int, chunk: int, drawn: FloatArray, columns: list[str]
) -> str | None:
    """Why ``row`` is not a row of sample ``index`` in chunk ``chunk`` (None: it is)."""
    if not isinstance(row, dict):
        return "expected a JSON object"
    if row.get("index") != index or row.get("chunk") != chunk:
        return f"names sample {row.get('index')!r} of chunk {row.get('chunk')!r}"
    for name, value in zip(columns, drawn.tolist(), strict=True):
        if row.get(name) != value:
            return f"{name}: expected the drawn {value!r}, got {row.get(name)!r}"
    if row.get("status") not in STATUSES:
        return f"status: expected one of {', '.join(STATUSES)}, got {row.get('status')!r}"
    if not isinstance(row.get("success"), bool):
        return f"success: expected true or false, got {row.get('success')!r}"
    return None


def _differences(a: Any, b: Any, path: str = "") -> list[str]:
    """Dotted paths at which two JSON-like trees differ."""
    if isinstance(a, dict) and isinstance(b, dict):
        out: list[str] = []
        for key in sorted(set(a) | set(b), key=str):
            out += _differences(a.get(key), b.get(key), f"{path}.{key}" if path else str(key))
        return out
    return [] if a == b else [path or "<root>"]
