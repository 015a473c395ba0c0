"""What the figures share: a figure outside pyplot, axis labels, colours, name checks.

matplotlib is imported inside the functions, so importing this module costs nothing.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import ArrayLike

from fuzzyrled.errors import InputError, suggest

if TYPE_CHECKING:
    from matplotlib.colors import Colormap, Normalize
    from matplotlib.figure import Figure

__all__ = [
    "FIRE",
    "MARK",
    "RANGE_SHADE",
    "RESOLUTION",
    "axis_label",
    "format_number",
    "level_norm",
    "new_figure",
    "require_name",
    "term_colors",
]

RESOLUTION = 501
"""Sample points of a membership curve across its variable's range."""

RANGE_SHADE = "0.94"
"""Grey behind a variable's range."""

FIRE = "#f2b705"
"""Fill of fired antecedents and implied consequents."""

MARK = "#c0392b"
"""Colour of input and crisp-output markers."""


def new_figure(width: float, height: float) -> Figure:
    """A constrained-layout figure of ``width`` by ``height`` inches, outside pyplot."""
    from matplotlib.figure import Figure

    return Figure(figsize=(width, height), layout="constrained")


def axis_label(name: str, units: str) -> str:
    """``name [units]``, or the name alone without units."""
    return f"{name} [{units}]" if units else name


def format_number(value: float, spec: str = "g") -> str:
    """``value`` formatted with ``spec``, never as ``-0`` (a negative zero, or one rounded to it).

    Examples
    --------
    >>> format_number(-0.0), format_number(-1e-17, ".2f"), format_number(-0.25)
    ('0', '0.00', '-0.25')
    """
    text = format(value, spec)
    return text[1:] if text.startswith("-") and float(text) == 0.0 else text


def term_colors(n: int) -> list[Any]:
    """``n`` line colours, one per term (``tab10``, repeating)."""
    from matplotlib import colormaps

    cmap = colormaps["tab10"]
    return [cmap(i % 10) for i in range(n)]


def require_name(name: str, choices: Sequence[str], what: str) -> None:
    """Raise :class:`~fuzzyrled.errors.InputError` when ``name`` is not one of ``choices``."""
    if name not in choices:
        raise InputError(
            f"unknown {what} '{name}' (expected one of {', '.join(choices)}"
            f"{suggest(name, choices)})"
        )


def level_norm(lo: float, hi: float, values: ArrayLike = ()) -> tuple[Colormap, Normalize]:
    """Colour map and normalisation of output levels over ``[lo, hi]`` (widened to ``values``).

    Diverging (``RdBu_r``) and symmetric about 0 when the interval spans 0, ``viridis``
    otherwise.

    Examples
    --------
    >>> cmap, norm = level_norm(-1.0, 0.5)
    >>> cmap.name, norm.vmin, norm.vmax
    ('RdBu_r', -1.0, 1.0)
    """
    from matplotlib import colormaps
    from matplotlib.colors import Normalize

    finite = np.asarray(values, dtype=float).reshape(-1)
    finite = finite[np.isfinite(finite)]
    if finite.size:
        lo, hi = min(lo, float(finite.min())), max(hi, float(finite.max()))
    if lo < 0.0 < hi:
        top = max(-lo, hi)
        return colormaps["RdBu_r"], Normalize(-top, top)
    if lo == hi:
        lo, hi = lo - 0.5, hi + 0.5
    return colormaps["viridis"], Normalize(lo, hi)
