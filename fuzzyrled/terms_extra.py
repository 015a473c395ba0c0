"""fuzzylite's further membership families: edges, extended shapes and formulas.

Every class here is registered with the classic families in :data:`fuzzyrled.terms.Term` and
:data:`fuzzyrled.terms.TERM_TYPES`; the ``type`` names are the snake-case of fuzzylite's class
names (``s_shape`` for ``SShape``). The shapes are fuzzylite 8's (``fuzzylite.term``), evaluated
without floating-point warnings; parameters are validated (positive widths, distinct ends).

Monotonic families (:class:`Ramp`, :class:`SShape`, :class:`ZShape`, :class:`Concave`,
:class:`Arc`, and :class:`~fuzzyrled.terms.Sigmoid`) also invert their membership
(:meth:`~fuzzyrled.terms_base.MembershipTerm.tsukamoto`), which is what Tsukamoto inference uses
when such terms are the consequents of a weighted-average or weighted-sum output.

As in :mod:`fuzzyrled.terms_base`, numpy is imported inside the methods that compute.

Examples
--------
>>> Ramp(start=0, end=2).membership([-1.0, 0.5, 3.0])
array([0.  , 0.25, 1.  ])
>>> Ramp(start=0, end=2).tsukamoto(0.25)
array([0.5])
"""

import math
from functools import lru_cache
from typing import TYPE_CHECKING, Annotated, Literal

from pydantic import AfterValidator, field_validator, model_validator

from fuzzyrled.errors import InputError
from fuzzyrled.terms_base import SUPPORT_TOLERANCE, ExtendedReal, MembershipTerm, Real

if TYPE_CHECKING:
    from fuzzyrled.formula import Formula
    from fuzzyrled.types import FloatArray

__all__ = [
    "Arc",
    "Binary",
    "Concave",
    "Cosine",
    "Function",
    "GaussianProduct",
    "PiShape",
    "Ramp",
    "Rectangle",
    "SShape",
    "SemiEllipse",
    "SigmoidDifference",
    "SigmoidProduct",
    "Spike",
    "ZShape",
]

_INF = math.inf


def _positive(value: float) -> float:
    if value <= 0.0:
        raise ValueError(f"expected a number > 0, got {value}")
    return value


PositiveReal = Annotated[Real, AfterValidator(_positive)]
"""A finite float > 0."""


def _sigmoid(x: "FloatArray", inflection: float, slope: float) -> "FloatArray":
    import numpy as np

    out: FloatArray = 1.0 / (1.0 + np.exp(-slope * (x - inflection)))
    return out


def _gaussian(x: "FloatArray", mean: float, sigma: float) -> "FloatArray":
    import numpy as np

    out: FloatArray = np.exp(-np.square(x - mean) / (2.0 * sigma**2))
    return out


def _half_width(sigma: float, tolerance: float) -> float:
    return sigma * math.sqrt(2.0 * math.log(1.0 / tolerance))


class _StartEnd(MembershipTerm):
    """Families given by two distinct abscissas ``start`` and ``end``."""

    start: Real
    end: Real

    @model_validator(mode="after")
    def _distinct(self) -> "_StartEnd":
        if self.start == self.end:
            raise ValueError(f"expected start != end, got start = end = {self.start}")
        return self


class Ramp(_StartEnd):
    r"""Ramp from 0 at ``start`` to 1 at ``end`` (falling when ``end < start``); flat beyond.

    Examples
    --------
    >>> Ramp(start=1, end=0).membership([-1.0, 0.25, 2.0])
    array([1.  , 0.75, 0.  ])
    """

    type: Literal["ramp"] = "ramp"
    monotonic = True

    def _shape(self, x: "FloatArray") -> "FloatArray":
        import numpy as np

        s, e = self.start, self.end
        if s < e:
            return np.where((x > s) & (x < e), (x - s) / (e - s), np.where(x >= e, 1.0, 0.0))
        return np.where((x > e) & (x < s), (s - x) / (s - e), np.where(x <= e, 1.0, 0.0))

    def support(self, *, tolerance: float = SUPPORT_TOLERANCE) -> tuple[float, float]:
        """Return the half-line beyond ``start`` towards ``end``."""
        return (self.start, _INF) if self.start < self.end else (-_INF, self.start)

    def _inverse(self, y: "FloatArray") -> "FloatArray":
        out: FloatArray = self.start + (self.end - self.start) * y / self.height
        return out


