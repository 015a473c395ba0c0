"""T-norms, s-norms and hedges: elementwise numpy functions with fuzzylite 8's semantics.

T-norms (:data:`TNORMS`) combine degrees with ``and`` and implement implication; s-norms
(:data:`SNORMS`) combine with ``or`` and aggregate. Each takes two arrays that broadcast together
and returns their broadcast shape. :func:`reduce_tnorm` / :func:`reduce_snorm` fold a norm along an
axis. Hedges (:data:`HEDGES`) modify one degree array.

The formulas are fuzzylite's (``fuzzylite.norm``, ``fuzzylite.hedge``), evaluated without
floating-point warnings (e.g. the Hamacher product of 0 and 0 is 0). Deliberate differences: a
NaN in either argument always gives NaN, where fuzzylite's case-based norms (drastic, nilpotent,
Hamacher sum) and the ``any`` hedge may turn it into 0 or 1; and the Hamacher sum is clipped to its
bounds ``[max(a, b), 1]``, which fuzzylite's formula leaves by cancellation near ``a b = 1``.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import TYPE_CHECKING, Final, Literal

from fuzzyrled.errors import expected_one_of

if TYPE_CHECKING:
    from fuzzyrled.types import FloatArray

    Norm = Callable[[FloatArray, FloatArray], FloatArray]
    Hedge = Callable[[FloatArray], FloatArray]

__all__ = [
    "HEDGES",
    "SNORMS",
    "TNORMS",
    "HedgeName",
    "SNormName",
    "TNormName",
    "reduce_snorm",
    "reduce_tnorm",
]

TNormName = Literal[
    "min",
    "product",
    "bounded_difference",
    "drastic_product",
    "einstein_product",
    "hamacher_product",
    "nilpotent_min",
]
SNormName = Literal[
    "max",
    "probabilistic_sum",
    "bounded_sum",
    "drastic_sum",
    "einstein_sum",
    "hamacher_sum",
    "nilpotent_max",
    "normalized_sum",
    "unbounded_sum",
]
HedgeName = Literal["not", "very", "somewhat", "extremely", "seldom", "any"]


def _nan_either(a: FloatArray, b: FloatArray, y: FloatArray) -> FloatArray:
    """Return ``y`` with NaN wherever ``a`` or ``b`` is NaN."""
    import numpy as np

    out: FloatArray = np.where(np.isnan(a) | np.isnan(b), np.nan, y)
    return out


# ------------------------------------------------------------------------------ t-norms


def minimum(a: FloatArray, b: FloatArray) -> FloatArray:
    """Return ``min(a, b)`` (Zadeh's and).

    Examples
    --------
    >>> import numpy as np
    >>> minimum(np.array([0.2, 0.9]), np.array([0.5, 0.4]))
    array([0.2, 0.4])
    """
    import numpy as np

    return np.minimum(a, b)


def algebraic_product(a: FloatArray, b: FloatArray) -> FloatArray:
    """Return ``a * b``.

    Examples
    --------
    >>> import numpy as np
    >>> algebraic_product(np.array([0.5]), np.array([0.4]))
    array([0.2])
    """
    import numpy as np

    return np.multiply(a, b)


def bounded_difference(a: FloatArray, b: FloatArray) -> FloatArray:
    """Return ``max(0, a + b - 1)`` (Łukasiewicz t-norm).

    Examples
    --------
    >>> import numpy as np
    >>> bounded_difference(np.array([0.5, 0.75]), np.array([0.25, 0.5]))
    array([0.  , 0.25])
    """
    import numpy as np

    return np.maximum(0.0, np.add(a, b) - 1.0)


def drastic_product(a: FloatArray, b: FloatArray) -> FloatArray:
    """Return ``min(a, b)`` where ``max(a, b) == 1``, else 0.

    Examples
    --------
    >>> import numpy as np
    >>> drastic_product(np.array([1.0, 0.9]), np.array([0.3, 0.3]))
    array([0.3, 0. ])
    """
    import numpy as np

    return _nan_either(a, b, np.where(np.maximum(a, b) == 1.0, np.minimum(a, b), 0.0))


def einstein_product(a: FloatArray, b: FloatArray) -> FloatArray:
    """Return ``a b / (2 - (a + b - a b))``.

    Examples
    --------
    >>> import numpy as np
    >>> einstein_product(np.array([0.5]), np.array([0.5]))
    array([0.2])
    """
    import numpy as np

    ab = np.multiply(a, b)
    return ab / (2.0 - (np.add(a, b) - ab))


def hamacher_product(a: FloatArray, b: FloatArray) -> FloatArray:
    """Return ``a b / (a + b - a b)``, and 0 where ``a + b == 0``.

    Examples
    --------
    >>> import numpy as np
    >>> hamacher_product(np.array([0.0, 0.5]), np.array([0.0, 0.5]))
    array([0.        , 0.33333333])
    """
    import numpy as np

    ab = np.multiply(a, b)
    total = np.add(a, b)
    nonzero = total != 0.0
    with np.errstate(divide="ignore", invalid="ignore"):
        ratio = ab / np.where(nonzero, total - ab, 1.0)
    return _nan_either(a, b, np.where(nonzero, ratio, 0.0))


def nilpotent_minimum(a: FloatArray, b: FloatArray) -> FloatArray:
    """Return ``min(a, b)`` where ``a + b > 1``, else 0.

    Examples
    --------
    >>> import numpy as np
    >>> nilpotent_minimum(np.array([0.7, 0.3]), np.array([0.6, 0.6]))
    array([0.6, 0. ])
    """
    import numpy as np

    return _nan_either(a, b, np.where(np.add(a, b) > 1.0, np.minimum(a, b), 0.0))


# ------------------------------------------------------------------------------ s-norms


def maximum(a: FloatArray, b: FloatArray) -> FloatArray:
    """Return ``max(a, b)`` (Zadeh's or).

    Examples
    --------
    >>> import numpy as np
    >>> maximum(np.array([0.2, 0.9]), np.array([0.5, 0.4]))
    array([0.5, 0.9])
    """
    import numpy as np

    return np.maximum(a, b)


def algebraic_sum(a: FloatArray, b: FloatArray) -> FloatArray:
    """Return ``a + b - a b`` (probabilistic sum).

    Examples
    --------
    >>> import numpy as np
    >>> algebraic_sum(np.array([0.5]), np.array([0.5]))
    array([0.75])
    """
    import numpy as np

    return np.add(a, b) - np.multiply(a, b)


def bounded_sum(a: FloatArray, b: FloatArray) -> FloatArray:
    """Return ``min(1, a + b)``.

    Examples
    --------
    >>> import numpy as np
    >>> bounded_sum(np.array([0.5, 0.75]), np.array([0.25, 0.5]))
    array([0.75, 1.  ])
    """
    import numpy as np

    return np.minimum(1.0, np.add(a, b))


def drastic_sum(a: FloatArray, b: FloatArray) -> FloatArray:
    """Return ``max(a, b)`` where ``min(a, b) == 0``, else 1.

    Examples
    --------
    >>> import numpy as np
    >>> drastic_sum(np.array([0.0, 0.1]), np.array([0.3, 0.3]))
    array([0.3, 1. ])
    """
    import numpy as np

    return _nan_either(a, b, np.where(np.minimum(a, b) == 0.0, np.maximum(a, b), 1.0))


def einstein_sum(a: FloatArray, b: FloatArray) -> FloatArray:
    """Return ``(a + b) / (1 + a b)``.

    Examples
    --------
    >>> import numpy as np
    >>> einstein_sum(np.array([0.5]), np.array([0.5]))
    array([0.8])
    """
    import numpy as np

    return np.add(a, b) / (1.0 + np.multiply(a, b))


def hamacher_sum(a: FloatArray, b: FloatArray) -> FloatArray:
    """Return ``(a + b - 2 a b) / (1 - a b)``, and 1 where ``a b == 1``.

    fuzzylite's formula, clipped to ``[max(a, b), 1]`` where its true value lies: the formula
    cancels near ``a b = 1`` (it gives 2 for ``a = 1 - 2**-53, b = 1``, and 1 + 2**-52 for
    ``a = 1, b = 0.45``); the clip keeps the result a degree, within ``1 - max(a, b)`` of exact.

    Examples
    --------
    >>> import numpy as np
    >>> hamacher_sum(np.array([1.0, 0.5]), np.array([1.0, 0.5]))
    array([1.        , 0.66666667])
    """
    import numpy as np

    ab = np.multiply(a, b)
    regular = ab != 1.0
    with np.errstate(divide="ignore", invalid="ignore"):
        ratio = (np.add(a, b) - 2.0 * ab) / np.where(regular, 1.0 - ab, 1.0)
    bounded = np.clip(ratio, np.maximum(a, b), 1.0)
    return _nan_either(a, b, np.where(regular, bounded, 1.0))


def nilpotent_maximum(a: FloatArray, b: FloatArray) -> FloatArray:
    """Return ``max(a, b)`` where ``a + b < 1``, else 1.

    Examples
    --------
    >>> import numpy as np
    >>> nilpotent_maximum(np.array([0.2, 0.5]), np.array([0.3, 0.6]))
    array([0.3, 1. ])
    """
    import numpy as np

    return _nan_either(a, b, np.where(np.add(a, b) < 1.0, np.maximum(a, b), 1.0))


def normalized_sum(a: FloatArray, b: FloatArray) -> FloatArray:
    """Return ``(a + b) / max(1, a + b)``.

    Examples
    --------
    >>> import numpy as np
    >>> normalized_sum(np.array([0.25, 0.75]), np.array([0.5, 0.75]))
    array([0.75, 1.  ])
    """
    import numpy as np

    total = np.add(a, b)
    return total / np.maximum(1.0, total)


def unbounded_sum(a: FloatArray, b: FloatArray) -> FloatArray:
    """Return ``a + b`` (not clipped).

    Examples
    --------
    >>> import numpy as np
    >>> unbounded_sum(np.array([0.75]), np.array([0.75]))
    array([1.5])
    """
    import numpy as np

    return np.add(a, b)


TNORMS: Final[dict[str, Norm]] = {
    "min": minimum,
    "product": algebraic_product,
    "bounded_difference": bounded_difference,
    "drastic_product": drastic_product,
    "einstein_product": einstein_product,
    "hamacher_product": hamacher_product,
    "nilpotent_min": nilpotent_minimum,
}
"""T-norms by name (``and``, implication)."""

SNORMS: Final[dict[str, Norm]] = {
    "max": maximum,
    "probabilistic_sum": algebraic_sum,
    "bounded_sum": bounded_sum,
    "drastic_sum": drastic_sum,
    "einstein_sum": einstein_sum,
    "hamacher_sum": hamacher_sum,
    "nilpotent_max": nilpotent_maximum,
    "normalized_sum": normalized_sum,
    "unbounded_sum": unbounded_sum,
}
"""S-norms by name (``or``, aggregation)."""


def _lookup(registry: dict[str, Norm], kind: str, name: str) -> Norm:
    try:
        return registry[name]
    except KeyError:
        raise ValueError(expected_one_of(kind, name, list(registry))) from None


_IN_PLACE: Final[dict[str, str]] = {
    "min": "minimum",
    "product": "multiply",
    "max": "maximum",
    "unbounded_sum": "add",
}
"""Norms that are one numpy ufunc (by name): folded in place, without a temporary per operand."""


def _fold(name: str, norm: Norm, values: FloatArray, axis: int, identity: float) -> FloatArray:
    """Fold ``norm`` left to right along ``axis``: ``norm(norm(v0, v1), v2)...``.

    One operation per operand on whole slices (vectorised over the other axes): for the few
    operands of a rule or an aggregation this is much cheaper than numpy's reduction along a
    short axis, and it is exactly fuzzylite's left-to-right order (for the sum too, where
    ``np.sum`` would add pairwise).
    """
    import numpy as np

    moved = np.moveaxis(values, axis, 0)
    if moved.shape[0] == 0:
        return np.full(moved.shape[1:], identity)
    acc: FloatArray = moved[0].copy()
    ufunc = getattr(np, _IN_PLACE[name]) if name in _IN_PLACE else None
    for k in range(1, moved.shape[0]):
        if ufunc is not None:
            ufunc(acc, moved[k], out=acc)
        else:
            acc = norm(acc, moved[k])
    return acc


def reduce_tnorm(name: str, values: FloatArray, axis: int = -1) -> FloatArray:
    """Combine degrees with a t-norm along ``axis`` (left to right, as fuzzylite).

    Parameters
    ----------
    name : str
        A key of :data:`TNORMS`.
    values : ndarray, shape (..., K, ...)
        Degrees; ``K`` (along ``axis``) operands are combined.
    axis : int
        The axis to reduce.

    Returns
    -------
    ndarray, shape of ``values`` without ``axis``
        The combined degrees; 1 (the t-norm identity) where ``K == 0``.

    Examples
    --------
    >>> import numpy as np
    >>> reduce_tnorm("product", np.array([[0.5, 0.5, 0.4], [1.0, 0.3, 1.0]]))
    array([0.1, 0.3])
    """
    import numpy as np

    norm = _lookup(TNORMS, "t-norm", name)
    return _fold(name, norm, np.asarray(values, dtype=float), axis, 1.0)


def reduce_snorm(name: str, values: FloatArray, axis: int = -1) -> FloatArray:
    """Combine degrees with an s-norm along ``axis`` (pairwise, left to right, as fuzzylite).

    Parameters
    ----------
    name : str
        A key of :data:`SNORMS`.
    values : ndarray, shape (..., K, ...)
        Degrees; ``K`` (along ``axis``) operands are combined.
    axis : int
        The axis to reduce.

    Returns
    -------
    ndarray, shape of ``values`` without ``axis``
        The combined degrees; 0 (the s-norm identity) where ``K == 0``. ``normalized_sum`` is
        folded pairwise, ``(a + b) / max(1, a + b)`` at each step, like fuzzylite; the
        ``unbounded_sum`` adds left to right.

    Examples
    --------
    >>> import numpy as np
    >>> reduce_snorm("probabilistic_sum", np.array([[0.5, 0.5], [0.0, 0.3]]))
    array([0.75, 0.3 ])
    """
    import numpy as np

    norm = _lookup(SNORMS, "s-norm", name)
    return _fold(name, norm, np.asarray(values, dtype=float), axis, 0.0)


# ------------------------------------------------------------------------------- hedges


def hedge_not(x: FloatArray) -> FloatArray:
    """Return ``1 - x``.

    Examples
    --------
    >>> import numpy as np
    >>> hedge_not(np.array([0.25]))
    array([0.75])
    """
    import numpy as np

    return 1.0 - np.asarray(x, dtype=float)


def hedge_very(x: FloatArray) -> FloatArray:
    """Return ``x**2``.

    Examples
    --------
    >>> import numpy as np
    >>> hedge_very(np.array([0.5]))
    array([0.25])
    """
    import numpy as np

    return np.square(np.asarray(x, dtype=float))


def hedge_somewhat(x: FloatArray) -> FloatArray:
    """Return ``sqrt(x)``.

    Examples
    --------
    >>> import numpy as np
    >>> hedge_somewhat(np.array([0.25]))
    array([0.5])
    """
    import numpy as np

    return np.sqrt(np.asarray(x, dtype=float))


def hedge_extremely(x: FloatArray) -> FloatArray:
    """Return ``2 x**2`` for ``x <= 0.5``, else ``1 - 2 (1 - x)**2``.

    Examples
    --------
    >>> import numpy as np
    >>> hedge_extremely(np.array([0.25, 0.75]))
    array([0.125, 0.875])
    """
    import numpy as np

    x = np.asarray(x, dtype=float)
    return np.where(x <= 0.5, 2.0 * x**2, 1.0 - 2.0 * (1.0 - x) ** 2)


def hedge_seldom(x: FloatArray) -> FloatArray:
    """Return ``sqrt(x / 2)`` for ``x <= 0.5``, else ``1 - sqrt((1 - x) / 2)``.

    Examples
    --------
    >>> import numpy as np
    >>> hedge_seldom(np.array([0.125, 0.875]))
    array([0.25, 0.75])
    """
    import numpy as np

    x = np.asarray(x, dtype=float)
    with np.errstate(invalid="ignore"):
        return np.where(x <= 0.5, np.sqrt(0.5 * x), 1.0 - np.sqrt(0.5 * (1.0 - x)))


def hedge_any(x: FloatArray) -> FloatArray:
    """Return 1 everywhere (NaN where ``x`` is NaN).

    Examples
    --------
    >>> import numpy as np
    >>> hedge_any(np.array([0.0, 0.3]))
    array([1., 1.])
    """
    import numpy as np

    x = np.asarray(x, dtype=float)
    return np.where(np.isnan(x), np.nan, 1.0)


HEDGES: Final[dict[str, Hedge]] = {
    "not": hedge_not,
    "very": hedge_very,
    "somewhat": hedge_somewhat,
    "extremely": hedge_extremely,
    "seldom": hedge_seldom,
    "any": hedge_any,
}
"""Hedges by name, as written in rule sentences."""
