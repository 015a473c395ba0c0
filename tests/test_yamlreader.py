"""Tests of located, safe YAML reading and located validation errors.

(:mod:`fuzzyrled.io.yamlreader`, :mod:`fuzzyrled.io.located`, :mod:`fuzzyrled.io.issues`)

Positions in the hand-written documents below were counted by hand (1-based line, column).
"""

from __future__ import annotations

import builtins
import math
import re
import textwrap
from pathlib import Path
from typing import Annotated, Any, Literal

import pydantic
import pytest
import yaml
from hypothesis import given, settings
from hypothesis import strategies as st

from fuzzyrled.errors import Issue, RulesetError, RuleSyntaxError, TextOffset
from fuzzyrled.io import yamlreader
from fuzzyrled.io.issues import issues_from_validation_error, locate_issues, validate
from fuzzyrled.io.located import Limits, Mark, YamlDocument
from fuzzyrled.io.yamlreader import read_yaml, read_yaml_file

LOADERS = [yaml.SafeLoader] + ([yaml.CSafeLoader] if hasattr(yaml, "CSafeLoader") else [])


@pytest.fixture(params=LOADERS, ids=lambda loader: loader.__name__)
def loader(request: pytest.FixtureRequest, monkeypatch: pytest.MonkeyPatch) -> type:
    """Run a test with PyYAML's pure-Python and (when built) libyaml parsers."""
    monkeypatch.setattr(yamlreader, "_LOADER", request.param)
    return request.param  # type: ignore[no-any-return]


def problems(text: str, **kwargs: Any) -> list[Issue]:
    with pytest.raises(RulesetError) as info:
        read_yaml(text, "t.yaml", **kwargs)
    return list(info.value.issues)


def where(issue: Issue) -> tuple[int | None, int | None]:
    return issue.line, issue.column


DOC = textwrap.dedent(
    """\
    name: planner
    inputs:
      d:
        range: [-2.8, 2.8]
        terms:
          - {name: FL, type: trapezoid}
          - name: L
            type: triangle
    rules:
      - "if d is FL then F is Z"
      - 'it''s'
      - |
        block text
    empty:
    """
)


# -- marks ------------------------------------------------------------------------------------


def test_marks_of_nested_values_match_hand_counted_positions(loader: type) -> None:
    doc = read_yaml(DOC, "p.yaml")
    expected = {
        ("name",): (1, 7),
        ("inputs",): (3, 3),  # a block mapping starts at its first key
        ("inputs", "d"): (4, 5),
        ("inputs", "d", "range"): (4, 12),
        ("inputs", "d", "range", 0): (4, 13),
        ("inputs", "d", "range", 1): (4, 19),
        ("inputs", "d", "terms"): (6, 7),
        ("inputs", "d", "terms", 0): (6, 9),
        ("inputs", "d", "terms", 0, "name"): (6, 16),
        ("inputs", "d", "terms", 0, "type"): (6, 26),
        ("inputs", "d", "terms", 1): (7, 9),
        ("inputs", "d", "terms", 1, "name"): (7, 15),
        ("inputs", "d", "terms", 1, "type"): (8, 15),
        ("rules", 0): (10, 5),
        ("rules", 1): (11, 5),
        ("rules", 2): (12, 5),
    }
    for path, (line, column) in expected.items():
        assert doc.marks[path] == Mark(line, column), path
    assert doc.key_marks[("inputs", "d", "terms")] == Mark(5, 5)
    assert doc.key_marks[("inputs", "d", "terms", 0, "type")] == Mark(6, 20)
    assert doc.key_marks[("inputs", "d", "terms", 1, "type")] == Mark(8, 9)
    assert doc.key_marks[("empty",)] == Mark(14, 1)
    assert doc.marks[("empty",)].line == 14
    assert doc.data["empty"] is None
    assert doc.data["rules"][1] == "it's"
    assert doc.data["inputs"]["d"]["range"] == [-2.8, 2.8]


def test_locate_falls_back_to_deepest_existing_prefix() -> None:
    doc = read_yaml(DOC, "p.yaml")
    assert doc.locate(("inputs", "d", "terms", 1, "peak")) == Mark(7, 9)
    assert doc.locate(("inputs", "d", "terms", 1, "type"), key=True) == Mark(8, 9)
    assert doc.locate(("nowhere", 3)) == Mark(1, 1)
    assert read_yaml("").locate(("a",)) is None


