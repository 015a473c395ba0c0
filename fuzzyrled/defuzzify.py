"""Defuzzifiers: integral methods on a sampled universe and weighted averages / sums.

Integral defuzzifiers (:data:`INTEGRAL_DEFUZZIFIERS`) take the sample points ``x`` of an output
universe (see :func:`universe`) and aggregated memberships ``mu`` sampled there, one row per batch
point, and return one crisp value per row. Weighted defuzzifiers (:data:`WEIGHTED_DEFUZZIFIERS`)
take rule (or term) activation degrees ``w`` and output levels ``z``.

The algorithms are fuzzylite 8's (``fuzzylite.defuzzifier``): midpoint sampling, the bisector as
the mean of the samples where the normalised cumulative area is closest to one half, maxima by
exact equality with the row maximum (no tolerance). A row with no positive membership (or no
weight) gives NaN; so does a row containing NaN (fuzzylite's bisector would skip the NaN).

numpy is imported inside the functions, so that the ruleset model (which reads the names of the
defuzzifiers from here) can be built and validated without importing it.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Final, Literal

from fuzzyrled.errors import InputError

if TYPE_CHECKING:
    from collections.abc import Callable

    from numpy.typing import ArrayLike

    from fuzzyrled.types import BoolArray, FloatArray

    IntegralDefuzzifier = Callable[[FloatArray, FloatArray], FloatArray]
    WeightedDefuzzifier = Callable[[FloatArray, FloatArray], FloatArray]

__all__ = [
    "DEFAULT_RESOLUTION",
    "INTEGRAL_DEFUZZIFIERS",
    "WEIGHTED_DEFUZZIFIERS",
    "DefuzzifierName",
    "IntegralDefuzzifierName",
    "WeightedDefuzzifierName",
    "bisector",
    "centroid",
    "lom",
    "mom",
    "som",
    "universe",
    "weighted_average",
    "weighted_sum",
]

DEFAULT_RESOLUTION: Final[int] = 1000
"""fuzzylite's default number of samples of an output universe."""

IntegralDefuzzifierName = Literal["centroid", "bisector", "mom", "som", "lom"]
WeightedDefuzzifierName = Literal["weighted_average", "weighted_sum"]
DefuzzifierName = Literal[
    "centroid", "bisector", "mom", "som", "lom", "weighted_average", "weighted_sum"
]


def universe(lo: float, hi: float, resolution: int = DEFAULT_RESOLUTION) -> FloatArray:
    """Return the midpoints fuzzylite's integral defuzzifiers sample ``[lo, hi]`` at.

    Parameters
    ----------
    lo, hi : float
        The output range, in the output's unit; ``lo < hi``.
    resolution : int
        Number of samples (of equal width ``(hi - lo) / resolution``), at least 1.

    Returns
    -------
    ndarray, shape (resolution,)
        ``lo + (i + 0.5) (hi - lo) / resolution`` for ``i = 0 .. resolution - 1``.

    Examples
    --------
    >>> universe(0.0, 1.0, 4)
    array([0.125, 0.375, 0.625, 0.875])
    """
    import numpy as np

    if resolution < 1:
        raise InputError(f"expected a resolution >= 1, got {resolution}")
    if not lo < hi:
        raise InputError(f"expected lo < hi, got lo={lo}, hi={hi}")
    x: FloatArray = lo + (np.arange(resolution, dtype=np.float64) + 0.5) * ((hi - lo) / resolution)
    return x


def _rows(x: ArrayLike, mu: ArrayLike) -> tuple[FloatArray, FloatArray]:
    """Check shapes: ``x`` (R,), ``mu`` (..., R) (a single row becomes (1, R))."""
    import numpy as np

    xs = np.asarray(x, dtype=float)
    m = np.atleast_2d(np.asarray(mu, dtype=float))
    if xs.ndim != 1 or m.shape[-1] != xs.size:
        raise InputError(
            f"expected x of shape (R,) and mu of shape (N, R), got {xs.shape} and {m.shape}"
        )
    return xs, m


