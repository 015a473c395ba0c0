"""``fuzzyrled.fit``: fit a ruleset's numbers to input/output data, and write what came out.

:func:`fit` takes the hybrid rule of ANFIS (:mod:`fuzzyrled.fitting.anfis`) when the ruleset
qualifies (a Takagi–Sugeno ruleset of bell or gaussian terms) and a derivative-free optimiser
(:mod:`fuzzyrled.fitting.search`) over every term position and width otherwise (Mamdani,
piecewise-linear terms). Every reported error is computed by the library's own engine on the
fitted ruleset (``fuzzyrled.compile(result.ruleset)``), not by the fitting code's model.
"""

from __future__ import annotations

import json
import os
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any, Literal

import numpy as np

from fuzzyrled.fitting.data import Dataset, holdout, k_folds
from fuzzyrled.model import Ruleset
from fuzzyrled.types import FloatArray, IntArray

if TYPE_CHECKING:  # the hybrid rule's module (and scipy) loads only when a fit runs
    from fuzzyrled.fitting.anfis import PremiseStep

__all__ = ["FitResult", "fit", "predict", "write_fit"]

Method = Literal["auto", "hybrid", "cmaes", "de"]


@dataclass(frozen=True)
class FitResult:
    """What :func:`fit` found.

    Attributes
    ----------
    ruleset : Ruleset
        The fitted ruleset (validated).
    method : str
        ``"hybrid"`` (ANFIS), ``"cmaes"`` or ``"de"``.
    train_rmse, check_rmse : float
        RMSE of the fitted ruleset (by the engine) on the training and checking rows
        (``check_rmse`` is NaN without checking rows; with k folds, both are fold means).
    curve_train, curve_check : list of float
        RMSE per epoch (hybrid) or per generation's best (derivative-free).
    target, predicted : ndarray, shape (N,)
        Every row's target and the fitted ruleset's output.
    check_rows : ndarray of int
        Rows that checked (for the plot).
    folds : list of dict
        With k folds: each fold's ``train_rmse`` and ``check_rmse``.
    seconds : float
        Wall time of the fit.
    premise_step : str or None
        The hybrid rule's premise step, ``"lm"`` or ``"gd"``; None for the derivative-free
        methods.
    """

    ruleset: Ruleset
    method: str
    train_rmse: float
    check_rmse: float
    curve_train: list[float]
    curve_check: list[float]
    target: FloatArray
    predicted: FloatArray
    check_rows: IntArray
    folds: list[dict[str, float]] = field(default_factory=list)
    seconds: float = 0.0
    premise_step: str | None = None

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready summary (no arrays but the curves)."""
        return {
            "ruleset": self.ruleset.name, "method": self.method,
            "train_rmse": self.train_rmse, "check_rmse": _json_number(self.check_rmse),
            "epochs": len(self.curve_train) - 1, "curve_train": self.curve_train,
            "curve_check": [_json_number(v) for v in self.curve_check],
            "rows": len(self.target), "check_rows": len(self.check_rows), "folds": self.folds,
            "seconds": self.seconds, "premise_step": self.premise_step,
        }


def _json_number(v: float) -> float | None:
    return None if not np.isfinite(v) else float(v)


def predict(ruleset: Ruleset, data: Dataset) -> FloatArray:
    """The ruleset's single output at every row of ``data``, by the compiled engine."""
    from fuzzyrled.engine import compile as compile_ruleset

    (out,) = ruleset.outputs
    ctl = compile_ruleset(ruleset)
    values: FloatArray = ctl({name: data.columns[name] for name in ruleset.inputs})[out]
    return values


