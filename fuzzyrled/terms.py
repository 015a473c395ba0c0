"""Membership-function families: frozen, validated pydantic models, vectorised over ``x``.

Every family is a :class:`TermBase` subclass whose ``type`` field names it in a ruleset file
(``type: triangle``); :data:`Term` is the discriminated union of all of them and
:data:`TERM_TYPES` maps each name to its class. Two groups exist:

- *membership* families (:class:`MembershipTerm`: triangle, trapezoid, gaussian, bell, sigmoid,
  points, and fuzzylite's further families in :mod:`fuzzyrled.terms_extra`: ramp, rectangle,
  s_shape, z_shape, pi_shape, cosine, concave, spike, binary, gaussian_product,
  sigmoid_difference, sigmoid_product, arc, semi_ellipse, function) map a crisp value to a degree
  in ``[0, height]`` with ``0 <= height <= 1`` (a ``function`` formula is not bounded);
- *Sugeno* output levels (:class:`Constant`, :class:`Linear`) are evaluated from the inputs by
  :meth:`Constant.evaluate` / :meth:`Linear.evaluate` (see :func:`is_sugeno_term`).

Semantics follow fuzzylite 8 (``fuzzylite.term``) so that results agree with pyfuzzylite, with two
deliberate differences: parameters are validated (ordered vertices, positive widths, finite
numbers), and a NaN input always gives a NaN membership, also for :class:`Constant`.

Numbers are read strictly: ``True`` or ``"1.5"`` are refused, but the strings ``"inf"``,
``"-inf"`` (and ``"+inf"``, ``".inf"``, ``"-.inf"``, ``"infinity"``) are accepted where an
infinity is allowed, i.e. for open trapezoid shoulders.

To add a family: subclass :class:`MembershipTerm` (implement ``_shape`` and ``support``, plus
``piecewise_linear`` if it is piecewise linear, and ``monotonic = True`` with ``_inverse`` for
Tsukamoto), then list the class in ``_FAMILIES`` and in :data:`Term`. The base classes live in
:mod:`fuzzyrled.terms_base`.

numpy is imported inside the methods that compute (see :mod:`fuzzyrled.terms_base`): defining
and validating terms does not import it.
"""

import math
from collections.abc import Mapping
from typing import TYPE_CHECKING, Annotated, Final, Literal, TypeGuard

from pydantic import Field, field_validator, model_validator

from fuzzyrled.errors import InputError
from fuzzyrled.terms_base import (
    SUPPORT_TOLERANCE,
    ExtendedReal,
    MembershipTerm,
    Real,
    TermBase,
    _as_points,
)
from fuzzyrled.terms_extra import (
    Arc,
    Binary,
    Concave,
    Cosine,
    Function,
    GaussianProduct,
    PiShape,
    Ramp,
    Rectangle,
    SemiEllipse,
    SigmoidDifference,
    SigmoidProduct,
    Spike,
    SShape,
    ZShape,
)

if TYPE_CHECKING:
    from numpy.typing import ArrayLike

    from fuzzyrled.types import FloatArray

__all__ = [
    "SUPPORT_TOLERANCE",
    "TERM_TYPES",
    "Arc",
    "Bell",
    "Binary",
    "Concave",
    "Constant",
    "Cosine",
    "Function",
    "Gaussian",
    "GaussianProduct",
    "Linear",
    "MembershipTerm",
    "PiShape",
    "Points",
    "Ramp",
    "Rectangle",
    "SShape",
    "SemiEllipse",
    "Sigmoid",
    "SigmoidDifference",
    "SigmoidProduct",
    "Spike",
    "SugenoTerm",
    "Term",
    "TermBase",
    "Trapezoid",
    "Triangle",
    "ZShape",
    "is_sugeno_term",
]


