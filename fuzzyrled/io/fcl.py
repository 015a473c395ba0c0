r"""IEC 61131-7 Fuzzy Control Language (``.fcl``), as jFuzzyLogic reads it: read and write.

An FCL file holds one ``FUNCTION_BLOCK`` with ``VAR_INPUT`` / ``VAR_OUTPUT`` declarations,
one ``FUZZIFY`` block per input and one ``DEFUZZIFY`` block per output (``TERM name := ...;``,
``RANGE := (lo .. hi);``, ``METHOD : COG;``, ``DEFAULT := value | NC;``) and ``RULEBLOCK``\ s
(``AND : MIN;``, ``OR : MAX;``, ``ACT : MIN;``, ``ACCU : MAX;``, ``RULE 1 : IF ... THEN ...;``).
Comments are ``(* ... *)`` and ``// ...``.

Terms: points ``(x, y) (x, y) ...`` (our ``points``), a number (a singleton: ``constant``), and
jFuzzyLogic's ``trian a b c``, ``trape a b c d``, ``gauss mean sigma``, ``gbell a b mean``
(width, slope, center), ``sigm gain center``; any other family is read and written as fuzzylite's
FCL does, with its FLL name and parameters (``Ramp 0 1``, ``Linear 1 2 0``; height last).

Methods: ``COG`` centroid, ``COA`` bisector, ``MM`` / ``LM`` / ``RM`` mean / smallest / largest of
maximum, ``COGS`` weighted average (of singletons), ``WTSUM`` weighted sum (ours). Operators:
``MIN PROD BDIF DPROD EPROD HPROD NMIN`` and ``MAX ASUM BSUM DSUM ESUM HSUM NMAX NSUM SUM``
(``PROBOR`` is read as ``ASUM``). ``DEFAULT := NC`` ("no change") is ``no_fire: hold``; no
``DEFAULT`` is ``no_fire: nan``; fuzzylite's ``LOCK : RANGE;`` clamps an input / clips an output.
A ``RANGE`` left out of a ``FUZZIFY`` block is the span of its terms' numbers.

What FCL has no statement for (units, descriptions, resolution, the default value of a held
output) is written as ``(* fuzzyrled key: value *)`` comments, which jFuzzyLogic ignores and
:func:`loads` reads back. Rule blocks are concatenated and must agree on their operators.

Examples
--------
>>> import fuzzyrled
>>> text = dumps(fuzzyrled.load_builtin("tipper"))
>>> text.splitlines()[0]
'FUNCTION_BLOCK tipper'
>>> loads(text).rules.sentences[1]
'IF service IS good THEN tip IS average'
"""

from __future__ import annotations

import os
import re
import warnings
from dataclasses import dataclass
from pathlib import Path as FilePath
from typing import Any

from fuzzyrled.errors import Issue, RulesetError, expected_one_of, short_repr
from fuzzyrled.io.fll_names import FAMILIES
from fuzzyrled.io.foreign import (
    MAX_COUNT,
    ConversionWarning,
    Locations,
    number_text,
    parse_number,
    validate_located,
    whole_number,
)
from fuzzyrled.io.reading import check_text_size, read_text_file
from fuzzyrled.model import Ruleset
from fuzzyrled.rules import format_rule

__all__ = ["METHODS", "SNORMS", "TNORMS", "dump", "dumps", "load", "loads"]