class Rectangle(MembershipTerm):
    """Membership 1 on ``[start, end]``, 0 elsewhere (``start <= end``).

    Examples
    --------
    >>> Rectangle(start=0, end=1).membership([-0.5, 0.0, 1.0, 1.5])
    array([0., 1., 1., 0.])
    """

    type: Literal["rectangle"] = "rectangle"
    start: Real
    end: Real

    @model_validator(mode="after")
    def _ordered(self) -> "Rectangle":
        if self.start > self.end:
            raise ValueError(f"expected start <= end, got start={self.start}, end={self.end}")
        return self

    def _shape(self, x: "FloatArray") -> "FloatArray":
        import numpy as np

        return np.where((x >= self.start) & (x <= self.end), 1.0, 0.0)

    def support(self, *, tolerance: float = SUPPORT_TOLERANCE) -> tuple[float, float]:
        """Return ``(start, end)``."""
        return (self.start, self.end)


class _Ordered(_StartEnd):
    @model_validator(mode="after")
    def _ordered(self) -> "_Ordered":
        if not self.start < self.end:
            raise ValueError(f"expected start < end, got start={self.start}, end={self.end}")
        return self


class SShape(_Ordered):
    """Smooth S-shaped step from 0 at ``start`` to 1 at ``end`` (two parabolas).

    Examples
    --------
    >>> SShape(start=0, end=2).membership([0.0, 0.5, 1.0, 1.5, 2.0])
    array([0.   , 0.125, 0.5  , 0.875, 1.   ])
    """

    type: Literal["s_shape"] = "s_shape"
    monotonic = True

    def _shape(self, x: "FloatArray") -> "FloatArray":
        import numpy as np

        s, e = self.start, self.end
        rising = np.where(
            x <= 0.5 * (s + e),
            2.0 * np.square((x - s) / (e - s)),
            np.where(x < e, 1.0 - 2.0 * np.square((x - e) / (e - s)), 1.0),
        )
        return np.where(x <= s, 0.0, rising)

    def support(self, *, tolerance: float = SUPPORT_TOLERANCE) -> tuple[float, float]:
        """Return ``(start, inf)``."""
        return (self.start, _INF)

    def _inverse(self, y: "FloatArray") -> "FloatArray":
        import numpy as np

        h, s, e = self.height, self.start, self.end
        out: FloatArray = np.where(
            y <= h / 2.0,
            s + (e - s) * np.sqrt(y / (2 * h)),
            e - (e - s) * np.sqrt((h - y) / (2 * h)),
        )
        return out


class ZShape(_Ordered):
    """Smooth Z-shaped step from 1 at ``start`` to 0 at ``end`` (two parabolas).

    Examples
    --------
    >>> ZShape(start=0, end=2).membership([0.0, 0.5, 1.0, 1.5, 2.0])
    array([1.   , 0.875, 0.5  , 0.125, 0.   ])
    """

    type: Literal["z_shape"] = "z_shape"
    monotonic = True

    def _shape(self, x: "FloatArray") -> "FloatArray":
        import numpy as np

        s, e = self.start, self.end
        falling = np.where(
            x < 0.5 * (s + e),
            1.0 - 2.0 * np.square((x - s) / (e - s)),
            np.where(x < e, 2.0 * np.square((x - e) / (e - s)), 0.0),
        )
        return np.where(x <= s, 1.0, falling)

    def support(self, *, tolerance: float = SUPPORT_TOLERANCE) -> tuple[float, float]:
        """Return ``(-inf, end)``."""
        return (-_INF, self.end)

    def _inverse(self, y: "FloatArray") -> "FloatArray":
        import numpy as np

        h, s, e = self.height, self.start, self.end
        out: FloatArray = np.where(
            y <= h / 2.0,
            e - (e - s) * np.sqrt(y / (2 * h)),
            s + (e - s) * np.sqrt((h - y) / (2 * h)),
        )
        return out


