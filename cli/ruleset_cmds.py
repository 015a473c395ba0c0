"""Commands over one ruleset: ``validate``, ``show``, ``eval``."""

import csv
import io
import sys
from pathlib import Path
from typing import TYPE_CHECKING, Annotated, Any

import typer

from cli._common import (
    DEFAULT_DPI,
    EXIT_INVALID,
    EXIT_USAGE,
    Dpi,
    fail,
    json_safe,
    load_ruleset,
    parse_point,
    summary,
    user_errors,
)
from cli._figures import save_rule_table, save_rule_viewer

if TYPE_CHECKING:
    from fuzzyrled.engine import Controller
    from fuzzyrled.model import Ruleset


def register(app: typer.Typer) -> None:
    """Add this group's commands to ``app``."""
    app.command("validate")(validate)
    app.command("show")(show)
    app.command("eval")(eval_)


# ------------------------------------------------------------------------------ validate


def validate(
    files: Annotated[list[str], typer.Argument(help="Ruleset files (or built-in names).")],
) -> None:
    """Check rulesets; print a summary per valid file, every error as FILE:LINE:COL: message."""
    from fuzzyrled.errors import FuzzyError, RulesetError

    failed = False
    for source in files:
        try:
            rs = load_ruleset(source)
        except RulesetError as exc:
            failed = True
            for issue in exc.issues:
                typer.echo(str(issue.located(source, None, None)), err=True)
        except (FuzzyError, OSError, UnicodeDecodeError) as exc:
            failed = True
            reason = exc.strerror if isinstance(exc, OSError) and exc.strerror else str(exc)
            typer.echo(f"{source}: {reason}", err=True)
        else:
            typer.echo(f"{source}: ok, {summary(rs)}")
    if failed:
        raise typer.Exit(EXIT_INVALID)


# ------------------------------------------------------------------------------ show


def _grid(header: list[str], rows: list[list[str]]) -> str:
    widths = [max(len(r[j]) for r in [header, *rows]) for j in range(len(header))]
    line = "+".join("-" * (w + 2) for w in widths)

    def fmt(cells: list[str]) -> str:
        return "|".join(f" {c:<{w}} " for c, w in zip(cells, widths, strict=True))

    return "\n".join([fmt(header), line, *(fmt(r) for r in rows)])


def _term_text(term: Any) -> str:
    params = term.to_params()
    kind = params.pop("type")
    return f"{kind}(" + ", ".join(f"{k}={v}" for k, v in params.items()) + ")"


def render(rs: "Ruleset") -> str:
    """The ruleset as text: variables, terms and the rule table (or the rule list)."""
    out = io.StringIO()
    out.write(f"{rs.name}: {rs.description}\n" if rs.description else f"{rs.name}\n")
    for group, title in ((rs.inputs, "input"), (rs.outputs, "output")):
        for name, var in group.items():
            units = f" [{var.units}]" if var.units else ""
            out.write(f"\n{title} {name}{units} in [{var.range[0]:g}, {var.range[1]:g}]\n")
            for term_name, term in var.terms.items():
                out.write(f"  {term_name:<10} {_term_text(term)}\n")
    ops = rs.operators
    out.write(
        f"\noperators: and={ops.and_} or={ops.or_} implication={ops.implication} "
        f"aggregation={ops.aggregation or 'none'}; defuzzifier: {rs.defuzzifier.type}\n"
    )
    table = rs.rules.table
    if table is not None:
        columns = list(table.column_terms or rs.inputs[table.columns].term_names)
        rows = [
            [row, *(c if c not in (None, "", "-") else "~" for c in cells)]
            for row, cells in table.cells.items()
        ]
        out.write(
            f"\nrule table: {table.output} by {table.rows} (rows) x {table.columns} (columns)\n"
        )
        out.write(_grid([f"{table.rows} \\ {table.columns}", *columns], rows) + "\n")
    if rs.rules.sentences:
        offset = len(rs.parsed_rules) - len(rs.rules.sentences)
        out.write("\nrules:\n")
        for i, text in enumerate(rs.rules.sentences, start=offset + 1):
            out.write(f"  {i:>3}. {text}\n")
    return out.getvalue()


def show(
    file: Annotated[str, typer.Argument(help="Ruleset file (or built-in name).")],
    plot: Annotated[
        bool, typer.Option("--plot", help="Draw the rule table as a coloured grid (PNG) instead.")
    ] = False,
    out: Annotated[
        Path | None, typer.Option("--out", help="PNG file for --plot (default <name>_table.png).")
    ] = None,
    dpi: Dpi = DEFAULT_DPI,
) -> None:
    """Print variables, terms and the rule table as a grid (or draw the table: --plot)."""
    with user_errors():
        rs = load_ruleset(file)
    if plot:
        typer.echo(str(save_rule_table(rs, out, dpi)))
        return
    if out is not None:
        fail("show: --out needs --plot", EXIT_USAGE)
    typer.echo(render(rs), nl=False)


# ------------------------------------------------------------------------------ eval