class Triangle(MembershipTerm):
    r"""Triangle with feet ``a``, ``c`` and peak ``b`` (``a <= b <= c``, ``a < c``).

    .. math:: \mu(x) = \max\left(0, \min\left(\frac{x-a}{b-a}, \frac{c-x}{c-b}\right)\right)

    A vertical side is allowed (``a == b`` or ``b == c``); the membership at the peak is then 1.

    Examples
    --------
    >>> Triangle(a=0, b=1, c=3).membership([-1.0, 0.5, 1.0, 2.0, 3.0])
    array([0. , 0.5, 1. , 0.5, 0. ])
    """

    type: Literal["triangle"] = "triangle"
    a: Real
    b: Real
    c: Real

    @model_validator(mode="after")
    def _check_order(self) -> "Triangle":
        if not (self.a <= self.b <= self.c and self.a < self.c):
            raise ValueError(
                f"expected a <= b <= c with a < c, got a={self.a}, b={self.b}, c={self.c}"
            )
        return self

    def _shape(self, x: "FloatArray") -> "FloatArray":
        import numpy as np

        a, b, c = self.a, self.b, self.c
        rising = (x - a) / (b - a)
        falling = (c - x) / (c - b)
        inner = np.where(x == b, 1.0, np.where(x < b, rising, falling))
        return np.where((x < a) | (x > c), 0.0, inner)

    def support(self, *, tolerance: float = SUPPORT_TOLERANCE) -> tuple[float, float]:
        """Return ``(a, c)``."""
        return (self.a, self.c)

    def piecewise_linear(self) -> "tuple[FloatArray, FloatArray]":
        """Return ``([a, b, c], [0, h, 0])``; a vertical right side ends just above ``c``."""
        import numpy as np

        right = np.nextafter(self.c, np.inf) if self.b == self.c else self.c
        xs = np.array([self.a, self.b, right])
        return xs, self.height * np.array([0.0, 1.0, 0.0])


class Trapezoid(MembershipTerm):
    r"""Trapezoid with feet ``a``, ``d`` and plateau ``[b, c]`` (``a <= b <= c <= d``, ``a < d``).

    Open shoulders: ``a = b = -inf`` gives membership 1 for all ``x <= c``; ``c = d = +inf``
    gives 1 for all ``x >= b`` (``a = -inf`` alone, or ``d = +inf`` alone, means the same).
    No other infinities are allowed.

    Examples
    --------
    >>> Trapezoid(a=0, b=1, c=2, d=4).membership([0.5, 1.5, 3.0, 5.0])
    array([0.5, 1. , 0.5, 0. ])
    >>> Trapezoid(a="-inf", b="-inf", c=0, d=1).membership([-1e9, 0.25])
    array([1.  , 0.75])
    """

    type: Literal["trapezoid"] = "trapezoid"
    a: ExtendedReal
    b: ExtendedReal
    c: ExtendedReal
    d: ExtendedReal

    @model_validator(mode="after")
    def _check_order(self) -> "Trapezoid":
        bad = [f"{k}={v}" for k, v in (("a", self.a), ("b", self.b)) if v == math.inf]
        bad += [f"{k}={v}" for k, v in (("c", self.c), ("d", self.d)) if v == -math.inf]
        if bad:
            raise ValueError(
                "expected a, b finite or -inf and c, d finite or +inf (open shoulders), "
                f"got {', '.join(bad)}"
            )
        if not (self.a <= self.b <= self.c <= self.d and self.a < self.d):
            raise ValueError(
                "expected a <= b <= c <= d with a < d, "
                f"got a={self.a}, b={self.b}, c={self.c}, d={self.d}"
            )
        return self

    def _shape(self, x: "FloatArray") -> "FloatArray":
        import numpy as np

        a, b, c, d = self.a, self.b, self.c, self.d
        rising = (x - a) / (b - a)
        falling = (d - x) / (d - c)
        top = ((b <= x) & (x <= c)) | ((a == -math.inf) & (x < b)) | ((d == math.inf) & (x > c))
        inner = np.where(top, 1.0, np.where(x < b, rising, falling))
        return np.where((x < a) | (x > d), 0.0, inner)

    def support(self, *, tolerance: float = SUPPORT_TOLERANCE) -> tuple[float, float]:
        """Return ``(a, d)`` (infinite for an open shoulder)."""
        return (self.a, self.d)

    def piecewise_linear(self) -> "tuple[FloatArray, FloatArray]":
        """Return the finite vertices with their memberships; shoulders become flat ends."""
        import numpy as np

        pts: list[tuple[float, float]] = []
        if self.a != -math.inf:
            pts += [(self.a, 0.0), (self.b, 1.0)]
        if self.d != math.inf:
            right = float(np.nextafter(self.d, np.inf)) if self.c == self.d else self.d
            pts += [(self.c, 1.0), (right, 0.0)]
        if not pts:  # both shoulders open: membership 1 everywhere
            pts = [(0.0, 1.0), (1.0, 1.0)]
        xs, ys = (np.array(v) for v in zip(*pts, strict=True))
        return xs, self.height * ys


