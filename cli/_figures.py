"""The PNG files the commands draw: their default names and how they are written.

Figures are drawn headless (matplotlib figures without pyplot). Default file names start with
the ruleset's name: ``<name>_variables.png`` (``plot``), ``<name>_surface_<output>.png``
(``surface``), ``<name>_table.png`` (``show --plot``) and ``<name>_rules.png``
(``eval --at ... --plot``).
"""

import re
from pathlib import Path
from typing import TYPE_CHECKING

from cli._common import user_errors
from cli._output import refuse_existing

if TYPE_CHECKING:
    from matplotlib.figure import Figure

    from fuzzyrled.engine import Controller
    from fuzzyrled.model import Ruleset


def stem(rs: "Ruleset") -> str:
    """The start of a ruleset's default file names: its name, made safe for a file name."""
    return re.sub(r"[^A-Za-z0-9_.-]+", "_", rs.name) or "ruleset"


def save_figure(fig: "Figure", path: Path, dpi: int, force: bool) -> Path:
    """Write ``fig`` as PNG to ``path``, atomically (OS errors become exit code 1).

    An existing ``path`` is refused unless ``force``.
    """
    from fuzzyrled.io.atomic import replacing

    refuse_existing([path], force)
    with user_errors(), replacing(path, binary=True) as handle:
        fig.savefig(handle, dpi=dpi, format="png")
    return path


def save_rule_table(rs: "Ruleset", out: Path | None, dpi: int, force: bool) -> Path:
    """``show --plot``: the rule table as a coloured grid."""
    from fuzzyrled import plots

    with user_errors():
        ax = plots.plot_rule_table(rs)
    path = out or Path(f"{stem(rs)}_table.png")
    return save_figure(ax.figure, path, dpi, force)  # type: ignore[arg-type]


def save_rule_viewer(
    ctl: "Controller", point: dict[str, float], out: Path | None, dpi: int, force: bool
) -> Path:
    """``eval --at ... --plot``: the rule viewer at one point."""
    from fuzzyrled import plots

    with user_errors():
        fig = plots.plot_rules(ctl, point)
    return save_figure(fig, out or Path(f"{stem(ctl.ruleset)}_rules.png"), dpi, force)