def test_list_items_have_no_key_marks() -> None:
    doc = read_yaml("a: [x, y]\n")
    assert ("a", 0) in doc.marks
    assert ("a", 0) not in doc.key_marks
    assert set(doc.key_marks) == {("a",)}


def test_scalar_types_follow_pyyaml_safe_loader(loader: type) -> None:
    text = textwrap.dedent(
        """\
        i: 0x1f
        o: 017
        u: 1_000
        s: 190:20:30
        f: 1.5e+3
        e: 1e3
        inf: -.inf
        b: [yes, Off, true]
        n: [~, null, ]
        q: ['1', "true", !!str 2]
        t: [!!int '7', !!float "2", !!bool 'on', !!null '']
        block: |
          x
        folded: >
          a
          b
        """
    )
    # one deliberate difference: 1e3 is text in YAML 1.1 (PyYAML) but a float in YAML 1.2
    assert read_yaml(text).data == yaml.safe_load(text) | {"e": 1000.0}
    nan = read_yaml("x: .NaN\n").data["x"]
    assert isinstance(nan, float) and math.isnan(nan)


def test_plain_dates_and_value_indicator_stay_strings() -> None:
    data = read_yaml("d: 2001-12-14\nv: =\nm: <<\n").data
    assert data == {"d": "2001-12-14", "v": "=", "m": "<<"}


def test_non_string_keys_are_kept_and_stringified_in_paths() -> None:
    doc = read_yaml("2: a\ntrue: b\n1.5: [c]\n")
    assert doc.data == {2: "a", True: "b", 1.5: ["c"]}
    assert doc.marks[("2",)] == Mark(1, 4)
    assert doc.marks[("True",)] == Mark(2, 7)
    assert doc.marks[("1.5", 0)] == Mark(3, 7)


def test_empty_document_gives_none_and_no_marks() -> None:
    for text in ("", "# only a comment\n", "\n\n"):
        doc = read_yaml(text)
        assert doc.data is None
        assert len(doc.marks) == 0
    assert read_yaml("---\n").data is None


# -- scalar offsets ------------------------------------------------------------------------


def test_offset_in_plain_scalar_is_column_plus_offset(loader: type) -> None:
    doc = read_yaml("a: if d is XX then F is Z\n")
    assert doc.scalar_offset_mark(("a",), 8) == Mark(1, 12)
    assert doc.scalar_offset_mark(("a",), 0) == Mark(1, 4)


def test_offset_in_quoted_scalars_skips_quote_and_escapes(loader: type) -> None:
    doc = read_yaml(DOC)
    assert doc.scalar_offset_mark(("rules", 0), 8) == Mark(10, 14)  # the F of FL
    assert doc.scalar_offset_mark(("rules", 1), 3) == Mark(11, 10)  # the s after ''
    doc = read_yaml('a: "caf\\u00e9 x\\ty"\n')
    assert doc.data["a"] == "café x\ty"
    assert doc.scalar_offset_mark(("a",), 5) == Mark(1, 15)  # the x
    assert doc.scalar_offset_mark(("a",), 7) == Mark(1, 18)  # the y, after \t


def test_offset_in_block_or_multiline_scalar_is_the_scalar_mark(loader: type) -> None:
    doc = read_yaml(DOC)
    assert doc.scalar_offset_mark(("rules", 2), 3) == Mark(12, 5)
    doc = read_yaml("a: one\n  two\n")
    assert doc.data["a"] == "one two"
    assert doc.scalar_offset_mark(("a",), 5) == Mark(1, 4)


def test_offset_outside_the_string_or_on_a_non_string_is_the_value_mark() -> None:
    doc = read_yaml("a: abc\nb: 12\n")
    assert doc.scalar_offset_mark(("a",), 3) == Mark(1, 7)  # just past the end is allowed
    assert doc.scalar_offset_mark(("a",), 4) == Mark(1, 4)
    assert doc.scalar_offset_mark(("a",), -1) == Mark(1, 4)
    assert doc.scalar_offset_mark(("b",), 1) == Mark(2, 4)
    assert doc.scalar_offset_mark(("c",), 1) == Mark(1, 1)


# -- structural errors -------------------------------------------------------------------------


