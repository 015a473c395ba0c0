"""Control surfaces: a controller evaluated on a grid (:func:`surface`), then drawn.

:func:`surface` computes (one vectorised call of the controller) and returns a :class:`Surface`;
:func:`plot_surface_heatmap`, :func:`plot_surface_3d` and :func:`plot_surface` draw one.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from functools import partial
from typing import TYPE_CHECKING, Any

import numpy as np

from fuzzyrled.errors import InputError
from fuzzyrled.plots.style import (
    axis_label,
    format_number,
    level_norm,
    new_figure,
    require_name,
)
from fuzzyrled.types import FloatArray

if TYPE_CHECKING:
    from matplotlib.axes import Axes
    from matplotlib.figure import Figure
    from mpl_toolkits.mplot3d.axes3d import Axes3D  # type: ignore[import-untyped]

    from fuzzyrled.engine import Controller

__all__ = ["Surface", "plot_surface", "plot_surface_3d", "plot_surface_heatmap", "surface"]


@dataclass(frozen=True)
class Surface:
    """A controller output sampled on a grid of two inputs, the others held fixed.

    Attributes
    ----------
    x, y : ndarray, shape (n, n)
        The grid (``numpy.meshgrid`` order: ``x[i, j]`` varies with ``j``), in the inputs' units.
    z : ndarray, shape (n, n)
        The output at each grid point, in the output's unit.
    x_name, y_name, z_name : str
        Input and output names.
    x_units, y_units, z_units : str
        Their units.
    z_range : (float, float)
        The output variable's range (colour limits).
    fixed : dict of str to float
        Values of the other inputs.
    """

    x: FloatArray
    y: FloatArray
    z: FloatArray
    x_name: str
    y_name: str
    z_name: str
    x_units: str = ""
    y_units: str = ""
    z_units: str = ""
    z_range: tuple[float, float] = (0.0, 1.0)
    fixed: dict[str, float] = field(default_factory=dict)

    @property
    def title(self) -> str:
        """``F(d, e)``, with the fixed inputs: ``tip(service, food) | x = 1``."""
        text = f"{self.z_name}({self.x_name}, {self.y_name})"
        if self.fixed:
            text += " | " + ", ".join(f"{k} = {v:g}" for k, v in self.fixed.items())
        return text


def surface(
    ctl: Controller,
    *,
    x: str | None = None,
    y: str | None = None,
    output: str | None = None,
    fixed: Mapping[str, float] | None = None,
    n: int = 101,
    progress: Callable[[int], None] | None = None,
) -> Surface:
    """Sample a controller output on an ``n × n`` grid over the ranges of two inputs.

    The whole grid is one vectorised call of the controller. With ``progress`` the grid is
    evaluated in blocks of rows (same numbers: the controller evaluates rows independently) and
    ``progress(rows_done)`` is called after each block.

    Parameters
    ----------
    ctl : Controller
    x, y : str, optional
        The inputs along the horizontal and vertical axes; the first two inputs by default.
    output : str, optional
        The output to sample; the first by default.
    fixed : mapping of str to float, optional
        Values of the other inputs; an input not given is held at the middle of its range.
    n : int
        Grid points per axis, at least 2.
    progress : callable, optional
        Called with the number of grid rows evaluated so far.

    Returns
    -------
    Surface

    Raises
    ------
    fuzzyrled.errors.InputError
        Unknown or repeated names, fewer than two inputs, ``n < 2``, bad fixed values.

    Examples
    --------
    >>> import fuzzyrled
    >>> ctl = fuzzyrled.compile(fuzzyrled.load_builtin("tipper"))
    >>> s = surface(ctl, n=3)
    >>> s.x[0].tolist(), s.y[:, 0].tolist()
    ([0.0, 5.0, 10.0], [0.0, 5.0, 10.0])
    """
    inputs = list(ctl.inputs)
    if len(inputs) < 2:
        raise InputError(
            f"a control surface needs two inputs; ruleset '{ctl.ruleset.name}' has "
            f"{len(inputs)} ({', '.join(inputs)})"
        )
    x = inputs[0] if x is None else x
    y = (inputs[1] if x != inputs[1] else inputs[0]) if y is None else y
    output = ctl.outputs[0] if output is None else output
    require_name(x, inputs, "input")
    require_name(y, inputs, "input")
    require_name(output, list(ctl.outputs), "output")
    if x == y:
        raise InputError(f"x and y are both '{x}': expected two different inputs")
    if int(n) < 2:
        raise InputError(f"expected at least 2 grid points per axis, got n={n}")
    held = _fixed_values(ctl, x, y, fixed or {})
    xv, yv = (ctl.ruleset.inputs[name] for name in (x, y))
    xs = np.linspace(*xv.range, int(n))
    ys = np.linspace(*yv.range, int(n))
    gx, gy = np.meshgrid(xs, ys)
    block = len(ys) if progress is None else max(1, 65_536 // len(xs))
    z = np.empty_like(gx)
    for start in range(0, len(ys), block):
        rows = slice(start, start + block)
        z[rows] = ctl({x: gx[rows], y: gy[rows], **held})[output]
        if progress is not None:
            progress(min(start + block, len(ys)))
    out = ctl.ruleset.outputs[output]
    return Surface(
        x=gx,
        y=gy,
        z=z,
        x_name=x,
        y_name=y,
        z_name=output,
        x_units=xv.units,
        y_units=yv.units,
        z_units=out.units,
        z_range=out.range,
        fixed=held,
    )


def _fixed_values(ctl: Controller, x: str, y: str, fixed: Mapping[str, float]) -> dict[str, float]:
    others = [name for name in ctl.inputs if name not in (x, y)]
    for name in fixed:
        if name in (x, y):
            raise InputError(f"input '{name}' is an axis of the surface; it cannot be fixed")
        require_name(name, others, "input to fix")
    held = {}
    for name in others:
        lo, hi = ctl.ruleset.inputs[name].range
        value = float(fixed.get(name, 0.5 * (lo + hi)))
        if not math.isfinite(value):
            raise InputError(f"fixed input '{name}': expected a finite number, got {value}")
        held[name] = value
    return held


def _jumps(z: FloatArray, step: float) -> np.ndarray[Any, np.dtype[np.bool_]]:
    """Grid points beside a jump of more than ``step`` (contours would pile up there)."""
    mask = ~np.isfinite(z)
    across = np.abs(np.diff(z, axis=1)) > step
    down = np.abs(np.diff(z, axis=0)) > step
    mask[:, 1:] |= across
    mask[:, :-1] |= across
    mask[1:] |= down
    mask[:-1] |= down
    return mask


def _contour_label(level: float, *, scale: float) -> str:
    """A contour's label (``%g``): ``0`` for a level within rounding of 0 at ``scale``.

    Not ``-0`` or ``-2.8e-17``, which the contour levels of a surface spanning 0 can be.
    """
    return format_number(0.0 if abs(level) < 1e-9 * scale else level)


def plot_surface_heatmap(s: Surface, *, ax: Axes | None = None, levels: int = 9) -> Axes:
    """Draw a surface as a heatmap with labelled contour lines and a colour bar.

    Parameters
    ----------
    s : Surface
    ax : matplotlib.axes.Axes, optional
        Where to draw; a new figure when omitted.
    levels : int
        Approximate number of contour lines.

    Returns
    -------
    matplotlib.axes.Axes

    Examples
    --------
    >>> import fuzzyrled
    >>> s = surface(fuzzyrled.compile(fuzzyrled.load_builtin("tipper")), n=11)
    >>> plot_surface_heatmap(s).get_xlabel()
    'service [score]'
    """
    from matplotlib.ticker import MaxNLocator

    if ax is None:
        ax = new_figure(5.6, 4.4).add_subplot()
    cmap, norm = level_norm(*s.z_range, s.z)
    mesh = ax.pcolormesh(s.x, s.y, s.z, cmap=cmap, norm=norm, shading="nearest", rasterized=True)
    finite = s.z[np.isfinite(s.z)]
    if finite.size and np.ptp(finite) > 0.0:
        ticks = MaxNLocator(levels).tick_values(float(finite.min()), float(finite.max()))
        inner = ticks[(ticks > finite.min()) & (ticks < finite.max())]
        if inner.size:
            z = np.ma.masked_array(s.z, mask=_jumps(s.z, 0.25 * float(np.ptp(finite))))
            lines = ax.contour(s.x, s.y, z, levels=inner, colors="k", linewidths=0.7)
            scale = float(np.abs(finite).max())
            ax.clabel(lines, fontsize=7, fmt=partial(_contour_label, scale=scale), inline=True)
    bar = ax.figure.colorbar(mesh, ax=ax, shrink=0.9)
    bar.set_label(axis_label(s.z_name, s.z_units))
    ax.set_xlabel(axis_label(s.x_name, s.x_units))
    ax.set_ylabel(axis_label(s.y_name, s.y_units))
    ax.set_title(s.title, fontsize=10)
    return ax


def plot_surface_3d(s: Surface, *, ax: Axes3D | None = None) -> Axes3D:
    """Draw a surface in 3-D.

    Parameters
    ----------
    s : Surface
    ax : mpl_toolkits.mplot3d.axes3d.Axes3D, optional
        A 3-D axes (``fig.add_subplot(projection="3d")``); a new figure when omitted.

    Returns
    -------
    mpl_toolkits.mplot3d.axes3d.Axes3D

    Examples
    --------
    >>> import fuzzyrled
    >>> s = surface(fuzzyrled.compile(fuzzyrled.load_builtin("tipper")), n=11)
    >>> plot_surface_3d(s).get_zlabel()
    'tip [%]'
    """
    from matplotlib.ticker import FuncFormatter, MaxNLocator

    if ax is None:
        ax = new_figure(5.6, 4.4).add_subplot(projection="3d")
    cmap, norm = level_norm(*s.z_range, s.z)
    count = min(s.z.shape[0], 60)
    ax.plot_surface(
        s.x,
        s.y,
        s.z,
        cmap=cmap,
        norm=norm,
        rcount=count,
        ccount=count,
        lw=0.15,
        edgecolor="0.25",
        antialiased=True,
    )
    for axis in (ax.xaxis, ax.yaxis, ax.zaxis):  # a few ticks: 3-D labels crowd each other
        axis.set_major_locator(MaxNLocator(5))
        axis.set_major_formatter(
            FuncFormatter(lambda v, _: format_number(v).replace("-", "\N{MINUS SIGN}"))
        )
    ax.set_xlabel(axis_label(s.x_name, s.x_units), labelpad=2)
    ax.set_ylabel(axis_label(s.y_name, s.y_units), labelpad=2)
    ax.set_zlabel(axis_label(s.z_name, s.z_units), labelpad=6)
    ax.tick_params(labelsize=8, pad=1)
    ax.view_init(elev=30, azim=-60)
    ax.set_box_aspect(None, zoom=0.95)
    ax.set_title(s.title, fontsize=10)
    return ax


def plot_surface(s: Surface, *, fig: Figure | None = None) -> Figure:
    """Draw a surface as a heatmap (left) and in 3-D (right), side by side.

    Examples
    --------
    >>> import fuzzyrled
    >>> s = surface(fuzzyrled.compile(fuzzyrled.load_builtin("tipper")), n=11)
    >>> len(plot_surface(s).axes)   # heatmap, colour bar, 3-D
    3
    """
    if fig is None:
        fig = new_figure(11.0, 4.4)
    plot_surface_heatmap(s, ax=fig.add_subplot(1, 2, 1))
    plot_surface_3d(s, ax=fig.add_subplot(1, 2, 2, projection="3d"))
    return fig
