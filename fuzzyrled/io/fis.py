r"""MATLAB Fuzzy Logic Toolbox ``.fis`` files: read and write.

A FIS file has a ``[System]`` section (name, type, operator methods), one ``[InputN]`` /
``[OutputN]`` section per variable (name, range, ``MFk='name':'type',[params]``) and ``[Rules]``
with one index-based rule per line: ``1 2, 3 (1) : 1`` means "if input 1 is its MF 1 and input 2
is its MF 2 then output 1 is its MF 3, weight 1"; ``0`` is "don't care", a negative index is
``not``; the connective after ``:`` is 1 (and) or 2 (or).

Mapping (MATLAB names <-> ours):

- membership functions ``trimf``, ``trapmf``, ``gaussmf [sigma c]``, ``gauss2mf``, ``gbellmf
  [a b c]`` (width, slope, center), ``sigmf [a c]`` (slope, center), ``dsigmf``, ``psigmf``,
  ``pimf``, ``smf``, ``zmf``, and for Sugeno outputs ``constant`` and ``linear [c1 .. cn k]``;
  fuzzylite's extensions ``rampmf``, ``rectmf``, ``cosinemf``, ``concavemf``, ``spikemf``,
  ``binarymf``, ``arcmf``, ``semiellipsemf``, ``discretemf`` are read and written too (MATLAB
  itself lacks them: a warning says so when writing);
- ``AndMethod`` ``min``/``prod``, ``OrMethod`` ``max``/``probor``, ``ImpMethod`` ``min``/``prod``,
  ``AggMethod`` ``max``/``sum``/``probor``, ``DefuzzMethod`` ``centroid``, ``bisector``, ``mom``,
  ``som``, ``lom``, ``wtaver``, ``wtsum``; any other method is written by our name (MATLAB would
  need a custom function of that name; a warning says so);
- a file without our comments gets MATLAB's behaviour where ours differs: an output where no rule
  fires is the middle of its range, integral defuzzifiers use 101 samples (midpoint sampling, as
  fuzzylite: MATLAB samples the end points, so values differ slightly).

What MATLAB's format has no field for (units, descriptions, the out-of-range and no-fire policies,
the clip, the resolution) is written as ``% fuzzyrled key: value`` comment lines, which MATLAB
ignores and :func:`loads` reads back, so a round trip gives an equal ruleset. A rule FIS cannot
express (hedges other than ``not`` on a proposition, nested ``and``/``or``, an input named twice,
a consequent weight) and an output setting it lacks (mixed Mamdani and Sugeno outputs, a Sugeno
aggregation) are :class:`~fuzzyrled.errors.RulesetError`\ s naming them.

Examples
--------
>>> import fuzzyrled
>>> text = dumps(fuzzyrled.load_builtin("tipper"))
>>> text.splitlines()[:3]
['[System]', "Name='tipper'", "Type='mamdani'"]
>>> loads(text).rules.sentences[0]
'if service is poor or food is rancid then tip is cheap'
"""

from __future__ import annotations

import math
import os
import re
import warnings
from dataclasses import dataclass, field
from pathlib import Path as FilePath
from typing import Any

from fuzzyrled.errors import Issue, RulesetError, expected_one_of, short_repr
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
from fuzzyrled.rules import And, Not, Or, Proposition, Rule

__all__ = ["MEMBERSHIPS", "dump", "dumps", "load", "loads"]

