"""One regression test per hostile input of issue 14 (ruleset and format side) fixed."""

from __future__ import annotations

import json
import os
import re
import warnings
from pathlib import Path

import numpy as np
import pytest
import yaml
from typer.testing import CliRunner

import fuzzyrled
from cli.main import app
from fuzzyrled.errors import InputError, NonFiniteWarning, RulesetError
from fuzzyrled.io import formats
from fuzzyrled.io.located import Limits
from fuzzyrled.io.reading import check_text_size

RUNNER = CliRunner()


def tipper(fmt: str) -> str:
    return formats.dumps(fuzzyrled.load_builtin("tipper"), fmt)


def only_issue(exc: pytest.ExceptionInfo[RulesetError]) -> str:
    assert len(exc.value.issues) == 1, str(exc.value)
    return str(exc.value.issues[0])


# ------------------------------------------------------------------ bounded reads and counts


@pytest.mark.parametrize("ext", ["fll", "fis", "fcl", "yaml"])
def test_a_fifo_is_refused_by_name_without_blocking(tmp_path: Path, ext: str) -> None:
    fifo = tmp_path / f"r.{ext}"
    os.mkfifo(fifo)
    with pytest.raises(RulesetError, match=r"r\.\w+: cannot read the file: it is a FIFO"):
        formats.load(fifo)


@pytest.mark.parametrize("ext", ["fll", "yaml"])
def test_a_symlink_to_dev_zero_is_refused_unread(tmp_path: Path, ext: str) -> None:
    link = tmp_path / f"zero.{ext}"
    link.symlink_to("/dev/zero")
    with pytest.raises(RulesetError, match="it is a character device, not a regular file"):
        formats.load(link)


def test_the_size_bound_holds_for_text_in_every_format() -> None:
    with pytest.raises(RulesetError, match="more than the limit of 100 bytes"):
        check_text_size(tipper("fis"), "t.fis", Limits(max_bytes=100))
    big = "#" * 10_000_001
    for fmt in ("fll", "fis", "fcl"):
        with pytest.raises(RulesetError, match="Limits.max_bytes"):
            formats.loads(big, fmt, f"big.{fmt}")


@pytest.mark.parametrize(
    ("count", "message"),
    [
        ("999999999", "NumMFs: expected a whole number of at most 1,000,000, got 999,999,999"),
        ("3000000", "NumMFs: expected a whole number of at most 1,000,000, got 3,000,000"),
        ("abc", "NumMFs: expected a whole number, got 'abc'"),
        ("3.5", "NumMFs: expected a whole number, got '3.5'"),
        ("9", r"NumMFs=9 but \[Input1\] has 3 MF lines; no MF4, MF5, MF6"),
    ],
)
def test_a_fis_mf_count_is_checked_before_it_is_used(count: str, message: str) -> None:
    text = tipper("fis").replace("NumMFs=3", f"NumMFs={count}", 1)
    with pytest.raises(RulesetError) as exc:
        formats.loads(text, "fis", "t.fis")
    assert re.search(r"^t\.fis:19:1: " + message, only_issue(exc))


@pytest.mark.parametrize(
    ("old", "new", "message"),
    [
        ("resolution: 200", "resolution: abc", r"t\.fis:13:1: % fuzzyrled resolution: expected"),
        ("default: 0", "default: abc", r"t\.fis:\d+:1: % fuzzyrled default: expected a number"),
        ("[Rules]\n", "[Rules]\n" + "9" * 400 + " 1, 1 (1) : 1\n", r"expected MF indices"),
    ],
)
def test_fis_comment_values_and_rule_indices_are_located(old: str, new: str, message: str) -> None:
    with pytest.raises(RulesetError) as exc:
        formats.loads(tipper("fis").replace(old, new), "fis", "t.fis")
    assert re.search(message, only_issue(exc))


def test_a_mistyped_fis_membership_function_is_one_error_without_knock_ons() -> None:
    text = tipper("fis").replace("'gaussmf'", "'gausmf'", 1)  # rules read the MF after it
    with pytest.raises(RulesetError) as exc:
        formats.loads(text, "fis", "t.fis")
    assert "unknown membership function 'gausmf'" in only_issue(exc)
    assert "did you mean 'gaussmf'?" in only_issue(exc)


