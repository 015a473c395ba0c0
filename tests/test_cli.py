"""The ruleset commands, run in-process: exit codes, messages, outputs."""

from __future__ import annotations

import csv
import json
from pathlib import Path

import numpy as np
import pytest
from typer.testing import CliRunner

import fuzzyrled
from cli.main import app

RUNNER = CliRunner()


def paper_path() -> str:
    from fuzzyrled.io.yaml import builtin_path

    return str(builtin_path("rled_avoidance"))


def test_validate_every_builtin_ruleset_exits_0_with_a_summary() -> None:
    from fuzzyrled.io.yaml import builtin_names, builtin_path

    paths = [str(builtin_path(n)) for n in builtin_names()]
    result = RUNNER.invoke(app, ["validate", *paths])
    assert result.exit_code == 0, result.output
    assert result.stdout.count(": ok, ") == len(paths)
    assert "ruleset 'rled_avoidance': inputs (d: 6 terms, e: 5 terms)" in result.stdout
    assert "30 rules, weighted_average" in result.stdout


def test_validate_reports_all_files_and_exits_1_if_any_is_bad(tmp_path: Path) -> None:
    bad = tmp_path / "bad.yaml"
    bad.write_text("name: x\n", encoding="utf-8")
    result = RUNNER.invoke(app, ["validate", paper_path(), str(bad)])
    assert result.exit_code == 1
    assert ": ok, " in result.stdout
    assert f"{bad}:" in result.stderr and "inputs" in result.stderr


def test_validate_missing_file_is_a_clear_error() -> None:
    result = RUNNER.invoke(app, ["validate", "no/such/file.yaml"])
    assert result.exit_code == 1
    assert "no/such/file.yaml" in result.stderr
    assert "Traceback" not in result.output


def test_show_prints_the_rule_table_as_a_grid() -> None:
    result = RUNNER.invoke(app, ["show", "rled_avoidance"])
    assert result.exit_code == 0, result.output
    lines = result.stdout.splitlines()
    grid = [line for line in lines if "|" in line]
    header = grid[0]
    assert header.strip().startswith("e \\ d")
    assert [c.strip() for c in header.split("|")[1:]] == ["FL", "L", "CL", "CR", "R", "FR"]
    bn = next(line for line in grid if line.strip().startswith("BN "))
    assert [c.strip() for c in bn.split("|")] == ["BN", "LS", "Z", "RS", "LVB", "LVB", "LS"]
    assert "input d [m] in [-2.8, 2.8]" in result.stdout


def test_show_lists_sentences_of_a_list_ruleset() -> None:
    result = RUNNER.invoke(app, ["show", "tipper"])
    assert result.exit_code == 0
    assert "1. if service is poor or food is rancid then tip is cheap" in result.stdout


def test_eval_one_point() -> None:
    result = RUNNER.invoke(app, ["eval", paper_path(), "--at", "d=-2.5,e=-2.0"])
    assert result.exit_code == 0, result.output
    assert result.stdout.strip() == "F = 0.5"


def test_eval_explain_json_lists_fired_rules() -> None:
    result = RUNNER.invoke(
        app, ["eval", "rled_avoidance", "--at", "d=-0.7,e=-0.01", "--explain", "--json"]
    )
    assert result.exit_code == 0, result.output
    data = json.loads(result.stdout)
    assert data["outputs"]["F"] == pytest.approx(-0.625)
    assert [f["strength"] for f in data["fired"]] == pytest.approx([0.25] * 4)
    assert {f["text"].split()[-1] for f in data["fired"]} == {"RVS", "RB", "RS", "RVB"}


def test_eval_csv_batch_keeps_rows_and_appends_outputs(tmp_path: Path) -> None:
    src = tmp_path / "in.csv"
    rng = np.random.default_rng(0)
    d, e = rng.uniform(-2.8, 2.8, 25), rng.uniform(-3, 3, 25)
    src.write_text(
        "e,d\n" + "".join(f"{float(a)!r},{float(b)!r}\n" for a, b in zip(e, d, strict=True))
    )
    out = tmp_path / "out.csv"
    result = RUNNER.invoke(app, ["eval", "rled_avoidance", "--csv", str(src), "--out", str(out)])
    assert result.exit_code == 0, result.output
    rows = list(csv.DictReader(out.open()))
    assert list(rows[0]) == ["d", "e", "F"]
    expected = fuzzyrled.compile(fuzzyrled.load_builtin("rled_avoidance"))({"d": d, "e": e})["F"]
    np.testing.assert_array_equal([float(r["F"]) for r in rows], expected)
    np.testing.assert_array_equal([float(r["d"]) for r in rows], d)


def test_eval_csv_error_names_file_and_line(tmp_path: Path) -> None:
    src = tmp_path / "in.csv"
    src.write_text("d,e\n0.1,0.2\n0.3,abc\n")
    result = RUNNER.invoke(app, ["eval", "rled_avoidance", "--csv", str(src)])
    assert result.exit_code == 1
    assert f"{src}:3: column 'e': expected a number, got 'abc'" in result.stderr


def test_eval_unknown_input_is_exit_1_with_suggestion() -> None:
    result = RUNNER.invoke(app, ["eval", "rled_avoidance", "--at", "d=0.1,ee=0.2"])
    assert result.exit_code == 1
    assert "did you mean 'e'" in result.stderr


@pytest.mark.parametrize("at", ["d0.1", "d=abc", "d=nan"])
def test_eval_malformed_point_is_a_usage_error(at: str) -> None:
    result = RUNNER.invoke(app, ["eval", "rled_avoidance", "--at", at])
    assert result.exit_code == 2
    assert "--at" in result.stderr


def test_eval_needs_exactly_one_source() -> None:
    assert RUNNER.invoke(app, ["eval", "rled_avoidance"]).exit_code == 2


def test_no_arguments_prints_help() -> None:
    result = RUNNER.invoke(app, [])
    assert "validate" in result.output


def test_validate_alias_bomb_fails_fast_with_a_message(tmp_path: Path) -> None:
    lines = ['a0: &a0 ["x", "x", "x", "x", "x", "x", "x", "x", "x", "x"]']
    for i in range(1, 10):
        lines.append(f"a{i}: &a{i} [" + ", ".join([f"*a{i - 1}"] * 10) + "]")
    bomb = tmp_path / "bomb.yaml"
    bomb.write_text("\n".join(lines) + "\n")
    result = RUNNER.invoke(app, ["validate", str(bomb)])
    assert result.exit_code == 1
    assert f"{bomb}:" in result.stderr and "alias" in result.stderr


def test_validate_huge_file_is_refused_before_reading(tmp_path: Path) -> None:
    big = tmp_path / "big.yaml"
    with big.open("wb") as fh:
        fh.truncate(100 * 1024 * 1024)  # sparse: 100 MB without writing them
    result = RUNNER.invoke(app, ["validate", str(big)])
    assert result.exit_code == 1
    assert f"{big}" in result.stderr and "Traceback" not in result.output


def test_validate_deep_nesting_is_a_clear_error(tmp_path: Path) -> None:
    deep = tmp_path / "deep.yaml"
    deep.write_text("name: x\ninputs: " + "[" * 5000 + "]" * 5000 + "\n")
    result = RUNNER.invoke(app, ["validate", str(deep)])
    assert result.exit_code == 1
    assert f"{deep}:" in result.stderr and "Traceback" not in result.output