def test_duplicate_keys_at_several_depths_are_all_reported_with_both_positions(
    loader: type,
) -> None:
    text = "a:\n  b: 1\n  c:\n    d: 2\n    d: 3\n  b: 4\nx: 1\nx: 2\n"
    issues = problems(text)
    assert [(i.path, where(i)) for i in issues] == [
        (("a", "c", "d"), (5, 5)),
        (("a", "b"), (6, 3)),
        (("x",), (8, 1)),
    ]
    assert issues[0].message == "duplicate key 'd' (first defined at line 4, column 5)"
    assert "first defined at line 2" in issues[1].message
    assert all(i.file == "t.yaml" for i in issues)


def test_keys_equal_in_python_or_in_path_are_duplicates() -> None:
    issues = problems("1: a\n'1': b\n1.0: c\ntrue: d\n")
    assert [where(i) for i in issues] == [(2, 1), (3, 1), (4, 1)]
    assert all("first defined at line 1" in i.message for i in issues)


def test_non_scalar_and_null_keys_are_rejected(loader: type) -> None:
    issues = problems("? [1, 2]\n: x\n~: y\n? {a: 1}\n: z\nok: 1\n")
    assert [where(i) for i in issues] == [(1, 3), (3, 1), (4, 3)]
    assert "got a list" in issues[0].message
    assert "got null" in issues[1].message
    assert "got a mapping" in issues[2].message


def test_python_tags_are_rejected_and_never_executed(loader: type) -> None:
    text = "a: !!python/object/apply:os.system ['echo pwned']\nb: !!python/name:os.system\n"
    issues = problems(text)
    assert [where(i) for i in issues] == [(1, 4), (2, 4)]
    assert all("unsupported tag '!!python/" in i.message for i in issues)


def test_other_non_standard_tags_are_rejected() -> None:
    text = "a: !!binary aGk=\nb: !!set {x: ~}\nc: !local 1\nd: !!map [1]\ne: !!timestamp 2001-01-01"
    issues = problems(text)
    assert [i.path for i in issues] == [("a",), ("b",), ("c",), ("d",), ("e",)]
    assert all(i.message.startswith("unsupported tag") for i in issues)
    assert "'!!seq' on a sequence" not in issues[3].message
    assert "!!map" in issues[3].message


def test_explicit_tags_with_bad_values_are_errors() -> None:
    issues = problems("a: !!int x\nb: !!bool maybe\nc: !!float '1.5'\n")
    assert [(i.path, i.message) for i in issues] == [
        (("a",), "invalid !!int value 'x'"),
        (("b",), "invalid !!bool value 'maybe'"),
    ]


def test_several_documents_are_refused(loader: type) -> None:
    (issue,) = problems("a: 1\n---\nb: 2\n")
    assert "single YAML document" in issue.message
    assert where(issue) == (2, 1)


def test_syntax_errors_carry_pyyaml_problem_and_position(loader: type) -> None:
    (issue,) = problems("a: [1\nb: 2\n")
    assert where(issue) == (2, 2)
    assert "','" in issue.message and "flow sequence at line 1, column 4" in issue.message
    (issue,) = problems("a: b: c\n")
    assert where(issue) == (1, 5)
    assert issue.message.startswith("mapping values are not allowed")


def test_non_printable_characters_are_refused_with_position() -> None:
    (issue,) = problems("a: 1\nb: x\x07y\n")
    assert where(issue) == (2, 5)
    assert "U+0007" in issue.message


def test_merge_keys_follow_yaml_11_semantics_with_marks_at_the_source(loader: type) -> None:
    text = textwrap.dedent(
        """\
        base: &b {x: 1, y: [2]}
        c:
          <<: *b
          y: 3
        d:
          <<: [{p: 1, x: 0}, *b]
          q: 4
        """
    )
    doc = read_yaml(text)
    assert doc.data == yaml.safe_load(text)
    assert doc.data["c"] == {"x": 1, "y": 3}
    assert doc.data["d"] == {"p": 1, "x": 0, "y": [2], "q": 4}
    assert doc.marks[("c", "x")] == Mark(3, 7)  # at the alias
    assert doc.marks[("c", "y")] == Mark(4, 6)  # the explicit key wins
    assert doc.marks[("d", "p")] == Mark(6, 12)  # inline source: exact
    assert doc.key_marks[("d", "p")] == Mark(6, 9)
    assert doc.marks[("d", "y", 0)] == Mark(6, 22)  # inside the aliased source
    assert doc.data["d"]["y"] is not doc.data["base"]["y"]
    assert set(doc.marks) == set(all_paths(doc.data))
    assert not any("\x00<<" in p for path in doc.marks for p in path if isinstance(p, str))