@pytest.mark.parametrize(
    ("old", "new", "message"),
    [
        ("resolution: 200 *)", "resolution: abc *)", r"t\.fcl:3:1: \(\* fuzzyrled resolution"),
        ("resolution: 200 *)", "resolution: 200", r"t\.fcl:3:1: a comment '\(\*' without"),
    ],
)
def test_fcl_comments_are_located(old: str, new: str, message: str) -> None:
    with pytest.raises(RulesetError) as exc:
        formats.loads(tipper("fcl").replace(old, new), "fcl", "t.fcl")
    assert re.search(message, only_issue(exc))


def test_an_fll_resolution_of_5000_digits_is_a_message() -> None:
    text = tipper("fll").replace("Centroid 200", "Centroid " + "9" * 5000)
    with pytest.raises(RulesetError) as exc:
        formats.loads(text, "fll", "t.fll")
    assert "defuzzifier resolution: expected a whole number of at most 1,000,000, got a " in (
        only_issue(exc)
    )


@pytest.mark.parametrize("ext", ["fll", "fis", "fcl"])
def test_a_non_utf8_foreign_file_names_file_line_column_and_byte(tmp_path: Path, ext: str) -> None:
    path = tmp_path / f"t.{ext}"
    path.write_bytes(tipper(ext).replace("tipper", "tipp\xe9r", 1).encode("cp1252"))
    with pytest.raises(RulesetError, match=r"t\.\w+:\d+:\d+: invalid UTF-8 byte 0xe9"):
        formats.load(path)


def test_compiling_many_terms_uses_bounded_tables() -> None:
    from fuzzyrled.compiler import table_ineligibility
    from fuzzyrled.piecewise import MAX_CELLS, PiecewiseLinearTable
    from fuzzyrled.terms import Triangle

    terms = [Triangle(a=i - 1, b=i, c=i + 1) for i in range(1000)]
    assert PiecewiseLinearTable.from_terms(terms[:100]) is not None
    assert 3 * 1000 * 1000 > MAX_CELLS and PiecewiseLinearTable.from_terms(terms) is None
    data = fuzzyrled.load_builtin("rled_avoidance").to_data()
    many = {f"t{i}": {"type": "triangle", "a": -1, "b": 0, "c": 1} for i in range(1000)}
    data["inputs"]["d"]["terms"] = many
    data["rules"] = {"list": ["if d is t999 and e is Z then F is Z"]}
    reason = table_ineligibility(fuzzyrled.Ruleset.model_validate(data))
    assert reason == "input 'd' has too many terms for a table (1,000)"


# ------------------------------------------------------------------ YAML numbers and messages


def test_1e_minus_3_is_a_number_in_a_ruleset_term() -> None:
    text = tipper("yaml").replace("sigma: 1.5", "sigma: 15e-1", 1)
    assert fuzzyrled.loads(text).inputs["service"].terms["poor"].sigma == 1.5  # type: ignore[union-attr]


def test_a_400_digit_integer_in_a_term_is_a_located_message() -> None:
    text = tipper("yaml").replace("sigma: 1.5", "sigma: " + "9" * 400, 1)
    with pytest.raises(RulesetError) as exc:
        fuzzyrled.loads(text, "t.yaml")
    assert "t.yaml:11:16: inputs.service.terms.poor.sigma: expected a number within" in (
        only_issue(exc)
    )


def test_a_tab_in_yaml_says_tab_and_where() -> None:
    with pytest.raises(RulesetError) as exc:
        fuzzyrled.loads("name: x\ninputs:\n\td: 1\n", "t.yaml")
    assert only_issue(exc).startswith("t.yaml:3:1: a tab character here: YAML indents with spaces")


def test_a_weighted_defuzzifier_over_mamdani_terms_is_one_error() -> None:
    data = fuzzyrled.load_builtin("tipper").to_data()
    data["defuzzifier"] = "weighted_average"
    with pytest.raises(RulesetError) as exc:
        fuzzyrled.loads(yaml.safe_dump(data, sort_keys=False))
    message = only_issue(exc)
    assert "got cheap (triangle), average (triangle), generous (triangle)" in message


# ------------------------------------------------------------------ non-finite numbers


def test_a_nan_threshold_and_an_infinite_default_are_refused() -> None:
    data = fuzzyrled.load_builtin("tipper").to_data()
    data["operators"]["activation"] = {"type": "threshold", "threshold": float("nan")}
    data["outputs"]["tip"]["default"] = float("inf")
    with pytest.raises(RulesetError) as exc:
        fuzzyrled.loads(yaml.safe_dump(data, sort_keys=False))
    text = str(exc.value)
    assert "operators.activation.threshold: expected a finite number, got nan" in text
    assert "outputs.tip.default: expected a finite number (or .nan for no value), got inf" in text