TNORMS = {
    "MIN": "min",
    "PROD": "product",
    "BDIF": "bounded_difference",
    "DPROD": "drastic_product",
    "EPROD": "einstein_product",
    "HPROD": "hamacher_product",
    "NMIN": "nilpotent_min",
}
SNORMS = {
    "MAX": "max",
    "ASUM": "probabilistic_sum",
    "BSUM": "bounded_sum",
    "DSUM": "drastic_sum",
    "ESUM": "einstein_sum",
    "HSUM": "hamacher_sum",
    "NMAX": "nilpotent_max",
    "NSUM": "normalized_sum",
    "SUM": "unbounded_sum",
    "PROBOR": "probabilistic_sum",
}
METHODS = {
    "COG": "centroid",
    "COA": "bisector",
    "MM": "mom",
    "LM": "som",
    "RM": "lom",
    "COGS": "weighted_average",
    "WTSUM": "weighted_sum",
}
_JFUZZY = {
    "trian": ("triangle", ("a", "b", "c")),
    "trape": ("trapezoid", ("a", "b", "c", "d")),
    "gauss": ("gaussian", ("mean", "sigma")),
    "gbell": ("bell", ("width", "slope", "center")),
    "sigm": ("sigmoid", ("slope", "center")),
}
_TOKEN = re.compile(
    r"(?P<meta>\(\*[ \t]*fuzzyrled[ \t]+(?P<key>[a-z_]+):[ \t]?(?P<value>[^\n]*?)[ \t]*\*\))"
    r"|(?P<comment>\(\*(?:(?!\(\*).)*?\*\)|//[^\n]*)"
    r"|(?P<unclosed>\(\*[^\n]*)"
    r"|(?P<number>[-+]?(?:\d+\.?\d*|\.\d+)(?:[eE][-+]?\d+)?|[-+]?(?:inf|nan)(?![\w.]))"
    r"|(?P<word>[A-Za-z_][A-Za-z0-9_.]*)"
    r"|(?P<symbol>:=|\.\.|[:;(),])"
    r"|(?P<space>\s+)"
    r"|(?P<bad>.)",
    re.DOTALL,
)


@dataclass(frozen=True)
class _Tok:
    kind: str
    text: str
    line: int
    column: int
    start: int


def _tokens(text: str, loc: Locations) -> list[_Tok]:
    out: list[_Tok] = []
    line_starts = [0] + [m.end() for m in re.finditer("\n", text)]
    for m in _TOKEN.finditer(text):
        kind = m.lastgroup or ""
        if kind in ("space", "comment"):
            continue
        line = _line_of(line_starts, m.start())
        column = m.start() - line_starts[line - 1] + 1
        if kind == "bad":
            loc.problem(f"unexpected character {m.group()!r}", line, column)
            continue
        if kind == "unclosed":
            loc.problem("a comment '(*' without its '*)' (comments do not nest)", line, column)
            continue
        if kind == "meta":
            out.append(
                _Tok("meta", f"{m.group('key')}={m.group('value')}", line, column, m.start())
            )
            continue
        out.append(_Tok(kind, m.group(), line, column, m.start()))
    return out


def _line_of(starts: list[int], index: int) -> int:
    lo, hi = 0, len(starts)
    while hi - lo > 1:
        mid = (lo + hi) // 2
        lo, hi = (mid, hi) if starts[mid] <= index else (lo, mid)
    return lo + 1


@dataclass
class _Statement:
    head: _Tok
    words: list[_Tok]  # tokens after the head, up to (not including) ';'


class _Reader:
    def __init__(self, text: str, filename: str | None) -> None:
        self.text = text
        self.loc = Locations(filename)
        self.toks = _tokens(text, self.loc)
        self.pos = 0

    def peek(self) -> _Tok | None:
        return self.toks[self.pos] if self.pos < len(self.toks) else None

    def take(self) -> _Tok | None:
        tok = self.peek()
        self.pos += 1
        return tok

    def statements(self, end: str) -> tuple[list[_Statement], list[_Tok]]:
        """Statements up to the ``end`` keyword (consumed), and the meta comments met."""
        found: list[_Statement] = []
        metas: list[_Tok] = []
        while (tok := self.take()) is not None and tok.text.upper() != end:
            if tok.kind == "meta":
                metas.append(tok)
                continue
            words: list[_Tok] = []
            while (nxt := self.peek()) is not None and nxt.text != ";":
                if nxt.text.upper().startswith("END_"):
                    break
                words.append(nxt)
                self.pos += 1
            end_tok = self.peek()
            if end_tok is None or end_tok.text != ";":
                self.loc.problem(
                    f"expected ';' to end the statement '{tok.text} ...'", tok.line, tok.column
                )
            else:
                self.pos += 1
            found.append(_Statement(tok, words))
        if tok is None:
            self.loc.problem(
                f"expected {end} before the end of the file", len(self.text.splitlines())
            )
        return found, metas


