"""Tests of the rule-sentence parser, printer and name checks.

(:mod:`fuzzyrled.rules`, :mod:`fuzzyrled.rule_parser`, :func:`fuzzyrled.model_checks.check_names`)
"""

from __future__ import annotations

import re

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from fuzzyrled.errors import RuleSyntaxError
from fuzzyrled.model_checks import check_names
from fuzzyrled.rule_parser import parse_rule
from fuzzyrled.rules import (
    HEDGES,
    And,
    Assignment,
    Expr,
    Not,
    Or,
    Proposition,
    Rule,
    format_rule,
    is_identifier,
    propositions,
    simple_conjunction,
    variables,
)

# The paper's variables (Wei, Mbede, Huang) as DESIGN.md names them.
D_TERMS = ["FL", "L", "CL", "CR", "R", "FR"]
E_TERMS = ["BN", "SN", "Z", "SP", "BP"]
F_TERMS = ["LVB", "LB", "LS", "LVS", "Z", "RVS", "RS", "RB", "RVB"]
INPUTS = {"d": D_TERMS, "e": E_TERMS}
OUTPUTS = {"F": F_TERMS}


def P(variable: str, term: str, *hedges: str) -> Proposition:
    return Proposition(variable, term, hedges)


def A(variable: str, term: str, *hedges: str, weight: float = 1.0) -> Assignment:
    return Assignment(variable, term, hedges, weight=weight)


F_Z = (A("F", "Z"),)


def antecedent(text: str) -> Expr:
    return parse_rule(f"if {text} then F is Z").antecedent


# --------------------------------------------------------------------------- parsing


def test_simple_sentence_parses_to_conjunction_with_hedge_and_weight() -> None:
    rule = parse_rule("if d is CL and e is not Z then F is RB with 0.5")
    assert rule == Rule(And((P("d", "CL"), P("e", "Z", "not"))), (A("F", "RB"),), weight=0.5)
    assert rule.text == "if d is CL and e is not Z then F is RB with 0.5"


def test_offsets_point_at_the_names_in_the_sentence() -> None:
    text = "  if d is CL and e is not Z then F is RB"
    rule = parse_rule(text)
    assert isinstance(rule.antecedent, And)
    d, e = rule.antecedent.operands
    assert isinstance(d, Proposition) and isinstance(e, Proposition)
    assert (d.variable_offset, d.term_offset) == (5, 10)
    assert (e.variable_offset, e.term_offset) == (17, 26)
    f = rule.consequents[0]
    assert (f.variable_offset, f.term_offset) == (33, 38)


def test_and_binds_tighter_than_or() -> None:
    assert antecedent("a is X or b is Y and c is Z") == Or(
        (P("a", "X"), And((P("b", "Y"), P("c", "Z"))))
    )
    assert antecedent("a is X and b is Y or c is Z") == Or(
        (And((P("a", "X"), P("b", "Y"))), P("c", "Z"))
    )


def test_parentheses_override_precedence() -> None:
    assert antecedent("(a is X or b is Y) and c is Z") == And(
        (Or((P("a", "X"), P("b", "Y"))), P("c", "Z"))
    )


def test_chains_and_redundant_parentheses_flatten() -> None:
    flat = And((P("a", "X"), P("b", "Y"), P("c", "Z")))
    assert antecedent("a is X and b is Y and c is Z") == flat
    assert antecedent("(a is X and b is Y) and c is Z") == flat
    assert antecedent("a is X and (b is Y and (c is Z))") == flat
    assert len(flat.operands) == 3
    assert antecedent("((a is X))") == P("a", "X")


def test_prefix_not_nests_and_binds_tightest() -> None:
    assert antecedent("not not a is X") == Not(Not(P("a", "X")))
    assert antecedent("not a is X and b is Y") == And((Not(P("a", "X")), P("b", "Y")))
    assert antecedent("not (a is X or b is Y)") == Not(Or((P("a", "X"), P("b", "Y"))))


def test_hedge_not_differs_from_prefix_not() -> None:
    hedged = antecedent("e is not Z")
    prefixed = antecedent("not e is Z")
    assert hedged == P("e", "Z", "not")
    assert prefixed == Not(P("e", "Z"))
    assert hedged != prefixed
    assert antecedent("not e is not Z") == Not(P("e", "Z", "not"))