class Gaussian(MembershipTerm):
    r"""Gaussian bell ``exp(-(x - mean)^2 / (2 sigma^2))``, ``sigma > 0``.

    Examples
    --------
    >>> Gaussian(mean=1, sigma=2).membership([1.0, 3.0]).round(6)
    array([1.      , 0.606531])
    """

    type: Literal["gaussian"] = "gaussian"
    mean: Real
    sigma: Real

    @field_validator("sigma")
    @classmethod
    def _check_sigma(cls, value: float) -> float:
        if value <= 0.0:
            raise ValueError(f"expected sigma > 0, got {value}")
        return value

    def _shape(self, x: "FloatArray") -> "FloatArray":
        import numpy as np

        return np.exp(-np.square(x - self.mean) / (2.0 * self.sigma**2))

    def support(self, *, tolerance: float = SUPPORT_TOLERANCE) -> tuple[float, float]:
        """Return where the shape is at least ``tolerance``: ``mean ± sigma sqrt(2 ln(1/tol))``."""
        half = self.sigma * math.sqrt(2.0 * math.log(1.0 / tolerance))
        return (self.mean - half, self.mean + half)


class Bell(MembershipTerm):
    r"""Generalised bell ``1 / (1 + |(x - center) / width|^(2 slope))``, width, slope > 0.

    Examples
    --------
    >>> Bell(center=0, width=2, slope=1).membership([0.0, 2.0, 4.0])
    array([1. , 0.5, 0.2])
    """

    type: Literal["bell"] = "bell"
    center: Real
    width: Real
    slope: Real

    @field_validator("width", "slope")
    @classmethod
    def _check_positive(cls, value: float) -> float:
        if value <= 0.0:
            raise ValueError(f"expected a number > 0, got {value}")
        return value

    def _shape(self, x: "FloatArray") -> "FloatArray":
        import numpy as np

        return 1.0 / (1.0 + np.power(np.abs((x - self.center) / self.width), 2.0 * self.slope))

    def support(self, *, tolerance: float = SUPPORT_TOLERANCE) -> tuple[float, float]:
        """Return where the shape is at least ``tolerance`` (infinite for very flat bells)."""
        exponent = math.log(1.0 / tolerance - 1.0) / (2.0 * self.slope)
        half = self.width * math.exp(exponent) if exponent < 700.0 else math.inf
        return (self.center - half, self.center + half)


class Sigmoid(MembershipTerm):
    r"""Sigmoid ``1 / (1 + exp(-slope (x - center)))``; ``slope != 0`` (negative: falling).

    Computed without overflow for any ``x``.

    Examples
    --------
    >>> Sigmoid(center=0, slope=2).membership([-1e6, 0.0, 1e6])
    array([0. , 0.5, 1. ])
    """

    type: Literal["sigmoid"] = "sigmoid"
    center: Real
    slope: Real

    @field_validator("slope")
    @classmethod
    def _check_slope(cls, value: float) -> float:
        if value == 0.0:
            raise ValueError(f"expected a non-zero slope, got {value}")
        return value

    def _shape(self, x: "FloatArray") -> "FloatArray":
        import numpy as np

        z = self.slope * (x - self.center)
        e = np.exp(-np.abs(z))
        return np.where(z >= 0.0, 1.0 / (1.0 + e), e / (1.0 + e))

    def support(self, *, tolerance: float = SUPPORT_TOLERANCE) -> tuple[float, float]:
        """Return the half-line where the shape is at least ``tolerance``."""
        edge = self.center - math.log(1.0 / tolerance - 1.0) / self.slope
        return (edge, math.inf) if self.slope > 0 else (-math.inf, edge)

    monotonic = True

    def _inverse(self, y: "FloatArray") -> "FloatArray":
        import numpy as np

        out: FloatArray = self.center + np.log(self.height / y - 1.0) / -self.slope
        return out


