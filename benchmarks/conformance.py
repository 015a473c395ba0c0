"""Conformance with fuzzylite: our FLL importer and engine on pyfuzzylite's 61 example engines.

Every example engine ``fuzzylite/examples/**/*.fll`` of the installed pyfuzzylite 8.0.6 wheel is
read by :func:`fuzzyrled.io.fll.load`, compiled, and evaluated on the input columns of the
``.fld`` next to it (rows as a time sequence, as fuzzylite evaluates a batch); the outputs are
compared with the ``.fld`` outputs. Tolerances: 1e-9 for engines whose outputs all use weighted
defuzzifiers, 1e-3 when an output uses an integral one (fuzzylite's own benchmark tolerance).

The ``.fld`` files print every number to 9 decimals, inputs included, while fuzzylite computed
the outputs at the exact inputs: an evenly spaced grid over each input's range (``linspace``). On
steep engines (``invkine2``, ``cubic_approximator``, ``tank2``) the input rounding alone moves the
outputs by up to 2e-7, so an input column that is the 9-decimal rounding of such a grid is
replaced by the grid itself before evaluation (:func:`exact_inputs`; checked: every printed value
within half a unit of the 9th decimal of the grid). The remaining error is the outputs' own
printing, below 5e-10. As a second, independent oracle the table shows pyfuzzylite's evaluation
of the same ``.fll`` on the same inputs.

Run ``python benchmarks/conformance.py`` (all rows; ``--rows N`` to subsample): prints a table
(engine, rows, max abs error vs .fld, pyfuzzylite's error, ours vs pyfuzzylite, status) and writes
``benchmarks/results/conformance.json``. The files are read from the installed wheel, never copied.
"""

from __future__ import annotations

import argparse
import importlib.util
import json
import sys
import warnings
from dataclasses import asdict, dataclass
from pathlib import Path

import numpy as np

WEIGHTED_TOL = 1e-9
INTEGRAL_TOL = 1e-3


def examples_root() -> Path:
    """The ``examples`` folder of the installed pyfuzzylite wheel."""
    spec = importlib.util.find_spec("fuzzylite")
    if spec is None or spec.origin is None:
        raise RuntimeError("pyfuzzylite is not installed (pip install --no-deps pyfuzzylite)")
    return Path(spec.origin).parent / "examples"


def example_files() -> list[Path]:
    """Every example engine, sorted."""
    return sorted(examples_root().rglob("*.fll"))


@dataclass(frozen=True)
class Result:
    """One engine's conformance numbers."""

    engine: str
    rows: int
    kind: str  # "weighted" or "integral"
    tolerance: float
    error: float  # ours vs .fld
    fuzzylite_error: float  # pyfuzzylite vs .fld (nan when not run)
    oracle_error: float  # ours vs pyfuzzylite (nan when not run)
    status: str  # "pass", "fail", "error"
    reason: str = ""


def _rows(n: int, limit: int | None) -> np.ndarray:
    """Deterministic subsample: evenly spaced rows, always the first and the last."""
    if limit is None or n <= limit:
        return np.arange(n)
    return np.unique(np.linspace(0, n - 1, limit).round().astype(int))


HALF_UNIT = 0.5e-9 * (1 + 1e-6)
"""Half a unit of the 9th decimal: the largest rounding error of an FLD number."""


def exact_inputs(values: np.ndarray) -> np.ndarray:
    """Input columns with the 9-decimal rounding of an evenly spaced grid undone.

    Parameters
    ----------
    values : ndarray, shape (N, K)
        Input columns as an FLD file prints them.

    Returns
    -------
    ndarray, shape (N, K)
        Each column that is a rounded ``linspace(lo, hi, n)`` (over its ``n`` distinct values)
        replaced by that grid; other columns unchanged.
    """
    out = values.copy()
    for j in range(values.shape[1]):
        column = values[:, j]
        distinct = np.unique(column)
        if len(distinct) < 2 or not np.all(np.isfinite(distinct)):
            continue
        grid = np.linspace(distinct[0], distinct[-1], len(distinct))
        if np.max(np.abs(grid - distinct)) <= HALF_UNIT:
            out[:, j] = grid[np.searchsorted(distinct, column)]
    return out


def _fuzzylite_outputs(path: Path, inputs: np.ndarray) -> np.ndarray:
    import fuzzylite as fl

    engine = fl.FllImporter().from_file(path)
    engine.input_values = inputs
    with np.errstate(all="ignore"), warnings.catch_warnings():
        warnings.simplefilter("ignore")
        engine.process()
    return np.asarray(engine.output_values, dtype=float).reshape(len(inputs), -1)