def _number(tok: _Tok, loc: Locations) -> float | None:
    try:
        return float(tok.text)
    except ValueError:
        loc.problem(f"expected a number, got '{tok.text}'", tok.line, tok.column)
        return None


def _values(words: list[_Tok], loc: Locations) -> list[float] | None:
    values = [_number(w, loc) for w in words if w.kind != "symbol"]
    return None if any(v is None for v in values) else [v for v in values if v is not None]


_POINT_SHAPE = ("(", "number", ",", "number", ")")


def _point_values(body: list[_Tok], loc: Locations) -> list[float] | None:
    """``x1, y1, x2, y2, ...`` of a term body ``(x, y) (x, y) ...``, or None.

    None after reporting the first token out of shape: an unclosed or misplaced parenthesis, a
    missing comma, a missing number.
    """
    for i, tok in enumerate(body):
        want = _POINT_SHAPE[i % len(_POINT_SHAPE)]
        if not (tok.kind == "number" if want == "number" else tok.text == want):
            expected = "a number" if want == "number" else f"'{want}'"
            loc.problem(
                f"expected points (x, y) (x, y) ...: {expected} here, got '{tok.text}'",
                tok.line, tok.column,
            )  # fmt: skip
            return None
    if len(body) % len(_POINT_SHAPE):
        last = body[-1]
        loc.problem("expected points (x, y) (x, y) ...: the last point is not closed with ')'",
                    last.line, last.column)  # fmt: skip
        return None
    return _values(body, loc)


def _term(st: _Statement, inputs: list[str], loc: Locations) -> tuple[str, dict[str, Any]] | None:
    words = st.words
    if len(words) < 3 or words[1].text != ":=":
        loc.problem("expected 'TERM name := definition;'", st.head.line, st.head.column)
        return None
    name, body = words[0].text, words[2:]
    first = body[0]
    if first.text == "(":
        values = _point_values(body, loc)
        if values is None:
            return None
        return name, {"type": "points", "points": list(zip(values[::2], values[1::2], strict=True))}
    if first.kind == "number" and len(body) == 1:
        value = _number(first, loc)
        return (name, {"type": "constant", "value": value}) if value is not None else None
    values = _values(body[1:], loc)
    if values is None:
        return None
    if first.text in _JFUZZY:
        kind, fields = _JFUZZY[first.text]
        if len(values) != len(fields):
            loc.problem(
                f"{first.text} expects {len(fields)} numbers, got {len(values)}", first.line
            )
            return None
        return name, {"type": kind, **dict(zip(fields, values, strict=True))}
    if first.text in FAMILIES:
        return name, _fll_term(first, values, inputs, loc)
    loc.problem(
        expected_one_of("membership function", first.text, [*_JFUZZY, *FAMILIES]),
        first.line,
        first.column,
    )
    return None


def _fll_term(
    first: _Tok, values: list[float], inputs: list[str], loc: Locations
) -> dict[str, Any]:
    kind, fields = FAMILIES[first.text]
    if kind == "linear":
        constant = values[len(inputs)] if len(values) > len(inputs) else 0.0
        pairs = zip(inputs, values[: len(inputs)], strict=False)
        return {"type": kind, "coefficients": {i: c for i, c in pairs if c}, "constant": constant}
    if kind == "points":
        return {"type": kind, "points": list(zip(values[::2], values[1::2], strict=False))}
    term: dict[str, Any] = {"type": kind, **dict(zip(fields, values, strict=False))}
    if len(values) == len(fields) + 1 and kind != "constant":
        term["height"] = values[-1]
    elif len(values) != len(fields):
        loc.problem(f"{first.text} expects {len(fields)} numbers, got {len(values)}", first.line)
    return term


