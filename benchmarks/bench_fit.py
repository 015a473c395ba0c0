"""The fitting benchmarks of the ANFIS literature: Mackey–Glass prediction and sin(x)/x.

Usage::

    python benchmarks/bench_fit.py [--epochs N] [--out FILE.json]

- **Mackey–Glass** (Jang 1993): the series of :func:`fuzzyrled.fitting.series.mackey_glass`
  (τ = 17, x(0) = 1.2, x(t) = 0 for t < 0, 4th-order Runge–Kutta, step 0.1); inputs x(t-18),
  x(t-12), x(t-6), x(t), output x(t+6), t = 118 .. 1117; the first 500 rows train, the last 500
  check (never used to choose anything: the returned ruleset is the last epoch's). The start is
  MATLAB ``genfis1``'s grid partition of the training rows: 2 bells per input (16 first-order
  rules, 104 parameters). Fitted by the hybrid rule with Levenberg–Marquardt premise steps
  (100 and 500 epochs), with Jang's gradient descent (500 epochs, initial step 0.01), and on
  the series integrated with step 0.01 (the same solution to ~3e-6).
- **sin(x)/x** on [-10, 10] (201 points, all training): 9 bells, first order.

Every RMSE is that of the fitted ruleset written to YAML, read back and evaluated by the
engine. Goals (issue 16): Mackey–Glass checking RMSE <= ~1.5e-3 in under 10 s; sin(x)/x RMSE
<= 1e-3. Prints the numbers and writes ``benchmarks/results/fit.json``.
"""

from __future__ import annotations

import argparse
import json
import platform
import time
from pathlib import Path
from typing import Any

import numpy as np

import fuzzyrled
from fuzzyrled.fitting.anfis import PremiseStep
from fuzzyrled.fitting.api import fit, predict
from fuzzyrled.fitting.data import Dataset
from fuzzyrled.fitting.data import holdout as holdout_rows
from fuzzyrled.fitting.genfis import grid_partition
from fuzzyrled.fitting.series import mackey_glass, sinc_dataset

HERE = Path(__file__).resolve().parent


def _mackey_glass(step: float) -> Dataset:
    x = mackey_glass(1200.0, step=step)
    t = np.arange(118, 1118)
    cols = {"x_18": x[t - 18], "x_12": x[t - 12], "x_6": x[t - 6], "x_0": x[t], "x_p6": x[t + 6]}
    return Dataset(cols, f"mackey_glass(step={step})")


def _reloaded_rmse(ruleset: fuzzyrled.Ruleset, data: Dataset, rows: slice) -> float:
    """RMSE of the ruleset after a round trip through YAML, by the engine."""
    back = fuzzyrled.loads(fuzzyrled.dumps(ruleset))
    (out,) = back.outputs
    err = predict(back, data)[rows] - data.columns[out][rows]
    return float(np.sqrt(np.mean(err * err)))


def _case(
    name: str, data: Dataset, terms: int, holdout: float, epochs: int,
    premise_step: PremiseStep = "lm",
) -> dict[str, Any]:
    started = time.perf_counter()
    train, _ = holdout_rows(data.rows, holdout)
    n_train = len(train)
    start = grid_partition(data.take(train), terms=terms)
    result = fit(start, data, holdout_fraction=holdout, epochs=epochs, premise_step=premise_step)
    seconds = time.perf_counter() - started
    record = {
        "case": name,
        "premise_step": premise_step,
        "rules": len(start.parsed_rules),
        "parameters": _parameters(start),
        "epochs": len(result.curve_train) - 1,
        "train_rmse": _reloaded_rmse(result.ruleset, data, slice(0, n_train)),
        "check_rmse": (
            _reloaded_rmse(result.ruleset, data, slice(n_train, None))
            if len(result.check_rows) else None
        ),
        "seconds": seconds,
    }
    print(
        f"{name:32s} {record['rules']:3d} rules {record['parameters']:4d} params "
        f"{record['epochs']:4d} epochs  train {record['train_rmse']:.3e}  "
        f"check {record['check_rmse'] or float('nan'):.3e}  {seconds:6.2f} s"
    )
    return record


def _parameters(rs: fuzzyrled.Ruleset) -> int:
    from fuzzyrled.fitting.anfis import AnfisModel

    m = AnfisModel.of(rs)
    return len(m.premise_vector()) + len(m.consequent_vector())


def main() -> None:
    """Run the benchmarks and write the JSON file."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--epochs", type=int, default=100)
    parser.add_argument("--out", type=Path, default=HERE / "results" / "fit.json")
    args = parser.parse_args()
    mg = _mackey_glass(0.1)
    cases = [
        _case("mackey_glass rk4 h=0.1", mg, 2, 0.5, args.epochs),
        _case("mackey_glass rk4 h=0.1, 500 ep", mg, 2, 0.5, 500),
        _case("mackey_glass h=0.1 gd, 500 ep", mg, 2, 0.5, 500, "gd"),
        _case("mackey_glass rk4 h=0.01", _mackey_glass(0.01), 2, 0.5, args.epochs),
        _case("sin(x)/x, 9 terms", sinc_dataset(), 9, 0.0, args.epochs),
    ]
    goals = {
        "mackey_glass_check_rmse_max": 1.5e-3,
        "mackey_glass_seconds_max": 10.0,
        "sinc_rmse_max": 1e-3,
    }
    met = {
        "mackey_glass_check_rmse": cases[0]["check_rmse"] <= goals["mackey_glass_check_rmse_max"],
        "mackey_glass_seconds": cases[0]["seconds"] < goals["mackey_glass_seconds_max"],
        "sinc_rmse": cases[-1]["train_rmse"] <= goals["sinc_rmse_max"],
    }
    print("goals met:", met)
    doc = {
        "benchmark": "bench_fit",
        "python": platform.python_version(),
        "machine": platform.machine(),
        "fuzzyrled": str(Path(fuzzyrled.__file__).parent),
        "epochs": args.epochs,
        "cases": cases,
        "goals": goals,
        "met": met,
    }
    args.out.parent.mkdir(parents=True, exist_ok=True)
    args.out.write_text(json.dumps(doc, indent=2) + "\n", encoding="utf-8")
    print(f"wrote {args.out}")


if __name__ == "__main__":
    main()