def _mean_where(x: FloatArray, mask: BoolArray) -> FloatArray:
    """Mean of ``x`` over ``mask`` along the last axis; NaN where the mask is empty."""
    import numpy as np

    count = mask.sum(axis=-1)
    total = np.where(mask, x, 0.0).sum(axis=-1)
    with np.errstate(invalid="ignore", divide="ignore"):
        out: FloatArray = np.where(count > 0, total / np.maximum(count, 1), np.nan)
    return out


def centroid(x: FloatArray, mu: FloatArray) -> FloatArray:
    r"""Centre of gravity ``sum(x mu) / sum(mu)`` of each row (midpoint rule).

    Parameters
    ----------
    x : ndarray, shape (R,)
        Sample points of the output universe (see :func:`universe`).
    mu : ndarray, shape (N, R)
        Aggregated membership at ``x``, one row per batch point.

    Returns
    -------
    ndarray, shape (N,)
        Centroids, in the unit of ``x``; NaN for rows whose membership is all zero.

    Examples
    --------
    >>> import numpy as np
    >>> x = universe(0.0, 4.0, 4)
    >>> centroid(x, np.array([[0.0, 1.0, 1.0, 0.0], [1.0, 0.0, 0.0, 0.0]]))
    array([2. , 0.5])
    """
    import numpy as np

    xs, m = _rows(x, mu)
    with np.errstate(invalid="ignore", divide="ignore"):
        out: FloatArray = (xs * m).sum(axis=-1) / m.sum(axis=-1)
    return out


def bisector(x: FloatArray, mu: FloatArray) -> FloatArray:
    """Abscissa splitting the area of each row in two halves (fuzzylite's algorithm).

    The normalised cumulative area ``A_i = cumsum(mu)_i / sum(mu)`` is computed at each sample;
    the bisector is the mean of the samples where ``|A_i - 1/2|`` is smallest.

    Parameters
    ----------
    x : ndarray, shape (R,)
        Sample points of the output universe.
    mu : ndarray, shape (N, R)
        Aggregated membership at ``x``.

    Returns
    -------
    ndarray, shape (N,)
        Bisectors, in the unit of ``x``; NaN for all-zero rows.

    Examples
    --------
    >>> import numpy as np
    >>> x = universe(0.0, 4.0, 4)
    >>> bisector(x, np.array([[1.0, 1.0, 0.0, 0.0], [0.0, 1.0, 3.0, 0.0]]))
    array([0.5, 1.5])
    """
    import numpy as np

    xs, m = _rows(x, mu)
    area = np.cumsum(m, axis=-1)
    with np.errstate(invalid="ignore", divide="ignore"):
        distance = np.abs(area / area[..., -1:] - 0.5)
    closest = distance == distance.min(axis=-1, keepdims=True)
    return _mean_where(np.broadcast_to(xs, m.shape), closest)


def _maxima(m: FloatArray) -> BoolArray:
    """Return the mask of samples equal to their row's (positive) maximum."""
    top: BoolArray = (m > 0.0) & (m == m.max(axis=-1, keepdims=True))
    return top


def mom(x: FloatArray, mu: FloatArray) -> FloatArray:
    """Mean of the samples where each row reaches its maximum.

    Parameters
    ----------
    x : ndarray, shape (R,)
        Sample points of the output universe.
    mu : ndarray, shape (N, R)
        Aggregated membership at ``x``.

    Returns
    -------
    ndarray, shape (N,)
        Mean of maximum, in the unit of ``x``; NaN for all-zero rows.

    Examples
    --------
    >>> import numpy as np
    >>> mom(universe(0.0, 4.0, 4), np.array([[0.5, 1.0, 1.0, 0.2]]))
    array([2.])
    """
    import numpy as np

    xs, m = _rows(x, mu)
    return _mean_where(np.broadcast_to(xs, m.shape), _maxima(m))