def _span(terms: dict[str, Any]) -> list[float]:
    numbers = [
        float(v)
        for t in terms.values()
        for k, v in t.items()
        if isinstance(v, float) and k != "height" and abs(v) != float("inf")
    ] + [x for t in terms.values() for x, _ in t.get("points", ())]
    return [min(numbers), max(numbers)] if numbers else [0.0, 1.0]


def _variable(reader: _Reader, kind: str, inputs: list[str], data: dict[str, Any]) -> None:
    loc = reader.loc
    head = reader.take()
    if head is None or head.kind != "word":
        loc.problem(f"expected a variable name after {kind}", reader.toks[-1].line)
        return
    group = "inputs" if kind == "FUZZIFY" else "outputs"
    if head.text not in data[group]:
        loc.problem(f"{kind} {head.text}: not declared in VAR_{group[:-1].upper()}", head.line)
        data[group][head.text] = {}
    var = data[group][head.text]
    loc.mark((group, head.text), head.line, head.column)
    statements, metas = reader.statements(f"END_{kind}")
    var["terms"] = {}
    for st in statements:
        _variable_statement(st, group, head.text, var, inputs, loc)
    for meta in metas:
        key, _, value = meta.text.partition("=")
        var[key] = _meta_value(key, value, meta, loc)
    if "range" not in var:
        var["range"] = _span(var["terms"])
    if group == "inputs":
        var.setdefault("out_of_range", "ignore")
    else:
        var.setdefault("no_fire", "nan")


def _meta_value(key: str, value: str, tok: _Tok, loc: Locations) -> Any:
    """The value of a ``(* fuzzyrled key: value *)`` comment; numbers checked where they are."""
    if key == "default":
        try:
            return parse_number(value)
        except ValueError:
            message = f"(* fuzzyrled default *): expected a number, got {short_repr(value)}"
            loc.problem(message, tok.line, tok.column)
            return None
    if key == "resolution":
        try:
            return whole_number(value, "(* fuzzyrled resolution *)", MAX_COUNT)
        except ValueError as exc:
            loc.problem(str(exc), tok.line, tok.column)
            return None
    return value


def _variable_statement(
    st: _Statement, group: str, name: str, var: dict[str, Any], inputs: list[str], loc: Locations
) -> None:
    key = st.head.text.upper()
    words = [w.text.upper() for w in st.words]
    if key == "TERM":
        parsed = _term(st, inputs, loc)
        if parsed is not None:
            var["terms"][parsed[0]] = parsed[1]
            loc.mark((group, name, "terms", parsed[0]), st.head.line, st.head.column)
    elif key == "RANGE":
        values = _values(st.words[1:], loc)
        if values is None or len(values) != 2 or not words or words[0] != ":=":
            loc.problem("expected 'RANGE := (low .. high);'", st.head.line, st.head.column)
        else:
            var["range"] = values
            loc.mark((group, name, "range"), st.head.line, st.head.column)
    elif key == "LOCK" and words[1:] in (["RANGE"], ["PREVIOUS"], ["PREVIOUS", ",", "RANGE"]):
        if "RANGE" in words and group == "inputs":
            var["out_of_range"] = "clamp"
        elif "RANGE" in words:
            var["clip"] = True
        if "PREVIOUS" in words:
            var["no_fire"] = "hold"
    elif group == "outputs" and key in ("METHOD", "DEFAULT", "ACCU"):
        _defuzzify_statement(st, key, words, name, var, loc)
    else:
        loc.problem(f"unexpected statement '{st.head.text}' in a variable block", st.head.line)