def read_csv(path: Path) -> dict[str, list[float]]:
    """Columns of a CSV file with a header row; every error names file and line."""
    from fuzzyrled.errors import RulesetError
    from fuzzyrled.io.reading import decode

    try:
        text = decode(path.read_bytes(), str(path))  # a non-UTF-8 byte: file:line:column
    except OSError as exc:
        fail(f"{path}: {exc.strerror or exc}")
    except RulesetError as exc:
        fail(str(exc))
    reader = csv.reader(io.StringIO(text))
    header = next(reader, None)
    if not header:
        fail(f"{path}:1: expected a header row of input names, got an empty file")
    names = [h.strip() for h in header]
    columns: dict[str, list[float]] = {n: [] for n in names}
    for lineno, row in enumerate(reader, start=2):
        if not row or all(not c.strip() for c in row):
            continue
        if len(row) != len(names):
            fail(
                f"{path}:{lineno}: expected {len(names)} values ({', '.join(names)}), "
                f"got {len(row)}"
            )
        for name, cell in zip(names, row, strict=True):
            try:
                columns[name].append(float(cell))
            except ValueError:
                fail(f"{path}:{lineno}: column '{name}': expected a number, got '{cell.strip()}'")
    return columns


def _explain_rows(ctl: "Controller", strengths: Any, row: int) -> list[dict[str, Any]]:
    return [
        {"rule": r + 1, "text": ctl.rule_texts[r], "strength": float(strengths[row, r])}
        for r in range(ctl.n_rules)
        if strengths[row, r] > 0.0
    ]


def eval_(
    file: Annotated[str, typer.Argument(help="Ruleset file (or built-in name).")],
    at: Annotated[
        str | None, typer.Option("--at", help="One point: name=value pairs, e.g. d=0.5,e=-1.")
    ] = None,
    csv_in: Annotated[
        Path | None, typer.Option("--csv", help="Batch: a CSV file whose header names the inputs.")
    ] = None,
    out: Annotated[
        Path | None,
        typer.Option(
            "--out",
            help="Write the batch result here (default: stdout); with --plot, the PNG file "
            "(default <name>_rules.png).",
        ),
    ] = None,
    explain: Annotated[
        bool, typer.Option("--explain", help="Print the firing strength of each rule that fired.")
    ] = False,
    as_json: Annotated[bool, typer.Option("--json", help="Print JSON.")] = False,
    plot: Annotated[
        bool,
        typer.Option("--plot", help="With --at: draw the rule viewer (fired rules, aggregate)."),
    ] = False,
    dpi: Dpi = DEFAULT_DPI,
) -> None:
    """Evaluate a ruleset at one point (--at) or on a CSV batch (--csv)."""
    if (at is None) == (csv_in is None):
        fail("eval: give exactly one of --at or --csv", EXIT_USAGE)
    if plot and at is None:
        fail("eval: --plot draws one point: use it with --at, not --csv", EXIT_USAGE)
    columns: dict[str, list[float]] = (
        {k: [v] for k, v in parse_point(at).items()} if at is not None else read_csv(csv_in)  # type: ignore[arg-type]
    )
    import numpy as np

    from fuzzyrled.engine import compile

    with user_errors():
        rs = load_ruleset(file)
        ctl = compile(rs)
        arrays = {k: np.asarray(v, dtype=float) for k, v in columns.items()}
        evaluation = ctl.evaluate(arrays) if explain else None
        outputs = evaluation.outputs if evaluation is not None else ctl(arrays)
    if at is not None:
        _print_point(ctl, columns, outputs, evaluation, as_json)
        if plot:
            point = {k: v[0] for k, v in columns.items()}
            typer.echo(f"wrote {save_rule_viewer(ctl, point, out, dpi)}", err=True)
        return
    text = _batch_text(ctl, columns, outputs, as_json)
    if out is None:
        sys.stdout.write(text)
    else:
        with user_errors():
            out.write_text(text, encoding="utf-8")
    if evaluation is not None:
        for i in range(len(next(iter(outputs.values())))):
            fired = _explain_rows(ctl, evaluation.strengths, i)
            typer.echo(
                f"row {i}: " + "; ".join(f"rule {f['rule']}={f['strength']:.4g}" for f in fired),
                err=True,
            )


def _batch_text(
    ctl: "Controller", columns: dict[str, list[float]], outputs: dict[str, Any], as_json: bool
) -> str:
    """The rows of a batch, inputs then outputs: CSV (exact floats) or JSON records."""
    n = len(next(iter(outputs.values())))
    records = [
        {**{k: columns[k][i] for k in ctl.inputs}, **{k: float(outputs[k][i]) for k in ctl.outputs}}
        for i in range(n)
    ]
    if as_json:
        import json

        return json.dumps(json_safe(records), indent=2, allow_nan=False) + "\n"
    buffer = io.StringIO()
    writer = csv.DictWriter(buffer, fieldnames=[*ctl.inputs, *ctl.outputs], lineterminator="\n")
    writer.writeheader()
    for record in records:
        writer.writerow({k: repr(v) for k, v in record.items()})
    return buffer.getvalue()


def _print_point(
    ctl: "Controller",
    columns: dict[str, list[float]],
    outputs: dict[str, Any],
    evaluation: Any,
    as_json: bool,
) -> None:
    result: dict[str, Any] = {
        "inputs": {k: columns[k][0] for k in ctl.inputs},
        "outputs": {k: float(outputs[k][0]) for k in ctl.outputs},
    }
    if evaluation is not None:
        result["fired"] = _explain_rows(ctl, evaluation.strengths, 0)
    if as_json:
        import json

        typer.echo(json.dumps(json_safe(result), indent=2, allow_nan=False))
        return
    for name, value in result["outputs"].items():
        typer.echo(f"{name} = {value:.6g}")
    for fired in result.get("fired", []):
        typer.echo(f"  rule {fired['rule']:>3} {fired['strength']:.4f}  {fired['text']}")
