"""Commands that draw, describe and write rulesets: plot, surface, schema, new, edit.

Figures are PNG files drawn headless (matplotlib figures without pyplot). Default file names
start with the ruleset's name: ``<name>_variables.png``, ``<name>_surface_<output>.png``,
``<name>_table.png`` (``show --plot``) and ``<name>_rules.png`` (``eval --at ... --plot``).
"""

import contextlib
import math
import os
import re
import shutil
import subprocess
import tempfile
from collections.abc import Iterator
from pathlib import Path
from typing import TYPE_CHECKING, Annotated, Any

import typer

from cli._common import (
    DEFAULT_DPI,
    EXIT_USAGE,
    Dpi,
    fail,
    load_ruleset,
    stdout_is_terminal,
    user_errors,
)

if TYPE_CHECKING:
    from matplotlib.figure import Figure
    from pydantic import BaseModel

    from fuzzyrled.engine import Controller
    from fuzzyrled.model import Ruleset

PROGRESS_POINTS = 250_000
"""Grids of at least this many points show a progress bar (on a terminal)."""


def register(app: typer.Typer) -> None:
    """Add this group's commands to ``app``."""
    app.command("plot")(plot)
    app.command("surface")(surface)
    app.command("schema")(schema)
    app.command("new")(new)
    app.command("edit")(edit)


# ------------------------------------------------------------------------------ figures


def _stem(rs: "Ruleset") -> str:
    return re.sub(r"[^A-Za-z0-9_.-]+", "_", rs.name) or "ruleset"


def save_figure(fig: "Figure", path: Path, dpi: int) -> Path:
    """Write ``fig`` as PNG to ``path`` (OS errors become exit code 1)."""
    with user_errors():
        fig.savefig(path, dpi=dpi, format="png")
    return path


def save_rule_table(rs: "Ruleset", out: Path | None, dpi: int) -> Path:
    """``show --plot``: the rule table as a coloured grid."""
    from fuzzyrled import plots

    with user_errors():
        ax = plots.plot_rule_table(rs)
    return save_figure(ax.figure, out or Path(f"{_stem(rs)}_table.png"), dpi)  # type: ignore[arg-type]


def save_rule_viewer(
    ctl: "Controller", point: dict[str, float], out: Path | None, dpi: int
) -> Path:
    """``eval --at ... --plot``: the rule viewer at one point."""
    from fuzzyrled import plots

    with user_errors():
        fig = plots.plot_rules(ctl, point)
    return save_figure(fig, out or Path(f"{_stem(ctl.ruleset)}_rules.png"), dpi)


def plot(
    file: Annotated[str, typer.Argument(help="Ruleset file (or built-in name).")],
    var: Annotated[
        list[str] | None,
        typer.Option("--var", help="Variable to draw (repeatable); all by default."),
    ] = None,
    out: Annotated[Path, typer.Option("--out", help="Directory to write the PNG files to.")] = Path(
        "."
    ),
    each: Annotated[
        bool, typer.Option("--each", help="One PNG per variable instead of one with all.")
    ] = False,
    dpi: Dpi = DEFAULT_DPI,
) -> None:
    """Draw membership functions: one PNG with a panel per variable (or one PNG each)."""
    from fuzzyrled import plots

    with user_errors():
        rs = load_ruleset(file)
        names = list(var or [*rs.inputs, *rs.outputs])
        out.mkdir(parents=True, exist_ok=True)
        if each:
            figures = [(f"{_stem(rs)}_{n}.png", plots.plot_variables(rs, [n])) for n in names]
        else:
            figures = [(f"{_stem(rs)}_variables.png", plots.plot_variables(rs, names))]
    for name, fig in figures:
        typer.echo(str(save_figure(fig, out / name, dpi)))