def _defuzzify_statement(
    st: _Statement, key: str, words: list[str], name: str, var: dict[str, Any], loc: Locations
) -> None:
    if key == "METHOD":
        method = words[1] if len(words) > 1 else ""
        if method not in METHODS:
            loc.problem(expected_one_of("METHOD", method, list(METHODS)), st.head.line)
            return
        var["_method"] = METHODS[method]
        loc.mark(("outputs", name, "defuzzifier"), st.head.line, st.head.column)
    elif key == "DEFAULT":
        if words[1:] == ["NC"]:
            var["no_fire"] = "hold"
            return
        value = _values(st.words[1:], loc) or []
        if len(value) != 1:
            loc.problem("expected 'DEFAULT := value;' or 'DEFAULT := NC;'", st.head.line)
            return
        var.update(no_fire="default", default=value[0])
    else:
        var["_accu"] = SNORMS.get(words[1] if len(words) > 1 else "", None)


def _declarations(reader: _Reader, group: str, data: dict[str, Any]) -> None:
    statements, _ = reader.statements("END_VAR")
    for st in statements:
        reader.loc.mark((group, st.head.text), st.head.line, st.head.column)
        data[group][st.head.text] = {}


def _rule_block(reader: _Reader, data: dict[str, Any], sentences: list[str]) -> None:
    loc = reader.loc
    name = reader.peek()
    if name is not None and name.kind == "word" and name.text.upper() != "END_RULEBLOCK":
        reader.pos += 1
    statements, _ = reader.statements("END_RULEBLOCK")
    ops = data["operators"]
    for st in statements:
        key = st.head.text.upper()
        if key == "RULE":
            text = _rule_text(reader.text, st)
            if text is None:
                loc.problem("expected 'RULE n : IF ... THEN ...;'", st.head.line, st.head.column)
                continue
            loc.mark(("rules", "list", len(sentences)), st.words[2].line, st.words[2].column)
            sentences.append(text)
            continue
        value = st.words[1].text.upper() if len(st.words) > 1 else ""
        table, field = _OPERATOR_STATEMENTS.get(key, (None, ""))
        if table is None or value not in table:
            choices = list(table) if table else [*_OPERATOR_STATEMENTS, "RULE"]
            loc.problem(
                expected_one_of(f"{key or 'statement'} value", value, choices), st.head.line
            )
            continue
        if field in ops and ops[field] != table[value]:
            loc.problem(f"rule blocks use different {key} operators", st.head.line)
        ops[field] = table[value]
        loc.mark(("operators", field), st.head.line, st.head.column)


_OPERATOR_STATEMENTS: dict[str, tuple[dict[str, str], str]] = {
    "AND": (TNORMS, "and"),
    "OR": (SNORMS, "or"),
    "ACT": (TNORMS, "implication"),
    "ACCU": (SNORMS, "aggregation"),
}


def _rule_text(text: str, st: _Statement) -> str | None:
    words = st.words
    if len(words) < 3 or words[1].text != ":" or words[2].text.upper() != "IF":
        return None
    end = words[-1].start + len(words[-1].text)
    return re.sub(r"\s", " ", text[words[2].start : end])  # same length: offsets stay columns


def loads(text: str, filename: str | None = None) -> Ruleset:
    """Read a ruleset from FCL text.

    Raises
    ------
    fuzzyrled.errors.RulesetError
        Every problem found, each with ``file:line:column``.
    """
    check_text_size(text, filename)
    reader = _Reader(text, filename)
    loc = reader.loc
    data: dict[str, Any] = {"name": FilePath(filename or "fcl").stem, "inputs": {}, "outputs": {}}
    data["operators"] = {}
    sentences: list[str] = []
    while (tok := reader.take()) is not None:
        word = tok.text.upper()
        if tok.kind == "meta":
            key, _, value = tok.text.partition("=")
            data[key] = _meta_value(key, value, tok, loc)
        elif word == "FUNCTION_BLOCK":
            name = reader.peek()
            if name is not None and name.kind == "word":
                data["name"] = name.text
                reader.pos += 1
            loc.mark(("name",), tok.line, tok.column)
        elif word in ("VAR_INPUT", "VAR_OUTPUT"):
            _declarations(reader, "inputs" if word == "VAR_INPUT" else "outputs", data)
        elif word in ("FUZZIFY", "DEFUZZIFY"):
            _variable(reader, word, list(data["inputs"]), data)
        elif word == "RULEBLOCK":
            _rule_block(reader, data, sentences)
        elif word != "END_FUNCTION_BLOCK":
            loc.problem(f"unexpected '{tok.text}'", tok.line, tok.column)
    data["rules"] = {"list": sentences}
    _settle_outputs(data, loc)
    return validate_located(data, loc)


