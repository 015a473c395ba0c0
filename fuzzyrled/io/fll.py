"""The FuzzyLite Language (FLL): read fuzzylite engines, write rulesets as FLL.

FLL is fuzzylite's text format: blocks ``Engine:``, ``InputVariable:``, ``OutputVariable:``,
``RuleBlock:`` of indented ``key: value`` lines, ``#`` comments. Reading follows fuzzylite 8's
``FllImporter`` and maps an engine onto one :class:`~fuzzyrled.model.Ruleset`:

- ``lock-range`` of an input is ``out_of_range: clamp`` (true) or ``ignore`` (false); of an output,
  ``clip``; ``default`` and ``lock-previous`` become ``no_fire`` (``nan``, ``default`` or ``hold``)
  and ``default``;
- each output keeps its own defuzzifier and aggregation when they differ from the first output's
  (hybrid engines); ``aggregation: none`` is the textbook Takagi–Sugeno average, and for
  Tsukamoto outputs fuzzylite's grouping by unbounded sum (``unbounded_sum``);
- the rules of all rule blocks are concatenated in order; their operators must agree wherever a
  rule needs them (``conjunction`` for ``and``, ``disjunction`` for ``or``, ``implication`` for
  Mamdani consequents), since a ruleset has one set of operators; ``none`` is fine where unused;
- a ``Linear`` term's zero coefficients are left out (they add nothing);
- a term defined twice in a variable keeps its last definition, which is the one fuzzylite's rules
  refer to (a :class:`~fuzzyrled.io.foreign.ConversionWarning` says so); a disabled rule block is
  dropped with a warning; a disabled variable is an error.

Writing produces FLL that fuzzylite reads with the same meaning (numbers in shortest round-trip
form, units as ``# units:`` comments, which fuzzylite ignores); a construct FLL cannot express
(a consequent weight, ``not`` before a parenthesis) is a :class:`~fuzzyrled.errors.RulesetError`
naming it, and a policy it has no word for (``out_of_range: error``, ``no_fire: error``) is written
as the nearest FLL with a warning.

Examples
--------
>>> from fuzzyrled.io import fll
>>> rs = fll.loads('''
... Engine: demo
... InputVariable: x
...   range: 0 1
...   term: lo Ramp 1 0
...   term: hi Ramp 0 1
... OutputVariable: y
...   range: 0 1
...   aggregation: Maximum
...   defuzzifier: Centroid 100
...   term: off Triangle 0 0 0.5
...   term: on Triangle 0.5 1 1
... RuleBlock:
...   implication: Minimum
...   rule: if x is lo then y is off
...   rule: if x is hi then y is on
... ''')
>>> rs.inputs["x"].terms["hi"].type, rs.defuzzifier.type
('ramp', 'centroid')
"""

from __future__ import annotations

import math
import os
import re
import warnings
from dataclasses import dataclass, field
from pathlib import Path as FilePath
from typing import Any

from fuzzyrled.errors import RuleSyntaxError, expected_one_of, short_repr
from fuzzyrled.io.fll_names import ACTIVATIONS, DEFUZZIFIERS, FAMILIES, SNORMS, TNORMS
from fuzzyrled.io.foreign import (
    MAX_COUNT,
    ConversionWarning,
    Locations,
    validate_located,
    whole_number,
)
from fuzzyrled.io.reading import check_text_size, read_text_file
from fuzzyrled.model import Ruleset
from fuzzyrled.rule_parser import parse_rule
from fuzzyrled.rules import And, Assignment, Expr, Not, Or, Rule, format_rule

__all__ = ["ACTIVATIONS", "DEFUZZIFIERS", "FAMILIES", "SNORMS", "TNORMS", "dump", "dumps", "load",
           "loads"]  # fmt: skip

INTEGRAL_RESOLUTION = 1000
"""fuzzylite's resolution of an integral defuzzifier written without one."""

_SECTIONS = ("Engine", "InputVariable", "OutputVariable", "RuleBlock")
_UNITS = re.compile(r"^\s*#\s*units:\s*(.*?)\s*$")
_LEVELS = ("constant", "linear", "function")


