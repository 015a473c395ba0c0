"""A starting ruleset from data: the grid partition of MATLAB's ``genfis`` (``genfis1``).

Each input's range (the data's minimum to maximum) gets ``terms`` generalised bells (or
gaussians) with evenly spaced centres; neighbouring terms cross at 0.5 (bell width = half the
spacing, slope 2, as ``genfis1``); the output's range is the data's widened by
:data:`OUTPUT_MARGIN` on each side. One rule per combination of terms (``terms ** n_inputs`` of
them), each with its own output term: first-order linear (``order=1``) or a constant
(``order=0``), all zero, for the least squares of :func:`fuzzyrled.fitting.fit` to set.
"""

from __future__ import annotations

import itertools
from typing import Any, Literal

import numpy as np

from fuzzyrled.fitting.data import DataError, Dataset
from fuzzyrled.model import Ruleset

__all__ = ["grid_partition"]

MAX_RULES = 4096
"""Most rules a grid partition may have (``terms ** inputs`` grows fast)."""

OUTPUT_MARGIN = 0.1
"""The output's range is the data's, widened by this fraction of it on each side: the range only
checks and plots a Sugeno output, and a fit that overshoots the data's extremes by a little is
not a reason to warn on every evaluation."""


def grid_partition(
    data: Dataset,
    *,
    terms: int = 2,
    kind: Literal["bell", "gaussian"] = "bell",
    order: Literal[0, 1] = 1,
    output: str | None = None,
    name: str = "fitted",
) -> Ruleset:
    """Build a grid-partition Takagi–Sugeno ruleset over the columns of ``data``.

    Parameters
    ----------
    data : Dataset
        Every column but ``output`` is an input.
    terms : int
        Terms per input (at least 1).
    kind : {"bell", "gaussian"}
        Input term family.
    order : {0, 1}
        Constant or linear consequents.
    output : str, optional
        The output column; default the last one.
    name : str
        The ruleset's name.

    Returns
    -------
    Ruleset
        Rules ``if x1 is mf1 and x2 is mf2 then y is r1``, ... in lexicographic term order.

    Examples
    --------
    >>> import numpy as np
    >>> d = Dataset({"x": np.linspace(0, 1, 5), "y": np.zeros(5)})
    >>> rs = grid_partition(d, terms=3)
    >>> [t.center for t in rs.inputs["x"].terms.values()], len(rs.parsed_rules)
    ([0.0, 0.5, 1.0], 3)
    """
    out = output or data.names[-1]
    inputs = [n for n in data.names if n != out]
    if out not in data.columns or not inputs:
        raise DataError(f"{data.source}: expected input columns and an output column {out!r}")
    if not (isinstance(terms, int) and terms >= 1):
        raise DataError(f"--grid: expected a whole number >= 1, got {terms!r}")
    if terms ** len(inputs) > MAX_RULES:
        raise DataError(
            f"--grid {terms} over {len(inputs)} inputs gives {terms ** len(inputs)} rules "
            f"(at most {MAX_RULES})"
        )
    doc: dict[str, Any] = {"name": name, "inputs": {}, "outputs": {}}
    doc["description"] = f"grid partition ({terms} {kind} terms per input) of {data.source}"
    for var in inputs:
        lo, hi = float(data.columns[var].min()), float(data.columns[var].max())
        if not hi > lo:
            raise DataError(f"{data.source}: column {var} is constant ({lo}): not an input")
        doc["inputs"][var] = {"range": [lo, hi], "terms": _grid_terms(lo, hi, terms, kind)}
    y = data.columns[out]
    rule_terms: dict[str, Any] = {}
    rules = []
    for k, combo in enumerate(itertools.product(range(1, terms + 1), repeat=len(inputs)), 1):
        level = f"r{k}"
        rule_terms[level] = (
            {"type": "linear", "coefficients": dict.fromkeys(inputs, 0.0), "constant": 0.0}
            if order == 1
            else {"type": "constant", "value": 0.0}
        )
        ante = " and ".join(f"{v} is mf{j}" for v, j in zip(inputs, combo, strict=True))
        rules.append(f"if {ante} then {out} is {level}")
    lo, hi = float(y.min()), float(y.max())
    margin = OUTPUT_MARGIN * (hi - lo)  # a fitted output overshoots its data a little
    doc["outputs"][out] = {"range": [lo - margin, hi + margin], "terms": rule_terms}
    doc["operators"] = {"and": "product"}
    doc["defuzzifier"] = "weighted_average"
    doc["rules"] = {"list": rules}
    return Ruleset.model_validate(doc)


def _grid_terms(lo: float, hi: float, n: int, kind: str) -> dict[str, Any]:
    centres = np.linspace(lo, hi, n) if n > 1 else np.array([(lo + hi) / 2])
    half = (hi - lo) / (2 * (n - 1)) if n > 1 else (hi - lo) / 2
    if kind == "bell":
        shape = [{"type": "bell", "center": float(c), "width": half, "slope": 2.0} for c in centres]
    else:  # sigma giving 0.5 at half the spacing
        sigma = half / np.sqrt(2 * np.log(2))
        shape = [{"type": "gaussian", "mean": float(c), "sigma": float(sigma)} for c in centres]
    return {f"mf{j}": term for j, term in enumerate(shape, 1)}