def test_merge_of_an_aliased_list_of_mappings_is_located_at_the_alias() -> None:
    doc = read_yaml("m: &m [{a: [1]}, {b: 2, a: 0}]\nc:\n  <<: *m\n")
    assert doc.data["c"] == {"a": [1], "b": 2}
    assert doc.marks[("c", "a", 0)] == doc.marks[("c", "b")] == Mark(3, 7)
    assert doc.key_marks[("c", "a")] == Mark(3, 7)
    assert set(doc.marks) == set(all_paths(doc.data))


def test_too_many_problems_stop_the_reading() -> None:
    issues = problems("".join(f"a: {i}\n" for i in range(200)))
    assert len(issues) == 101
    assert issues[-1].message.startswith("too many problems")
    assert issues[99].line == 101


def test_merge_of_a_non_mapping_is_an_error() -> None:
    (issue,) = problems("a:\n  <<: 3\n  b: 1\n")
    assert "merge key '<<' expects a mapping" in issue.message
    assert issue.line == 2


# -- aliases and limits ------------------------------------------------------------------------


def test_alias_is_a_deep_copy_located_at_the_alias(loader: type) -> None:
    doc = read_yaml("a: &x {l: [1, {m: 2}]}\nb: *x\nc: [*x]\n")
    a, b, c0 = doc.data["a"], doc.data["b"], doc.data["c"][0]
    assert a == b == c0 == {"l": [1, {"m": 2}]}
    assert b is not a and b["l"] is not a["l"] and b["l"][1] is not a["l"][1]
    assert c0["l"] is not b["l"]
    b["l"].append(3)
    assert a["l"] == [1, {"m": 2}]
    assert doc.marks[("a", "l", 1, "m")] == Mark(1, 19)
    assert doc.marks[("b", "l", 1, "m")] == Mark(2, 4)
    assert doc.key_marks[("b", "l")] == Mark(2, 4)
    assert doc.key_marks[("b",)] == Mark(2, 1)
    assert doc.marks[("c", 0, "l", 0)] == Mark(3, 5)
    assert ("b", "l", 7) not in doc.marks
    assert ("c", 0, "l", 0) not in doc.key_marks  # a list item has no key


def test_alias_refers_to_the_latest_anchor_of_that_name() -> None:
    assert read_yaml("a: &x 1\nb: &x [2]\nc: *x\n").data["c"] == [2]


def test_undefined_and_recursive_aliases_are_errors() -> None:
    issues = problems("a: *nope\nb: &r [1, *r]\n")
    assert [where(i) for i in issues] == [(1, 4), (2, 11)]
    assert "undefined alias '*nope'" in issues[0].message
    assert "contains it" in issues[1].message


def test_aliases_can_be_forbidden() -> None:
    (issue,) = problems("a: &x 1\nb: *x\n", limits=Limits(allow_aliases=False))
    assert "allow_aliases" in issue.message
    assert read_yaml("a: &x 1\n", limits=Limits(allow_aliases=False)).data == {"a": 1}


def billion_laughs(levels: int = 9, width: int = 10) -> str:
    lines = ["l0: &l0 [" + ", ".join(["lol"] * width) + "]"]
    for k in range(1, levels):
        lines.append(f"l{k}: &l{k} [" + ", ".join([f"*l{k - 1}"] * width) + "]")
    return "\n".join(lines) + "\n"


def test_alias_bomb_fails_on_the_node_limit(loader: type) -> None:
    (issue,) = problems(billion_laughs())
    assert issue.message == "document expands to more than 1000000 nodes (alias bomb?)"
    assert issue.line == 6  # l5 would hold 1,111,111 nodes
    small = Limits(max_nodes=500)
    (issue,) = problems(billion_laughs(), limits=small)
    assert issue.message == "document expands to more than 500 nodes (alias bomb?)"


def test_node_limit_counts_plain_nodes_too() -> None:
    (issue,) = problems("[1, 2, 3]\n", limits=Limits(max_nodes=3))
    assert "more than 3 nodes" in issue.message
    assert read_yaml("[1, 2, 3]\n", limits=Limits(max_nodes=4)).data == [1, 2, 3]