def surface(
    file: Annotated[str, typer.Argument(help="Ruleset file (or built-in name).")],
    x: Annotated[str | None, typer.Option("--x", help="Input on the horizontal axis.")] = None,
    y: Annotated[str | None, typer.Option("--y", help="Input on the vertical axis.")] = None,
    output: Annotated[str | None, typer.Option("--output", help="Output to draw.")] = None,
    fix: Annotated[
        list[str] | None,
        typer.Option(
            "--fix",
            help="Value of another input, name=value (repeatable); default: "
            "the middle of its range.",
        ),
    ] = None,
    n: Annotated[int, typer.Option("--n", min=2, max=4001, help="Grid points per axis.")] = 101,
    out: Annotated[
        Path | None, typer.Option("--out", help="PNG file (default <name>_surface_<output>.png).")
    ] = None,
    dpi: Dpi = DEFAULT_DPI,
) -> None:
    """Draw a control surface: heatmap with contours (left) and 3-D view (right), one PNG."""
    from cli.ruleset_cmds import parse_point
    from fuzzyrled import plots
    from fuzzyrled.engine import compile

    fixed: dict[str, float] = {}
    for item in fix or []:
        fixed.update(parse_point(item, option="--fix"))
    with user_errors():
        ctl = compile(load_ruleset(file))
        with _progress(n) as step:
            s = plots.surface(ctl, x=x, y=y, output=output, fixed=fixed, n=n, progress=step)
        fig = plots.plot_surface(s)
    path = out or Path(f"{_stem(ctl.ruleset)}_surface_{s.z_name}.png")
    typer.echo(str(save_figure(fig, path, dpi)))


@contextlib.contextmanager
def _progress(n: int) -> Iterator[Any]:
    """A ``progress(rows_done)`` callback drawing a bar on a terminal for big grids, else None."""
    if n * n < PROGRESS_POINTS or not stdout_is_terminal():
        yield None
        return
    with typer.progressbar(length=n, label="surface") as bar:
        done = [0]

        def step(rows: int) -> None:
            bar.update(rows - done[0])
            done[0] = rows

        yield step


# ------------------------------------------------------------------------------ schema

DRAFT_07 = "http://json-schema.org/draft-07/schema#"
INFINITY_PATTERN = r"^\s*[+-]?(\.?[iI][nN][fF]|[iI][nN][fF][iI][nN][iI][tT][yY])\s*$"
"""The spelled-out infinities the term parameters accept (``inf``, ``-.inf``, ``+Infinity``...)."""


def _models_in(annotation: Any) -> "Iterator[type[BaseModel]]":
    from typing import get_args

    from pydantic import BaseModel

    if isinstance(annotation, type) and issubclass(annotation, BaseModel):
        yield annotation
        return
    for arg in get_args(annotation):
        yield from _models_in(arg)


def _model_classes(model: "type[BaseModel]") -> "dict[str, type[BaseModel]]":
    found: dict[str, type[BaseModel]] = {}
    stack = [model]
    while stack:
        cls = stack.pop()
        if cls.__name__ not in found:
            found[cls.__name__] = cls
            for info in cls.model_fields.values():
                stack.extend(_models_in(info.annotation))
    return found


def _plain_rst(text: str) -> str:
    text = re.sub(r":\w+:`~?(?:[\w.]*\.)?([^`]+)`", r"\1", text)
    return " ".join(text.replace("``", "").split())


def _doc_parts(cls: type) -> tuple[str, dict[str, str]]:
    """A class docstring's summary paragraph and its numpydoc ``Attributes`` entries."""
    import inspect

    lines = (inspect.getdoc(cls) or "").splitlines()
    blank = lines.index("") if "" in lines else len(lines)
    entries: dict[str, str] = {}
    fallback: dict[str, str] = {}
    section, names = "", list[str]()
    for i, line in enumerate(lines):
        underlined = i + 1 < len(lines) and set(lines[i + 1].strip()) == {"-"}
        if underlined and line.strip():
            section, names = line.strip(), []
        elif section != "Attributes" or set(line.strip()) <= {"-"}:
            continue
        elif not line[0].isspace():
            names = [n.strip() for n in line.split(" : ")[0].split(",")]
            kind = line.partition(" : ")[2]
            if " " in kind:  # "Defuzzifier (a bare string is ...)": prose in the type
                fallback.update(dict.fromkeys(names, kind))
        else:
            for name in names:
                entries[name] = f"{entries.get(name, '')} {line.strip()}"
    summary = _plain_rst(" ".join(lines[:blank]))
    return summary, {k: _plain_rst(v) for k, v in {**fallback, **entries}.items()}


