"""``fuzzyrled schema``: the JSON Schema of ruleset (or scenario) files, for editor completion.

The schemas are :mod:`fuzzyrled.schema`'s; this command picks one and writes it.
"""

from pathlib import Path
from typing import Annotated, Any

import typer

from cli._common import fail, user_errors
from cli._output import Force, refuse_existing


def register(app: typer.Typer) -> None:
    """Add this group's commands to ``app``."""
    app.command("schema")(schema)


def scenario_schema() -> dict[str, Any]:
    """The JSON Schema of a scenario file (:func:`fuzzyrled.schema.json_schema` of the model)."""
    from fuzzyrled.schema import json_schema

    try:
        from plant.scenario import Scenario
    except ImportError as exc:
        fail(f"schema --scenario: the scenario model is not available ({exc})")
    return json_schema(Scenario, title="fuzzyrled scenario")


def schema(
    out: Annotated[
        Path | None, typer.Option("--out", help="Write the schema here (default: stdout).")
    ] = None,
    scenario: Annotated[
        bool, typer.Option("--scenario", help="The schema of scenario files instead.")
    ] = False,
    force: Force = False,
) -> None:
    """Print the JSON Schema of ruleset files (or scenario files), for editor completion.

    In VS Code with the YAML extension, write it once (fuzzyrled schema --out
    ruleset.schema.json) and start a ruleset with the line
    "# yaml-language-server: $schema=ruleset.schema.json".
    """
    import json

    from fuzzyrled.io.atomic import write_text
    from fuzzyrled.schema import ruleset_schema

    if out is not None:
        refuse_existing([out], force)
    data = scenario_schema() if scenario else ruleset_schema()
    text = json.dumps(data, indent=2, ensure_ascii=False) + "\n"
    if out is None:
        typer.echo(text, nl=False)
        return
    with user_errors():
        write_text(out, text)
    typer.echo(f"wrote {out}", err=True)