_PointList = tuple[tuple[float, float], ...]


class Points(MembershipTerm):
    """Piecewise-linear set through ``points`` ``(x, y)``; end values hold outside.

    ``x`` is non-decreasing (a repeated ``x`` makes a vertical step), ``y`` in ``[0, 1]``; at
    least two points. Equal to fuzzylite's ``Discrete`` term.

    Examples
    --------
    >>> Points(points=[(0, 0), (1, 1), (3, 0.5)]).membership([-5.0, 0.5, 2.0, 9.0])
    array([0.  , 0.5 , 0.75, 0.5 ])
    """

    type: Literal["points"] = "points"
    points: tuple[tuple[Real, Real], ...]

    @field_validator("points")
    @classmethod
    def _check_points(cls, value: _PointList) -> _PointList:
        if len(value) < 2:
            raise ValueError(f"expected at least 2 points, got {len(value)}")
        for i in range(1, len(value)):
            if value[i][0] < value[i - 1][0]:
                raise ValueError(
                    f"expected non-decreasing x, got x={value[i][0]} at points[{i}] "
                    f"after x={value[i - 1][0]}"
                )
        for i, (_, y) in enumerate(value):
            if not 0.0 <= y <= 1.0:
                raise ValueError(f"expected y in [0, 1], got y={y} at points[{i}]")
        return value

    def _xy(self) -> "tuple[FloatArray, FloatArray]":
        import numpy as np

        arr = np.array(self.points, dtype=float)
        return arr[:, 0], arr[:, 1]

    def _shape(self, x: "FloatArray") -> "FloatArray":
        import numpy as np

        xs, ys = self._xy()
        return np.interp(x, xs, ys)

    def support(self, *, tolerance: float = SUPPORT_TOLERANCE) -> tuple[float, float]:
        """Return the closure of where the membership is positive; ``(nan, nan)`` if nowhere."""
        # Plain Python: validating a ruleset checks supports, and should not import numpy.
        positive = [i for i, (_, y) in enumerate(self.points) if y > 0.0]
        if not positive:
            return (math.nan, math.nan)
        first, last = positive[0], positive[-1]
        lo = -math.inf if first == 0 else float(self.points[first - 1][0])
        hi = math.inf if last == len(self.points) - 1 else float(self.points[last + 1][0])
        return (lo, hi)

    def piecewise_linear(self) -> "tuple[FloatArray, FloatArray]":
        """Return the points themselves (heights scaled)."""
        xs, ys = self._xy()
        return xs, self.height * ys


class Constant(TermBase):
    """Zero-order Sugeno output level ``value``.

    ``membership(x)`` is ``value`` everywhere (fuzzylite's semantics, not clipped to [0, 1]),
    except NaN where ``x`` is NaN.

    Examples
    --------
    >>> Constant(value=-2.5).evaluate({}, 3)
    array([-2.5, -2.5, -2.5])
    """

    type: Literal["constant"] = "constant"
    value: Real

    def membership(self, x: "ArrayLike") -> "FloatArray":
        """Return ``value`` with the shape of ``np.atleast_1d(x)`` (NaN where ``x`` is NaN)."""
        import numpy as np

        points = _as_points(x)
        y: FloatArray = np.where(np.isnan(points), np.nan, self.value)
        return y

    def evaluate(self, inputs: "Mapping[str, ArrayLike]", n: int) -> "FloatArray":
        """Return the output level for a batch of ``n`` points.

        Parameters
        ----------
        inputs : mapping of str to array_like
            Input values by variable name (unused).
        n : int
            Batch size.

        Returns
        -------
        ndarray, shape (n,)
            ``value`` everywhere.
        """
        import numpy as np

        return np.full(n, self.value)

    def support(self, *, tolerance: float = SUPPORT_TOLERANCE) -> tuple[float, float]:
        """Return ``(-inf, inf)``."""
        return (-math.inf, math.inf)