def _shorthand(cls: "type[BaseModel]", name: str) -> list[str]:
    """The ``type`` names a field also accepts as a bare string, if a before-validator allows it.

    A field holding a model with a ``type: Literal[...]`` field and a ``mode="before"``
    validator (``defuzzifier: centroid`` for ``defuzzifier: {type: centroid}``) accepts them.
    """
    from typing import get_args

    validators = cls.__pydantic_decorators__.field_validators.values()
    if not any(name in v.info.fields and v.info.mode == "before" for v in validators):
        return []
    sub = next(_models_in(cls.model_fields[name].annotation), None)
    if sub is None or "type" not in sub.model_fields:
        return []
    return [v for v in get_args(sub.model_fields["type"].annotation) if isinstance(v, str)]


def _describe(sub: dict[str, Any], cls: "type[BaseModel]") -> None:
    from fuzzyrled.terms import ExtendedReal

    summary, entries = _doc_parts(cls)
    for base in cls.__mro__[1:]:
        if isinstance(base, type) and base.__doc__ and hasattr(base, "model_fields"):
            for key, text in _doc_parts(base)[1].items():
                entries.setdefault(key, text)
    if summary:
        sub["description"] = summary
    infinite = list(getattr(ExtendedReal, "__metadata__", ()))
    for name, info in cls.model_fields.items():
        prop = sub.get("properties", {}).get(info.alias or name)
        if prop is None:
            continue
        doc = info.description or entries.get(name) or entries.get(info.alias or "")
        if doc and "description" not in prop:
            prop["description"] = doc
        if infinite and all(m in info.metadata for m in infinite) and prop.get("type") == "number":
            del prop["type"]
            prop["anyOf"] = [{"type": "number"}, {"type": "string", "pattern": INFINITY_PATTERN}]
        choices = _shorthand(cls, name)
        if choices:
            string = {"type": "string", "enum": choices}
            if "$ref" in prop:
                prop["anyOf"] = [{"$ref": prop.pop("$ref")}, string]
            elif "anyOf" in prop:
                prop["anyOf"].append(string)
    const_type = sub.get("properties", {}).get("type", {})
    if "const" in const_type and "type" not in sub.get("required", []):
        sub["required"] = ["type", *sub.get("required", [])]


def _draft_07(node: Any) -> Any:
    """Rewrite pydantic's 2020-12 output as draft-07 (what editors' YAML plugins implement)."""
    if isinstance(node, list):
        return [_draft_07(v) for v in node]
    if isinstance(node, str):
        return node.replace("#/$defs/", "#/definitions/")
    if not isinstance(node, dict):
        return node
    out = {k: _draft_07(v) for k, v in node.items()}
    if "prefixItems" in out:
        rest = out.pop("items", False)
        out["items"] = out.pop("prefixItems")
        out["additionalItems"] = rest
    return out


def json_schema(model: "type[BaseModel]", *, title: str) -> dict[str, Any]:
    """The JSON Schema (draft-07) of a pydantic model, for editors.

    Descriptions come from the numpydoc docstrings (class summaries, ``Attributes`` entries);
    fields that accept infinities also accept them spelled out (``"-inf"``); every
    discriminated model requires its ``type``.

    Examples
    --------
    >>> from fuzzyrled.model import Ruleset
    >>> s = json_schema(Ruleset, title="ruleset")
    >>> s["$schema"], sorted(s["required"])
    ('http://json-schema.org/draft-07/schema#', ['inputs', 'name', 'outputs'])
    """
    schema = model.model_json_schema(by_alias=True)
    defs = schema.pop("$defs", {})
    classes = _model_classes(model)
    for name, sub in [*defs.items(), (model.__name__, schema)]:
        if name in classes:
            _describe(sub, classes[name])
    schema.pop("title", None)
    result = {"$schema": DRAFT_07, "title": title, **schema}
    if defs:
        result["definitions"] = defs
    converted: dict[str, Any] = _draft_07(result)
    return converted


def ruleset_schema() -> dict[str, Any]:
    """The JSON Schema of a ruleset file (see :func:`json_schema`), with names checked.

    Examples
    --------
    >>> ruleset_schema()["properties"]["defuzzifier"]["anyOf"][1]["enum"][:2]
    ['centroid', 'bisector']
    """
    from fuzzyrled.model import NAME_PATTERN, Ruleset

    schema = json_schema(Ruleset, title="fuzzyrled ruleset")
    names = {"pattern": NAME_PATTERN.pattern}
    defs = schema["definitions"]
    for props, key in [
        (schema["properties"], "inputs"),
        (schema["properties"], "outputs"),
        (defs["InputVariable"]["properties"], "terms"),
        (defs["OutputVariable"]["properties"], "terms"),
        (defs["RuleTable"]["properties"], "cells"),
    ]:
        props[key]["propertyNames"] = names
    return schema