def _max_error(expected: np.ndarray, actual: np.ndarray) -> float:
    same = (expected == actual) | (np.isnan(expected) & np.isnan(actual))
    with np.errstate(invalid="ignore"):
        diff = np.where(same, 0.0, np.abs(expected - actual))
    return float(np.where(np.isnan(diff), np.inf, diff).max()) if diff.size else 0.0


def run_one(path: Path, *, max_rows: int | None = None, oracle: bool = True) -> Result:
    """Conformance of one example engine."""
    import fuzzyrled
    from fuzzyrled.io import fld, fll

    name = str(path.relative_to(examples_root()).with_suffix(""))
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", fll.ConversionWarning)
            ruleset = fll.load(path)
        ctl = fuzzyrled.compile(ruleset)
        data = fld.load(path.with_suffix(".fld"))
    except Exception as exc:  # noqa: BLE001 - reported in the table
        return Result(name, 0, "?", 0.0, np.inf, np.nan, np.nan, "error", str(exc)[:300])
    weighted = all(ruleset.output_defuzzifier(o).is_weighted for o in ruleset.outputs)
    kind, tol = ("weighted", WEIGHTED_TOL) if weighted else ("integral", INTEGRAL_TOL)
    rows = _rows(len(data.values), max_rows)
    sample = fld.Dataset(data.names, data.values[rows])
    # fuzzylite's lock-previous reads the row before: keep consecutive pairs when subsampling
    if len(rows) < len(data.values):
        prev = np.maximum(rows - 1, 0)
        both = np.unique(np.concatenate([prev, rows]))
        sample = fld.Dataset(data.names, data.values[both])
        rows = both
    n_in = len(ctl.inputs)
    columns = [sample.names.index(i) for i in ctl.inputs]
    exact = exact_inputs(sample.values[:, columns])
    sample = fld.Dataset(sample.names, sample.values.copy())
    sample.values[:, columns] = exact[:, :n_in]
    ours = fld.evaluate(ctl, sample)
    outputs = ctl.outputs
    expected = np.stack([sample.column(o) for o in outputs], axis=-1)
    actual = np.stack([ours.column(o) for o in outputs], axis=-1)
    error = _max_error(expected, actual)
    fl_error = oracle_error = np.nan
    if oracle:
        theirs = _fuzzylite_outputs(path, np.stack([sample.column(i) for i in ctl.inputs], -1))
        fl_error = _max_error(expected, theirs)
        oracle_error = _max_error(theirs, actual)
    status = "pass" if error <= tol else "fail"
    reason = "" if status == "pass" else f"max abs error {error:.3e} above {tol:g}"
    return Result(name, len(rows), kind, tol, error, fl_error, oracle_error, status, reason)


def run_all(*, max_rows: int | None = None, oracle: bool = True) -> list[Result]:
    """Conformance of every example engine."""
    return [run_one(p, max_rows=max_rows, oracle=oracle) for p in example_files()]


def _table(results: list[Result]) -> str:
    head = f"{'engine':<44} {'rows':>5} {'kind':<8} {'vs .fld':>9} {'fl vs .fld':>10} "
    head += f"{'vs fl':>9}  status"
    lines = [head, "-" * len(head)]
    for r in results:
        lines.append(
            f"{r.engine:<44} {r.rows:>5} {r.kind:<8} {r.error:>9.2e} {r.fuzzylite_error:>10.2e} "
            f"{r.oracle_error:>9.2e}  {r.status}"
        )
    passed = sum(r.status == "pass" for r in results)
    lines.append(f"{len(results)} engines: {passed} pass, {len(results) - passed} fail")
    return "\n".join(lines)


def _json(value: object) -> object:
    """JSON has no infinities or NaN: write them as null."""
    return None if isinstance(value, float) and not np.isfinite(value) else value


def main(argv: list[str] | None = None) -> int:
    """Print the conformance table and write ``benchmarks/results/conformance.json``."""
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--rows", type=int, default=None, help="subsample to N rows per engine")
    parser.add_argument("--no-oracle", action="store_true", help="skip pyfuzzylite's evaluation")
    args = parser.parse_args(argv)
    results = run_all(max_rows=args.rows, oracle=not args.no_oracle)
    print(_table(results))
    out = Path(__file__).parent / "results" / "conformance.json"
    out.parent.mkdir(parents=True, exist_ok=True)
    payload = [{k: _json(v) for k, v in asdict(r).items()} for r in results]
    out.write_text(json.dumps(payload, indent=2) + "\n", encoding="utf-8")
    failed = [r for r in results if r.status in ("fail", "error")]
    return 1 if failed else 0


if __name__ == "__main__":
    sys.exit(main())
