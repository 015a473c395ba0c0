"""Base classes of the membership-function families and their number types.

:class:`TermBase` is what every family shares (frozen pydantic model discriminated by ``type``);
:class:`MembershipTerm` adds the height and NaN handling of fuzzy sets, and the Tsukamoto hooks
(:attr:`MembershipTerm.monotonic`, :meth:`MembershipTerm.tsukamoto`). The families themselves live
in :mod:`fuzzyrled.terms` (the classic ones and the registry) and :mod:`fuzzyrled.terms_extra`
(fuzzylite's further families); both import from here, so neither imports the other's module
half-built.

numpy is imported inside the methods that compute, not at module level: building and validating
terms (what ``fuzzyrled validate`` does) then never pays for importing numpy. The term modules do
not use ``from __future__ import annotations`` (pydantic would evaluate each field annotation
from its string when a class is defined, a few milliseconds of every start); names that exist
only for the type checker are quoted where they appear.
"""

import math
import numbers
from abc import abstractmethod
from collections.abc import Callable
from typing import TYPE_CHECKING, Annotated, Any, ClassVar, Final

from pydantic import BaseModel, ConfigDict, GetCoreSchemaHandler, field_validator
from pydantic_core import core_schema

if TYPE_CHECKING:
    from numpy.typing import ArrayLike

    from fuzzyrled.types import FloatArray

__all__ = [
    "SUPPORT_TOLERANCE",
    "ExtendedReal",
    "MembershipTerm",
    "Real",
    "TermBase",
]

SUPPORT_TOLERANCE: Final[float] = 1e-6
"""Membership level below which a curved family (gaussian, bell, sigmoid) counts as outside its
support (relative to its height)."""

_INFINITY_WORDS: Final[dict[str, float]] = {
    word: sign * math.inf
    for sign, prefix in ((1.0, ""), (1.0, "+"), (-1.0, "-"))
    for word in (f"{prefix}inf", f"{prefix}.inf", f"{prefix}infinity")
}


def _number(value: object) -> object:
    """Accept real numbers (not bools) and the spelled-out infinities; refuse anything else."""
    if isinstance(value, str) and value.strip().lower() in _INFINITY_WORDS:
        return _INFINITY_WORDS[value.strip().lower()]
    if isinstance(value, bool) or not isinstance(value, numbers.Real):
        raise ValueError(f"expected a number, got {value!r}")
    try:
        return float(value)
    except OverflowError:  # an integer beyond the largest float (1.8e308)
        digits = len(str(abs(int(value))))  # type: ignore[call-overload]  # an int here
        raise ValueError(
            f"expected a number within ±1.8e308, got an integer of {digits} digits"
        ) from None


def _finite(value: float) -> float:
    if not math.isfinite(value):
        raise ValueError(f"expected a finite number, got {value}")
    return value


def _not_nan(value: float) -> float:
    if math.isnan(value):
        raise ValueError(f"expected a number or an infinity, got {value}")
    return value


class _Number:
    """Annotation of a float field: :func:`_number` before the float validation, ``check`` after.

    The same core schema as ``Annotated[float, BeforeValidator(_number), AfterValidator(check)]``
    (same checks, same errors, same JSON Schema), built without pydantic inspecting the
    signatures of both functions again for each of the hundred-odd such fields of a ruleset's
    validator: that inspection was a third of the time to build it.
    """

    __slots__ = ("check",)

    def __init__(self, check: Callable[[float], float]) -> None:
        self.check = check

    def __get_pydantic_core_schema__(
        self, source: Any, handler: GetCoreSchemaHandler
    ) -> core_schema.CoreSchema:
        inner = core_schema.no_info_before_validator_function(_number, handler(source))
        return core_schema.no_info_after_validator_function(self.check, inner)


Real = Annotated[float, _Number(_finite)]
"""A finite float (bools and strings refused)."""
ExtendedReal = Annotated[float, _Number(_not_nan)]
"""A float that may be infinite but not NaN."""


def _as_points(x: "ArrayLike") -> "FloatArray":
    """Convert ``x`` to a float array of at least one dimension (a scalar is a batch of one)."""
    import numpy as np

    return np.atleast_1d(np.asarray(x, dtype=float))


def _plain(value: Any) -> Any:
    """Turn tuples into lists recursively, for YAML-friendly output."""
    if isinstance(value, tuple | list):
        return [_plain(v) for v in value]
    if isinstance(value, dict):
        return {k: _plain(v) for k, v in value.items()}
    return value


