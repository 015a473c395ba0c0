"""Commands over one ruleset: ``validate``, ``show``, ``eval``."""

import csv
import io
import json
import math
import sys
from collections.abc import Iterator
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
from cli._output import Force, refuse_existing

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
    force: Force = False,
) -> None:
    """Print variables, terms and the rule table as a grid (or draw the table: --plot)."""
    with user_errors():
        rs = load_ruleset(file)
    if plot:
        typer.echo(str(save_rule_table(rs, out, dpi, force)))
        return
    if out is not None:
        fail("show: --out needs --plot", EXIT_USAGE)
    typer.echo(render(rs), nl=False)


# ------------------------------------------------------------------------------ eval


CSV_CHUNK = 65_536
"""Rows of an ``eval --csv`` batch read, evaluated and written at a time (memory stays bounded
whatever the file's length)."""


def open_csv(path: Path) -> "tuple[Any, list[str]]":
    """Open a CSV file (a regular file only) and read its header; errors name file and line."""
    import stat

    try:
        if not stat.S_ISREG(path.stat().st_mode):
            fail(f"{path}: not a regular file (a CSV file is read whole, a device or pipe is not)")
        handle = path.open(encoding="utf-8", newline="")
    except OSError as exc:
        fail(f"{path}: {exc.strerror or exc}")
    reader = csv.reader(handle)
    header = _next_row(path, reader, 1)
    if not header:
        fail(f"{path}:1: expected a header row of input names, got an empty file")
    return reader, [h.strip() for h in header]


def _next_row(path: Path, reader: Any, lineno: int) -> "list[str] | None":
    try:
        return next(reader, None)
    except UnicodeDecodeError as exc:  # the text reader decodes ahead: find the byte's line
        line, byte = _first_bad_byte(path, exc)
        fail(f"{path}:{line}: expected UTF-8 text, got the byte 0x{byte:02x}")
    except csv.Error as exc:
        fail(f"{path}:{lineno}: {exc}")


def _first_bad_byte(path: Path, error: UnicodeDecodeError) -> tuple[int, int]:
    """Line and value of the first byte of ``path`` that is not UTF-8."""
    import codecs

    decoder = codecs.getincrementaldecoder("utf-8")()
    line = 1
    with path.open("rb") as handle:
        for block in iter(lambda: handle.read(1 << 16), b""):
            try:
                decoder.decode(block)
            except UnicodeDecodeError as exc:
                start = max(0, exc.start - (len(exc.object) - len(block)))
                return line + block.count(b"\n", 0, start), block[start]
            line += block.count(b"\n")
    return line, error.object[error.start]


def read_csv_chunks(
    path: Path, reader: Any, names: list[str], size: int = CSV_CHUNK
) -> "Iterator[dict[str, list[float]]]":
    """The rows after the header, ``size`` at a time, as columns; every error names the line."""
    lineno = 1
    while True:
        columns: dict[str, list[float]] = {n: [] for n in names}
        count = 0
        while count < size:
            lineno += 1
            row = _next_row(path, reader, lineno)
            if row is None:
                break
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
                    fail(
                        f"{path}:{lineno}: column '{name}': expected a number, "
                        f"got '{cell.strip()}'"
                    )
            count += 1
        if count:
            yield columns
        if count < size:
            return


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
    force: Force = False,
) -> None:
    """Evaluate a ruleset at one point (--at) or on a CSV batch (--csv)."""
    if (at is None) == (csv_in is None):
        fail("eval: give exactly one of --at or --csv", EXIT_USAGE)
    if plot and at is None:
        fail("eval: --plot draws one point: use it with --at, not --csv", EXIT_USAGE)
    columns = {k: [v] for k, v in parse_point(at).items()} if at is not None else {}
    if at is None and out is not None:
        refuse_existing([out], force)
    import numpy as np

    from fuzzyrled.engine import compile

    with user_errors():
        ctl = compile(load_ruleset(file))
    if at is None:
        _eval_batch(ctl, csv_in, out, explain, as_json)  # type: ignore[arg-type]
        return
    with user_errors():
        arrays = {k: np.asarray(v, dtype=float) for k, v in columns.items()}
        evaluation = ctl.evaluate(arrays) if explain else None
        outputs = evaluation.outputs if evaluation is not None else ctl(arrays)
    _print_point(ctl, columns, outputs, evaluation, as_json)
    if plot:
        point = {k: v[0] for k, v in columns.items()}
        typer.echo(f"wrote {save_rule_viewer(ctl, point, out, dpi, force)}", err=True)


def _eval_batch(
    ctl: "Controller", csv_in: Path, out: Path | None, explain: bool, as_json: bool
) -> None:
    """Evaluate a CSV batch chunk by chunk, writing each chunk's rows as it is done."""
    from fuzzyrled.io.atomic import replacing

    reader, names = open_csv(csv_in)
    chunks = read_csv_chunks(csv_in, reader, names)
    if out is None:
        _write_batch(ctl, chunks, sys.stdout, explain, as_json)
        return
    with user_errors(), replacing(out) as handle:
        _write_batch(ctl, chunks, handle, explain, as_json)


def _json_number(value: float) -> str:
    """``value`` for JSON: the shortest repr, ``null`` for a non-finite number (JSON has none)."""
    return repr(value) if math.isfinite(value) else "null"


def _write_batch(
    ctl: "Controller",
    chunks: "Iterator[dict[str, list[float]]]",
    stream: Any,
    explain: bool,
    as_json: bool,
) -> None:
    """The rows, inputs then outputs: CSV (exact floats) or one JSON list of records."""
    import numpy as np

    writer = csv.writer(stream, lineterminator="\n")
    fields = [*ctl.inputs, *ctl.outputs]
    # one record as json.dumps(records, indent=2) lays it out, its numbers filled in below
    template = "  {\n" + ",\n".join(f"    {json.dumps(k)}: %s" for k in fields) + "\n  }"
    if as_json:
        stream.write("[")
    else:
        writer.writerow(fields)
    first, row0, nonfinite = True, 0, 0
    for columns in chunks:
        with user_errors():
            arrays = {k: np.asarray(v, dtype=float) for k, v in columns.items()}
            evaluation = ctl.evaluate(arrays) if explain else None
            outputs = evaluation.outputs if evaluation is not None else ctl(arrays)
        n = len(next(iter(outputs.values())))
        for i in range(n):
            values = [columns[k][i] for k in ctl.inputs]
            values += [float(outputs[k][i]) for k in ctl.outputs]
            if as_json:
                nonfinite += sum(not math.isfinite(v) for v in values)
                record = template % tuple(map(_json_number, values))
                stream.write(("\n" if first else ",\n") + record)
            else:
                writer.writerow([repr(v) for v in values])
            first = False
        if evaluation is not None:
            for i in range(n):
                fired = _explain_rows(ctl, evaluation.strengths, i)
                typer.echo(
                    f"row {row0 + i}: "
                    + "; ".join(f"rule {f['rule']}={f['strength']:.4g}" for f in fired),
                    err=True,
                )
        row0 += n
    if as_json:
        stream.write("]\n" if first else "\n]\n")
        if nonfinite:
            typer.echo(
                f"warning: {nonfinite} non-finite number(s) written as null (JSON has no NaN)",
                err=True,
            )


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