class PiShape(MembershipTerm):
    """S-shape rising from ``a`` to ``b`` times Z-shape falling from ``c`` to ``d``.

    ``a < b <= c < d``.

    Examples
    --------
    >>> PiShape(a=0, b=1, c=2, d=3).membership([0.5, 1.5, 2.5])
    array([0.5, 1. , 0.5])
    """

    type: Literal["pi_shape"] = "pi_shape"
    a: Real
    b: Real
    c: Real
    d: Real

    @model_validator(mode="after")
    def _ordered(self) -> "PiShape":
        if not (self.a < self.b <= self.c < self.d):
            raise ValueError(
                f"expected a < b <= c < d, got a={self.a}, b={self.b}, c={self.c}, d={self.d}"
            )
        return self

    def _shape(self, x: "FloatArray") -> "FloatArray":
        s = SShape(start=self.a, end=self.b)._shape(x)
        z = ZShape(start=self.c, end=self.d)._shape(x)
        return s * z

    def support(self, *, tolerance: float = SUPPORT_TOLERANCE) -> tuple[float, float]:
        """Return ``(a, d)``."""
        return (self.a, self.d)


class Cosine(MembershipTerm):
    r"""Raised cosine ``(1 + cos(2 pi (x - center) / width)) / 2`` on ``center ± width / 2``.

    Examples
    --------
    >>> Cosine(center=0, width=2).membership([-1.0, -0.5, 0.0, 2.0])
    array([0. , 0.5, 1. , 0. ])
    """

    type: Literal["cosine"] = "cosine"
    center: Real
    width: PositiveReal

    def _shape(self, x: "FloatArray") -> "FloatArray":
        import numpy as np

        c, w = self.center, self.width
        within = np.isfinite(x) & (x >= c - 0.5 * w) & (x <= c + 0.5 * w)
        return np.where(within, 0.5 * (1.0 + np.cos(2.0 / w * np.pi * (x - c))), 0.0)

    def support(self, *, tolerance: float = SUPPORT_TOLERANCE) -> tuple[float, float]:
        """Return ``(center - width / 2, center + width / 2)``."""
        return (self.center - 0.5 * self.width, self.center + 0.5 * self.width)


class Concave(MembershipTerm):
    r"""Concave edge reaching 1 at ``end``: 1/2 at ``inflection``, a hyperbola in between.

    Increasing (``inflection < end``): ``(e - i) / (2e - i - x)`` for ``x < e``, 1 after;
    decreasing (``inflection > end``): ``(i - e) / (i - 2e + x)`` for ``x > e``, 1 before.

    Examples
    --------
    >>> Concave(inflection=0, end=1).membership([-1.0, 0.0, 1.0, 5.0])
    array([0.33333333, 0.5       , 1.        , 1.        ])
    """

    type: Literal["concave"] = "concave"
    inflection: Real
    end: Real
    monotonic = True

    @model_validator(mode="after")
    def _distinct(self) -> "Concave":
        if self.inflection == self.end:
            raise ValueError(f"expected inflection != end, got both {self.end}")
        return self

    def _shape(self, x: "FloatArray") -> "FloatArray":
        import numpy as np

        i, e = self.inflection, self.end
        if i < e:
            return np.where(x < e, (e - i) / (2.0 * e - i - x), 1.0)
        return np.where(x > e, (i - e) / (i - 2.0 * e + x), 1.0)

    def support(self, *, tolerance: float = SUPPORT_TOLERANCE) -> tuple[float, float]:
        """Return the half-line where the membership is at least ``tolerance``."""
        i, e = self.inflection, self.end
        if i < e:
            return (2.0 * e - i - (e - i) / tolerance, _INF)
        return (-_INF, 2.0 * e - i + (i - e) / tolerance)

    def _inverse(self, y: "FloatArray") -> "FloatArray":
        out: FloatArray = self.height * (self.inflection - self.end) / y + 2 * self.end
        return out - self.inflection


class Spike(MembershipTerm):
    r"""Spike ``exp(-|10 (x - center) / width|)``.

    Examples
    --------
    >>> Spike(center=0, width=10).membership([0.0, 1.0]).round(6)
    array([1.      , 0.367879])
    """

    type: Literal["spike"] = "spike"
    center: Real
    width: PositiveReal

    def _shape(self, x: "FloatArray") -> "FloatArray":
        import numpy as np

        return np.exp(-np.abs(10.0 / self.width * (x - self.center)))

    def support(self, *, tolerance: float = SUPPORT_TOLERANCE) -> tuple[float, float]:
        """Return ``center ± width ln(1/tolerance) / 10``."""
        half = self.width * math.log(1.0 / tolerance) / 10.0
        return (self.center - half, self.center + half)