def scenario_schema() -> dict[str, Any]:
    """The JSON Schema of a scenario file (see :func:`json_schema`)."""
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
) -> None:
    """Print the JSON Schema of ruleset files (or scenario files), for editor completion.

    In VS Code with the YAML extension, write it once (fuzzyrled schema --out
    ruleset.schema.json) and start a ruleset with the line
    "# yaml-language-server: $schema=ruleset.schema.json".
    """
    import json

    data = scenario_schema() if scenario else ruleset_schema()
    text = json.dumps(data, indent=2, ensure_ascii=False) + "\n"
    if out is None:
        typer.echo(text, nl=False)
        return
    with user_errors():
        out.write_text(text, encoding="utf-8")
    typer.echo(f"wrote {out}", err=True)


# ------------------------------------------------------------------------------ new

_LABELS = {
    1: ["N", "P"],
    2: ["NB", "NS", "PS", "PB"],
    3: ["NB", "NM", "NS", "PS", "PM", "PB"],
    4: ["NVB", "NB", "NM", "NS", "PS", "PM", "PB", "PVB"],
}
MAX_TERMS = 25


def term_names(count: int) -> list[str]:
    """Names of ``count`` evenly spaced terms, negative to positive (``Z`` in the middle).

    Examples
    --------
    >>> term_names(5), term_names(4)
    (['NB', 'NS', 'Z', 'PS', 'PB'], ['NB', 'NS', 'PS', 'PB'])
    """
    half = count // 2
    sides = _LABELS.get(half) or [f"N{k}" for k in range(half, 0, -1)] + [
        f"P{k}" for k in range(1, half + 1)
    ]
    return sides[:half] + ["Z"] * (count % 2) + sides[half:]


def _num(value: float) -> str:
    if math.isinf(value):
        return ".inf" if value > 0 else "-.inf"
    import numpy as np

    text = np.format_float_positional(round(value, 12), trim="-", precision=12)
    return "0" if text in ("-0", "0") else text


def _term_lines(names: list[str], lo: float, hi: float, sugeno_output: bool) -> list[str]:
    """YAML lines of evenly spaced terms: shoulders at the ends, triangles between."""
    count = len(names)
    centers = [lo + k * (hi - lo) / (count - 1) for k in range(count)]
    width = max(len(n) for n in names)
    lines = []
    for k, name in enumerate(names):
        key = f"{name}:".ljust(width + 1)
        if sugeno_output:
            lines.append(f"{key} {{type: constant, value: {_num(centers[k])}}}")
            continue
        left = centers[k - 1] if k > 0 else -math.inf
        right = centers[k + 1] if k < count - 1 else math.inf
        if k == 0 or k == count - 1:
            a, b = (left, left) if k == 0 else (left, centers[k])
            c, d = (centers[k], right) if k == 0 else (right, right)
            params = f"a: {_num(a)}, b: {_num(b)}, c: {_num(c)}, d: {_num(d)}"
            lines.append(f"{key} {{type: trapezoid, {params}}}")
        else:
            params = f"a: {_num(left)}, b: {_num(centers[k])}, c: {_num(right)}"
            lines.append(f"{key} {{type: triangle, {params}}}")
    return lines


def _parse_counts(text: str, option: str) -> list[tuple[str, int]]:
    from fuzzyrled.rules import is_identifier

    specs: list[tuple[str, int]] = []
    for item in text.split(","):
        name, sep, count = (s.strip() for s in item.partition(":"))
        if not sep or not count.isdigit():
            fail(
                f"{option}: expected name:count pairs separated by commas, got '{item}'", EXIT_USAGE
            )
        if not is_identifier(name):
            fail(
                f"{option}: '{name}' is not a valid name (letters, digits, '_', '.'; not a "
                "keyword)",
                EXIT_USAGE,
            )
        if not 2 <= int(count) <= MAX_TERMS:
            fail(f"{option}: {name}: expected 2 to {MAX_TERMS} terms, got {count}", EXIT_USAGE)
        if any(name == other for other, _ in specs):
            fail(f"{option}: '{name}' is given twice", EXIT_USAGE)
        specs.append((name, int(count)))
    return specs