MEMBERSHIPS: dict[str, tuple[str, tuple[str, ...]]] = {
    "trimf": ("triangle", ("a", "b", "c")),
    "trapmf": ("trapezoid", ("a", "b", "c", "d")),
    "gaussmf": ("gaussian", ("sigma", "mean")),
    "gauss2mf": ("gaussian_product", ("sigma_a", "mean_a", "sigma_b", "mean_b")),
    "gbellmf": ("bell", ("width", "slope", "center")),
    "sigmf": ("sigmoid", ("slope", "center")),
    "dsigmf": ("sigmoid_difference", ("rising", "left", "falling", "right")),
    "psigmf": ("sigmoid_product", ("rising", "left", "falling", "right")),
    "pimf": ("pi_shape", ("a", "b", "c", "d")),
    "smf": ("s_shape", ("start", "end")),
    "zmf": ("z_shape", ("start", "end")),
    "constant": ("constant", ("value",)),
    "linear": ("linear", ()),
    "rampmf": ("ramp", ("start", "end")),
    "rectmf": ("rectangle", ("start", "end")),
    "cosinemf": ("cosine", ("center", "width")),
    "concavemf": ("concave", ("inflection", "end")),
    "spikemf": ("spike", ("center", "width")),
    "binarymf": ("binary", ("start", "direction")),
    "arcmf": ("arc", ("start", "end")),
    "semiellipsemf": ("semi_ellipse", ("start", "end")),
    "discretemf": ("points", ()),
}
"""FIS membership-function type -> (our ``type``, parameters in FIS order)."""

_MATLAB = frozenset(list(MEMBERSHIPS)[:13])
_AND = {"min": "min", "prod": "product"}
_OR = {"max": "max", "probor": "probabilistic_sum"}
_AGG = {"max": "max", "sum": "unbounded_sum", "probor": "probabilistic_sum"}
_DEFUZZ = {
    "centroid": "centroid",
    "bisector": "bisector",
    "mom": "mom",
    "som": "som",
    "lom": "lom",
    "wtaver": "weighted_average",
    "wtsum": "weighted_sum",
}
MATLAB_RESOLUTION = 101
_MF_KEY = re.compile(r"^MF\d+$")
_META = re.compile(r"^\s*%\s*fuzzyrled\s+([a-z_]+):\s?(.*?)\s*$")
_MF = re.compile(r"^'(?P<name>[^']*)'\s*:\s*'(?P<type>[^']*)'\s*,\s*\[(?P<params>[^\]]*)\]\s*$")
_RULE = re.compile(
    r"^(?P<ante>[-\d.\s]+),(?P<cons>[-\d.\s]+)\((?P<weight>[^)]*)\)\s*:\s*(?P<conn>\d+)\s*$"
)


@dataclass
class _Section:
    name: str
    line: int
    values: dict[str, tuple[str, int]] = field(default_factory=dict)  # key -> (value, line)
    meta: dict[str, tuple[str, int]] = field(default_factory=dict)  # key -> (value, line)
    rules: list[tuple[str, int]] = field(default_factory=list)


def _sections(text: str, loc: Locations) -> list[_Section]:
    sections: list[_Section] = []
    for number, raw in enumerate(text.splitlines(), start=1):
        meta = _META.match(raw)
        if meta and sections:
            sections[-1].meta[meta.group(1)] = (meta.group(2), number)
            continue
        line = raw.split("%", 1)[0].split("#", 1)[0].strip()
        if not line:
            continue
        if line.startswith("[") and line.endswith("]"):
            sections.append(_Section(line[1:-1].strip(), number))
        elif not sections:
            loc.problem(f"expected a [System] section first, got {line!r}", number)
        elif sections[-1].name == "Rules":
            sections[-1].rules.append((line, number))
        elif "=" in line:
            key, _, value = line.partition("=")
            sections[-1].values[key.strip()] = (value.strip(), number)
        else:
            loc.problem(f"expected 'Key=value', got {line!r}", number)
    return sections


def _text(section: _Section, key: str, loc: Locations, default: str | None = None) -> str:
    if key not in section.values:
        if default is None:
            loc.problem(f"[{section.name}] has no {key}", section.line)
            return ""
        return default
    value = section.values[key][0]
    return value[1:-1] if len(value) >= 2 and value[0] == value[-1] == "'" else value