def _settle_outputs(data: dict[str, Any], loc: Locations) -> None:
    """Move each output's METHOD and ACCU to the ruleset (first output) or the output."""
    resolution = data.pop("resolution", None)
    first: dict[str, Any] | None = None
    for name, var in data["outputs"].items():
        method = var.pop("_method", None)
        var.pop("_accu", None)
        if method is None:
            loc.problem(
                f"DEFUZZIFY {name} has no METHOD", loc.marks.get(("outputs", name), (1, 1))[0]
            )
            continue
        defuzz: dict[str, Any] = {"type": method}
        if resolution is not None and method not in ("weighted_average", "weighted_sum"):
            defuzz["resolution"] = resolution
        if first is None:
            first = data["defuzzifier"] = defuzz
        elif defuzz != first:
            var["defuzzifier"] = defuzz


def load(path: str | os.PathLike[str]) -> Ruleset:
    """Read a ruleset from an FCL file (see :func:`loads`)."""
    return loads(read_text_file(path), os.fspath(path))


# ------------------------------------------------------------------------------------ writing

_FLL_NAME = {kind: name for name, (kind, _) in FAMILIES.items()}
_JFUZZY_NAME = {kind: (name, fields) for name, (kind, fields) in _JFUZZY.items()}
_KEYWORDS = re.compile(r"(?<![\w.])(if|then|and|or|is|not|with)(?![\w.])")


def _first_key(table: dict[str, str], value: str) -> str:
    return next(k for k, v in table.items() if v == value)


def _term_text(term: Any, inputs: tuple[str, ...]) -> str:
    height = getattr(term, "height", 1.0)
    if term.type == "points" and height == 1.0:
        return " ".join(f"({number_text(x)}, {number_text(y)})" for x, y in term.points)
    if term.type == "constant":
        return number_text(term.value)
    if term.type in _JFUZZY_NAME and height == 1.0:
        name, fields = _JFUZZY_NAME[term.type]
        return " ".join([name, *(number_text(getattr(term, f)) for f in fields)])
    family = _FLL_NAME[term.type]
    warnings.warn(
        f"'{term.type}' is written as fuzzylite's FCL extension '{family} ...' (not jFuzzyLogic)",
        ConversionWarning,
        stacklevel=5,
    )
    if term.type == "function":
        raise RulesetError([Issue("FCL cannot express a formula term")])
    if term.type == "linear":
        values = [term.coefficients.get(i, 0.0) for i in inputs] + [term.constant]
    elif term.type == "points":
        values = [v for p in term.points for v in p]
    else:
        values = [getattr(term, f) for f in FAMILIES[family][1]]
    text = " ".join([family, *map(number_text, values)])
    return text + (f" {number_text(height)}" if height != 1.0 else "")


def _block_lines(rs: Ruleset, group: str, name: str) -> list[str]:
    var = getattr(rs, group)[name]
    kind = "FUZZIFY" if group == "inputs" else "DEFUZZIFY"
    lines = [f"{kind} {name}"]
    if var.units:
        lines.append(f"    (* fuzzyrled units: {var.units} *)")
    if var.description:
        lines.append(f"    (* fuzzyrled description: {' '.join(var.description.split())} *)")
    inputs = tuple(rs.inputs)
    lines += [f"    TERM {t} := {_term_text(term, inputs)};" for t, term in var.terms.items()]
    lo, hi = var.range
    lines.append(f"    RANGE := ({number_text(lo)} .. {number_text(hi)});")
    if group == "inputs":
        if var.out_of_range == "error":
            warnings.warn(f"input '{name}': FCL has no 'out_of_range: error'", ConversionWarning, 4)
        if var.out_of_range == "clamp":
            lines.append("    LOCK : RANGE;")
    else:
        lines += _defuzzify_lines(rs, name)
    return [*lines, f"END_{kind}", ""]