def _parse_ranges(items: list[str], names: list[str]) -> dict[str, tuple[float, float]]:
    from fuzzyrled.errors import suggest

    ranges: dict[str, tuple[float, float]] = {}
    for item in ",".join(items).split(",") if items else []:
        name, _, bounds = (s.strip() for s in item.partition("="))
        low, sep, high = bounds.partition(":")
        try:
            lo, hi = float(low), float(high)
        except ValueError:
            lo = hi = math.nan
        if not sep or not (math.isfinite(lo) and math.isfinite(hi) and lo < hi):
            fail(
                f"--range: expected name=low:high with finite low < high, got '{item}'", EXIT_USAGE
            )
        if name not in names:
            fail(
                f"--range: unknown variable '{name}' (expected one of {', '.join(names)}"
                f"{suggest(name, names)})",
                EXIT_USAGE,
            )
        ranges[name] = (lo, hi)
    return ranges


_HEADER = """\
# {name}: a starter ruleset written by `fuzzyrled new`. Every term below is a placeholder:
# move the breakpoints, rename the terms, fill the rules, then check the file with
#   fuzzyrled validate {file}      (and look at it: fuzzyrled plot {file})
#
# Editor completion (VS Code + YAML extension): run `fuzzyrled schema --out ruleset.schema.json`
# and uncomment the next line (the path is relative to this file).
# # yaml-language-server: $schema=ruleset.schema.json"""

COMMENT_COLUMN = 36


def _c(content: str, comment: str) -> str:
    """``content`` with ``# comment`` aligned at :data:`COMMENT_COLUMN`."""
    return f"{content.ljust(COMMENT_COLUMN - 1)} # {comment}"


def _variable_block(
    name: str, names: list[str], rng: tuple[float, float], output: bool, sugeno: bool
) -> list[str]:
    lo, hi = rng
    lines = [
        f"  {name}:",
        '    description: ""',
        _c('    units: ""', 'shown on plots and in messages, e.g. m, rad, "%"'),
        _c(f"    range: [{_num(lo)}, {_num(hi)}]", "[low, high] of the universe of discourse"),
    ]
    if output:
        lines += [
            _c("    no_fire: default", "where no rule fires: default | hold | nan | error"),
            _c("    default: 0", "the value for no_fire: default"),
        ]
        kind = "constant levels (Sugeno)" if sugeno else "fuzzy sets (Mamdani)"
        lines.append(_c("    terms:", f"evenly spaced {kind}"))
    else:
        lines.append(_c("    terms:", "triangles; open shoulders at the ends"))
    body = _term_lines(names, lo, hi, output and sugeno)
    return lines + [f"      {line}" for line in body]


def _table_lines(row_terms: list[str], col_terms: list[str]) -> list[str]:
    """The ``cells`` of an empty table, with a header comment aligned on the columns."""
    width = max(len(t) for t in col_terms) + 2
    pad = max(len(t) for t in row_terms) + 1
    header = "#".ljust(pad + 2) + "".join(t.ljust(width) for t in col_terms)
    cells = "".join("~,".ljust(width) for _ in col_terms[:-1]) + "~"
    return [header.rstrip()] + [f"{(t + ':').ljust(pad)} [{cells}]" for t in row_terms]


def _rules_block(ins: list[tuple[str, list[str]]], outs: list[tuple[str, list[str]]]) -> list[str]:
    (first, terms), (out_name, out_terms) = ins[0], outs[0]
    example = f"  #   - if {first} is {terms[0]} then {out_name} is {out_terms[-1]} with 0.5"
    if not (len(ins) == 2 and len(outs) == 1):
        return [
            "rules:",
            "  # Rules as sentences (and, or, not, hedges, weights):",
            "  list: []",
            example,
        ]
    (rows, row_terms), (cols, col_terms) = ins
    return [
        "rules:",
        f"  # One rule per cell: if {rows} is ROW and {cols} is COLUMN then {out_name} is CELL.",
        f"  # A cell is a term of {out_name} ({', '.join(out_terms)}) or ~ for no rule.",
        "  table:",
        f"    rows: {rows}",
        _c(f"    columns: {cols}", f"columns in {cols}'s term order"),
        f"    output: {out_name}",
        "    cells:",
        *(f"      {line}" for line in _table_lines(row_terms, col_terms)),
        "  # More rules as sentences (and, or, not, hedges, weights):",
        "  # list:",
        example,
    ]