def fit(
    ruleset: Ruleset,
    data: Dataset,
    *,
    holdout_fraction: float = 0.0,
    folds: int | None = None,
    method: Method = "auto",
    epochs: int = 200,
    premise_step: PremiseStep = "lm",
    step_size: float = 0.01,
    generations: int = 100,
    seed: int = 0,
) -> FitResult:
    """Fit ``ruleset`` to ``data`` (columns named like its inputs and its one output).

    Parameters
    ----------
    ruleset : Ruleset
        The start: its structure stays, its numbers change.
    data : Dataset
    holdout_fraction : float
        The last fraction of the rows checks (0: every row trains).
    folds : int, optional
        K contiguous folds instead of a holdout: each fold checks a fit on the others; the
        returned ruleset is then fitted on every row.
    method : {"auto", "hybrid", "cmaes", "de"}
        ``auto``: the hybrid rule when the ruleset qualifies, else CMA-ES.
    epochs : int
        Hybrid-rule epochs.
    premise_step : {"lm", "gd"}
        The hybrid rule's premise step: Levenberg–Marquardt, or Jang's gradient descent with
        his step-length heuristic (see :func:`fuzzyrled.fitting.anfis.hybrid_fit`).
    step_size : float
        Initial step length of ``gd`` (MATLAB ``anfis``'s default 0.01).
    generations : int
        Derivative-free generations.
    seed : int
        Seed of the derivative-free optimisers (the hybrid rule draws nothing).

    Returns
    -------
    FitResult

    Examples
    --------
    >>> from fuzzyrled.fitting.series import sinc_dataset
    >>> from fuzzyrled.fitting.genfis import grid_partition
    >>> data = sinc_dataset()
    >>> result = fit(grid_partition(data, terms=9), data, epochs=100)
    >>> result.method, result.train_rmse < 1e-3
    ('hybrid', True)
    """
    import time

    from threadpoolctl import threadpool_limits

    started = time.perf_counter()
    if premise_step not in ("lm", "gd"):
        raise ValueError(f"premise step: expected 'lm' or 'gd', got {premise_step!r}")
    if not (np.isfinite(step_size) and step_size > 0):
        raise ValueError(f"step size: expected a number > 0, got {step_size!r}")
    hybrid = _HybridOptions(epochs, premise_step, step_size)
    if len(ruleset.outputs) != 1:
        raise ValueError(f"expected a ruleset with one output, got {list(ruleset.outputs)}")
    (out,) = ruleset.outputs
    y = data.matrix((*ruleset.inputs, out))[:, -1]  # every missing column named at once
    with threadpool_limits(1):  # small matrices: one BLAS thread is faster, and far steadier
        if folds is not None:
            fold_records = []
            for train, check in k_folds(data.rows, folds):
                part = _fit_rows(ruleset, data, train, method, hybrid, generations, seed)
                p = predict(part[0], data)
                fold_records.append(
                    {"train_rmse": _rmse(p[train] - y[train]),
                     "check_rmse": _rmse(p[check] - y[check])}
                )
            rows = np.arange(data.rows)
            fitted, used, ct, cc = _fit_rows(
                ruleset, data, rows, method, hybrid, generations, seed
            )
            p = predict(fitted, data)
            return FitResult(
                fitted, used, float(np.mean([f["train_rmse"] for f in fold_records])),
                float(np.mean([f["check_rmse"] for f in fold_records])), ct, cc, y, p,
                np.array([], dtype=np.intp), fold_records, time.perf_counter() - started,
                _premise(used, hybrid),
            )
        train, check = holdout(data.rows, holdout_fraction)
        fitted, used, ct, cc = _fit_rows(
            ruleset, data, train, method, hybrid, generations, seed, check
        )
        p = predict(fitted, data)
    check_rmse = _rmse(p[check] - y[check]) if len(check) else float("nan")
    return FitResult(
        fitted, used, _rmse(p[train] - y[train]), check_rmse, ct, cc, y, p, check,
        seconds=time.perf_counter() - started, premise_step=_premise(used, hybrid),
    )


def _premise(method: str, options: _HybridOptions) -> str | None:
    return options.premise_step if method == "hybrid" else None


@dataclass(frozen=True)
class _HybridOptions:
    epochs: int
    premise_step: PremiseStep
    step_size: float


def _fit_rows(
    ruleset: Ruleset, data: Dataset, train: IntArray, method: Method, hybrid: _HybridOptions,
    generations: int, seed: int, check: IntArray | None = None,
) -> tuple[Ruleset, str, list[float], list[float]]:
    from fuzzyrled.fitting.anfis import anfis_issue

    issue = anfis_issue(ruleset)
    if method == "hybrid" and issue is not None:
        raise ValueError(f"--method hybrid: {issue}")
    if method in ("auto", "hybrid") and issue is None:
        return _hybrid(ruleset, data, train, hybrid, check)
    chosen: Literal["cmaes", "de"] = "de" if method == "de" else "cmaes"
    return _derivative_free(ruleset, data, train, chosen, generations, seed, check)