def _defuzzify_lines(rs: Ruleset, name: str) -> list[str]:
    var = rs.outputs[name]
    lines = [f"    METHOD : {_first_key(METHODS, rs.output_defuzzifier(name).type)};"]
    if var.no_fire == "default":
        lines.append(f"    DEFAULT := {number_text(var.default)};")
    elif var.no_fire == "hold":
        lines += ["    DEFAULT := NC;", f"    (* fuzzyrled default: {number_text(var.default)} *)"]
    elif var.no_fire == "error":
        warnings.warn(f"output '{name}': FCL has no 'no_fire: error'", ConversionWarning, 4)
    if var.clip:
        lines.append("    LOCK : RANGE;")
    return lines


def _check_outputs(rs: Ruleset) -> None:
    first = rs.output_defuzzifier(next(iter(rs.outputs)))
    for name, var in rs.outputs.items():
        if var.aggregation is not None and var.aggregation != rs.operators.aggregation:
            raise RulesetError(
                [Issue("FCL has one ACCU per rule block", ("outputs", name, "aggregation"))]
            )
        defuzz = rs.output_defuzzifier(name)
        if defuzz.resolution != first.resolution and not defuzz.is_weighted:
            raise RulesetError(
                [Issue("FCL files hold one resolution", ("outputs", name, "defuzzifier"))]
            )
    if rs.operators.activation.type != "general":
        raise RulesetError([Issue("FCL cannot express an activation method", ("operators",))])


def dumps(ruleset: Ruleset) -> str:
    """Write a ruleset as FCL text.

    Raises
    ------
    fuzzyrled.errors.RulesetError
        For a construct FCL cannot express, naming it.
    """
    rs = ruleset
    _check_outputs(rs)
    lines = [f"FUNCTION_BLOCK {rs.name}"]
    if rs.description:
        lines.append(f"(* fuzzyrled description: {' '.join(rs.description.split())} *)")
    defuzz = rs.output_defuzzifier(next(iter(rs.outputs)))
    lines += [f"(* fuzzyrled resolution: {defuzz.resolution} *)", ""]
    for group, header in (("inputs", "VAR_INPUT"), ("outputs", "VAR_OUTPUT")):
        lines += [header, *(f"    {n} : REAL;" for n in getattr(rs, group)), "END_VAR", ""]
    for group in ("inputs", "outputs"):
        for name in getattr(rs, group):
            lines += _block_lines(rs, group, name)
    ops = rs.operators
    lines += [
        "RULEBLOCK rules",
        f"    AND : {_first_key(TNORMS, ops.and_)};",
        f"    OR : {_first_key(SNORMS, ops.or_)};",
        f"    ACT : {_first_key(TNORMS, ops.implication)};",
    ]
    if ops.aggregation is not None:
        lines.append(f"    ACCU : {_first_key(SNORMS, ops.aggregation)};")
    for k, sourced in enumerate(rs.parsed_rules, start=1):
        text = _KEYWORDS.sub(lambda m: m.group(1).upper(), format_rule(sourced.rule))
        lines.append(f"    RULE {k} : {text};")
    lines += ["END_RULEBLOCK", "", "END_FUNCTION_BLOCK"]
    return "\n".join(lines) + "\n"


def dump(ruleset: Ruleset, path: str | os.PathLike[str]) -> None:
    """Write a ruleset to an FCL file (see :func:`dumps`)."""
    FilePath(path).write_text(dumps(ruleset), encoding="utf-8")