def starter_text(
    name: str,
    inputs: list[tuple[str, int]],
    outputs: list[tuple[str, int]],
    *,
    sugeno: bool = True,
    ranges: dict[str, tuple[float, float]] | None = None,
    file: str = "FILE",
) -> str:
    """The commented YAML text of a starter ruleset (see ``fuzzyrled new``).

    Examples
    --------
    >>> from fuzzyrled.io.yaml import loads
    >>> rs = loads(starter_text("demo", [("d", 3), ("e", 2)], [("F", 5)]))
    >>> rs.inputs["d"].term_names, rs.rules.table.cells["N"]
    (('N', 'Z', 'P'), (None, None))
    """
    ranges = ranges or {}
    ins = [(n, term_names(c)) for n, c in inputs]
    outs = [(n, term_names(c)) for n, c in outputs]
    lines = _HEADER.format(name=name, file=file).splitlines()
    lines += [f"name: {name}", _c('description: ""', "one line: what this controller does")]
    lines.append("inputs:")
    for var, terms in ins:
        lines += _variable_block(var, terms, ranges.get(var, (-1.0, 1.0)), False, sugeno)
    lines.append("outputs:")
    for var, terms in outs:
        lines += _variable_block(var, terms, ranges.get(var, (-1.0, 1.0)), True, sugeno)
    lines.append("operators:")
    if sugeno:
        lines += [
            _c("  and: product", "t-norm of 'and' (the paper's choice)"),
            _c("  or: max", "s-norm of 'or'"),
            _c("defuzzifier: weighted_average", "Takagi-Sugeno: weighted average of levels"),
        ]
    else:
        lines += [
            _c("  and: min", "t-norm of 'and'"),
            _c("  or: max", "s-norm of 'or'"),
            _c("  implication: min", "how a rule's strength shapes its output set"),
            _c("  aggregation: max", "how the rules' output sets combine"),
            _c("defuzzifier: {type: centroid, resolution: 200}", "or bisector, mom, som, lom"),
        ]
    lines += _rules_block(ins, outs)
    return "\n".join(lines) + "\n"


def new(
    file: Annotated[Path, typer.Argument(help="The ruleset file to write.")],
    inputs: Annotated[
        str, typer.Option("--inputs", help="Inputs and their term counts, e.g. d:6,e:5.")
    ],
    outputs: Annotated[
        str, typer.Option("--outputs", help="Outputs and their term counts, e.g. F:9.")
    ],
    sugeno: Annotated[
        bool,
        typer.Option(
            "--sugeno/--mamdani",
            help="Constant output levels with a weighted "
            "average (Sugeno), or fuzzy output sets with a centroid (Mamdani).",
        ),
    ] = True,
    ranges: Annotated[
        list[str] | None,
        typer.Option(
            "--range", help="A variable's range, name=low:high (repeatable); default -1:1."
        ),
    ] = None,
    force: Annotated[bool, typer.Option("--force", help="Overwrite an existing file.")] = False,
) -> None:
    """Write a commented starter ruleset: evenly spaced terms and an empty rule table."""
    from cli.ruleset_cmds import summary
    from fuzzyrled.io.yaml import loads

    ins = _parse_counts(inputs, "--inputs")
    outs = _parse_counts(outputs, "--outputs")
    every = [n for n, _ in ins + outs]
    both = sorted(set(n for n, _ in ins) & set(n for n, _ in outs))
    if both:
        fail(f"'{both[0]}' is both an input and an output", EXIT_USAGE)
    bounds = _parse_ranges(ranges or [], every)
    if file.exists() and not force:
        fail(f"{file}: already exists (use --force to overwrite it)")
    name = re.sub(r"[^A-Za-z0-9_.-]+", "_", file.stem) or "ruleset"
    text = starter_text(name, ins, outs, sugeno=sugeno, ranges=bounds, file=str(file))
    with user_errors():
        rs = loads(text, filename=str(file))
        file.write_text(text, encoding="utf-8")
    typer.echo(f"{file}: written, {summary(rs)}")


# ------------------------------------------------------------------------------ edit