def test_hedges_keep_reading_order_and_are_lower_cased() -> None:
    assert antecedent("d is VERY not Somewhat CL") == P("d", "CL", "very", "not", "somewhat")
    assert antecedent("d is extremely seldom CL").hedges == ("extremely", "seldom")  # type: ignore[union-attr]


def test_any_needs_no_term_like_fuzzylite() -> None:
    # fuzzylite's approximation.fll: "if inputX is any then ..."
    rule = parse_rule("if x is any and d is CL then F is Z")
    assert rule.antecedent == And((Proposition("x", "", ("any",)), P("d", "CL")))
    assert antecedent("x is any Q") == P("x", "Q", "any")


def test_keywords_are_case_insensitive_and_names_case_sensitive() -> None:
    rule = parse_rule("IF d Is cl AnD E IS Z THEN F iS Rb WITH 0.25")
    assert rule == Rule(And((P("d", "cl"), P("E", "Z"))), (A("F", "Rb"),), weight=0.25)


def test_identifiers_allow_digits_underscores_and_dots() -> None:
    rule = parse_rule("if link_2.d is C_L1 then out.F is RB.x")
    assert rule == Rule(P("link_2.d", "C_L1"), (A("out.F", "RB.x"),))


def test_several_consequents() -> None:
    rule = parse_rule("if d is CL then F is RB and G is very Z and H is LS")
    assert rule.consequents == (A("F", "RB"), A("G", "Z", "very"), A("H", "LS"))
    assert rule.weight == 1.0


def test_with_before_and_weighs_that_consequent_and_final_with_weighs_the_rule() -> None:
    rule = parse_rule("if d is CL then F is RB with 0.5 and G is Z with 0.25")
    assert rule.consequents == (A("F", "RB", weight=0.5), A("G", "Z"))
    assert rule.weight == 0.25


def test_two_withs_after_last_consequent_are_its_weight_then_the_rule_weight() -> None:
    rule = parse_rule("if d is CL then F is RB with 0.5 with 0.75")
    assert rule.consequents == (A("F", "RB", weight=0.5),)
    assert rule.weight == 0.75


@pytest.mark.parametrize(
    ("number", "value"),
    [
        ("1", 1.0),
        ("0", 0.0),
        ("0.5", 0.5),
        ("5e-1", 0.5),
        (".5", 0.5),
        ("1E-3", 1e-3),
        ("+0.25", 0.25),
        ("1.0", 1.0),
        ("25e-2", 0.25),
        ("0.", 0.0),
    ],
)
def test_weight_numbers_in_every_notation(number: str, value: float) -> None:
    assert parse_rule(f"if d is CL then F is RB with {number}").weight == value


def test_whitespace_is_free() -> None:
    a = parse_rule("if(d is L or d is CL)and e is Z then F is RB")
    b = parse_rule("if ( d  is L\tor d is\nCL ) and e is Z then F is RB")
    assert a == b


# --------------------------------------------------------------------------- errors