@dataclass
class _Entry:
    key: str
    value: str
    line: int
    column: int  # 1-based column of the value


@dataclass
class _Block:
    kind: str
    name: str
    line: int
    entries: list[_Entry] = field(default_factory=list)

    def get(self, key: str) -> _Entry | None:
        found = [e for e in self.entries if e.key == key]
        return found[-1] if found else None

    def all(self, key: str) -> list[_Entry]:
        return [e for e in self.entries if e.key == key]


# ------------------------------------------------------------------------------------ reading


def _blocks(text: str, loc: Locations) -> list[_Block]:
    blocks: list[_Block] = []
    for number, raw in enumerate(text.splitlines(), start=1):
        units = _UNITS.match(raw)
        if units and blocks:
            blocks[-1].entries.append(_Entry("units", units.group(1), number, units.start(1) + 1))
            continue
        line = raw.split("#", 1)[0]
        if not line.strip():
            continue
        key, sep, value = line.partition(":")
        if not sep:
            loc.problem(f"expected 'key: value', got {line.strip()!r}", number, _indent(line))
            continue
        key = key.strip()
        column = len(key) + _indent(line) + 1 + (len(value) - len(value.lstrip()))
        value = value.strip()
        if key in _SECTIONS:
            blocks.append(_Block(key, value, number))
        elif not blocks:
            loc.problem(
                f"'{key}' outside a block (expected one of {', '.join(_SECTIONS)} first)", number
            )
        else:
            blocks[-1].entries.append(_Entry(key, value, number, column))
    return blocks


def _indent(line: str) -> int:
    return len(line) - len(line.lstrip()) + 1


_KEYS = {
    "Engine": ("description",),
    "InputVariable": ("description", "enabled", "range", "lock-range", "term", "units"),
    "OutputVariable": (
        "description", "enabled", "range", "lock-range", "term", "units", "aggregation",
        "defuzzifier", "default", "lock-previous",
    ),
    "RuleBlock": (
        "description", "enabled", "conjunction", "disjunction", "implication", "activation",
        "rule",
    ),
}  # fmt: skip


def _check_keys(block: _Block, loc: Locations) -> None:
    allowed = _KEYS[block.kind]
    for e in block.entries:
        if e.key not in allowed:
            loc.problem(expected_one_of(f"key of {block.kind}", e.key, allowed), e.line)


def _boolean(entry: _Entry | None, default: bool, loc: Locations) -> bool:
    if entry is None:
        return default
    if entry.value in ("true", "false"):
        return entry.value == "true"
    loc.problem(f"expected true or false, got {entry.value!r}", entry.line, entry.column)
    return default


def _numbers(entry: _Entry, text: str, loc: Locations) -> list[float] | None:
    try:
        return [float(v) for v in text.split()]
    except ValueError:
        bad = next(v for v in text.split() if not _is_float(v))
        loc.problem(f"expected a number, got {bad!r}", entry.line, entry.column)
        return None


def _is_float(text: str) -> bool:
    try:
        float(text)
    except ValueError:
        return False
    return True


def _name(name: str, what: str, entry_line: int, loc: Locations) -> str:
    if not name:
        loc.problem(f"expected a name after '{what}:'", entry_line)
    return name


def _range(block: _Block, data: dict[str, Any], path: tuple[str, str], loc: Locations) -> None:
    entry = block.get("range")
    if entry is None:
        loc.problem(f"{block.kind} '{block.name}' has no range", block.line)
        return
    values = _numbers(entry, entry.value, loc)
    if values is not None and len(values) != 2:
        loc.problem(f"expected 'range: low high', got {entry.value!r}", entry.line, entry.column)
    elif values is not None:
        data["range"] = values
    loc.mark((*path, "range"), entry.line, entry.column)