def _vector(text: str, line: int, loc: Locations) -> list[float] | None:
    body = text.strip()
    if body.startswith("[") and body.endswith("]"):
        body = body[1:-1]
    try:
        return [float(v) for v in body.replace(",", " ").split()]
    except ValueError:
        loc.problem(f"expected numbers, got {text!r}", line)
        return None


def _method(
    section: _Section, key: str, table: dict[str, str], loc: Locations, default: str
) -> str:
    word = _text(section, key, loc, default)
    if word in table:
        return table[word]
    if word in table.values() or word in _OWN_NAMES:
        return word  # our own name (written by dumps for a non-MATLAB operator)
    loc.problem(expected_one_of(key, word, list(table)), section.values[key][1])
    return table[default]


_OWN_NAMES = frozenset(
    {"bounded_difference", "drastic_product", "einstein_product", "hamacher_product",
     "nilpotent_min", "bounded_sum", "drastic_sum", "einstein_sum", "hamacher_sum",
     "nilpotent_max", "normalized_sum", "unbounded_sum", "probabilistic_sum", "product"}
)  # fmt: skip


def _mf(text: str, line: int, inputs: list[str], loc: Locations) -> tuple[str, Any] | None:
    match = _MF.match(text)
    if match is None:
        loc.problem(f"expected 'name':'type',[parameters], got {text!r}", line)
        return None
    kind = match.group("type")
    if kind not in MEMBERSHIPS:
        loc.problem(expected_one_of("membership function", kind, list(MEMBERSHIPS)), line)
        return None
    values = _vector(match.group("params"), line, loc)
    if values is None:
        return None
    ours, fields = MEMBERSHIPS[kind]
    name = match.group("name")
    if ours == "linear":
        if len(values) != len(inputs) + 1:
            loc.problem(f"linear expects {len(inputs) + 1} parameters, got {len(values)}", line)
            return None
        coefficients = {i: c for i, c in zip(inputs, values, strict=False) if c != 0.0}
        return name, {"type": "linear", "coefficients": coefficients, "constant": values[-1]}
    if ours == "points":
        pairs = list(zip(values[::2], values[1::2], strict=False))
        return name, {"type": "points", "points": pairs}
    if len(values) != len(fields):
        loc.problem(f"{kind} expects {len(fields)} parameters, got {len(values)}", line)
        return None
    return name, {"type": ours, **dict(zip(fields, values, strict=True))}


def _variable(section: _Section, group: str, inputs: list[str], loc: Locations) -> tuple[str, Any]:
    name = _text(section, "Name", loc)
    data: dict[str, Any] = {}
    loc.mark((group, name), section.line)
    if "Range" in section.values:
        text, line = section.values["Range"]
        values = _vector(text, line, loc)
        if values is not None and len(values) == 2:
            data["range"] = values
        else:
            loc.problem(f"expected Range=[low high], got {text!r}", line)
        loc.mark((group, name, "range"), line)
    else:
        loc.problem(f"[{section.name}] has no Range", section.line)
    terms: dict[str, Any] = {}
    for k in range(1, _mf_count(section, loc) + 1):
        text, line = section.values[f"MF{k}"]
        parsed = _mf(text, line, inputs, loc)
        if parsed is not None:
            terms[parsed[0]] = parsed[1]
            loc.mark((group, name, "terms", parsed[0]), line)
    data["terms"] = terms
    for key, (value, line) in section.meta.items():
        data[key] = _meta_value(key, value, line, loc)
        loc.mark((group, name, key), line)
    return name, data