ERRORS = [
    ("", r"^empty rule", 0),
    ("   \t", r"^empty rule", 0),
    ("d is CL then F is Z", r"^expected 'if' at the start of the rule, got 'd'", 0),
    ("if d iss CL then F is Z", r"^expected 'is' after variable 'd', got 'iss'$", 5),
    ("if d is then F is Z", r"^expected a term name after 'is', got 'then'$", 8),
    ("if d is very then F is Z", r"^expected a term name after hedge 'very', got 'then'$", 13),
    ("if d is CL then F is", r"^expected a term name after 'is', got end of text$", 20),
    ("if d is CL then F is any", r"^expected a term name after hedge 'any'", 24),
    (
        "if (d is CL then F is Z",
        r"^unbalanced parenthesis: '\(' is not closed \(expected '\)', got 'then'\)$",
        3,
    ),
    ("if ((d is CL) then F is Z", r"^unbalanced parenthesis: '\(' is not closed", 3),
    ("if d is CL) then F is Z", r"^unbalanced parenthesis: '\)' without a matching '\('$", 10),
    ("if () then F is Z", r"^unexpected '\)', expected a variable name$", 4),
    ("if then F is Z", r"^unexpected 'then', expected a variable name$", 3),
    ("if d is CL and then F is Z", r"^unexpected 'then', expected a variable name$", 15),
    ("if d is CL F is Z", r"^expected 'then' \(or 'and', 'or'\), got 'F'$", 11),
    ("if d is CL", r"^expected 'then' \(or 'and', 'or'\), got end of text$", 10),
    ("if d is CL with 0.5 then F is Z", r"^expected 'then'.*got 'with'$", 11),
    ("if d is CL then", r"^expected an output variable, got end of text$", 15),
    ("if d is CL then (F is Z)", r"^unexpected '\(', expected an output variable$", 16),
    ("if d is CL then not F is Z", r"^unexpected 'not', expected an output variable$", 16),
    ("if d is CL then F is Z and", r"^expected an output variable, got end of text$", 26),
    ("if d is CL then F is Z with 1.5", r"^rule weight must be in \[0, 1\], got 1.5$", 28),
    ("if d is CL then F is Z with -0.5", r"^rule weight must be in \[0, 1\], got -0.5$", 28),
    (
        "if d is CL then F is Z with 2 and G is Z",
        r"^weight of consequent 'F' must be in \[0, 1\], got 2$",
        28,
    ),
    (
        "if d is CL then F is Z with 2 with 1",
        r"^weight of consequent 'F' must be in \[0, 1\], got 2$",
        28,
    ),
    ("if d is CL then F is Z with 0.5 with 7", r"^rule weight must be in \[0, 1\], got 7$", 37),
    ("if d is CL then F is Z with 1e999", r"^rule weight must be a finite number, got 1e999$", 28),
    ("if d is CL then F is Z with nan", r"^weight must be a finite number, got 'nan'$", 28),
    ("if d is CL then F is Z with Inf", r"^weight must be a finite number, got 'Inf'$", 28),
    ("if d is CL then F is Z with", r"^expected a number after 'with', got end of text$", 27),
    ("if d is CL then F is Z with high", r"^expected a number after 'with', got 'high'$", 28),
    (
        "if d is CL then F is Z with 0.5 with 0.5 with 0.5",
        r"^unexpected 'with' after the rule weight",
        41,
    ),
    (
        "if d is vry CL then F is Z",
        r"^unknown hedge 'vry' \(expected one of not, very, somewhat, "
        r"extremely, seldom, any; did you mean 'very'\?\)$",
        8,
    ),
    ("if d is slightly CL then F is Z", r"^unknown hedge 'slightly'", 8),
    ("if d is CL then F is smwhat Z", r"^unknown hedge 'smwhat'.*did you mean 'somewhat'", 21),
    (
        "if d is CL then F is Z junk",
        r"^unexpected 'junk' after the consequent, expected 'and', 'with' or end of text$",
        23,
    ),
    (
        "if d is CL then F is Z or G is Z",
        r"^unexpected 'or' in the consequent; consequents are joined with 'and'$",
        23,
    ),
    ("if d is CL then F is Z then", r"^unexpected 'then' after the consequent", 23),
    ("if d is CL then F is Z with 0.5 junk", r"^unexpected 'junk' after the rule weight", 32),
    ("if d is CL then F is Z )", r"^unexpected '\)' after the consequent", 23),
    ("if 3 is CL then F is Z", r"^unexpected '3', expected a variable name$", 3),
    ("if is is CL then F is Z", r"^unexpected 'is', expected a variable name$", 3),
    ("if very is CL then F is Z", r"^unexpected 'very', expected a variable name$", 3),
    ("if d is é then F is Z", r"^unexpected character 'é'$", 8),
    ("if d is CL; then F is Z", r"^unexpected character ';'$", 10),
    ("if d is CL then F is Z with 1e", r"^malformed number '1e'$", 28),
    ("if d is CL then F is Z with 0.5.1", r"^malformed number '0.5.1'$", 28),
    ("if d is 2nd then F is Z", r"^malformed number '2nd'$", 8),
    ("if d is CL then F is Z with -", r"^unexpected character '-'$", 28),
    ("if d is CL then F is Z with .", r"^unexpected character '.'$", 28),
]


@pytest.mark.parametrize(("text", "match", "offset"), ERRORS)
def test_each_syntax_error_names_the_problem_at_its_offset(
    text: str, match: str, offset: int
) -> None:
    with pytest.raises(RuleSyntaxError) as info:
        parse_rule(text)
    assert re.search(match, info.value.reason), info.value.reason
    assert info.value.offset == offset
    assert info.value.text == text