def _term(entry: _Entry, inputs: list[str], loc: Locations) -> tuple[str, dict[str, Any]] | None:
    parts = entry.value.split(maxsplit=2)
    if len(parts) < 2:
        loc.problem(f"expected 'term: name Family parameters', got {entry.value!r}", entry.line)
        return None
    name, family = parts[0], parts[1]
    params = parts[2] if len(parts) > 2 else ""
    if family not in FAMILIES:
        column = entry.column + entry.value.index(family, len(name))
        loc.problem(expected_one_of("term family", family, list(FAMILIES)), entry.line, column)
        return None
    kind, fields = FAMILIES[family]
    if kind == "function":
        return name, {"type": "function", "formula": params}
    values = _numbers(entry, params, loc)
    if values is None:
        return None
    if kind == "linear":
        if len(values) not in (len(inputs), len(inputs) + 1):
            loc.problem(
                f"expected {len(inputs)} coefficients (one per input: {', '.join(inputs)}) and "
                f"an optional constant, got {len(values)}",
                entry.line,
                entry.column,
            )
            return None
        constant = values[len(inputs)] if len(values) > len(inputs) else 0.0
        named = zip(inputs, values[: len(inputs)], strict=True)
        coefficients = {i: c for i, c in named if c != 0.0}  # 0 × input adds nothing
        return name, {"type": "linear", "coefficients": coefficients, "constant": constant}
    if kind == "points":
        height = values.pop() if len(values) % 2 else None
        pairs = list(zip(values[::2], values[1::2], strict=True))
        term: dict[str, Any] = {"type": "points", "points": pairs}
        return name, term if height is None else {**term, "height": height}
    taken = len(fields) + (0 if kind == "constant" else 1)
    if len(values) not in (len(fields), taken):
        extra = "" if kind == "constant" else " and an optional height"
        loc.problem(
            f"{family} expects {len(fields)} parameters ({' '.join(fields)}){extra}, "
            f"got {len(values)}",
            entry.line,
            entry.column,
        )
        return None
    term = {"type": kind, **dict(zip(fields, values, strict=False))}
    if len(values) > len(fields):
        term["height"] = values[-1]
    return name, term


def _terms(
    block: _Block, group: str, inputs: list[str], data: dict[str, Any], loc: Locations
) -> None:
    terms: dict[str, Any] = {}
    for entry in block.all("term"):
        parsed = _term(entry, inputs, loc)
        if parsed is None:
            continue
        name, term = parsed
        if name in terms:
            warnings.warn(
                f"{loc.filename or '<fll>'}:{entry.line}: term '{name}' of '{block.name}' is "
                "defined again; the last definition is kept (the one fuzzylite's rules use)",
                ConversionWarning,
                stacklevel=4,
            )
            loc.marks.pop((group, block.name, "terms", name), None)
        terms[name] = term
        loc.mark((group, block.name, "terms", name), entry.line, entry.column)
    data["terms"] = terms


def _variable(block: _Block, group: str, inputs: list[str], loc: Locations) -> dict[str, Any]:
    data: dict[str, Any] = {}
    path = (group, block.name)
    loc.mark(path, block.line)
    if not _boolean(block.get("enabled"), True, loc):
        loc.problem(f"disabled variable '{block.name}' is not supported", block.line)
    for key in ("description", "units"):
        entry = block.get(key)
        if entry is not None and entry.value:
            data[key] = entry.value
    _range(block, data, path, loc)
    _terms(block, group, inputs, data, loc)
    lock = _boolean(block.get("lock-range"), False, loc)
    if group == "inputs":
        data["out_of_range"] = "clamp" if lock else "ignore"
    elif lock:
        data["clip"] = True
    return data


def _lookup(entry: _Entry, table: dict[str, str], what: str, loc: Locations) -> str | None:
    word = entry.value.split()[0] if entry.value else "none"
    if word == "none":
        return None
    if word not in table:
        loc.problem(expected_one_of(what, word, list(table)), entry.line, entry.column)
        return None
    return table[word]


def _output_kind(data: dict[str, Any], weighted: bool) -> str:
    if not weighted:
        return "mamdani"
    types = {t.get("type") for t in data.get("terms", {}).values()}
    return "sugeno" if types <= set(_LEVELS) else "tsukamoto"