class Binary(MembershipTerm):
    """Membership 1 from ``start`` on in the ``direction`` (``inf`` or ``-inf``), else 0.

    fuzzylite's semantics: any ``direction > start`` means rightwards, ``< start`` leftwards.

    Examples
    --------
    >>> Binary(start=0.5, direction="inf").membership([0.0, 0.5, 1.0])
    array([0., 1., 1.])
    """

    type: Literal["binary"] = "binary"
    start: Real
    direction: ExtendedReal

    @model_validator(mode="after")
    def _directed(self) -> "Binary":
        if self.direction == self.start:
            raise ValueError(f"expected direction != start, got both {self.start}")
        return self

    def _shape(self, x: "FloatArray") -> "FloatArray":
        import numpy as np

        if self.direction > self.start:
            return np.where(x >= self.start, 1.0, 0.0)
        return np.where(x <= self.start, 1.0, 0.0)

    def support(self, *, tolerance: float = SUPPORT_TOLERANCE) -> tuple[float, float]:
        """Return the half-line from ``start`` in the direction."""
        return (self.start, _INF) if self.direction > self.start else (-_INF, self.start)


class GaussianProduct(MembershipTerm):
    """Two-sided gaussian: rising half-bell to ``mean_a``, 1 between, falling after ``mean_b``.

    Examples
    --------
    >>> GaussianProduct(mean_a=0, sigma_a=1, mean_b=1, sigma_b=2).membership([0.5, 3.0]).round(6)
    array([1.      , 0.606531])
    """

    type: Literal["gaussian_product"] = "gaussian_product"
    mean_a: Real
    sigma_a: PositiveReal
    mean_b: Real
    sigma_b: PositiveReal

    def _shape(self, x: "FloatArray") -> "FloatArray":
        import numpy as np

        a = np.where(x < self.mean_a, _gaussian(x, self.mean_a, self.sigma_a), 1.0)
        b = np.where(x > self.mean_b, _gaussian(x, self.mean_b, self.sigma_b), 1.0)
        return a * b

    def support(self, *, tolerance: float = SUPPORT_TOLERANCE) -> tuple[float, float]:
        """Return where each half-bell is at least ``tolerance``."""
        return (
            min(self.mean_a, self.mean_b) - _half_width(self.sigma_a, tolerance),
            max(self.mean_a, self.mean_b) + _half_width(self.sigma_b, tolerance),
        )


class _TwoSigmoids(MembershipTerm):
    left: Real
    rising: Real
    falling: Real
    right: Real

    def _pair(self, x: "FloatArray") -> "tuple[FloatArray, FloatArray]":
        return _sigmoid(x, self.left, self.rising), _sigmoid(x, self.right, self.falling)

    def support(self, *, tolerance: float = SUPPORT_TOLERANCE) -> tuple[float, float]:
        """Return ``(-inf, inf)`` (a conservative bound)."""
        return (-_INF, _INF)


class SigmoidDifference(_TwoSigmoids):
    """``|sigmoid(x; left, rising) - sigmoid(x; right, falling)|``.

    Examples
    --------
    >>> SigmoidDifference(left=-1, rising=10, falling=10, right=1).membership([0.0]).round(6)
    array([0.999909])
    """

    type: Literal["sigmoid_difference"] = "sigmoid_difference"

    def _shape(self, x: "FloatArray") -> "FloatArray":
        import numpy as np

        a, b = self._pair(x)
        return np.abs(a - b)


class SigmoidProduct(_TwoSigmoids):
    """``sigmoid(x; left, rising) * sigmoid(x; right, falling)``.

    Examples
    --------
    >>> SigmoidProduct(left=-1, rising=10, falling=-10, right=1).membership([0.0]).round(6)
    array([0.999909])
    """

    type: Literal["sigmoid_product"] = "sigmoid_product"

    def _shape(self, x: "FloatArray") -> "FloatArray":
        a, b = self._pair(x)
        return a * b