def test_syntax_error_message_matches_and_shows_a_caret() -> None:
    with pytest.raises(
        RuleSyntaxError, match="expected 'is' after variable 'd', got 'iss'"
    ) as info:
        parse_rule("if d iss CL then F is Z")
    lines = str(info.value).splitlines()
    assert lines[1] == "  if d iss CL then F is Z"
    assert lines[2] == "  " + " " * 5 + "^"


def test_syntax_error_is_a_value_error_not_the_builtin_syntax_error() -> None:
    with pytest.raises(ValueError, match="unbalanced parenthesis") as info:
        parse_rule("if (d is CL then F is Z")
    assert not isinstance(info.value, SyntaxError)


def test_deep_nesting_is_a_syntax_error_not_a_recursion_error() -> None:
    with pytest.raises(RuleSyntaxError, match="nested too deeply") as info:
        parse_rule("if " + "(" * 5000 + "d is CL" + ")" * 5000 + " then F is Z")
    assert info.value.offset == 3 + 100
    with pytest.raises(RuleSyntaxError, match="nested too deeply"):
        parse_rule("if " + "not " * 5000 + "d is CL then F is Z")
    # 100 levels are fine
    rule = parse_rule("if " + "(" * 100 + "d is CL" + ")" * 100 + " then F is Z")
    assert rule.antecedent == P("d", "CL")


@settings(max_examples=200, deadline=None)
@given(st.text())
def test_arbitrary_text_parses_or_raises_rule_syntax_error(text: str) -> None:
    try:
        parse_rule(text)
    except RuleSyntaxError as err:
        assert 0 <= err.offset <= len(text)


VOCABULARY = [
    "if",
    "then",
    "and",
    "or",
    "not",
    "is",
    "with",
    "(",
    ")",
    "very",
    "any",
    "d",
    "CL",
    "F",
    "Z",
    "0.5",
    "1.5",
    "1e",
    "-",
    "nan",
    "x.y",
    "\t",
    "IF",
    "With",
]


@settings(max_examples=200, deadline=None)
@given(st.lists(st.sampled_from(VOCABULARY), max_size=16))
def test_token_soup_parses_or_raises_rule_syntax_error(words: list[str]) -> None:
    text = " ".join(words)
    try:
        rule = parse_rule(text)
    except RuleSyntaxError as err:
        assert 0 <= err.offset <= len(text)
    else:
        assert parse_rule(format_rule(rule)) == rule


# --------------------------------------------------------------------------- printing, round trip


@pytest.mark.parametrize(
    ("text", "canonical"),
    [
        ("IF d IS CL THEN F IS RB", "if d is CL then F is RB"),
        (
            "if (d is L or d is CL) and e is Z then F is RB",
            "if (d is L or d is CL) and e is Z then F is RB",
        ),
        (
            "if (d is L and e is Z) or (d is CL) then F is RB",
            "if d is L and e is Z or d is CL then F is RB",
        ),
        ("if not (d is L) then F is RB", "if not d is L then F is RB"),
        ("if not (d is L and e is Z) then F is RB", "if not (d is L and e is Z) then F is RB"),
        (
            "if not not (d is L or e is Z) then F is RB",
            "if not not (d is L or e is Z) then F is RB",
        ),
        ("if d is VERY not CL then F is somewhat RB", "if d is very not CL then F is somewhat RB"),
        ("if x is any then F is RB with 1.0", "if x is any then F is RB"),
        ("if d is CL then F is RB with .50", "if d is CL then F is RB with 0.5"),
        (
            "if d is CL then F is RB with 1 and G is Z with 0",
            "if d is CL then F is RB and G is Z with 0",
        ),
        (
            "if d is CL then F is RB with 0.5 and G is Z",
            "if d is CL then F is RB with 0.5 and G is Z",
        ),
        ("if d is CL then F is RB with 0.5 with 1", "if d is CL then F is RB with 0.5 with 1"),
        ("if d is CL then F is RB with 1e-3", "if d is CL then F is RB with 0.001"),
    ],
)
def test_format_rule_writes_the_canonical_sentence(text: str, canonical: str) -> None:
    assert format_rule(parse_rule(text)) == canonical


def test_format_rule_of_a_hand_built_tree() -> None:
    rule = Rule(
        And((Or((P("d", "L"), P("d", "CL"))), Not(P("e", "Z", "very")))),
        (A("F", "RB", weight=0.5), A("G", "LS", weight=0.25)),
        weight=0.125,
    )
    assert format_rule(rule) == (
        "if (d is L or d is CL) and not e is very Z "
        "then F is RB with 0.5 and G is LS with 0.25 with 0.125"
    )