def editor_command() -> list[str]:
    """The editor to run: ``$VISUAL``, else ``$EDITOR`` (split like a shell), else nano, else vi."""
    import shlex

    for variable in ("VISUAL", "EDITOR"):
        value = os.environ.get(variable, "").strip()
        if not value:
            continue
        try:
            argv = shlex.split(value)
        except ValueError as exc:
            fail(f"${variable}: cannot split '{value}' into a command ({exc})")
        if not argv or shutil.which(argv[0]) is None:
            fail(
                f"editor '{argv[0] if argv else value}' (from ${variable}) not found; set "
                "$VISUAL or $EDITOR to an installed editor, e.g. EDITOR=nano or "
                'EDITOR="code --wait"'
            )
        return argv
    for fallback in ("nano", "vi"):
        if shutil.which(fallback):
            return [fallback]
    fail('no editor found: set $VISUAL or $EDITOR (e.g. EDITOR=nano or EDITOR="code --wait")')


def _problems(data: bytes, file: Path, fmt: str) -> "tuple[list[str], Ruleset | None]":
    """Every problem of an edited ruleset, messages naming ``file``; or the valid ruleset."""
    from fuzzyrled.errors import FuzzyError, RulesetError
    from fuzzyrled.io.formats import loads

    try:
        text = data.decode("utf-8")
    except UnicodeDecodeError as exc:
        return [f"{file}: not UTF-8 text ({exc.reason} at byte {exc.start})"], None
    try:
        return [], loads(text, fmt, filename=str(file))
    except RulesetError as exc:
        return [str(issue.located(str(file), None, None)) for issue in exc.issues], None
    except FuzzyError as exc:
        return [f"{file}: {exc}"], None


def replace_atomically(target: Path, data: bytes) -> None:
    """Write ``data`` to a temporary file beside ``target``, then rename it over ``target``."""
    fd, name = tempfile.mkstemp(dir=target.parent, prefix=f".{target.name}.", suffix=".tmp")
    try:
        with os.fdopen(fd, "wb") as handle:
            handle.write(data)
            handle.flush()
            os.fsync(handle.fileno())
        shutil.copymode(target, name)
        os.replace(name, target)
    except BaseException:
        with contextlib.suppress(OSError):
            os.unlink(name)
        raise


def _run_editor(argv: list[str], path: Path, file: Path, keep: Path) -> None:
    try:
        status = subprocess.run([*argv, str(path)], check=False).returncode
    except OSError as exc:
        fail(f"cannot run the editor '{argv[0]}': {exc.strerror or exc}")
    if status != 0:
        fail(
            f"{file}: the editor exited with status {status}; file left unchanged (your copy: "
            f"{keep})"
        )


def edit(
    file: Annotated[Path, typer.Argument(help="The ruleset file to edit.")],
) -> None:
    """Edit a ruleset in $VISUAL / $EDITOR; save it only if it is valid (re-open otherwise)."""
    from cli.ruleset_cmds import summary

    if not file.is_file():
        fail(f"{file}: no such file (create one with `fuzzyrled new {file} --inputs ...`)")
    from fuzzyrled.io.formats import format_of

    target = file.resolve()
    with user_errors():
        fmt = format_of(file)
    argv = editor_command()
    with user_errors():
        original = target.read_bytes()
        workdir = Path(tempfile.mkdtemp(prefix="fuzzyrled-edit-"))
        copy = workdir / target.name
        copy.write_bytes(original)
    while True:
        _run_editor(argv, copy, file, copy)
        with user_errors():
            edited = copy.read_bytes()
        if edited == original:
            shutil.rmtree(workdir, ignore_errors=True)
            typer.echo(f"{file}: no changes")
            return
        problems, rs = _problems(edited, file, fmt)
        if rs is not None:
            with user_errors():
                if target.read_bytes() != original:
                    fail(
                        f"{file}: changed on disk while you were editing; not overwritten "
                        f"(your version: {copy})"
                    )
                replace_atomically(target, edited)
            shutil.rmtree(workdir, ignore_errors=True)
            typer.echo(f"{file}: saved, {summary(rs)}")
            return
        for line in problems:
            typer.echo(line, err=True)
        try:
            again = typer.confirm("Re-open the editor?", default=True, err=True)
        except (typer.Abort, EOFError):
            again = False
        if not again:
            fail(f"{file}: not saved, it would be invalid; file left unchanged (your copy: {copy})")