@pytest.mark.parametrize("bound", [1.7e308, 8e307])  # the width overflows; the plot's ticks do
def test_a_range_too_wide_to_sample_is_refused_at_validation(bound: float) -> None:
    data = fuzzyrled.load_builtin("tipper").to_data()
    data["outputs"]["tip"]["range"] = [-bound, bound]
    with pytest.raises(RulesetError, match=r"outputs.tip.range: expected bounds within ±1e\+300"):
        fuzzyrled.loads(yaml.safe_dump(data, sort_keys=False))


def test_a_formula_level_that_divides_by_zero_gives_nan_and_a_warning_not_the_default() -> None:
    data = fuzzyrled.load_builtin("rled_avoidance").to_data()
    for name in data["outputs"]["F"]["terms"]:
        data["outputs"]["F"]["terms"][name] = {"type": "function", "formula": "d/0"}
    ctl = fuzzyrled.compile(fuzzyrled.Ruleset.model_validate(data))
    with pytest.warns(NonFiniteWarning) as caught:
        out = ctl({"d": 0.5, "e": 0.1})
    assert np.isnan(out["F"]).all()  # was 0.0, the no-fire default
    messages = [str(w.message) for w in caught]
    assert any("formula 'd/0' gives inf at d=0.5, e=0.1" in m for m in messages)
    assert any("output 'F' is nan at 1 of 1 points where rules fired" in m for m in messages)


@pytest.mark.parametrize("formula", ["x*2", "sqrt(-1-x*x)"])
def test_an_input_membership_outside_0_1_is_a_warning_naming_term_and_input(formula: str) -> None:
    data = fuzzyrled.load_builtin("tipper").to_data()
    data["inputs"]["service"]["terms"]["poor"] = {"type": "function", "formula": formula}
    ctl = fuzzyrled.compile(fuzzyrled.Ruleset.model_validate(data))
    with pytest.warns(
        NonFiniteWarning,
        match=r"term 'poor' of input 'service': formula .* at "
        r"service = 1\.0 \(1 of 1 points",
    ):
        ctl({"service": 1.0, "food": 5.0})


def test_an_output_membership_outside_0_1_warns_at_compile_with_its_path() -> None:
    data = fuzzyrled.load_builtin("tipper").to_data()
    data["outputs"]["tip"]["terms"]["cheap"] = {"type": "function", "formula": "x/0"}
    with pytest.warns(NonFiniteWarning, match=r"outputs.tip.terms.cheap: formula 'x/0' gives inf"):
        fuzzyrled.compile(fuzzyrled.Ruleset.model_validate(data))


def test_eval_json_writes_nan_as_null_with_a_warning(tmp_path: Path) -> None:
    data = fuzzyrled.load_builtin("rled_avoidance").to_data()
    for name in data["outputs"]["F"]["terms"]:
        data["outputs"]["F"]["terms"][name] = {"type": "function", "formula": "d/0"}
    path = tmp_path / "r.yaml"
    fuzzyrled.dump(fuzzyrled.Ruleset.model_validate(data), path)
    result = RUNNER.invoke(app, ["eval", str(path), "--at", "d=0.5,e=0.1", "--json"])
    assert result.exit_code == 0, result.output
    assert json.loads(result.stdout)["outputs"]["F"] is None
    assert "1 non-finite number (NaN or infinite) written as null" in result.stderr
    # d = 0.5 (CR, R), e = 0.1 (SP, BP): the first term of the fired rules' outputs is LB
    assert "warning: term 'LB' of output 'F': formula 'd/0' gives inf" in result.stderr


# ------------------------------------------------------------------ CLI and scenarios


def test_at_refuses_an_input_given_twice() -> None:
    result = RUNNER.invoke(app, ["eval", "tipper", "--at", "service=1,service=2,food=1"])
    assert result.exit_code == 2
    assert "--at: service given twice (1 and 2)" in result.stderr


def test_eval_csv_with_a_windows_1252_byte_is_located(tmp_path: Path) -> None:
    path = tmp_path / "p.csv"
    path.write_bytes(b"service,food\n1,2\n3\xe9,4\n")
    result = RUNNER.invoke(app, ["eval", "tipper", "--csv", str(path)])
    assert result.exit_code == 1
    assert "p.csv:3: expected UTF-8 text, got the byte 0xe9" in result.stderr


