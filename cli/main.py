"""The ``fuzzyrled`` application: registers the command groups.

Start-up time matters for ``fuzzyrled --help`` and ``fuzzyrled validate``, so:

- heavy imports (numpy, matplotlib, scipy, the plant) happen inside the commands that need them;
  ``validate`` imports pydantic and PyYAML but not numpy (``tests/test_startup.py`` checks this);
- the command modules do not use ``from __future__ import annotations``: typer reads the
  signature of every command when it builds the application, and with string annotations it
  evaluates them all again (twice per command) on every start. Names that exist only for the
  type checker are quoted where they appear in annotations.
"""

from typing import Annotated

import typer

from cli import bench_cmds, convert_cmds, ruleset_cmds, simulate_cmds, sweep_cmds, view_cmds
from cli._common import set_debug

app = typer.Typer(
    name="fuzzyrled",
    help="Fuzzy rulesets in YAML: validate, inspect, evaluate; simulate the RLED arm.",
    no_args_is_help=True,
    add_completion=False,
    pretty_exceptions_enable=False,
    rich_markup_mode=None,  # plain click help: importing rich's renderer costs ~0.1 s per start
)


@app.callback()
def _main(
    debug: Annotated[
        bool, typer.Option("--debug", help="Show a traceback for input errors too.")
    ] = False,
) -> None:
    set_debug(debug)


ruleset_cmds.register(app)
convert_cmds.register(app)
simulate_cmds.register(app)
sweep_cmds.register(app)
view_cmds.register(app)
bench_cmds.register(app)

if __name__ == "__main__":  # pragma: no cover
    app()