def _mf_count(section: _Section, loc: Locations) -> int:
    """``NumMFs``, checked against the ``MFk`` lines present before any is read (0 when bad)."""
    if "NumMFs" not in section.values:
        return 0
    text, line = section.values["NumMFs"]
    try:
        count = whole_number(text, "NumMFs", MAX_COUNT)
    except ValueError as exc:
        loc.problem(str(exc), line)
        return 0
    missing: list[str] = []
    k = 1
    while k <= count and len(missing) < 3:  # stops after 3 gaps: at most len(values) + 3 steps
        if f"MF{k}" not in section.values:
            missing.append(f"MF{k}")
        k += 1
    if count < 0 or missing:
        present = sum(1 for key in section.values if _MF_KEY.match(key))
        gaps = f"; no {', '.join(missing)}" if missing else ""
        loc.problem(f"NumMFs={count} but [{section.name}] has {present} MF lines{gaps}", line)
        return 0
    return count


def _meta_value(key: str, value: str, line: int, loc: Locations) -> Any:
    if key == "default":
        try:
            return parse_number(value)
        except ValueError:
            loc.problem(f"% fuzzyrled default: expected a number, got {short_repr(value)}", line)
            return None
    if key == "resolution":
        try:
            return whole_number(value, "% fuzzyrled resolution", MAX_COUNT)
        except ValueError as exc:
            loc.problem(str(exc), line)
            return None
    if key == "clip":
        return value == "true"
    return value


_Names = list[tuple[str, list[str] | None]]  # variable -> its MF names; None when unreadable


def _indices(words: list[str], line: int, loc: Locations) -> list[int] | None:
    """MF indices of a rule row (``1``, ``-2``, ``0``; ``1.0`` too, as MATLAB may write it)."""
    out = []
    for word in words:
        try:
            value = float(word)
        except ValueError:
            value = math.nan
        if not (math.isfinite(value) and value.is_integer() and abs(value) <= MAX_COUNT):
            loc.problem(
                f"expected MF indices (whole numbers of at most {MAX_COUNT:,}), got "
                f"{short_repr(word, 24)}",
                line,
            )
            return None
        out.append(int(value))
    return out


def _propositions(
    variables: _Names, indices: list[int], line: int, loc: Locations, *, output: bool
) -> list[str] | None:
    """``name is [not ]term`` for each non-zero index; ``None`` after a problem.

    A variable whose MFs could not be read (``None``) was reported already: no second error.
    """
    kind = "output" if output else "input"
    out = []
    for (name, terms), index in zip(variables, indices, strict=True):
        if output and index < 0:
            loc.problem(
                f"a negated consequent (output '{name}' index {index}) is not supported", line
            )
            return None
        if index and terms is None:
            return None
        if index and terms is not None and abs(index) > len(terms):
            loc.problem(f"{kind} '{name}' has {len(terms)} MFs, got index {index}", line)
            return None
        if index and terms is not None:
            out.append(f"{name} is {'not ' if index < 0 else ''}{terms[abs(index) - 1]}")
    return out


def _rule(text: str, line: int, ins: _Names, outs: _Names, loc: Locations) -> str | None:
    match = _RULE.match(text)
    if match is None:
        loc.problem(
            f"expected a rule 'i1 .. in, o1 .. om (weight) : connective', got {text!r}", line
        )
        return None
    ante, cons = match.group("ante").split(), match.group("cons").split()
    if len(ante) != len(ins) or len(cons) != len(outs):
        loc.problem(
            f"expected {len(ins)} input and {len(outs)} output indices, got {len(ante)} and "
            f"{len(cons)}",
            line,
        )
        return None
    indices = _indices(ante + cons, line, loc)
    try:
        weight = float(match.group("weight"))
    except ValueError:
        loc.problem(f"expected a rule weight, got {short_repr(match.group('weight'))}", line)
        return None
    conn = {"1": " and ", "2": " or "}.get(match.group("conn"))
    if conn is None:
        loc.problem(f"expected connective 1 (and) or 2 (or), got {match.group('conn')}", line)
        return None
    if indices is None:
        return None
    props = _propositions(ins, indices[: len(ins)], line, loc, output=False)
    assigns = _propositions(outs, indices[len(ins) :], line, loc, output=True)
    if props is None or assigns is None:
        return None
    if not assigns:
        loc.problem("a rule without consequents (every output index is 0)", line)
        return None
    antecedent = conn.join(props) if props else f"{ins[0][0]} is any"
    suffix = "" if weight == 1.0 else f" with {number_text(weight)}"
    return f"if {antecedent} then {' and '.join(assigns)}{suffix}"


