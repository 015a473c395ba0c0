"""Comment-preserving YAML edits: the text reads back as the edited data; nothing else moved."""

import copy
import difflib
import math
from pathlib import Path

from hypothesis import given, settings
from hypothesis import strategies as st

from fuzzyrled.io.yaml import loads
from fuzzyrled.io.yamlreader import read_yaml
from fuzzyrled.studio.yamledit import apply_edits, scalar_text, spans

ROOT = Path(__file__).resolve().parents[1]
PAPER = (ROOT / "tests" / "data" / "rled_avoidance_v1.yaml").read_text(encoding="utf-8")
DATA = read_yaml(PAPER).data

# every finite breakpoint of the paper's input terms: (variable, term, parameter)
BREAKPOINTS = [
    (v, t, p)
    for v in ("d", "e")
    for t, term in DATA["inputs"][v]["terms"].items()
    for p, value in term.items()
    if p != "type" and math.isfinite(value)
]
OUT_TERMS = list(DATA["outputs"]["F"]["terms"])


def changed_lines(old: str, new: str) -> list[int]:
    matcher = difflib.SequenceMatcher(None, old.splitlines(), new.splitlines(), autojunk=False)
    ops = matcher.get_opcodes()
    return [i for tag, i1, i2, _, _ in ops if tag != "equal" for i in range(i1, i2)]


def line_of(path: tuple) -> int:
    return PAPER.count("\n", 0, spans(PAPER).values[path].start)


@settings(max_examples=60, deadline=None)
@given(
    edits=st.lists(
        st.tuples(
            st.sampled_from(BREAKPOINTS),
            st.floats(-3, 3, allow_nan=False).map(lambda v: round(v, 3)),
        ),
        max_size=6,
    ),
    cells=st.lists(
        st.tuples(
            st.sampled_from(["BN", "SN", "Z", "SP", "BP"]),
            st.integers(0, 5),
            st.sampled_from(OUT_TERMS),
        ),
        max_size=4,
    ),
)
def test_scalar_edits_change_only_the_lines_of_the_edited_values(edits, cells):
    new = copy.deepcopy(DATA)
    touched = set()
    for (v, t, p), value in edits:
        new["inputs"][v]["terms"][t][p] = value
        touched.add(line_of(("inputs", v, "terms", t, p)))
    for row, j, term in cells:
        new["rules"]["table"]["cells"][row][j] = term
        touched.add(line_of(("rules", "table", "cells", row, j)))
    edit = apply_edits(PAPER, DATA, new)
    assert edit.preserved
    assert read_yaml(edit.text).data == new
    assert set(changed_lines(PAPER, edit.text)) <= touched
    for line in changed_lines(PAPER, edit.text):  # each changed line keeps its comment
        old_line = PAPER.splitlines()[line]
        new_line = edit.text.splitlines()[line]
        assert old_line.partition("#")[2] == new_line.partition("#")[2]


@settings(max_examples=40, deadline=None)
@given(
    order=st.permutations(list(DATA["inputs"]["d"]["terms"])),
    drop=st.sets(st.sampled_from(list(DATA["inputs"]["d"]["terms"])), max_size=3),
    added=st.lists(st.sampled_from(["N1", "N2", "N3"]), unique=True, max_size=2),
)
def test_structural_edits_keep_every_other_entry_and_its_comment(order, drop, added):
    new = copy.deepcopy(DATA)
    old_terms = DATA["inputs"]["d"]["terms"]
    terms = {name: old_terms[name] for name in order if name not in drop}
    for name in added:
        terms[name] = {"type": "triangle", "a": 0.0, "b": 0.5, "c": 1.0}
    if not terms:
        terms["N0"] = {"type": "triangle", "a": 0.0, "b": 0.5, "c": 1.0}
    new["inputs"]["d"]["terms"] = terms
    edit = apply_edits(PAPER, DATA, new)
    assert read_yaml(edit.text).data == new
    kept = [line for line in PAPER.splitlines() if "# " in line and "terms" not in line]
    for name in terms:
        if name in old_terms:  # the entry's own line, comment included, is still there
            original = next(
                line
                for line in PAPER.splitlines()
                if line.strip().startswith(f"{name}:")
                and "type: t" in line
                and line.startswith("      ")
                and line in PAPER.split("  e:")[0]
            )
            assert original in edit.text.splitlines()
    survived = [line for line in kept if line in edit.text.splitlines()]
    lost = set(kept) - set(survived)
    assert all(any(f"{name}:" in line for name in drop) for line in lost)


def test_an_edit_inside_an_alias_rewrites_the_whole_document():
    text = "base: &b {a: 1, b: 2}  # shared\nother: *b\n"
    old = read_yaml(text).data
    new = copy.deepcopy(old)
    new["other"]["a"] = 5
    edit = apply_edits(text, old, new)
    assert not edit.preserved
    assert read_yaml(edit.text).data == new


def test_unchanged_data_gives_the_same_bytes():
    assert apply_edits(PAPER, DATA, copy.deepcopy(DATA)).text == PAPER


def test_a_multi_line_description_replaced_by_one_line_keeps_the_next_key():
    new = copy.deepcopy(DATA)
    new["description"] = "two\nlines"
    edit = apply_edits(PAPER, DATA, new)
    assert loads(edit.text).description == "two\nlines"
    assert changed_lines(PAPER, edit.text) == [20, 21, 22, 23]


def test_scalars_are_written_as_the_reader_reads_them_back():
    values = [0.35, -0.0, 1e-7, 2.0, 1e20, math.inf, -math.inf, "LB", "a, b", "yes", None, True]
    for value in values:
        flow = f"k: [{scalar_text(value, flow=True)}]\n"
        block = f"k: {scalar_text(value, flow=False)}\n"
        assert read_yaml(flow).data["k"] == [value]
        assert read_yaml(block).data["k"] == value