def test_ten_thousand_deep_nesting_fails_with_a_line(loader: type) -> None:
    (issue,) = problems("x:\n  " + "- " * 10_000 + "1\n")  # block sequences, one line
    assert issue.message == "nesting deeper than 64 levels (Limits.max_depth)"
    assert where(issue) == (2, 3 + 2 * 63)  # the 64th '-' opens the 65th collection
    (issue,) = problems("x:\n  " + "[" * 10_000 + "]" * 10_000 + "\n")
    assert issue.line == 2  # libyaml's scanner refuses at 1000 levels before we see them
    assert "deeper than 64 levels" in issue.message or "nesting depth" in issue.message


def test_deep_nesting_within_the_limit_needs_no_recursion(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setattr(yamlreader, "_LOADER", yaml.SafeLoader)  # libyaml stops at 1000 levels
    depth = 3000  # three times Python's default recursion limit
    doc = read_yaml("- " * depth + "1\n", limits=Limits(max_depth=depth))
    node, path = doc.data, ()
    for _ in range(depth):
        (node,), path = node, (*path, 0)
    assert node == 1
    assert doc.marks[path] == Mark(1, 2 * depth + 1)
    (issue,) = problems("[" * 65 + "]" * 65)
    assert issue.message == "nesting deeper than 64 levels (Limits.max_depth)"
    assert where(issue) == (1, 65)


def test_alias_that_would_nest_too_deep_is_refused() -> None:
    (issue,) = problems("a: &a [[[1]]]\nb: [[*a]]\n", limits=Limits(max_depth=4))
    assert "nests deeper than 4 levels" in issue.message


def test_text_over_the_byte_limit_is_refused() -> None:
    (issue,) = problems("a: 1234\n", limits=Limits(max_bytes=5))
    assert "more than the limit of 5 bytes" in issue.message
    (issue,) = problems("a: ééé\n", limits=Limits(max_bytes=8))  # 7 characters, 10 bytes
    assert "10 bytes" in issue.message


def test_limits_must_be_positive() -> None:
    with pytest.raises(ValueError, match="max_depth"):
        Limits(max_depth=0)


# -- files -----------------------------------------------------------------------------------


def test_big_file_is_refused_before_it_is_opened(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    big = tmp_path / "big.yaml"
    with open(big, "wb") as handle:
        handle.truncate(20_000_000)  # sparse: cheap to make

    def no_open(*args: Any, **kwargs: Any) -> Any:
        raise AssertionError("the file was opened")

    monkeypatch.setattr(yamlreader, "open", no_open, raising=False)
    monkeypatch.setattr(builtins, "open", no_open)
    with pytest.raises(RulesetError, match=r"20,000,000 bytes, more than the limit") as info:
        read_yaml_file(big)
    assert info.value.issues[0].file == str(big)


def test_file_reading_names_the_file(tmp_path: Path) -> None:
    path = tmp_path / "r.yaml"
    path.write_text("a:\n  b: [1, 2]\n", encoding="utf-8")
    doc = read_yaml_file(path)
    assert doc.filename == str(path)
    assert doc.marks[("a", "b", 1)] == Mark(2, 10)
    path.write_text("a: 1\na: 2\n", encoding="utf-8")
    with pytest.raises(RulesetError, match=r"r\.yaml:2:1: a: duplicate key 'a'"):
        read_yaml_file(str(path))


def test_invalid_utf8_is_located(tmp_path: Path) -> None:
    path = tmp_path / "latin1.yaml"
    path.write_bytes("a: 1\nb: café\n".encode("latin-1"))
    with pytest.raises(RulesetError, match="invalid UTF-8 byte 0xe9") as info:
        read_yaml_file(path)
    assert where(info.value.issues[0]) == (2, 7)


def test_bom_marked_files_are_decoded(tmp_path: Path) -> None:
    path = tmp_path / "bom.yaml"
    path.write_bytes(b"\xef\xbb\xbfa: 1\n")
    assert read_yaml_file(path).data == {"a": 1}
    path.write_bytes("a: é\n".encode("utf-16"))
    assert read_yaml_file(path).data == {"a": "é"}


def test_missing_file_is_a_ruleset_error(tmp_path: Path) -> None:
    with pytest.raises(RulesetError, match="cannot read the file"):
        read_yaml_file(tmp_path / "nope.yaml")


# -- validation ------------------------------------------------------------------------------


class Term(pydantic.BaseModel, extra="forbid"):
    name: str
    peak: float


class Variable(pydantic.BaseModel, extra="forbid"):
    range: tuple[float, float]
    terms: list[Term]


class Ruleset(pydantic.BaseModel, extra="forbid"):
    name: str
    inputs: dict[str, Variable]


BAD = textwrap.dedent(
    """\
    name: [demo]
    inputs:
      d:
        range: [-1, oops]
        terms:
          - {name: FL, peak: 0}
          - name: CL
            peek: 1
    colour: red
    """
)


def test_validate_maps_each_pydantic_error_to_line_column_and_path(loader: type) -> None:
    with pytest.raises(RulesetError) as info:
        validate(Ruleset, read_yaml(BAD, "r.yaml"))
    found = {(i.path, i.line, i.column): i for i in info.value.issues}
    wrong_type = found[(("name",), 1, 7)]
    assert wrong_type.message == "Input should be a valid string (got ['demo'])"
    assert wrong_type.value == ["demo"]
    bad_item = found[(("inputs", "d", "range", 1), 4, 17)]
    assert "valid number" in bad_item.message and "'oops'" in bad_item.message
    missing = found[(("inputs", "d", "terms", 1, "peak"), 7, 9)]  # at the parent mapping
    assert missing.message == "missing required field 'peak'"
    extra = found[(("inputs", "d", "terms", 1, "peek"), 8, 9)]  # at the key
    assert extra.message == (
        "unknown field 'peek' (expected one of name, peak; did you mean 'peak'?)"
    )
    top = found[(("colour",), 9, 1)]
    assert top.message.startswith("unknown field 'colour' (expected one of name, inputs")
    assert len(info.value.issues) == 5
    assert all(i.file == "r.yaml" for i in info.value.issues)
    assert str(info.value).splitlines()[0] == (
        "r.yaml:1:7: name: Input should be a valid string (got ['demo'])"
    )


def test_validate_returns_the_model_for_valid_data() -> None:
    text = "name: x\ninputs:\n  d: {range: [0, 1], terms: [{name: Z, peak: 0.5}]}\n"
    ruleset = validate(Ruleset, read_yaml(text))
    assert ruleset.inputs["d"].terms[0].peak == 0.5


def test_union_labels_and_discriminator_tags_are_dropped_from_paths() -> None:
    class Tri(pydantic.BaseModel, extra="forbid"):
        type: Literal["triangle"]
        a: float

    class Sing(pydantic.BaseModel, extra="forbid"):
        type: Literal["singleton"]
        v: float

    class Model(pydantic.BaseModel):
        u: int | str = 0
        tagged: list[Annotated[Tri | Sing, pydantic.Field(discriminator="type")]] = []
        m: dict[str, int] = pydantic.Field(default_factory=dict)

    text = "u: []\ntagged:\n  - {type: triangle, b: 1}\nm: {1: 2}\n"
    with pytest.raises(RulesetError) as info:
        validate(Model, read_yaml(text, "m.yaml"))
    issues = info.value.issues
    assert [i.path for i in issues if i.path[:1] == ("u",)] == [("u",), ("u",)]
    assert all(where(i) == (1, 4) for i in issues if i.path == ("u",))
    tagged = {i.path: i for i in issues if i.path[:1] == ("tagged",)}
    assert where(tagged[("tagged", 0, "a")]) == (3, 5)
    extra = tagged[("tagged", 0, "b")]
    assert where(extra) == (3, 22)
    assert "expected one of type, a" in extra.message
    (key_issue,) = [i for i in issues if i.path[:1] == ("m",)]
    assert key_issue.path == ("m", "1")
    assert where(key_issue) == (4, 5)  # the key, not its value


class Tri(pydantic.BaseModel, extra="forbid"):
    type: Literal["triangle"]
    a: float


class Gauss(pydantic.BaseModel, extra="forbid"):
    type: Literal["gaussian"]
    sigma: float


class Terms(pydantic.BaseModel):
    terms: dict[str, Annotated[Tri | Gauss, pydantic.Field(discriminator="type")]]
    norm: Literal["min", "product"] = "min"


def test_unknown_discriminator_tag_is_located_at_the_tag_with_a_suggestion() -> None:
    text = "terms:\n  P: {type: triangel, a: 0}\n  Q: {a: 1}\nnorm: prodct\n"
    with pytest.raises(RulesetError) as info:
        validate(Terms, read_yaml(text, "t.yaml"))
    tag, no_tag, literal = info.value.issues
    assert (tag.path, where(tag)) == (("terms", "P", "type"), (2, 13))
    assert tag.message == (
        "unknown type 'triangel' (expected one of triangle, gaussian; did you mean 'triangle'?)"
    )
    assert tag.value == "triangel"
    assert (no_tag.path, where(no_tag)) == (("terms", "Q", "type"), (3, 6))
    assert no_tag.message == "missing required field 'type'"
    assert (literal.path, where(literal)) == (("norm",), (4, 7))
    assert literal.message == (
        "unknown value 'prodct' (expected one of min, product; did you mean 'product'?)"
    )


class Rules(pydantic.BaseModel):
    rules: list[str]

    @pydantic.model_validator(mode="after")
    def known_terms(self) -> Rules:
        issues = [
            Issue(f"unknown term '{word}'", ("rules", i), value=TextOffset(rule.index(word)))
            for i, rule in enumerate(self.rules)
            for word in rule.split()
            if word.startswith("X")
        ]
        if issues:
            raise RulesetError(issues)
        return self


def test_ruleset_error_from_a_validator_is_located_at_the_text_offset(loader: type) -> None:
    text = "rules:\n  - if d is XL then F is Z\n  - 'if e is Z then F is XB'\n  - >\n    if XZ\n"
    with pytest.raises(RulesetError) as info:
        validate(Rules, read_yaml(text, "r.yaml"))
    assert [(i.message, where(i)) for i in info.value.issues] == [
        ("unknown term 'XL'", (2, 13)),
        ("unknown term 'XB'", (3, 26)),
        ("unknown term 'XZ'", (4, 5)),  # folded block scalar: its own mark
    ]
    assert str(info.value.issues[0]).startswith("r.yaml:2:13: rules[0]: unknown term 'XL'")


def test_rule_syntax_error_from_a_field_validator_is_located_at_its_offset() -> None:
    class Sentences(pydantic.BaseModel):
        rules: list[str]

        @pydantic.field_validator("rules")
        @classmethod
        def parse(cls, rules: list[str]) -> list[str]:
            for rule in rules:
                if " then " not in rule:
                    raise RuleSyntaxError("expected 'then'", rule, len(rule))
            return rules

    with pytest.raises(RulesetError) as info:
        validate(Sentences, read_yaml("rules: ['if d is Z']\n", "s.yaml"))
    (issue,) = info.value.issues
    assert issue.message == "expected 'then'"
    assert issue.path == ("rules",)
    assert where(issue) == (1, 8)  # the list (the validator saw the whole field)


def test_ruleset_error_from_a_validator_passes_pydantic_and_is_located() -> None:
    class Outer(pydantic.BaseModel):
        items: list[int]

        @pydantic.model_validator(mode="after")
        def small(self) -> Outer:
            big = [i for i, n in enumerate(self.items) if n > 9]
            if big:
                raise RulesetError([Issue("must be at most 9", ("items", i)) for i in big])
            return self

    with pytest.raises(RulesetError) as info:
        validate(Outer, read_yaml("items:\n  - 1\n  - 12\n", "o.yaml"))
    (issue,) = info.value.issues
    assert issue.path == ("items", 1)
    assert (issue.file, where(issue)) == ("o.yaml", (3, 5))


def test_ruleset_error_raised_outside_pydantic_is_located_too() -> None:
    class Direct(pydantic.BaseModel):
        @classmethod
        def model_validate(cls, obj: Any, **kwargs: Any) -> Direct:
            raise RulesetError([Issue("bad", ("a", "b"))])

    with pytest.raises(RulesetError, match=r"d\.yaml:2:6: a\.b: bad"):
        validate(Direct, read_yaml("a:\n  b: 1\n", "d.yaml"))


def test_validation_context_reaches_validators() -> None:
    class Ctx(pydantic.BaseModel):
        x: int

        @pydantic.field_validator("x")
        @classmethod
        def below(cls, value: int, info: pydantic.ValidationInfo) -> int:
            if value > info.context["max"]:
                raise ValueError(f"x must be at most {info.context['max']}, got {value}")
            return value

    with pytest.raises(RulesetError, match=r"c\.yaml:1:4: x: x must be at most 3, got 5$"):
        validate(Ctx, read_yaml("x: 5\n", "c.yaml"), context={"max": 3})


def test_issues_without_a_document_keep_paths_only() -> None:
    with pytest.raises(pydantic.ValidationError) as info:
        Ruleset.model_validate({"name": "x", "inputs": {"d": {"range": [0], "terms": []}}})
    (issue,) = issues_from_validation_error(info.value, None)
    assert issue.path == ("inputs", "d", "range", 1)
    assert issue.line is None
    assert issue.message == "missing item 1"


def test_locate_issues_keeps_positions_already_known() -> None:
    doc = read_yaml("a:\n  b: 1\n", "f.yaml")
    known = Issue("x", ("a", "b"), file="g.yaml", line=9, column=3)
    line_only = Issue("y", ("a", "b"), line=2)
    unknown_path = Issue("z", ("q",))
    out = locate_issues([known, line_only, unknown_path], doc)
    assert (out[0].file, where(out[0])) == ("g.yaml", (9, 3))
    assert (out[1].file, where(out[1])) == ("f.yaml", (2, 6))
    assert where(out[2]) == (1, 1)  # the root mapping starts at its first key


def test_document_can_be_built_from_plain_mappings() -> None:
    doc = YamlDocument({"a": 1}, {(): Mark(1, 1), ("a",): Mark(1, 4)}, {("a",): Mark(1, 1)}, "m")
    assert doc.locate(("a",), key=True) == Mark(1, 1)
    assert doc.scalar_offset_mark(("a",), 0) == Mark(1, 4)


# -- properties ------------------------------------------------------------------------------


def all_paths(node: Any, prefix: tuple[Any, ...] = ()) -> list[tuple[Any, ...]]:
    paths = [prefix]
    if isinstance(node, dict):
        for key, value in node.items():
            paths += all_paths(value, (*prefix, str(key)))
    elif isinstance(node, list):
        for i, value in enumerate(node):
            paths += all_paths(value, (*prefix, i))
    return paths


# PyYAML's emitter writes NEL / LS / PS raw with allow_unicode=True and then reads them back as
# line breaks (yaml.safe_load itself does not round-trip them): keep them out of the text.
chars = st.characters(exclude_categories=("Cs",), exclude_characters="\x85\u2028\u2029")
# PyYAML (YAML 1.1) writes '1e3' or '0E0' unquoted; the reader takes such a plain scalar as the
# number YAML 1.2 says it is (tested in test_scalar_types_follow_pyyaml_safe_loader): leave out.
YAML_12_FLOAT = re.compile(r"[-+]?(?:\.[0-9]+|[0-9]+(?:\.[0-9]*)?)(?:[eE][-+]?[0-9]+)?")
texts = st.text(chars, max_size=12).filter(lambda t: not YAML_12_FLOAT.fullmatch(t))
json_like = st.recursive(
    st.none() | st.booleans() | st.integers() | st.floats(allow_nan=False) | texts,
    lambda children: st.lists(children, max_size=4)
    | st.dictionaries(texts.map(lambda t: t[:8]), children, max_size=4),
    max_leaves=20,
)


@settings(deadline=None, max_examples=150)
@given(data=json_like, flow=st.sampled_from([None, True, False]), unicode=st.booleans())
def test_safe_dump_round_trips_and_every_path_has_a_mark(
    data: Any, flow: bool | None, unicode: bool
) -> None:
    text = yaml.safe_dump(data, default_flow_style=flow, allow_unicode=unicode)
    doc = read_yaml(text)
    assert doc.data == data
    assert doc.data == yaml.safe_load(text)
    paths = all_paths(doc.data)
    assert set(doc.marks) == set(paths)
    keyed = {p for p in paths if p and isinstance(p[-1], str)}
    assert set(doc.key_marks) == keyed
    lines = text.splitlines()
    for path in paths:
        mark = doc.marks[path]
        assert 1 <= mark.line <= max(len(lines), 1)


@settings(deadline=None, max_examples=60)
@given(data=json_like)
def test_aliased_copies_equal_their_anchor_and_are_located_at_the_alias(data: Any) -> None:
    body = yaml.safe_dump(data, default_flow_style=True, width=10_000).strip()
    if body.endswith("..."):
        body = body[:-3].strip()
    text = f"a: &x {body}\nb: *x\n"
    doc = read_yaml(text)
    assert doc.data["a"] == doc.data["b"] == data
    alias_line = text.splitlines().index("b: *x") + 1  # the body may span lines ("\n" keys)
    for path in all_paths(doc.data["b"], ("b",)):
        assert doc.marks[path] == Mark(alias_line, 4)
    assert set(doc.marks) == set(all_paths(doc.data))
