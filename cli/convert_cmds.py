"""The ``convert`` command: a ruleset from one format to another, by file extension."""

import warnings
from typing import Annotated

import typer

from cli._common import EXIT_USAGE, fail, user_errors


def register(app: typer.Typer) -> None:
    """Add this group's commands to ``app``."""
    app.command("convert")(convert)


def convert(
    source: Annotated[str, typer.Argument(help="Ruleset file (.yaml, .yml, .fll, .fis, .fcl).")],
    target: Annotated[str, typer.Argument(help="File to write; its extension picks the format.")],
    force: Annotated[
        bool, typer.Option("--force", "-f", help="Overwrite TARGET if it exists.")
    ] = False,
) -> None:
    """Convert a ruleset between YAML, FLL, FIS and FCL (formats by extension).

    A construct the target format cannot express is an error naming it; a documented
    approximate mapping is printed as a warning on stderr.
    """
    from pathlib import Path

    from cli._common import load_ruleset
    from fuzzyrled.io import formats
    from fuzzyrled.io.atomic import write_text
    from fuzzyrled.io.foreign import ConversionWarning

    if Path(target).exists() and not force:
        fail(f"{target}: exists (use --force to overwrite)", EXIT_USAGE)
    with user_errors():
        fmt = formats.format_of(target)
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always", ConversionWarning)
            ruleset = load_ruleset(source)
            text = formats.dumps_to(ruleset, target)
        for w in caught:
            typer.echo(f"warning: {w.message}", err=True)
        write_text(target, text)
    typer.echo(f"{source} -> {target} ({fmt}): ruleset '{ruleset.name}'")
