"""The ruleset model: semantic checks with paths, and YAML round trips."""

from __future__ import annotations

import copy
from typing import Any

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import fuzzyrled
from fuzzyrled.errors import RulesetError, TextOffset
from fuzzyrled.model import Ruleset

PAPER_DATA = fuzzyrled.load_builtin("rled_avoidance").to_data()


def with_changes(**paths: Any) -> dict[str, Any]:
    data = copy.deepcopy(PAPER_DATA)
    for dotted, value in paths.items():
        keys = dotted.split("__")
        node = data
        for key in keys[:-1]:
            node = node[key]
        node[keys[-1]] = value
    return data


def issues_of(data: dict[str, Any]) -> list[str]:
    with pytest.raises(RulesetError) as info:
        Ruleset.model_validate(data)
    return [str(i) for i in info.value.issues]


def test_all_problems_are_reported_in_one_pass() -> None:
    data = with_changes(rules__table__output="G", rules__list=["if d is FL then F is ZZ"])
    found = issues_of(data)
    assert any(m.startswith("rules.table.output: unknown output 'G'") for m in found)
    assert any(m.startswith("rules.list[0]: unknown term of output 'F' 'ZZ'") for m in found)


def test_cell_path_names_row_and_index() -> None:
    data = copy.deepcopy(PAPER_DATA)
    data["rules"]["table"]["cells"]["SN"][2] = "LBB"
    (message,) = issues_of(data)
    assert message.startswith("rules.table.cells.SN[2]: unknown term of output 'F' 'LBB'")
    assert "did you mean 'LB'?" in message


def test_unknown_row_term_and_wrong_row_length() -> None:
    data = copy.deepcopy(PAPER_DATA)
    cells = data["rules"]["table"]["cells"]
    cells["SNN"] = cells.pop("SN")
    cells["Z"] = cells["Z"][:5]
    found = issues_of(data)
    assert any(
        "rules.table.cells.SNN: unknown term of input 'e' 'SNN'" in m and "'SN'" in m for m in found
    )
    assert any(m.startswith("rules.table.cells.Z: expected 6 cells") for m in found)


def test_rule_sentence_errors_carry_text_offsets() -> None:
    data = with_changes(rules__list=["if d is CL and e iss Z then F is Z"])
    with pytest.raises(RulesetError) as info:
        Ruleset.model_validate(data)
    (issue,) = info.value.issues
    assert issue.path == ("rules", "list", 0)
    assert isinstance(issue.value, TextOffset) and issue.value.offset == 17


def test_term_outside_its_range_is_an_error() -> None:
    data = copy.deepcopy(PAPER_DATA)
    data["inputs"]["d"]["terms"]["L"] = {"type": "triangle", "a": 5, "b": 6, "c": 7}
    (message,) = issues_of(data)
    assert message.startswith("inputs.d.terms.L: term lies outside its variable's range")


def test_reserved_and_invalid_names_are_rejected() -> None:
    data = copy.deepcopy(PAPER_DATA)
    data["inputs"]["d"]["terms"]["very"] = {"type": "triangle", "a": 0, "b": 1, "c": 2}
    data["inputs"]["e"]["terms"]["2x"] = {"type": "triangle", "a": 0, "b": 1, "c": 2}
    found = issues_of(data)
    assert any("inputs.d.terms.very: 'very' is a keyword" in m for m in found)
    assert any("inputs.e.terms.2x: expected a name" in m for m in found)


def test_a_name_with_a_trailing_line_break_is_rejected() -> None:
    data = copy.deepcopy(PAPER_DATA)
    data["inputs"]["d"]["terms"]["CL\n"] = data["inputs"]["d"]["terms"].pop("CL")
    found = issues_of(data)
    assert any("expected a name of letters, digits" in m and "'CL\\n'" in m for m in found)


def large_ruleset_data(terms: int, rules: int) -> dict[str, Any]:
    """Two inputs and an output of ``terms`` terms, a table of 4 columns, ``rules`` sentences."""
    triangles = {
        f"t{i}": {"type": "triangle", "a": i - 1, "b": i, "c": i + 1} for i in range(terms)
    }
    sentences = [
        f"if x is t{k % terms} and y is t{(7 * k) % terms} then z is o{(3 * k) % terms}"
        for k in range(rules)
    ]
    return {
        "name": "large",
        "inputs": {
            "x": {"range": [0, terms], "terms": triangles},
            "y": {"range": [0, terms], "terms": triangles},
        },
        "outputs": {
            "z": {
                "range": [0, terms],
                "terms": {f"o{i}": {"type": "constant", "value": i} for i in range(terms)},
            }
        },
        "defuzzifier": "weighted_average",
        "rules": {
            "table": {
                "rows": "x",
                "columns": "y",
                "output": "z",
                "column_terms": ["t0", "t1", "t2", "t3"],
                "cells": {f"t{i}": [f"o{(i + j) % terms}" for j in range(4)] for i in range(terms)},
            },
            "list": sentences,
        },
    }