class TermBase(BaseModel):
    """Base of every term family: frozen, no extra fields, discriminated by ``type``.

    The validator of a family is built when the family is first used (``defer_build``): a
    ruleset's validator includes those of its terms, so most families never need their own.
    """

    model_config = ConfigDict(frozen=True, extra="forbid", defer_build=True)

    type: str

    @abstractmethod
    def membership(self, x: "ArrayLike") -> "FloatArray":
        """Return the membership of every element of ``x``, shaped like ``np.atleast_1d(x)``."""

    @abstractmethod
    def support(self, *, tolerance: float = SUPPORT_TOLERANCE) -> tuple[float, float]:
        """Return the closed interval ``(lo, hi)`` outside which the membership is (nearly) 0."""

    def piecewise_linear(self) -> "tuple[FloatArray, FloatArray] | None":
        """Return breakpoints ``(xs, ys)`` with ``np.interp(x, xs, ys) == membership(x)``, or None.

        Returns
        -------
        tuple of ndarray, shape (P,) each, or None
            Non-decreasing ``xs`` and the membership ``ys`` there, with the end values holding
            outside ``[xs[0], xs[-1]]``; ``None`` for curved and Sugeno families.
        """
        return None

    def to_params(self) -> dict[str, Any]:
        """Return the YAML-friendly dict of this term: ``type`` first, no default values.

        Examples
        --------
        >>> from fuzzyrled.terms import Triangle
        >>> Triangle(a=0, b=1, c=2).to_params()
        {'type': 'triangle', 'a': 0.0, 'b': 1.0, 'c': 2.0}
        """
        fields = self.model_dump(exclude_defaults=True, exclude={"type"})
        if "height" in fields:  # after the family's own parameters
            fields["height"] = fields.pop("height")
        return {"type": self.type, **_plain(fields)}


class MembershipTerm(TermBase):
    """A fuzzy set: ``membership(x) = height * shape(x)`` with values in ``[0, 1]``.

    Attributes
    ----------
    height : float
        Scale of the membership function, in ``[0, 1]`` (fuzzylite's term height); default 1.
    """

    height: Real = 1.0

    @field_validator("height")
    @classmethod
    def _check_height(cls, value: float) -> float:
        if not 0.0 <= value <= 1.0:
            raise ValueError(f"expected height in [0, 1], got {value}")
        return value

    @abstractmethod
    def _shape(self, x: "FloatArray") -> "FloatArray":
        """Return the unscaled membership of ``x`` (any value at NaN entries: they are masked)."""

    def membership(self, x: "ArrayLike") -> "FloatArray":
        """Return the membership degree of every element of ``x``.

        Parameters
        ----------
        x : array_like
            Crisp values, any shape, in the variable's unit.

        Returns
        -------
        ndarray, shape of ``np.atleast_1d(x)``
            Degrees in ``[0, height]``; NaN where ``x`` is NaN.
        """
        import numpy as np

        points = _as_points(x)
        with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
            shape = self._shape(points)
        y: FloatArray = self.height * np.where(np.isnan(points), np.nan, shape)
        return y

    monotonic: ClassVar[bool] = False
    """Whether the family is monotonic, so that Tsukamoto inference can invert it."""

    def _inverse(self, y: "FloatArray") -> "FloatArray":
        raise TypeError(f"a '{self.type}' term is not monotonic: it has no Tsukamoto inverse")

    def tsukamoto(self, y: "ArrayLike") -> "FloatArray":
        """Return the crisp value where a monotonic term reaches the degree ``y``.

        Tsukamoto inference weights each rule's output by the abscissa where its (monotonic)
        consequent term takes the rule's activation degree. The formulas are fuzzylite's
        (``Term.tsukamoto``), including its results outside the term's support: a degree of 0
        or 1 on a sigmoid gives an infinity, as in fuzzylite.

        Parameters
        ----------
        y : array_like
            Activation degrees, any shape.

        Returns
        -------
        ndarray, shape of ``np.atleast_1d(y)``
            The abscissas, in the variable's unit.

        Raises
        ------
        TypeError
            For a family that is not monotonic (``monotonic`` is False).
        """
        import numpy as np

        degrees = _as_points(y)
        with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
            return self._inverse(degrees)