def _variables(
    sections: list[_Section], group: str, input_names: list[str], loc: Locations
) -> tuple[dict[str, Any], _Names]:
    """The variables of ``sections``, and their MF names (``None`` for one read with problems)."""
    variables: dict[str, Any] = {}
    names: _Names = []
    for section in sections:
        before = len(loc.issues)
        name, data = _variable(section, group, input_names, loc)
        variables[name] = data
        names.append((name, list(data["terms"]) if len(loc.issues) == before else None))
    return variables, names


def _rules(sections: list[_Section], ins: _Names, outs: _Names, loc: Locations) -> list[str]:
    """The rule sentences of the ``[Rules]`` section, each located at its row."""
    rules_section = next((s for s in sections if s.name == "Rules"), None)
    sentences: list[str] = []
    for text_line, number in rules_section.rules if rules_section else []:
        sentence = _rule(text_line, number, ins, outs, loc)
        if sentence is not None:
            loc.mark(("rules", "list", len(sentences)), number)
            sentences.append(sentence)
    return sentences


def loads(text: str, filename: str | None = None) -> Ruleset:
    """Read a ruleset from FIS text.

    Raises
    ------
    fuzzyrled.errors.RulesetError
        Every problem found, each with ``file:line``.
    """
    check_text_size(text, filename)
    loc = Locations(filename, offsets=False)
    sections = _sections(text, loc)
    system = next((s for s in sections if s.name == "System"), None)
    if system is None:
        loc.problem("expected a [System] section", 1)
        system = _Section("System", 1)
    sugeno = _text(system, "Type", loc, "mamdani").lower() == "sugeno"
    in_sections = [s for s in sections if s.name.startswith("Input")]
    # a missing name is reported once, by _variable
    input_names = [_text(s, "Name", loc, "") for s in in_sections]
    inputs, ins = _variables(in_sections, "inputs", input_names, loc)
    out_sections = [s for s in sections if s.name.startswith("Output")]
    outputs, outs = _variables(out_sections, "outputs", input_names, loc)
    for var in outputs.values():
        lo, hi = var.get("range", (0.0, 0.0))
        var.setdefault("no_fire", "default")
        var.setdefault("default", 0.5 * (lo + hi))  # MATLAB: the middle of the range
    defuzz = _method(system, "DefuzzMethod", _DEFUZZ, loc, "wtaver" if sugeno else "centroid")
    resolution = (
        _meta_value("resolution", *system.meta["resolution"], loc)
        if ("resolution" in system.meta)
        else (None if sugeno else MATLAB_RESOLUTION)
    )
    data: dict[str, Any] = {
        "name": _text(system, "Name", loc, FilePath(filename or "fis").stem),
        "inputs": inputs,
        "outputs": outputs,
        "operators": {
            "and": _method(system, "AndMethod", _AND, loc, "min"),
            "or": _method(system, "OrMethod", _OR, loc, "max"),
        },
        "defuzzifier": {"type": defuzz},
    }
    if resolution is not None:
        data["defuzzifier"]["resolution"] = resolution
    if "description" in system.meta:
        data["description"] = system.meta["description"][0]
    if not sugeno:
        data["operators"]["implication"] = _method(system, "ImpMethod", _AND, loc, "min")
        data["operators"]["aggregation"] = _method(system, "AggMethod", _AGG, loc, "max")
    loc.mark(("name",), system.line)
    loc.mark(("defuzzifier",), system.values.get("DefuzzMethod", ("", system.line))[1])
    data["rules"] = {"list": _rules(sections, ins, outs, loc)}
    return validate_located(data, loc)