class Linear(TermBase):
    r"""First-order Sugeno output ``z = sum_i coefficients[i] * inputs[i] + constant``.

    A linear term has no membership function (:meth:`membership` raises ``TypeError``).

    Examples
    --------
    >>> term = Linear(coefficients={"d": 2.0, "e": -1.0}, constant=0.5)
    >>> term.evaluate({"d": [1.0, 2.0], "e": [0.0, 3.0]}, 2)
    array([2.5, 1.5])
    """

    type: Literal["linear"] = "linear"
    coefficients: dict[str, Real] = Field(default_factory=dict)
    constant: Real = 0.0

    def __hash__(self) -> int:
        return hash((self.type, tuple(sorted(self.coefficients.items())), self.constant))

    def membership(self, x: "ArrayLike") -> "FloatArray":
        """Raise ``TypeError``: a linear term is evaluated from the inputs, see :meth:`evaluate`."""
        raise TypeError(
            "a linear term has no membership function; evaluate it with Linear.evaluate(inputs, n)"
        )

    def evaluate(self, inputs: "Mapping[str, ArrayLike]", n: int) -> "FloatArray":
        """Return the output level for a batch of ``n`` points.

        Parameters
        ----------
        inputs : mapping of str to array_like
            Input values by variable name, each broadcastable to shape (n,).
        n : int
            Batch size.

        Returns
        -------
        ndarray, shape (n,)
            ``sum(coefficients[name] * inputs[name]) + constant``.

        Raises
        ------
        InputError
            When an input named in ``coefficients`` is missing from ``inputs``.
        """
        import numpy as np

        missing = [name for name in self.coefficients if name not in inputs]
        if missing:
            raise InputError(
                f"expected values for inputs {missing} of a linear term, "
                f"got inputs {sorted(inputs)}"
            )
        total = np.zeros(n)
        for name, coefficient in self.coefficients.items():
            total = total + coefficient * np.broadcast_to(np.asarray(inputs[name], float), (n,))
        return total + self.constant

    def support(self, *, tolerance: float = SUPPORT_TOLERANCE) -> tuple[float, float]:
        """Return ``(-inf, inf)``."""
        return (-math.inf, math.inf)


SugenoTerm = Constant | Linear
"""The Takagi–Sugeno output levels."""


def is_sugeno_term(term: TermBase) -> TypeGuard[Constant | Linear]:
    """Return whether ``term`` is a Sugeno output level (constant or linear).

    Examples
    --------
    >>> is_sugeno_term(Constant(value=1.0)), is_sugeno_term(Triangle(a=0, b=1, c=2))
    (True, False)
    """
    return isinstance(term, Constant | Linear)


Term = Annotated[
    Triangle
    | Trapezoid
    | Gaussian
    | Bell
    | Sigmoid
    | Constant
    | Linear
    | Points
    | Ramp
    | Rectangle
    | SShape
    | ZShape
    | PiShape
    | Cosine
    | Concave
    | Spike
    | Binary
    | GaussianProduct
    | SigmoidDifference
    | SigmoidProduct
    | Arc
    | SemiEllipse
    | Function,
    Field(discriminator="type"),
]
"""Any term, discriminated by its ``type`` field (for pydantic models and ``TypeAdapter``)."""

_FAMILIES: Final[tuple[type[TermBase], ...]] = (
    Triangle,
    Trapezoid,
    Gaussian,
    Bell,
    Sigmoid,
    Constant,
    Linear,
    Points,
    Ramp,
    Rectangle,
    SShape,
    ZShape,
    PiShape,
    Cosine,
    Concave,
    Spike,
    Binary,
    GaussianProduct,
    SigmoidDifference,
    SigmoidProduct,
    Arc,
    SemiEllipse,
    Function,
)

TERM_TYPES: Final[dict[str, type[TermBase]]] = {
    family.model_fields["type"].default: family for family in _FAMILIES
}
"""The registry of term families: ``type`` name -> class, in declaration order."""