NAMES = st.sampled_from(["d", "e", "x_1", "a.b", "Q"])
TERMS = st.sampled_from(["FL", "Z", "t2", "b_c"])
HEDGE_LISTS = st.lists(st.sampled_from(HEDGES), max_size=3).map(tuple)
WEIGHTS = st.one_of(st.just(1.0), st.floats(min_value=0.0, max_value=1.0))


@st.composite
def propositions_st(draw: st.DrawFn) -> Proposition:
    hedges = draw(HEDGE_LISTS)
    alone = bool(hedges) and hedges[-1] == "any" and draw(st.booleans())
    return Proposition(draw(NAMES), "" if alone else draw(TERMS), hedges)


EXPRS: st.SearchStrategy[Expr] = st.recursive(
    propositions_st(),
    lambda inner: st.one_of(
        inner.map(Not),
        st.lists(inner, min_size=2, max_size=3).map(lambda ops: And(tuple(ops))),
        st.lists(inner, min_size=2, max_size=3).map(lambda ops: Or(tuple(ops))),
    ),
    max_leaves=8,
)
ASSIGNMENTS = st.builds(
    lambda v, t, h, w: Assignment(v, t, h, weight=w), NAMES, TERMS, HEDGE_LISTS, WEIGHTS
)
RULES = st.builds(
    lambda a, c, w: Rule(a, tuple(c), weight=w),
    EXPRS,
    st.lists(ASSIGNMENTS, min_size=1, max_size=3),
    WEIGHTS,
)


@settings(max_examples=200, deadline=None)
@given(RULES)
def test_parse_of_format_is_identity(rule: Rule) -> None:
    text = format_rule(rule)
    again = parse_rule(text)
    assert again == rule
    assert format_rule(again) == text
    for p in propositions(again.antecedent):
        assert text.startswith(p.variable, p.variable_offset)
        assert text.startswith(p.term or "any", p.term_offset)
    for a in again.consequents:
        assert text.startswith(a.variable, a.variable_offset)
        assert text.startswith(a.term, a.term_offset)


# --------------------------------------------------------------------------- tree invariants


def test_and_or_need_two_operands() -> None:
    with pytest.raises(ValueError, match="at least 2 operands, got 1"):
        And((P("d", "CL"),))
    with pytest.raises(ValueError, match="at least 2 operands, got 0"):
        Or(())


def test_tree_nodes_reject_bad_names_hedges_and_weights() -> None:
    with pytest.raises(ValueError, match="not a valid name"):
        Proposition("then", "Z")
    with pytest.raises(ValueError, match="not a valid name"):
        Proposition("d", "C L")
    with pytest.raises(ValueError, match="not a valid name"):
        Proposition("d", "")  # a term may be empty only after 'any'
    with pytest.raises(ValueError, match="unknown hedge 'vrey'.*did you mean 'very'"):
        Proposition("d", "CL", ("vrey",))
    with pytest.raises(ValueError, match=r"consequent weight must be a finite number in \[0, 1\]"):
        Assignment("F", "Z", weight=1.5)
    with pytest.raises(ValueError, match="rule weight"):
        Rule(P("d", "CL"), F_Z, weight=float("nan"))
    with pytest.raises(ValueError, match="one or more"):
        Rule(P("d", "CL"), ())
    with pytest.raises(TypeError, match="expression"):
        And((P("d", "CL"), "e is Z"))  # type: ignore[arg-type]


def test_offsets_and_text_do_not_take_part_in_equality() -> None:
    assert Proposition("d", "CL", variable_offset=1, term_offset=2) == P("d", "CL")
    assert hash(Proposition("d", "CL", variable_offset=1)) == hash(P("d", "CL"))
    assert Rule(P("d", "CL"), F_Z, text="if d is CL then F is Z") == Rule(P("d", "CL"), F_Z)


def test_is_identifier() -> None:
    assert is_identifier("CL") and is_identifier("_x.1")
    assert not is_identifier("") and not is_identifier("1x") and not is_identifier("a-b")
    assert not is_identifier("AND") and not is_identifier("Somewhat")


# --------------------------------------------------------------------------- queries


