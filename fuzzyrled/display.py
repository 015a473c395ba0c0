r"""Rich display of rulesets and controllers in Jupyter: compact HTML tables and PNG figures.

IPython asks an object for ``_repr_html_`` and ``_repr_png_``; :class:`~fuzzyrled.model.Ruleset`
and :class:`~fuzzyrled.engine.Controller` answer with :func:`ruleset_html` (one line per
variable: kind, range, units, terms; then rules, operators, defuzzifier) and :func:`png` of
their membership functions (:func:`fuzzyrled.plots.plot_variables`). The helpers are shared by
:mod:`plant.display`. matplotlib is imported only when a figure is drawn.

Examples
--------
>>> import fuzzyrled
>>> html = fuzzyrled.load("tipper")._repr_html_()
>>> html.count("<tr>")     # header, three variables, the footer
5
>>> fuzzyrled.load("tipper")._repr_png_()[:4]
b'\x89PNG'
"""

from __future__ import annotations

import html
import io
from collections.abc import Sequence
from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:
    from matplotlib.figure import Figure

    from fuzzyrled.model import Ruleset

__all__ = ["html_table", "inline_figures", "png", "ruleset_html", "ruleset_summary"]

PNG_DPI = 80
"""Resolution of the figures shown in a notebook [dots per inch]."""


def png(fig: Figure, dpi: int = PNG_DPI) -> bytes:
    """The PNG bytes of a figure (drawn headless, with the Agg canvas of ``savefig``)."""
    buffer = io.BytesIO()
    fig.savefig(buffer, format="png", dpi=dpi, bbox_inches="tight")
    return buffer.getvalue()


def inline_figures() -> None:
    """In a Jupyter kernel, show a matplotlib Figure left as a cell's value as its PNG.

    Our figures are made without pyplot, so matplotlib's inline backend (which registers this
    display when pyplot is imported) may not be active. Called by the ``plot``/``view`` helpers
    and the rich displays; outside a kernel, and when a PNG display of Figures exists, it does
    nothing.
    """
    from fuzzyrled.progress import in_notebook

    if not in_notebook():
        return
    import IPython
    from matplotlib.figure import Figure

    formatter = IPython.get_ipython().display_formatter.formatters["image/png"]
    try:
        formatter.lookup_by_type(Figure)
    except KeyError:
        formatter.for_type(Figure, png)


def html_table(
    header: Sequence[str], rows: Sequence[Sequence[Any]], *, caption: str = "", footer: str = ""
) -> str:
    """A small HTML table, every cell escaped; ``footer`` spans the last row."""

    def cells(tag: str, values: Sequence[Any]) -> str:
        return "".join(f"<{tag}>{html.escape(str(v))}</{tag}>" for v in values)

    lines = ['<table style="font-size: 90%">']
    if caption:
        lines.append(f'<caption style="text-align: left">{html.escape(caption)}</caption>')
    lines.append(f"<tr>{cells('th', header)}</tr>")
    lines.extend(f"<tr>{cells('td', row)}</tr>" for row in rows)
    if footer:
        lines.append(f'<tr><td colspan="{len(header)}">{html.escape(footer)}</td></tr>')
    lines.append("</table>")
    return "\n".join(lines)


def ruleset_summary(ruleset: Ruleset) -> str:
    """One line: the name, each variable with its number of terms, rules (for ``repr``)."""

    def group(kind: str) -> str:
        variables = getattr(ruleset, kind)
        return ", ".join(f"{n} ({len(v.terms)} terms)" for n, v in variables.items())

    n = len(ruleset.parsed_rules)
    return (
        f"'{ruleset.name}': inputs {group('inputs')}; outputs {group('outputs')}; "
        f"{n} rule{'s' * (n != 1)}"
    )


def ruleset_html(ruleset: Ruleset, *, kind: str = "ruleset", note: str = "") -> str:
    """The compact table of a ruleset: one row per variable, a footer with the inference."""
    rows = []
    for kind, group in (("input", ruleset.inputs), ("output", ruleset.outputs)):
        for name, var in group.items():
            lo, hi = var.range
            rows.append((name, kind, f"[{lo:g}, {hi:g}]", var.units, ", ".join(var.terms)))
    ops = ruleset.operators
    n = len(ruleset.parsed_rules)
    footer = (
        f"{n} rule{'s' * (n != 1)}; and {ops.and_}, or {ops.or_}; "
        f"defuzzifier {ruleset.defuzzifier.type}"
    )
    caption = f"{kind} '{ruleset.name}'" + (f" ({note})" if note else "") + (
        f": {ruleset.description.strip().splitlines()[0]}" if ruleset.description.strip() else ""
    )
    return html_table(("variable", "kind", "range", "units", "terms"), rows, caption=caption,
                      footer=footer)


def variables_png(ruleset: Ruleset) -> bytes:
    """The membership functions of every variable, as PNG bytes."""
    from fuzzyrled.plots import plot_variables

    inline_figures()
    return png(plot_variables(ruleset))