def load(path: str | os.PathLike[str]) -> Ruleset:
    """Read a ruleset from a FIS file (see :func:`loads`)."""
    return loads(read_text_file(path), os.fspath(path))


# ------------------------------------------------------------------------------------ writing

_FIS_NAME = {ours: kind for kind, (ours, _) in MEMBERSHIPS.items()}


def _error(message: str, path: tuple[str | int, ...] = ()) -> RulesetError:
    return RulesetError([Issue(message, path)])


def _method_name(value: str, table: dict[str, str], what: str) -> str:
    for matlab, ours in table.items():
        if ours == value:
            return matlab
    warnings.warn(
        f"{what} '{value}' is not a MATLAB method; written by its fuzzyrled name",
        ConversionWarning,
        stacklevel=4,
    )
    return value


def _mf_text(name: str, term: Any, inputs: tuple[str, ...], path: tuple[str, ...]) -> str:
    kind = _FIS_NAME.get(term.type)
    if kind is None:
        raise _error(f"FIS has no membership function for a '{term.type}' term", path)
    if getattr(term, "height", 1.0) != 1.0:
        raise _error("FIS cannot express a term height", path)
    if kind not in _MATLAB:
        warnings.warn(
            f"{'.'.join(path)}: '{kind}' is fuzzylite's extension, not a MATLAB membership "
            "function",
            ConversionWarning,
            stacklevel=4,
        )
    if kind == "linear":
        values = [term.coefficients.get(i, 0.0) for i in inputs] + [term.constant]
    elif kind == "discretemf":
        values = [v for point in term.points for v in point]
    else:
        values = [getattr(term, f) for f in MEMBERSHIPS[kind][1]]
    return f"'{name}':'{kind}',[{' '.join(map(number_text, values))}]"


def _meta_lines(var: Any, group: str) -> list[str]:
    lines = []
    if var.units:
        lines.append(f"% fuzzyrled units: {var.units}")
    if var.description:
        lines.append(f"% fuzzyrled description: {' '.join(var.description.split())}")
    if group == "inputs":
        if var.out_of_range != "clamp":
            lines.append(f"% fuzzyrled out_of_range: {var.out_of_range}")
        return lines
    lines.append(f"% fuzzyrled no_fire: {var.no_fire}")
    lines.append(f"% fuzzyrled default: {number_text(var.default)}")
    if var.clip:
        lines.append("% fuzzyrled clip: true")
    return lines


def _rule_row(
    rule: Rule, rs: Ruleset, numbers: dict[str, dict[str, int]], path: tuple[str | int, ...]
) -> str:
    """The index row of a rule; ``numbers`` gives each variable's MF number (1-based) by name."""
    ante = rule.antecedent
    operands = ante.operands if isinstance(ante, (And, Or)) else (ante,)
    index = dict.fromkeys(rs.inputs, 0)
    for op in operands:
        negate = isinstance(op, Not)
        prop = op.operand if isinstance(op, Not) else op
        if not isinstance(prop, Proposition):
            raise _error("FIS cannot express nested 'and'/'or' or 'not' before a parenthesis", path)
        hedges = ("not", *prop.hedges) if negate else prop.hedges
        if prop.variable not in rs.inputs:
            raise _error(f"FIS antecedents read inputs only, got output '{prop.variable}'", path)
        if "any" in hedges:
            continue
        if hedges not in ((), ("not",)) or index[prop.variable] != 0:
            raise _error(
                "FIS can only express 'x is T' and 'x is not T', each input at most once", path
            )
        term = numbers[prop.variable][prop.term]
        index[prop.variable] = -term if hedges else term
    outs = dict.fromkeys(rs.outputs, 0)
    for a in rule.consequents:
        if a.hedges or a.weight != 1.0:
            raise _error("FIS cannot express hedges or weights on a consequent", path)
        outs[a.variable] = numbers[a.variable][a.term]
    conn = 2 if isinstance(ante, Or) else 1
    return (
        f"{' '.join(map(str, index.values()))}, {' '.join(map(str, outs.values()))} "
        f"({number_text(rule.weight)}) : {conn}"
    )