@pytest.mark.parametrize("ext", ["fis", "fll", "fcl"])
def test_new_writes_the_format_of_the_extension(tmp_path: Path, ext: str) -> None:
    path = tmp_path / f"n.{ext}"
    result = RUNNER.invoke(app, ["new", str(path), "--inputs", "d:3", "--outputs", "F:3"])
    assert result.exit_code == 0, result.output
    first = {"fis": "[System]", "fll": "Engine: n", "fcl": "FUNCTION_BLOCK n"}[ext]
    assert path.read_text(encoding="utf-8").splitlines()[0] == first  # not the YAML starter
    assert len(formats.load(path).inputs["d"].terms) == 3


def test_new_refuses_an_extension_no_format_has(tmp_path: Path) -> None:
    result = RUNNER.invoke(app, ["new", str(tmp_path / "n.txt"), "--inputs", "d:3",
                                 "--outputs", "F:3"])  # fmt: skip
    assert result.exit_code == 1
    assert "unknown ruleset file extension '.txt'" in result.stderr
    assert not (tmp_path / "n.txt").exists()


def test_a_fis_export_refusal_names_the_target_file(tmp_path: Path) -> None:
    data = fuzzyrled.load_builtin("tipper").to_data()
    data["operators"]["activation"] = "first"
    source = tmp_path / "a.yaml"
    fuzzyrled.dump(fuzzyrled.Ruleset.model_validate(data), source)
    target = tmp_path / "a.fis"
    result = RUNNER.invoke(app, ["convert", str(source), str(target)])
    assert result.exit_code == 1
    assert f"{target}: operators.activation: FIS cannot express an activation method" in (
        result.stderr
    )


def test_a_scenario_ruleset_outside_its_folder_is_refused(tmp_path: Path) -> None:
    from plant.scenario import load_scenario

    scenario = tmp_path / "s.yaml"
    scenario.write_text("name: s\nplanner: {ruleset: ../../etc/passwd}\n", encoding="utf-8")
    with pytest.raises(RulesetError) as exc:
        load_scenario(scenario)
    assert re.search(r"s\.yaml:2:20: planner\.ruleset: '\.\./\.\./etc/passwd' is outside the "
                     r"scenario's folder", only_issue(exc))  # fmt: skip


def test_a_scenario_reads_a_foreign_ruleset_in_its_folder_by_extension(tmp_path: Path) -> None:
    from plant.scenario import load_scenario

    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        formats.dump(fuzzyrled.load_builtin("rled_avoidance"), tmp_path / "r.fll")
    scenario = tmp_path / "s.yaml"
    scenario.write_text("name: s\nplanner: {ruleset: r.fll}\n", encoding="utf-8")
    planner = load_scenario(scenario).build_planner()
    assert planner.controllers[0].n_rules == 30


def test_an_input_error_is_still_an_error() -> None:
    ctl = fuzzyrled.compile(fuzzyrled.load_builtin("tipper"))
    with pytest.raises(InputError):
        ctl({"service": float("nan"), "food": 1.0})


def test_a_number_like_string_is_quoted_when_written_so_it_reads_back_as_text() -> None:
    data = fuzzyrled.load_builtin("tipper").to_data()
    data["description"] = "1e3"
    rs = fuzzyrled.Ruleset.model_validate(data)
    text = fuzzyrled.dumps(rs)
    assert "description: '1e3'" in text
    assert fuzzyrled.loads(text) == rs


def test_an_integral_output_too_big_to_sample_is_refused_at_validation() -> None:
    data = fuzzyrled.load_builtin("tipper").to_data()
    data["defuzzifier"] = {"type": "centroid", "resolution": 1_000_000}
    many = {f"t{i}": {"type": "triangle", "a": 0, "b": 1, "c": 2} for i in range(30)}
    data["outputs"]["tip"]["terms"].update(many)
    with pytest.raises(RulesetError) as exc:
        fuzzyrled.loads(yaml.safe_dump(data, sort_keys=False), "t.yaml")
    assert re.search(
        r"^t\.yaml:\d+:15: defuzzifier\.resolution: output 'tip' has 33 terms sampled at "
        r"1,000,000 points: 33,000,000 samples, more than 20,000,000",
        only_issue(exc),
    )