class Arc(_StartEnd):
    """Quarter circle from 0 at ``start`` to 1 at ``end`` (flat 1 beyond ``end``).

    Examples
    --------
    >>> Arc(start=0, end=1).membership([0.0, 0.5, 1.0, 2.0]).round(6)
    array([0.      , 0.866025, 1.      , 1.      ])
    """

    type: Literal["arc"] = "arc"
    monotonic = True

    def _shape(self, x: "FloatArray") -> "FloatArray":
        import numpy as np

        s, e = self.start, self.end
        r = e - s
        c = s + r  # fuzzylite's centre: equal to e up to rounding, which decides x == e
        lo, hi = min(s, c), max(s, c)
        arc = np.sqrt(r**2 - np.square(x - c)) / abs(r)
        beyond = x > e if s < e else x < e
        return np.where((x >= lo) & (x <= hi), arc, np.where(beyond, 1.0, 0.0))

    def support(self, *, tolerance: float = SUPPORT_TOLERANCE) -> tuple[float, float]:
        """Return the half-line from ``start`` towards ``end``."""
        return (self.start, _INF) if self.start < self.end else (-_INF, self.start)

    def _inverse(self, y: "FloatArray") -> "FloatArray":
        import numpy as np

        r = self.end - self.start
        sign = -1.0 if self.start < self.end else 1.0
        c = self.start + r
        out: FloatArray = c + sign * np.sqrt(r**2 - np.square(y * r / self.height))
        return out


class SemiEllipse(_Ordered):
    """Half ellipse over ``[start, end]`` with height 1 at the midpoint.

    Examples
    --------
    >>> SemiEllipse(start=0, end=2).membership([0.0, 1.0, 3.0])
    array([0., 1., 0.])
    """

    type: Literal["semi_ellipse"] = "semi_ellipse"

    def _shape(self, x: "FloatArray") -> "FloatArray":
        import numpy as np

        r = 0.5 * (self.end - self.start)
        c = self.start + r
        inside = (x >= self.start) & (x <= self.end)
        return np.where(inside, np.sqrt(r**2 - np.square(x - c)) / r, 0.0)

    def support(self, *, tolerance: float = SUPPORT_TOLERANCE) -> tuple[float, float]:
        """Return ``(start, end)``."""
        return (self.start, self.end)


@lru_cache(maxsize=256)
def _parsed(text: str) -> "Formula":
    from fuzzyrled.formula import parse_formula  # only rulesets with a formula need the parser

    return parse_formula(text)


class Function(MembershipTerm):
    """A membership (or, in a weighted output, a level) given by a formula.

    As a fuzzy set the formula reads the point ``x``; in a weighted (Sugeno) output it may also
    read input variables and outputs defined before this one, and ``x`` is then the activation
    degree (fuzzylite's ``Function`` term). Its values are not clipped to ``[0, 1]``. See
    :mod:`fuzzyrled.formula` for the grammar; nothing is ever passed to ``eval``.

    Examples
    --------
    >>> Function(formula="1 - abs(x)").membership([-0.5, 0.0, 2.0])
    array([ 0.5,  1. , -1. ])
    """

    type: Literal["function"] = "function"
    formula: str

    @field_validator("formula")
    @classmethod
    def _parses(cls, value: str) -> str:
        _parsed(value)
        return value

    @property
    def parsed(self) -> "Formula":
        """The parsed formula."""
        return _parsed(self.formula)

    @property
    def variables(self) -> frozenset[str]:
        """The names the formula reads besides ``x``."""
        return self.parsed.variables - {"x"}

    def _shape(self, x: "FloatArray") -> "FloatArray":
        import numpy as np

        if self.variables:
            raise InputError(
                f"formula '{self.formula}' reads {sorted(self.variables)}: evaluate it with "
                "Function.evaluate(env)"
            )
        return np.broadcast_to(self.parsed.evaluate({"x": x}), x.shape)

    def evaluate(self, env: "dict[str, FloatArray]") -> "FloatArray":
        """Return ``height * formula`` with the names bound by ``env`` (``x`` included).

        Parameters
        ----------
        env : dict of str to ndarray
            Arrays broadcastable together, one per name the formula reads.

        Returns
        -------
        ndarray
            The broadcast values.
        """
        value: FloatArray = self.height * self.parsed.evaluate(env)
        return value

    def support(self, *, tolerance: float = SUPPORT_TOLERANCE) -> tuple[float, float]:
        """Return ``(-inf, inf)`` (a formula is not analysed)."""
        return (-_INF, _INF)
