"""``fuzzyrled new``: write a commented starter ruleset with evenly spaced terms."""

import math
import re
from pathlib import Path
from typing import Annotated

import typer

from cli._common import EXIT_USAGE, fail, summary, user_errors


def register(app: typer.Typer) -> None:
    """Add this group's commands to ``app``."""
    app.command("new")(new)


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
        str | None, typer.Option("--inputs", help="Inputs and their term counts, e.g. d:6,e:5.")
    ] = None,
    outputs: Annotated[
        str | None, typer.Option("--outputs", help="Outputs and their term counts, e.g. F:9.")
    ] = None,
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
    from_data: Annotated[
        Path | None,
        typer.Option(
            "--from-data",
            help="A CSV file (header row; the last column is the output): write a first-order "
            "Sugeno grid partition of its columns instead (as MATLAB's genfis), to fit with "
            "'fuzzyrled fit'.",
        ),
    ] = None,
    grid: Annotated[
        int, typer.Option("--grid", min=1, help="With --from-data: bell terms per input.")
    ] = 2,
) -> None:
    """Write a commented starter ruleset: evenly spaced terms and an empty rule table."""
    from fuzzyrled.io import formats
    from fuzzyrled.io.atomic import write_text
    from fuzzyrled.io.yaml import loads

    if from_data is not None:
        _new_from_data(file, from_data, grid, force)
        return
    if inputs is None or outputs is None:
        fail("expected --inputs and --outputs (or --from-data DATA.csv)", EXIT_USAGE)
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
        fmt = formats.format_of(file)  # an extension no format has is refused, naming them
        if fmt != "yaml":  # the starter's comments exist in YAML only
            text = formats.dumps(rs, fmt)
        write_text(file, text)
    typer.echo(f"{file}: written, {summary(rs)}")


def _new_from_data(file: Path, data_file: Path, grid: int, force: bool) -> None:
    """``new --from-data``: the grid partition of a CSV file's columns."""
    from fuzzyrled.fitting.data import read_csv
    from fuzzyrled.fitting.genfis import grid_partition
    from fuzzyrled.io.atomic import write_text
    from fuzzyrled.io.yaml import dumps

    if file.exists() and not force:
        fail(f"{file}: already exists (use --force to overwrite it)")
    name = re.sub(r"[^A-Za-z0-9_.-]+", "_", file.stem) or "ruleset"
    with user_errors():
        rs = grid_partition(read_csv(data_file), terms=grid, name=name)
        write_text(file, dumps(rs))
    typer.echo(f"{file}: written, {summary(rs)}")