def _defuzzifier(block: _Block, data: dict[str, Any], loc: Locations) -> tuple[Any, str | None]:
    """The output's defuzzifier (model data) and aggregation (None for none)."""
    entry = block.get("defuzzifier")
    if entry is None or _lookup(entry, DEFUZZIFIERS, "defuzzifier", loc) is None:
        if entry is None or entry.value.split()[:1] in ([], ["none"]):
            loc.problem(f"output '{block.name}' needs a defuzzifier", (entry or block).line)
        return None, None
    kind = DEFUZZIFIERS[entry.value.split()[0]]
    param = entry.value.split()[1] if len(entry.value.split()) > 1 else ""
    loc.mark(("outputs", block.name, "defuzzifier"), entry.line, entry.column)
    agg_entry = block.get("aggregation")
    aggregation = _lookup(agg_entry, SNORMS, "s-norm", loc) if agg_entry else None
    if kind in ("weighted_average", "weighted_sum"):
        family = _output_kind(data, True)
        wanted = {"": family, "Automatic": family, "TakagiSugeno": "sugeno"}
        wanted["Tsukamoto"] = "tsukamoto"
        if wanted.get(param) != family:
            loc.problem(
                f"defuzzifier type '{param}' does not suit the terms of '{block.name}' "
                f"(they make it {family.replace('sugeno', 'Takagi–Sugeno')}; fuzzylite's inverse "
                "Tsukamoto is not supported)",
                entry.line,
                entry.column,
            )
        if family == "tsukamoto" and aggregation is None:
            aggregation = "unbounded_sum"
        return {"type": kind}, aggregation
    if aggregation is None:
        loc.problem(f"Mamdani output '{block.name}' needs an aggregation", block.line)
    resolution = INTEGRAL_RESOLUTION
    if param:
        try:
            resolution = whole_number(param, "resolution", MAX_COUNT)
        except ValueError as exc:
            loc.problem(f"defuzzifier {exc}", entry.line, entry.column)
    return {"type": kind, "resolution": resolution}, aggregation


def _no_fire(block: _Block, data: dict[str, Any], loc: Locations) -> None:
    entry = block.get("default")
    default = math.nan
    if entry is not None:
        values = _numbers(entry, entry.value, loc)
        default = values[0] if values else math.nan
    if _boolean(block.get("lock-previous"), False, loc):
        data["no_fire"] = "hold"
    else:
        data["no_fire"] = "nan" if math.isnan(default) else "default"
    if not math.isnan(default) or data["no_fire"] == "hold":
        data["default"] = default


def _outputs(
    blocks: list[_Block], inputs: list[str], loc: Locations
) -> tuple[dict[str, Any], Any, str | None]:
    """Outputs (model data), the global defuzzifier and aggregation."""
    outputs: dict[str, Any] = {}
    settings: dict[str, tuple[Any, str | None]] = {}
    for block in blocks:
        data = _variable(block, "outputs", inputs, loc)
        settings[block.name] = _defuzzifier(block, data, loc)
        _no_fire(block, data, loc)
        outputs[block.name] = data
    if not settings:
        return outputs, None, None
    first_defuzz = next(iter(settings.values()))[0]
    wanted = {n: agg for n, (_, agg) in settings.items()}
    glob = None if any(a is None for a in wanted.values()) else next(iter(wanted.values()))
    for name, (defuzz, agg) in settings.items():
        if defuzz is not None and defuzz != first_defuzz:
            outputs[name]["defuzzifier"] = defuzz
        mamdani = defuzz is not None and "resolution" in defuzz
        effective = glob if glob is not None else ("max" if mamdani else None)
        if agg != effective:
            outputs[name]["aggregation"] = agg
    return outputs, first_defuzz, glob


def _needs(text: str, mamdani: set[str]) -> tuple[set[str], int]:
    """Operators a rule uses ({'and', 'or', 'implication'}) and its parse status."""
    try:
        rule = parse_rule(text)
    except RuleSyntaxError:
        return set(), 1
    needs: set[str] = set()
    stack: list[Expr] = [rule.antecedent]
    while stack:
        node = stack.pop()
        if isinstance(node, And):
            needs.add("and")
        if isinstance(node, Or):
            needs.add("or")
        if isinstance(node, (And, Or)):
            stack.extend(node.operands)
        elif isinstance(node, Not):
            stack.append(node.operand)
    if any(a.variable in mamdani for a in rule.consequents):
        needs.add("implication")
    return needs, 0


