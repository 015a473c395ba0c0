r"""Rich display of simulation results in Jupyter: the metrics as a table, the workspace figure.

:class:`~plant.results.SimResult` answers IPython's ``_repr_html_`` with :func:`result_html` (the
metrics, and the workspace figure inline) and ``_repr_png_`` with :func:`result_png`; its
``plot(kind)`` is :func:`plot`. The figures are those of :mod:`plant.figures`, as
``fuzzyrled simulate`` writes them.

Examples
--------
>>> from plant.scenario import Scenario
>>> from plant.simulate import simulate
>>> result = simulate(Scenario(name="demo"), duration=0.05)
>>> result
SimResult('demo': timeout after 0.05 s, min clearance -, final error (..., ...) deg)
>>> "<table" in result._repr_html_() and result._repr_png_()[:4] == b"\x89PNG"
True
"""

from __future__ import annotations

import base64
from typing import TYPE_CHECKING, Any

from fuzzyrled.display import html_table, png

if TYPE_CHECKING:
    from matplotlib.figure import Figure

    from plant.results import SimResult

__all__ = ["KINDS", "plot", "result_html", "result_png", "result_summary"]

KINDS = ("workspace", "time_series", "energy")
"""The figures :func:`plot` draws."""


def format_value(value: Any) -> str:
    """A metric's value for a table: ``-`` for None, yes/no, 4 significant digits, tuples."""
    if value is None:
        return "-"
    if isinstance(value, bool):
        return "yes" if value else "no"
    if isinstance(value, float):
        return f"{value:.4g}"
    if isinstance(value, (list, tuple)):
        return "(" + ", ".join(format_value(v) for v in value) + ")"
    return str(value)


def result_summary(result: SimResult) -> str:
    """One line: the scenario, status, time, least clearance, final error (for ``repr``)."""
    m = result.metrics.to_dict()
    when = (
        f"goal at {format_value(m['time_to_goal_s'])} s"
        if result.status == "goal"
        else f"{result.status} after {format_value(m['simulated_time_s'])} s"
    )
    return (
        f"'{result.scenario_name}': {when}, min clearance {format_value(m['min_clearance_m'])}"
        f"{' m' if m['min_clearance_m'] is not None else ''}, final error "
        f"{format_value(m['final_error_deg'])} deg"
    )


def plot(result: SimResult, kind: str = "workspace") -> Figure:
    """One of the run's figures as a new Figure: ``workspace``, ``time_series`` or ``energy``.

    Raises
    ------
    fuzzyrled.errors.FuzzyError
        An unknown kind, or the workspace of a result that does not know its scenario (one read
        from a file).
    """
    from fuzzyrled.display import inline_figures
    from fuzzyrled.errors import FuzzyError, expected_one_of
    from plant import figures

    inline_figures()
    if kind not in KINDS:
        raise FuzzyError(expected_one_of("figure", kind, KINDS))
    if kind == "time_series":
        return figures.plot_time_series(result)
    if kind == "energy":
        return figures.plot_energy(result)
    if result.scenario is None:
        raise FuzzyError(
            f"result '{result.scenario_name}': the workspace figure needs the scenario, which a "
            "result read from a file does not have; use plant.figures.plot_workspace(result, "
            "scenario)"
        )
    fig = figures.plot_workspace(result, result.scenario).get_figure(root=True)
    assert fig is not None  # a new figure's axes
    return fig


def result_png(result: SimResult) -> bytes:
    """The workspace figure (the time series without the scenario), as PNG bytes."""
    return png(plot(result, "workspace" if result.scenario is not None else "time_series"))


def result_html(result: SimResult) -> str:
    """The metrics as a two-column table, then the figure of :func:`result_png` inline."""
    metrics = result.metrics.to_dict()
    table = html_table(
        ("metric", "value"),
        [(k, format_value(v)) for k, v in metrics.items()],
        caption=f"simulation '{result.scenario_name}': {result.status}",
        footer=result.message,
    )
    image = base64.b64encode(result_png(result)).decode("ascii")
    return (
        '<div style="display: flex; gap: 1em; align-items: flex-start">'
        f'{table}<img src="data:image/png;base64,{image}" style="max-width: 480px"/></div>'
    )