def test_propositions_walk_in_reading_order() -> None:
    expr = antecedent("a is A and not (b is B or c is C) or not not d is D")
    assert [p.variable for p in propositions(expr)] == ["a", "b", "c", "d"]
    assert list(propositions(P("x", "X"))) == [P("x", "X")]


def test_variables_collects_inputs_and_outputs() -> None:
    rule = parse_rule("if d is L and (e is Z or d is CL) then F is RB and G is Z")
    assert variables(rule) == {"d", "e", "F", "G"}


@pytest.mark.parametrize(
    ("text", "expected"),
    [
        ("if d is FL then F is LS", {"d": "FL"}),
        ("if d is FL and e is BN then F is LS", {"d": "FL", "e": "BN"}),
        ("if (d is FL and e is BN) then F is LS with 0.5", {"d": "FL", "e": "BN"}),
        ("if d is FL or e is BN then F is LS", None),
        ("if d is FL and e is very BN then F is LS", None),
        ("if d is FL and e is not BN then F is LS", None),
        ("if x is any then F is LS", None),
        ("if not d is FL then F is LS", None),
        ("if d is FL and not e is BN then F is LS", None),
        ("if d is FL and d is L then F is LS", None),
        ("if d is FL and (e is BN or e is SN) then F is LS", None),
    ],
)
def test_simple_conjunction(text: str, expected: dict[str, str] | None) -> None:
    assert simple_conjunction(parse_rule(text)) == expected


# --------------------------------------------------------------------------- name checks


def test_check_names_accepts_a_consistent_rule() -> None:
    rule = parse_rule("if (d is CL or d is CR) and e is not Z then F is very RB with 0.5")
    assert check_names(rule, INPUTS, OUTPUTS) == []


def test_check_names_unknown_input_term_message() -> None:
    text = "if d is CLL and e is Z then F is RB"
    assert check_names(parse_rule(text), INPUTS, OUTPUTS) == [
        (
            8,
            "unknown term of input 'd' 'CLL' "
            "(expected one of FL, L, CL, CR, R, FR; did you mean 'CL'?)",
        )
    ]


def test_check_names_unknown_input_variable() -> None:
    [(offset, message)] = check_names(parse_rule("if dd is CL then F is RB"), INPUTS, OUTPUTS)
    assert offset == 3
    assert message == "unknown input variable 'dd' (expected one of d, e; did you mean 'd'?)"


def test_check_names_unknown_output_and_term() -> None:
    text = "if d is CL then G is RB and F is RBB"
    assert check_names(parse_rule(text), INPUTS, OUTPUTS) == [
        (16, "unknown output variable 'G' (expected one of F)"),
        (
            33,
            "unknown term of output 'F' 'RBB' (expected one of LVB, LB, LS, LVS, Z, RVS, RS, RB, "
            "RVB; did you mean 'RB'?)",
        ),
    ]


def test_check_names_output_in_antecedent_and_input_in_consequent() -> None:
    text = "if F is Z then d is CL"
    assert check_names(parse_rule(text), INPUTS, OUTPUTS) == [
        (3, "output variable 'F' used in the antecedent (expected one of the inputs d, e)"),
        (15, "input variable 'd' assigned in the consequent (expected one of the outputs F)"),
    ]


def test_check_names_same_output_twice() -> None:
    text = "if d is CL then F is RB and F is LS"
    assert check_names(parse_rule(text), INPUTS, OUTPUTS) == [
        (28, "output 'F' assigned more than once in one rule (first at offset 16)")
    ]


def test_check_names_reports_every_problem_in_reading_order() -> None:
    text = "if x is A and d is Q or e is very ZZ then F is W and y is Z"
    problems = check_names(parse_rule(text), INPUTS, OUTPUTS)
    assert [offset for offset, _ in problems] == [3, 19, 34, 47, 53]
    for offset, message in problems:
        word = re.match(r"[\w.]+", text[offset:])
        assert word is not None and f"'{word.group()}'" in message


def test_check_names_skips_the_missing_term_of_any_but_checks_a_given_one() -> None:
    assert check_names(parse_rule("if d is any then F is Z"), INPUTS, OUTPUTS) == []
    [(offset, message)] = check_names(parse_rule("if d is any Q then F is Z"), INPUTS, OUTPUTS)
    assert offset == 12 and "unknown term of input 'd' 'Q'" in message


