"""Figures of rulesets and controllers: membership functions, control surfaces, rule tables, rules.

Computing and drawing are apart: :func:`surface` evaluates a controller on a grid (one vectorised
call) and returns a :class:`Surface`; the ``plot_*`` functions draw. Every drawing function takes
an ``ax`` (or ``fig``) to draw into and returns what it drew; without one it makes a new
:class:`matplotlib.figure.Figure` (no pyplot, no global state, so it works headless). Nothing here
calls ``show()``; save with ``fig.savefig("out.png")``.

One module per figure: :mod:`~fuzzyrled.plots.variables` (membership functions),
:mod:`~fuzzyrled.plots.surfaces` (control surfaces), :mod:`~fuzzyrled.plots.rule_table` and
:mod:`~fuzzyrled.plots.rule_viewer`; what they share is in :mod:`~fuzzyrled.plots.style`. This
package gathers their public functions. matplotlib is imported inside the functions: importing
:mod:`fuzzyrled.plots` costs nothing.

Colours: output levels (rule-table cells, control surfaces) use a diverging map centred at 0 when
the output range spans 0 (``RdBu_r``: positive red, negative blue) and ``viridis`` otherwise.

Examples
--------
>>> import fuzzyrled
>>> from fuzzyrled import plots
>>> ctl = fuzzyrled.compile(fuzzyrled.load_builtin("rled_avoidance"))
>>> s = plots.surface(ctl, x="d", y="e", output="F", n=21)
>>> s.z.shape
(21, 21)
>>> ax = plots.plot_surface_heatmap(s)
>>> ax.figure.savefig("/tmp/fuzzyrled-surface-doctest.png", dpi=50)
"""

from fuzzyrled.plots.rule_table import output_levels, plot_rule_table
from fuzzyrled.plots.rule_viewer import plot_rules
from fuzzyrled.plots.style import level_norm
from fuzzyrled.plots.surfaces import (
    Surface,
    plot_surface,
    plot_surface_3d,
    plot_surface_heatmap,
    surface,
)
from fuzzyrled.plots.variables import plot_variable, plot_variables

__all__ = [
    "Surface",
    "level_norm",
    "output_levels",
    "plot_rule_table",
    "plot_rules",
    "plot_surface",
    "plot_surface_3d",
    "plot_surface_heatmap",
    "plot_variable",
    "plot_variables",
    "surface",
]