def _leaked_hedges(entry: _Entry, loc: Locations) -> str:
    """The rule, rewritten to mean what fuzzylite computes when a consequent has hedges.

    fuzzylite applies the hedges of a consequent to its activation degree in place, so the
    consequents after it receive them too (``then a is very X and b is Y`` gives ``b`` the degree
    ``very(d)``). The rewritten rule spells that out: ``then a is very X and b is very Y``.
    """
    try:
        rule = parse_rule(entry.value)
    except RuleSyntaxError:
        return entry.value  # reported when the ruleset is validated
    if not any(a.hedges for a in rule.consequents[:-1]):
        return entry.value
    leaked: tuple[str, ...] = ()
    consequents = []
    for a in rule.consequents:
        leaked = a.hedges + leaked
        consequents.append(Assignment(a.variable, a.term, leaked, weight=a.weight))
    text = format_rule(Rule(rule.antecedent, tuple(consequents), weight=rule.weight))
    warnings.warn(
        f"{loc.filename or '<fll>'}:{entry.line}: fuzzylite applies a consequent's hedges to the "
        f"consequents after it too; the rule is read as: {text}",
        ConversionWarning,
        stacklevel=5,
    )
    return text


_OPERATOR_KEYS = (
    ("and", "conjunction", TNORMS, "t-norm"),
    ("or", "disjunction", SNORMS, "s-norm"),
    ("implication", "implication", TNORMS, "t-norm"),
)


def _rule_blocks(
    blocks: list[_Block], mamdani: set[str], loc: Locations
) -> tuple[dict[str, Any], list[str]]:
    """Operators (model data) and rule sentences of every enabled rule block."""
    needed: dict[str, list[tuple[str, _Block]]] = {op: [] for op, *_ in _OPERATOR_KEYS}
    unused: dict[str, list[str]] = {op: [] for op, *_ in _OPERATOR_KEYS}
    sentences: list[str] = []
    activations: list[tuple[Any, _Block]] = []
    for block in blocks:
        if not _boolean(block.get("enabled"), True, loc):
            warnings.warn(
                f"{loc.filename or '<fll>'}:{block.line}: rule block '{block.name}' is disabled; "
                "its rules are left out",
                ConversionWarning,
                stacklevel=3,
            )
            continue
        loc.mark(("operators",), block.line)
        uses: set[str] = set()
        for entry in block.all("rule"):
            loc.mark(("rules", "list", len(sentences)), entry.line, entry.column)
            sentences.append(_leaked_hedges(entry, loc))
            uses |= _needs(entry.value, mamdani)[0]
        for op, key, table, what in _OPERATOR_KEYS:
            op_entry = block.get(key)
            value = _lookup(op_entry, table, what, loc) if op_entry else None
            if op in uses and value is None:
                loc.problem(
                    f"rules of block '{block.name}' need a {key} (they use "
                    f"{'Mamdani outputs' if op == 'implication' else repr(op)}), got none",
                    (op_entry or block).line,
                )
            elif op in uses and value is not None:
                needed[op].append((value, block))
            elif value is not None:
                unused[op].append(value)
        act = block.get("activation")
        if act is not None and block.all("rule"):
            activations.append((_activation(act, loc), block))
    ops: dict[str, Any] = {}
    for op, key, _, _ in _OPERATOR_KEYS:
        values = needed[op] or [(v, blocks[0]) for v in unused[op]]
        for value, block in values[1:] if needed[op] else ():
            if value != values[0][0]:
                loc.problem(
                    f"rule blocks '{values[0][1].name}' (line {values[0][1].line}) and "
                    f"'{block.name}' use different {key}s ({values[0][0]} and {value}); a "
                    "ruleset has one set of operators",
                    block.line,
                )
        if values:
            ops[op] = values[0][0]
    for parsed, block in activations[1:]:
        if parsed != activations[0][0]:
            loc.problem("rule blocks with different activation methods", block.line)
    if activations and activations[0][0] != "general":
        ops["activation"] = activations[0][0]
    return ops, sentences