def test_check_names_with_no_outputs_says_so() -> None:
    [(_, message)] = check_names(parse_rule("if d is CL then F is Z"), INPUTS, {})
    assert message == "unknown output variable 'F' (there are none)"


LEVELS = {4: "LVB", 3: "LB", 2: "LS", 1: "LVS", 0: "Z", -1: "RVS", -2: "RS", -3: "RB", -4: "RVB"}
A_OF_E = dict(zip(E_TERMS, (2, 1, 0, -1, -2), strict=True))
RP_OF_D = dict(zip(D_TERMS, (0, -2, -4, 4, 2, 0), strict=True))


def test_the_papers_thirty_rules_parse_and_check_clean() -> None:
    # DESIGN.md's table: level = clip(A(e) + Rp(d), -4, 4); rule 1 is FL & BN -> LS.
    sentences = [
        f"if d is {d} and e is {e} then F is {LEVELS[max(-4, min(4, A_OF_E[e] + RP_OF_D[d]))]}"
        for d in D_TERMS
        for e in E_TERMS
    ]
    assert sentences[0] == "if d is FL and e is BN then F is LS"
    rules = [parse_rule(s) for s in sentences]
    assert len(rules) == 30
    assert all(check_names(r, INPUTS, OUTPUTS) == [] for r in rules)
    pairs = {tuple(sorted(simple_conjunction(r).items())) for r in rules}  # type: ignore[union-attr]
    assert len(pairs) == 30
    assert [format_rule(r) for r in rules] == sentences


# --------------------------------------------------------------------------- pyfuzzylite as oracle

ORACLE_VARS = ("a", "b", "c", "d")
ORACLE_PROPS = st.builds(
    lambda v, neg: Proposition(v, "X", ("not",) if neg else ()),
    st.sampled_from(ORACLE_VARS),
    st.booleans(),
)
ORACLE_EXPRS: st.SearchStrategy[Expr] = st.recursive(
    ORACLE_PROPS,
    lambda inner: st.one_of(
        st.lists(inner, min_size=2, max_size=3).map(lambda ops: And(tuple(ops))),
        st.lists(inner, min_size=2, max_size=3).map(lambda ops: Or(tuple(ops))),
    ),
    max_leaves=6,
)


def _min_max(expr: Expr, mu: dict[str, float]) -> float:
    """Evaluate an and/or tree with min / max and the 'not' hedge as 1 - x."""
    if isinstance(expr, Proposition):
        return 1.0 - mu[expr.variable] if expr.hedges else mu[expr.variable]
    assert isinstance(expr, (And, Or))
    values = [_min_max(op, mu) for op in expr.operands]
    return min(values) if isinstance(expr, And) else max(values)


@settings(max_examples=60, deadline=None)
@given(ORACLE_EXPRS, st.lists(st.floats(0.0, 1.0), min_size=4, max_size=4))
def test_pyfuzzylite_reads_our_canonical_sentences_the_same_way(
    expr: Expr, values: list[float]
) -> None:
    fl = pytest.importorskip("fuzzylite")
    text = format_rule(Rule(expr, (A("F", "Z"),), weight=0.5))
    engine = fl.Engine(
        name="oracle",
        input_variables=[
            fl.InputVariable(name=v, minimum=0.0, maximum=1.0, terms=[fl.Ramp("X", 0.0, 1.0)])
            for v in ORACLE_VARS
        ],
        output_variables=[
            fl.OutputVariable(
                name="F",
                minimum=0.0,
                maximum=1.0,
                terms=[fl.Constant("Z", 1.0)],
                defuzzifier=fl.WeightedAverage(),
                aggregation=None,
            )
        ],
        rule_blocks=[
            fl.RuleBlock(
                name="rules",
                conjunction=fl.Minimum(),
                disjunction=fl.Maximum(),
                implication=None,
                activation=fl.General(),
                rules=[fl.Rule.create(text, None)],
            )
        ],
    )
    rule = engine.rule_blocks[0].rules[0]
    rule.load(engine)
    for v, x in zip(ORACLE_VARS, values, strict=True):
        engine.input_variable(v).value = x
    engine.process()
    mu = dict(zip(ORACLE_VARS, values, strict=True))  # Ramp(0, 1) is the identity on [0, 1]
    assert float(rule.weight) == 0.5
    assert float(rule.activation_degree) == pytest.approx(0.5 * _min_max(expr, mu), abs=1e-12)
