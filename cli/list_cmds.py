"""``fuzzyrled list``: what is built in: rulesets, scenarios, controllers, term families."""

from typing import Annotated, Final

import typer

from cli._common import EXIT_USAGE, fail, no_pydantic_plugins

KINDS: Final = ("rulesets", "scenarios", "controllers", "terms")
"""What ``fuzzyrled list`` can list, in the order it lists them."""


def register(app: typer.Typer) -> None:
    """Add this group's commands to ``app``."""
    app.command("list")(list_builtins)


def _first_line(text: str, width: int = 90) -> str:
    line = " ".join(text.split()).split(". ")[0].rstrip(".")
    return line if len(line) <= width else line[: width - 3] + "..."


def _table(title: str, rows: list[tuple[str, str]]) -> str:
    width = max(len(name) for name, _ in rows)
    return "\n".join([title, *(f"  {name:<{width}}  {text}" for name, text in rows)])


def _rulesets() -> str:
    import fuzzyrled

    with no_pydantic_plugins():
        rows = [(n, _first_line(fuzzyrled.load(n).description)) for n in fuzzyrled.builtin_names()]
    title = "rulesets (RULESET arguments; any .yaml, .fll, .fis or .fcl file works too):"
    return _table(title, rows)


def _scenarios() -> str:
    from plant.scenario import builtin_scenarios, load_scenario

    rows = [(n, _first_line(load_scenario(n).description)) for n in builtin_scenarios()]
    return _table("scenarios (simulate / sweep SCENARIO; or a scenario .yaml file):", rows)


def _controllers() -> str:
    from plant.baselines import CONTROLLER_HELP

    rows = list(CONTROLLER_HELP.items())
    return _table("controllers (sweep --controller, a scenario's controller.kind):", rows)


def _terms() -> str:
    from fuzzyrled.terms import TERM_TYPES

    rows = []
    for name, family in TERM_TYPES.items():
        fields = [f for f in family.model_fields if f not in ("type", "height")]
        rows.append((name, f"{', '.join(fields)}"))
    return _table("term families (a term's type: its parameters; memberships also take height):",
                  rows)


def list_builtins(
    what: Annotated[
        str | None,
        typer.Argument(help="rulesets, scenarios, controllers or terms (default: all four)."),
    ] = None,
) -> None:
    """List the built-in rulesets, scenarios, controllers and term families."""
    from fuzzyrled.errors import expected_one_of

    if what is not None and what not in KINDS:
        fail(expected_one_of("list", what, KINDS), EXIT_USAGE)
    makers = {"rulesets": _rulesets, "scenarios": _scenarios, "controllers": _controllers,
              "terms": _terms}
    chosen = KINDS if what is None else (what,)
    typer.echo("\n\n".join(makers[k]() for k in chosen))