def test_a_large_ruleset_validates_and_its_far_mistakes_are_found() -> None:
    # 2,000 terms per variable, 8,000 table rules and 4,000 sentences: the name checks are
    # dict look-ups (they were a scan of the term list per name: quadratic). Timing is measured
    # by benchmarks/bench_validate.py, not here.
    data = large_ruleset_data(2_000, 4_000)
    rs = Ruleset.model_validate(data)
    assert len(rs.parsed_rules) == 8_000 + 4_000
    last = rs.parsed_rules[-1]
    assert last.path == ("rules", "list", 3_999)
    assert last.rule.consequents[0].term == f"o{(3 * 3_999) % 2_000}"
    data["rules"]["list"][3_999] = "if x is t1999 and y is t20000 then z is o1999"
    data["rules"]["table"]["cells"]["t1999"][3] = "o19999"
    found = issues_of(data)
    assert len(found) == 2
    assert found[0].startswith("rules.table.cells.t1999[3]: unknown term of output 'z' 'o19999'")
    assert found[1].startswith("rules.list[3999]: unknown term of input 'y' 't20000'")
    assert "did you mean 't2000'?" not in found[1]  # t2000 does not exist: t0 .. t1999


def test_linear_coefficients_must_name_inputs() -> None:
    data = fuzzyrled.load_builtin("sugeno_linear").to_data()
    data["outputs"]["y"]["terms"]["left"]["coefficients"] = {"xx": 1.0}
    (message,) = issues_of(data)
    assert "outputs.y.terms.left.coefficients.xx: unknown input 'xx'" in message
    assert "did you mean 'x'" in message


def test_linear_term_needs_a_weighted_defuzzifier() -> None:
    data = fuzzyrled.load_builtin("sugeno_linear").to_data()
    data["defuzzifier"] = "centroid"
    found = issues_of(data)
    assert any(
        "outputs.y.terms.left.type: a 'linear' term needs a weighted defuzzifier" in m
        for m in found
    )


def test_model_is_frozen() -> None:
    rs = fuzzyrled.load_builtin("rled_avoidance")
    with pytest.raises(Exception, match="frozen"):
        rs.name = "other"  # type: ignore[misc]


# ------------------------------------------------------------------ YAML round trips


@pytest.mark.parametrize("name", ["rled_avoidance", "tipper", "sugeno_linear"])
def test_builtin_rulesets_round_trip_through_yaml(name: str) -> None:
    rs = fuzzyrled.load_builtin(name)
    again = fuzzyrled.loads(fuzzyrled.dumps(rs))
    assert again == rs
    ctl_a, ctl_b = fuzzyrled.compile(rs), fuzzyrled.compile(again)
    rng = np.random.default_rng(0)
    pts = {k: rng.uniform(*rs.inputs[k].range, 100) for k in rs.inputs}
    for out in rs.outputs:
        np.testing.assert_array_equal(ctl_a(pts)[out], ctl_b(pts)[out])


_names = st.sampled_from(["a", "b", "c", "lo", "hi", "mid"])


@st.composite
def rulesets(draw: st.DrawFn) -> Ruleset:
    n_terms = draw(st.integers(2, 4))
    peaks = sorted(
        draw(
            st.lists(
                st.floats(-5, 5, allow_nan=False), min_size=n_terms, max_size=n_terms, unique=True
            )
        )
    )
    names = [f"t{i}" for i in range(n_terms)]
    width = draw(st.floats(0.1, 3.0))
    terms = {
        n: {"type": "triangle", "a": p - width, "b": p, "c": p + width}
        for n, p in zip(names, peaks, strict=True)
    }
    values = draw(st.lists(st.floats(-10, 10, allow_nan=False, width=32), min_size=2, max_size=2))
    n_rules = draw(st.integers(1, 6))
    sentences = []
    for _ in range(n_rules):
        a, b = draw(st.sampled_from(names)), draw(st.sampled_from(names))
        op = draw(st.sampled_from(["and", "or"]))
        hedge = draw(st.sampled_from(["", "very ", "not ", "somewhat "]))
        out = draw(st.sampled_from(["o0", "o1"]))
        weight = draw(st.sampled_from(["", " with 0.5", " with 0.25"]))
        sentences.append(f"if x is {hedge}{a} {op} y is {b} then z is {out}{weight}")
    data = {
        "name": "gen",
        "inputs": {
            "x": {"range": [-6, 6], "terms": terms},
            "y": {"range": [-6, 6], "terms": terms},
        },
        "outputs": {
            "z": {
                "range": [-10, 10],
                "terms": {
                    "o0": {"type": "constant", "value": values[0]},
                    "o1": {"type": "constant", "value": values[1]},
                },
            }
        },
        "operators": {
            "and": draw(st.sampled_from(["min", "product"])),
            "or": draw(st.sampled_from(["max", "probabilistic_sum"])),
        },
        "defuzzifier": draw(st.sampled_from(["weighted_average", "weighted_sum"])),
        "rules": {"list": sentences},
    }
    return Ruleset.model_validate(data)


@settings(max_examples=60, deadline=None)
@given(rulesets())
def test_yaml_dump_load_round_trips_generated_rulesets(rs: Ruleset) -> None:
    assert fuzzyrled.loads(fuzzyrled.dumps(rs)) == rs