def _hybrid(
    ruleset: Ruleset, data: Dataset, train: IntArray, options: _HybridOptions,
    check: IntArray | None,
) -> tuple[Ruleset, str, list[float], list[float]]:
    from fuzzyrled.fitting.anfis import AnfisModel, hybrid_fit

    model = AnfisModel.of(ruleset)
    x = _clamped(ruleset, data.matrix(model.inputs))
    (out,) = ruleset.outputs
    y = data.matrix((out,))[:, 0]
    curve_check: list[float] = []

    def on_epoch(epoch: int, theta: FloatArray, c: FloatArray) -> None:
        if check is not None and len(check):
            curve_check.append(_rmse(model.predict(x[check], theta, c) - y[check]))

    trace = hybrid_fit(
        model, x[train], y[train], epochs=options.epochs, premise_step=options.premise_step,
        step_size=options.step_size, on_epoch=on_epoch,
    )
    return model.ruleset_with(trace.theta, trace.c), "hybrid", trace.train_rmse, curve_check


def _derivative_free(
    ruleset: Ruleset, data: Dataset, train: IntArray, method: Literal["cmaes", "de"],
    generations: int, seed: int, check: IntArray | None,
) -> tuple[Ruleset, str, list[float], list[float]]:
    from fuzzyrled.fitting.params import parameterise
    from fuzzyrled.fitting.search import SearchTrace, minimise

    specs = [f"inputs.{n}.terms" for n, v in ruleset.inputs.items() if v.terms]
    specs += [f"outputs.{n}.terms" for n in ruleset.outputs]
    params = parameterise(ruleset, specs)
    train_data, check_data = data.take(train), data.take(check if check is not None else train)
    (out,) = ruleset.outputs
    y_train, y_check = train_data.columns[out], check_data.columns[out]

    def evaluate(zs: FloatArray) -> FloatArray:
        return np.array([_rmse(predict(params.ruleset(z), train_data) - y_train) for z in zs])

    curve_train: list[float] = []
    curve_check: list[float] = []

    def on_generation(trace: SearchTrace) -> None:
        curve_train.append(trace.best_value)
        if check is not None and len(check):
            best = params.ruleset(trace.best_z)
            curve_check.append(_rmse(predict(best, check_data) - y_check))

    trace = minimise(
        evaluate, params.start, method=method, seed=seed, generations=generations,
        on_generation=on_generation,
    )
    return params.ruleset(trace.best_z), method, curve_train, curve_check


def _clamped(ruleset: Ruleset, x: FloatArray) -> FloatArray:
    """Inputs as the engine sees them: clamped to the ranges of ``out_of_range: clamp`` inputs."""
    out = x.copy()
    for i, var in enumerate(ruleset.inputs.values()):
        if var.out_of_range == "clamp":
            out[:, i] = np.clip(out[:, i], *var.range)
    return out


def _rmse(residual: FloatArray) -> float:
    return float(np.sqrt(np.mean(np.square(residual))))


def write_fit(result: FitResult, out: str | os.PathLike[str]) -> list[Path]:
    """Write ``ruleset.yaml``, ``report.json``, ``predicted.png`` and ``error.png`` into ``out``.

    Returns
    -------
    list of Path
        The files written.
    """
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from fuzzyrled.fitting.plots import plot_error_curve, plot_predicted
    from fuzzyrled.io.yaml import dumps

    folder = Path(out)
    folder.mkdir(parents=True, exist_ok=True)
    files = [folder / "ruleset.yaml", folder / "report.json"]
    files[0].write_text(dumps(result.ruleset), encoding="utf-8")
    files[1].write_text(json.dumps(result.to_dict(), indent=2) + "\n", encoding="utf-8")
    for name, draw in (("predicted.png", plot_predicted), ("error.png", plot_error_curve)):
        fig, ax = plt.subplots(figsize=(7, 4.2), layout="constrained")
        draw(result, ax=ax)
        fig.savefig(folder / name, dpi=110)
        plt.close(fig)
        files.append(folder / name)
    return files