def som(x: FloatArray, mu: FloatArray) -> FloatArray:
    """Smallest sample where each row reaches its maximum (see :func:`mom`).

    Examples
    --------
    >>> import numpy as np
    >>> som(universe(0.0, 4.0, 4), np.array([[0.5, 1.0, 1.0, 0.2]]))
    array([1.5])
    """
    import numpy as np

    xs, m = _rows(x, mu)
    top = _maxima(m)
    low = np.where(top, xs, np.inf).min(axis=-1)
    out: FloatArray = np.where(top.any(axis=-1), low, np.nan)
    return out


def lom(x: FloatArray, mu: FloatArray) -> FloatArray:
    """Largest sample where each row reaches its maximum (see :func:`mom`).

    Examples
    --------
    >>> import numpy as np
    >>> lom(universe(0.0, 4.0, 4), np.array([[0.5, 1.0, 1.0, 0.2]]))
    array([2.5])
    """
    import numpy as np

    xs, m = _rows(x, mu)
    top = _maxima(m)
    high = np.where(top, xs, -np.inf).max(axis=-1)
    out: FloatArray = np.where(top.any(axis=-1), high, np.nan)
    return out


def _weights(w: ArrayLike, z: ArrayLike) -> tuple[FloatArray, FloatArray]:
    import numpy as np

    ws = np.atleast_2d(np.asarray(w, dtype=float))
    zs = np.asarray(z, dtype=float)
    try:
        ws, zs = np.broadcast_arrays(ws, zs)
    except ValueError:
        raise InputError(
            f"expected w of shape (N, K) and z broadcastable to it, got {ws.shape} and {zs.shape}"
        ) from None
    return ws, zs


def weighted_average(w: FloatArray, z: FloatArray) -> FloatArray:
    """Takagi–Sugeno weighted average ``sum(w z) / sum(w)`` of each row.

    Parameters
    ----------
    w : ndarray, shape (N, K)
        Activation degrees of the K rules (or consequent terms).
    z : ndarray, shape (N, K) or broadcastable to it
        Output levels of those consequents, in the output's unit.

    Returns
    -------
    ndarray, shape (N,)
        The weighted average; NaN where ``sum(w) == 0``.

    Examples
    --------
    >>> import numpy as np
    >>> weighted_average(np.array([[0.5, 0.25], [0.0, 0.0]]), np.array([1.0, 4.0]))
    array([ 2., nan])
    """
    import numpy as np

    ws, zs = _weights(w, z)
    with np.errstate(invalid="ignore", divide="ignore"):
        out: FloatArray = (ws * zs).sum(axis=-1) / ws.sum(axis=-1)
    return out


def weighted_sum(w: FloatArray, z: FloatArray) -> FloatArray:
    """Takagi–Sugeno weighted sum ``sum(w z)`` of each row.

    Parameters
    ----------
    w : ndarray, shape (N, K)
        Activation degrees of the K rules (or consequent terms).
    z : ndarray, shape (N, K) or broadcastable to it
        Output levels of those consequents, in the output's unit.

    Returns
    -------
    ndarray, shape (N,)
        The weighted sum; NaN where ``sum(w) == 0`` (fuzzylite: no rule fired means no value).

    Examples
    --------
    >>> import numpy as np
    >>> weighted_sum(np.array([[0.5, 0.25], [0.0, 0.0]]), np.array([1.0, 4.0]))
    array([1.5, nan])
    """
    import numpy as np

    ws, zs = _weights(w, z)
    out: FloatArray = np.where(ws.sum(axis=-1) != 0.0, (ws * zs).sum(axis=-1), np.nan)
    return out


INTEGRAL_DEFUZZIFIERS: Final[dict[str, IntegralDefuzzifier]] = {
    "centroid": centroid,
    "bisector": bisector,
    "mom": mom,
    "som": som,
    "lom": lom,
}
"""Integral (Mamdani) defuzzifiers by name: ``f(x (R,), mu (N, R)) -> (N,)``."""

WEIGHTED_DEFUZZIFIERS: Final[dict[str, WeightedDefuzzifier]] = {
    "weighted_average": weighted_average,
    "weighted_sum": weighted_sum,
}
"""Weighted (Takagi–Sugeno) defuzzifiers by name: ``f(w (N, K), z (N, K)) -> (N,)``."""