def _system_lines(rs: Ruleset) -> list[str]:
    defuzz = rs.output_defuzzifier(next(iter(rs.outputs)))
    for name in rs.outputs:
        if rs.output_defuzzifier(name) != defuzz:
            raise _error(
                "FIS has one defuzzifier for all outputs", ("outputs", name, "defuzzifier")
            )
    sugeno = defuzz.is_weighted
    ops = rs.operators
    for name in rs.outputs:
        agg = rs.output_aggregation(name)
        if sugeno and agg is not None:
            raise _error(
                f"FIS cannot express aggregation '{agg}' of a Sugeno output (MATLAB ignores it)",
                ("outputs", name, "aggregation"),
            )
        if agg != ops.aggregation:
            raise _error("FIS has one aggregation for all outputs", ("outputs", name))
    implication = "prod" if sugeno else _method_name(ops.implication, _AND, "ImpMethod")
    aggregation = "sum" if sugeno else _method_name(ops.aggregation or "max", _AGG, "AggMethod")
    lines = [
        "[System]",
        f"Name='{rs.name}'",
        f"Type='{'sugeno' if sugeno else 'mamdani'}'",
        "Version=2.0",
        f"NumInputs={len(rs.inputs)}",
        f"NumOutputs={len(rs.outputs)}",
        f"NumRules={len(rs.parsed_rules)}",
        f"AndMethod='{_method_name(ops.and_, _AND, 'AndMethod')}'",
        f"OrMethod='{_method_name(ops.or_, _OR, 'OrMethod')}'",
        f"ImpMethod='{implication}'",
        f"AggMethod='{aggregation}'",
        f"DefuzzMethod='{_method_name(defuzz.type, _DEFUZZ, 'DefuzzMethod')}'",
    ]
    lines.append(f"% fuzzyrled resolution: {defuzz.resolution}")
    if rs.description:
        lines.append(f"% fuzzyrled description: {' '.join(rs.description.split())}")
    return lines


def dumps(ruleset: Ruleset) -> str:
    """Write a ruleset as FIS text.

    Raises
    ------
    fuzzyrled.errors.RulesetError
        For a construct FIS cannot express, naming it.
    """
    rs = ruleset
    if rs.operators.activation.type != "general":
        raise _error("FIS cannot express an activation method", ("operators", "activation"))
    lines = _system_lines(rs)
    inputs = tuple(rs.inputs)
    for group, header in (("inputs", "Input"), ("outputs", "Output")):
        for k, (name, var) in enumerate(getattr(rs, group).items(), start=1):
            lo, hi = var.range
            lines += ["", f"[{header}{k}]", f"Name='{name}'"]
            lines += [f"Range=[{number_text(lo)} {number_text(hi)}]", f"NumMFs={len(var.terms)}"]
            for j, (term_name, term) in enumerate(var.terms.items(), start=1):
                path = (group, name, "terms", term_name)
                lines.append(f"MF{j}={_mf_text(term_name, term, inputs, path)}")
            lines += _meta_lines(var, group)
    lines += ["", "[Rules]"]
    numbers = {
        name: {term: k for k, term in enumerate(var.terms, start=1)}
        for group in (rs.outputs, rs.inputs)
        for name, var in group.items()
    }
    lines += [_rule_row(s.rule, rs, numbers, tuple(s.path)) for s in rs.parsed_rules]
    return "\n".join(lines) + "\n"


def dump(ruleset: Ruleset, path: str | os.PathLike[str]) -> None:
    """Write a ruleset to a FIS file (see :func:`dumps`)."""
    FilePath(path).write_text(dumps(ruleset), encoding="utf-8")