def _activation(entry: _Entry, loc: Locations) -> Any:
    words = entry.value.split()
    kind = _lookup(entry, ACTIVATIONS, "activation method", loc) if words else None
    if kind is None or len(words) == 1:
        return kind or "general"
    result: dict[str, Any] = {"type": kind}
    try:
        if kind in ("first", "last"):
            result["rules"] = whole_number(words[1], "rules", MAX_COUNT)
            result["threshold"] = float(words[2])
        elif kind in ("highest", "lowest"):
            result["rules"] = whole_number(words[1], "rules", MAX_COUNT)
        elif kind == "threshold":
            result["comparator"], result["threshold"] = words[1], float(words[2])
    except (IndexError, ValueError) as exc:
        reason = f" ({exc})" if isinstance(exc, ValueError) and ": expected" in str(exc) else ""
        loc.problem(
            f"malformed parameters of activation {short_repr(entry.value)}{reason}", entry.line
        )
    return result


def loads(text: str, filename: str | None = None) -> Ruleset:
    """Read a ruleset from FLL text.

    Parameters
    ----------
    text : str
        The FLL document.
    filename : str, optional
        Name used in error messages (and as the ruleset's name when the engine has none).

    Returns
    -------
    Ruleset

    Raises
    ------
    fuzzyrled.errors.RulesetError
        Every problem found, each with ``file:line:column``.
    """
    check_text_size(text, filename)
    loc = Locations(filename)
    blocks = _blocks(text, loc)
    for block in blocks:
        _check_keys(block, loc)
    engine = next((b for b in blocks if b.kind == "Engine"), None)
    ins = [b for b in blocks if b.kind == "InputVariable"]
    outs = [b for b in blocks if b.kind == "OutputVariable"]
    for group, found in (("input", ins), ("output", outs)):
        seen: set[str] = set()
        for b in found:
            if b.name in seen:
                loc.problem(f"{group} variable '{b.name}' is defined twice", b.line)
            seen.add(b.name)
    names = [b.name for b in ins]
    stem = FilePath(filename).stem if filename else "engine"
    data: dict[str, Any] = {"name": (engine.name if engine and engine.name else stem)}
    if engine is not None:
        loc.mark(("name",), engine.line)
        description = engine.get("description")
        if description is not None and description.value:
            data["description"] = description.value
    data["inputs"] = {b.name: _variable(b, "inputs", names, loc) for b in ins}
    data["outputs"], defuzzifier, aggregation = _outputs(outs, names, loc)
    if defuzzifier is not None:
        data["defuzzifier"] = defuzzifier
    mamdani = {b.name for b in outs if "resolution" in (_defuzz_of(data, b.name) or {})}
    ops, sentences = _rule_blocks([b for b in blocks if b.kind == "RuleBlock"], mamdani, loc)
    if aggregation is not None:
        ops["aggregation"] = aggregation
    data["operators"] = ops
    data["rules"] = {"list": sentences}
    return validate_located(data, loc)


def _defuzz_of(data: dict[str, Any], name: str) -> Any:
    return data["outputs"][name].get("defuzzifier") or data.get("defuzzifier")


def load(path: str | os.PathLike[str]) -> Ruleset:
    """Read a ruleset from an FLL file (see :func:`loads`)."""
    return loads(read_text_file(path), os.fspath(path))


# ------------------------------------------------------------------------------------ writing


def dumps(ruleset: Ruleset) -> str:
    """Write a ruleset as FLL text that fuzzylite (and :func:`loads`) read with the same meaning.

    See :func:`fuzzyrled.io.fll_write.dumps`.
    """
    from fuzzyrled.io.fll_write import dumps as write

    return write(ruleset)


def dump(ruleset: Ruleset, path: str | os.PathLike[str]) -> None:
    """Write a ruleset to an FLL file (see :func:`dumps`)."""
    FilePath(path).write_text(dumps(ruleset), encoding="utf-8")
