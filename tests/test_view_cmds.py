"""The view and editing commands, run in-process: files written, exit codes, messages."""

from __future__ import annotations

import json
import shlex
import sys
from pathlib import Path

import jsonschema
import numpy as np
import pytest
import yaml
from PIL import Image
from typer.testing import CliRunner

import fuzzyrled
from cli.main import app
from fuzzyrled.io.yaml import builtin_names, builtin_path, loads

RUNNER = CliRunner()
DATA = Path(__file__).parent / "data"
PNG_MAGIC = b"\x89PNG\r\n\x1a\n"


def png(path: Path) -> tuple[int, int]:
    """Check ``path`` is a PNG that is not blank; return its (width, height) in pixels."""
    assert path.read_bytes()[:8] == PNG_MAGIC
    with Image.open(path) as image:
        gray = np.asarray(image.convert("L"), dtype=float)
        size = image.size
    assert gray.std() > 10.0, f"{path} looks blank"
    return size


# ------------------------------------------------------------------------------ plot


def test_plot_writes_one_png_with_a_panel_per_variable(tmp_path: Path) -> None:
    result = RUNNER.invoke(app, ["plot", "rled_avoidance", "--out", str(tmp_path), "--dpi", "40"])
    assert result.exit_code == 0, result.output
    path = tmp_path / "rled_avoidance_variables.png"
    assert result.stdout.strip() == str(path)
    # 6.4 in wide, 0.4 in + 2.3 in per panel (3 variables) high, at 40 dots per inch
    assert png(path) == (256, 292)


def test_plot_each_writes_one_png_per_variable_and_dpi_scales_them(tmp_path: Path) -> None:
    result = RUNNER.invoke(
        app, ["plot", "tipper", "--each", "--out", str(tmp_path / "a"), "--dpi", "30"]
    )
    assert result.exit_code == 0, result.output
    names = sorted(p.name for p in (tmp_path / "a").iterdir())
    assert names == ["tipper_food.png", "tipper_service.png", "tipper_tip.png"]
    small = png(tmp_path / "a" / "tipper_tip.png")
    RUNNER.invoke(
        app,
        ["plot", "tipper", "--var", "tip", "--each", "--out", str(tmp_path / "b"), "--dpi", "60"],
    )
    assert png(tmp_path / "b" / "tipper_tip.png") == (2 * small[0], 2 * small[1])


def test_plot_unknown_variable_exits_1_with_a_suggestion(tmp_path: Path) -> None:
    result = RUNNER.invoke(app, ["plot", "tipper", "--var", "tpi", "--out", str(tmp_path)])
    assert result.exit_code == 1
    assert "unknown variable 'tpi'" in result.stderr and "did you mean 'tip'" in result.stderr
    assert "Traceback" not in result.output


# ------------------------------------------------------------------------------ surface


def test_surface_writes_one_png_with_heatmap_and_3d(tmp_path: Path) -> None:
    out = tmp_path / "s.png"
    result = RUNNER.invoke(
        app,
        [
            "surface",
            "rled_avoidance",
            "--x",
            "d",
            "--y",
            "e",
            "--output",
            "F",
            "--n",
            "31",
            "--out",
            str(out),
            "--dpi",
            "40",
        ],
    )
    assert result.exit_code == 0, result.output
    assert png(out) == (440, 176)  # 11 in x 4.4 in


def test_surface_default_name_and_fixed_input(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    rs = tmp_path / "three.yaml"
    rs.write_text(
        """\
name: three
inputs:
  a: {range: [0, 1], terms: {lo: {type: triangle, a: 0, b: 0, c: 1}}}
  b: {range: [0, 1], terms: {lo: {type: triangle, a: 0, b: 0, c: 1}}}
  c: {range: [0, 1], terms: {lo: {type: triangle, a: 0, b: 0, c: 1}}}
outputs:
  y: {range: [0, 1], terms: {high: {type: constant, value: 1}}}
defuzzifier: weighted_average
rules: {list: [if c is lo then y is high]}
""",
        encoding="utf-8",
    )
    monkeypatch.chdir(tmp_path)
    result = RUNNER.invoke(app, ["surface", str(rs), "--fix", "c=0.25", "--n", "5", "--dpi", "30"])
    assert result.exit_code == 0, result.output
    assert png(tmp_path / "three_surface_y.png")


def test_surface_progress_bar_only_on_a_terminal_and_for_big_grids(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    import cli.view_cmds

    monkeypatch.setattr(cli.view_cmds, "PROGRESS_POINTS", 400)  # a 20 x 20 grid is "big"

    def run(n: int) -> str:
        out = tmp_path / f"{n}.png"
        result = RUNNER.invoke(
            app, ["surface", "rled_avoidance", "--n", str(n), "--dpi", "20", "--out", str(out),
                  "--force"]
        )
        assert result.exit_code == 0, result.output
        return result.stdout.replace(str(out), "").strip()

    assert run(21) == ""  # piped: quiet
    monkeypatch.setattr(cli.view_cmds, "stdout_is_terminal", lambda: True)
    assert "surface" in run(21)  # the bar's label
    assert run(19) == ""  # a small grid needs no bar


@pytest.mark.parametrize(
    ("args", "code", "message"),
    [
        (["--fix", "d=1"], 1, "'d' is an axis of the surface"),
        (["--fix", "d"], 2, "--fix: expected name=value pairs"),
        (["--x", "q"], 1, "unknown input 'q'"),
        (["--n", "1"], 2, "--n"),
    ],
)
def test_surface_mistakes_exit_with_a_message(
    tmp_path: Path, args: list[str], code: int, message: str
) -> None:
    result = RUNNER.invoke(
        app, ["surface", "rled_avoidance", "--out", str(tmp_path / "s.png"), *args]
    )
    assert result.exit_code == code
    assert message in result.stderr
    assert not (tmp_path / "s.png").exists()


# ------------------------------------------------------------------------------ show / eval


def test_show_plot_writes_the_rule_table(tmp_path: Path) -> None:
    out = tmp_path / "t.png"
    result = RUNNER.invoke(
        app, ["show", "rled_avoidance", "--plot", "--out", str(out), "--dpi", "40"]
    )
    assert result.exit_code == 0, result.output
    assert result.stdout.strip() == str(out)
    assert png(out) == (328, 184)  # 0.9 in per column + 2.8 in, 0.6 in per row + 1.6 in


def test_show_plot_of_a_rule_list_exits_1() -> None:
    result = RUNNER.invoke(app, ["show", "tipper", "--plot"])
    assert result.exit_code == 1
    assert "has no rule table" in result.stderr


def test_eval_plot_writes_the_rule_viewer_and_keeps_json_on_stdout(tmp_path: Path) -> None:
    out = tmp_path / "v.png"
    result = RUNNER.invoke(
        app,
        [
            "eval",
            "tipper",
            "--at",
            "service=3,food=8",
            "--plot",
            "--json",
            "--out",
            str(out),
            "--dpi",
            "40",
        ],
    )
    assert result.exit_code == 0, result.output
    data = json.loads(result.stdout)
    assert data["outputs"]["tip"] == pytest.approx(18.0051357, rel=1e-6)
    assert f"wrote {out}" in result.stderr
    width, height = png(out)
    assert width > height > 100


def test_eval_plot_needs_a_single_point() -> None:
    result = RUNNER.invoke(app, ["eval", "tipper", "--csv", "x.csv", "--plot"])
    assert result.exit_code == 2
    assert "--plot draws one point" in result.stderr


# ------------------------------------------------------------------------------ schema


@pytest.fixture(scope="module")
def validator() -> jsonschema.Draft7Validator:
    result = RUNNER.invoke(app, ["schema"])
    assert result.exit_code == 0, result.output
    schema = json.loads(result.stdout)
    jsonschema.Draft7Validator.check_schema(schema)
    return jsonschema.Draft7Validator(schema)


def messages(validator: jsonschema.Draft7Validator, data: object) -> list[str]:
    return [e.message for e in validator.iter_errors(data)]


@pytest.mark.parametrize("name", builtin_names())
def test_schema_accepts_every_builtin_ruleset(
    validator: jsonschema.Draft7Validator, name: str
) -> None:
    data = yaml.safe_load(builtin_path(name).read_text(encoding="utf-8"))
    assert messages(validator, data) == []


@pytest.mark.parametrize(
    "file", ["unknown_field.yaml", "unknown_term_type.yaml", "unknown_tnorm.yaml"]
)
def test_schema_rejects_structurally_broken_rulesets(
    validator: jsonschema.Draft7Validator, file: str
) -> None:
    data = yaml.safe_load((DATA / "broken" / file).read_text(encoding="utf-8"))
    assert messages(validator, data)


def paper_data() -> dict[str, object]:
    data: dict[str, object] = yaml.safe_load(
        builtin_path("rled_avoidance").read_text(encoding="utf-8")
    )
    return data


@pytest.mark.parametrize(
    ("path", "value"),
    [
        (("inputs", "d", "terms", "FL", "type"), None),  # a term without its type
        (("inputs", "d", "terms", "FL", "a"), "minus infinity"),
        (("defuzzifier",), "weighted_avg"),
        (("outputs", "F", "terms", "LS", "value"), "0.5"),
        (("rules", "table", "cells", "BN"), "LS"),
    ],
)
def test_schema_rejects_a_broken_field(
    validator: jsonschema.Draft7Validator, path: tuple[str, ...], value: object
) -> None:
    data = paper_data()
    node: dict[str, object] = data
    for key in path[:-1]:
        node = node[key]  # type: ignore[assignment]
    if value is None:
        del node[path[-1]]
    else:
        node[path[-1]] = value
    assert messages(validator, data)


def test_schema_rejects_a_variable_name_the_rules_cannot_spell(
    validator: jsonschema.Draft7Validator,
) -> None:
    data = paper_data()
    data["inputs"]["1d"] = data["inputs"].pop("d")  # type: ignore[index, attr-defined]
    assert any("1d" in m for m in messages(validator, data))


def test_schema_and_model_both_accept_spelled_out_infinities(
    validator: jsonschema.Draft7Validator,
) -> None:
    text = builtin_path("rled_avoidance").read_text(encoding="utf-8")
    spelled = text.replace("a: -.inf, b: -.inf", 'a: "-inf", b: "-Infinity"')
    spelled = spelled.replace("c: .inf, d: .inf", 'c: "+inf", d: ".inf"')
    assert spelled.count('"-inf"') == 2 and spelled.count('"+inf"') == 2
    assert messages(validator, yaml.safe_load(spelled)) == []
    assert loads(spelled) == fuzzyrled.load_builtin("rled_avoidance")
    bad = yaml.safe_load(spelled.replace('"+inf"', '"+infinite"', 1))
    assert messages(validator, bad)


def test_schema_describes_fields_for_editors(validator: jsonschema.Draft7Validator) -> None:
    schema = validator.schema
    assert schema["$schema"] == "http://json-schema.org/draft-07/schema#"
    defs = schema["definitions"]
    assert "YAML key and" in defs["Operators"]["properties"]["and"]["description"]
    assert defs["InputVariable"]["properties"]["range"]["description"].startswith("[low, high]")
    assert "Examples" not in json.dumps(schema)  # docstring summaries only


def test_schema_out_writes_a_file(tmp_path: Path) -> None:
    out = tmp_path / "ruleset.schema.json"
    result = RUNNER.invoke(app, ["schema", "--out", str(out)])
    assert result.exit_code == 0, result.output
    assert json.loads(out.read_text(encoding="utf-8"))["title"] == "fuzzyrled ruleset"


def test_schema_of_scenarios_accepts_the_builtin_scenarios() -> None:
    scenario = pytest.importorskip("plant.scenario")
    result = RUNNER.invoke(app, ["schema", "--scenario"])
    assert result.exit_code == 0, result.output
    schema = json.loads(result.stdout)
    jsonschema.Draft7Validator.check_schema(schema)
    check = jsonschema.Draft7Validator(schema)
    for name in scenario.builtin_scenarios():
        data = yaml.safe_load(scenario.scenario_path(name).read_text(encoding="utf-8"))
        assert [e.message for e in check.iter_errors(data)] == [], name
    assert [e.message for e in check.iter_errors({"name": "x", "speed": 1})]


def test_json_schema_of_any_model_is_draft_07_described_from_its_docstring() -> None:
    from typing import Literal

    from pydantic import BaseModel

    from fuzzyrled.schema import DRAFT_07, json_schema

    class Inner(BaseModel):
        """A part.

        Attributes
        ----------
        type : str
            Which part.
        """

        type: Literal["inner"] = "inner"

    class Outer(BaseModel):
        """A whole, with a pair.

        Attributes
        ----------
        pair : tuple of float
            Two numbers [m].
        """

        pair: tuple[float, float]
        inner: Inner

    schema = json_schema(Outer, title="outer")
    jsonschema.Draft7Validator.check_schema(schema)
    assert (schema["$schema"], schema["title"]) == (DRAFT_07, "outer")
    assert schema["description"] == "A whole, with a pair."
    pair = schema["properties"]["pair"]
    assert pair["description"] == "Two numbers [m]."
    assert len(pair["items"]) == 2 and pair["additionalItems"] is False  # not prefixItems
    assert schema["properties"]["inner"]["$ref"] == "#/definitions/Inner"
    assert schema["definitions"]["Inner"]["required"] == ["type"]  # discriminated: required
    check = jsonschema.Draft7Validator(schema)
    assert not list(check.iter_errors({"pair": [1, 2], "inner": {"type": "inner"}}))
    assert list(check.iter_errors({"pair": [1, 2, 3], "inner": {}}))


# ------------------------------------------------------------------------------ new


def test_new_writes_a_commented_starter_that_validates(tmp_path: Path) -> None:
    file = tmp_path / "planner.yaml"
    result = RUNNER.invoke(
        app, ["new", str(file), "--inputs", "d:6,e:5", "--outputs", "F:9", "--range", "d=-2.8:2.8"]
    )
    assert result.exit_code == 0, result.output
    assert "0 rules" in result.stdout
    text = file.read_text(encoding="utf-8")
    assert text.count("#") > 10  # commented
    rs = fuzzyrled.load(file)
    assert rs.name == "planner" and rs.defuzzifier.type == "weighted_average"
    assert rs.inputs["d"].range == (-2.8, 2.8) and rs.inputs["e"].range == (-1.0, 1.0)
    table = rs.rules.table
    assert table is not None and (table.rows, table.columns, table.output) == ("d", "e", "F")
    assert all(cell is None for cells in table.cells.values() for cell in cells)
    assert [len(c) for c in table.cells.values()] == [5] * 6
    values = [t.value for t in rs.outputs["F"].terms.values()]  # type: ignore[union-attr]
    np.testing.assert_allclose(values, np.linspace(-1, 1, 9))
    validate = RUNNER.invoke(app, ["validate", str(file)])
    assert validate.exit_code == 0, validate.output


@pytest.mark.parametrize("count", [2, 3, 6, 9])
def test_new_terms_are_evenly_spaced_and_sum_to_one_over_the_range(
    tmp_path: Path, count: int
) -> None:
    file = tmp_path / "x.yaml"
    result = RUNNER.invoke(
        app,
        ["new", str(file), "--inputs", f"x:{count},y:2", "--outputs", "z:3", "--range", "x=0:4"],
    )
    assert result.exit_code == 0, result.output
    var = fuzzyrled.load(file).inputs["x"]
    x = np.random.default_rng(0).uniform(0, 4, 500)
    total = sum(term.membership(x) for term in var.terms.values())
    np.testing.assert_allclose(total, 1.0, atol=1e-12)  # a fuzzy partition
    peaks = [term.membership(np.linspace(0, 4, count)) for term in var.terms.values()]
    np.testing.assert_allclose(np.array(peaks), np.eye(count), atol=1e-12)


def test_new_mamdani_with_three_variables_uses_a_rule_list(tmp_path: Path) -> None:
    file = tmp_path / "m.yaml"
    result = RUNNER.invoke(
        app, ["new", str(file), "--inputs", "a:3,b:3,c:2", "--outputs", "y:5", "--mamdani"]
    )
    assert result.exit_code == 0, result.output
    rs = fuzzyrled.load(file)
    assert rs.defuzzifier.type == "centroid" and rs.rules.table is None
    assert rs.outputs["y"].term_names == ("NB", "NS", "Z", "PS", "PB")
    out = fuzzyrled.compile(rs)({"a": 0.0, "b": 0.0, "c": 0.0})["y"]
    assert out == 0.0  # no rule yet: the default


def test_new_refuses_to_overwrite_unless_forced(tmp_path: Path) -> None:
    file = tmp_path / "x.yaml"
    file.write_text("keep me\n", encoding="utf-8")
    args = ["new", str(file), "--inputs", "d:3,e:3", "--outputs", "F:3"]
    result = RUNNER.invoke(app, args)
    assert result.exit_code == 1 and "already exists" in result.stderr
    assert file.read_text(encoding="utf-8") == "keep me\n"
    assert RUNNER.invoke(app, [*args, "--force"]).exit_code == 0
    assert fuzzyrled.load(file).name == "x"


@pytest.mark.parametrize(
    ("inputs", "extra", "message"),
    [
        ("d6", [], "expected name:count pairs"),
        ("d:1", [], "expected 2 to 25 terms"),
        ("if:3", [], "'if' is not a valid name"),
        ("d:3,d:4", [], "'d' is given twice"),
        ("d:3", ["--range", "d=2:1"], "finite low < high"),
        ("d:3", ["--range", "q=0:1"], "unknown variable 'q'"),
        ("F:3", [], "'F' is both an input and an output"),
    ],
)
def test_new_bad_options_are_usage_errors(
    tmp_path: Path, inputs: str, extra: list[str], message: str
) -> None:
    file = tmp_path / "x.yaml"
    result = RUNNER.invoke(app, ["new", str(file), "--inputs", inputs, "--outputs", "F:3", *extra])
    assert result.exit_code == 2
    assert message in result.stderr
    assert not file.exists()


# ------------------------------------------------------------------------------ edit

EDITOR = """\
import pathlib
import sys

state = pathlib.Path(sys.argv[1])
original = pathlib.Path(sys.argv[2])
actions = sys.argv[3].split(",")
target = pathlib.Path(sys.argv[4])
calls = len(list(state.glob("call-*"))) + 1
# what the original file held while the editor ran
(state / f"call-{calls}").write_bytes(original.read_bytes())
(state / f"target-{calls}").write_text(str(target))
text = target.read_bytes().decode("utf-8")
action = actions[calls - 1]
if action == "break":
    text = text.replace("then tip is cheap", "then tip is cheapo")
elif action == "fix":
    text = text.replace("cheapo", "cheap").replace("name: tipper", "name: tipper   # edited")
elif action == "crlf":
    text = text.replace("\\n", "\\r\\n") + "# appended\\r\\n"
elif action == "fail":
    sys.exit(3)
target.write_bytes(text.encode("utf-8"))
"""


@pytest.fixture()
def workspace(tmp_path: Path) -> tuple[Path, Path]:
    """A copy of the tipper ruleset (it has comments) and a state directory for the editor."""
    file = tmp_path / "tip.yaml"
    file.write_bytes(builtin_path("tipper").read_bytes())
    state = tmp_path / "state"
    state.mkdir()
    (tmp_path / "editor.py").write_text(EDITOR, encoding="utf-8")
    return file, state


def editor(file: Path, state: Path, *actions: str) -> str:
    script = file.parent / "editor.py"
    return shlex.join([sys.executable, str(script), str(state), str(file), ",".join(actions)])


def test_edit_reopens_on_error_and_saves_the_fixed_text_with_its_comments(
    workspace: tuple[Path, Path],
) -> None:
    file, state = workspace
    before = file.read_bytes()
    env = {"VISUAL": "", "EDITOR": editor(file, state, "break", "fix")}
    result = RUNNER.invoke(app, ["edit", str(file)], input="y\n", env=env)
    assert result.exit_code == 0, result.output
    # the errors named the user's file (not the temporary copy), with line and column
    line = before[: before.index(b"then tip is cheap")].count(b"\n") + 1
    assert f"{file}:{line}:" in result.stderr and "cheapo" in result.stderr
    assert "Re-open the editor?" in result.output
    assert "saved" in result.stdout
    # the original stayed untouched (and valid) while the editor ran, both times
    assert (state / "call-1").read_bytes() == before
    assert (state / "call-2").read_bytes() == before
    # the editor worked on a copy with the same suffix, elsewhere
    copy = Path((state / "target-1").read_text())
    assert copy.suffix == ".yaml" and copy != file and not copy.exists()  # cleaned up
    expected = before.replace(b"name: tipper", b"name: tipper   # edited")
    assert file.read_bytes() == expected  # the user's exact text, comments kept
    assert b"# A classic Mamdani controller" in file.read_bytes()
    fuzzyrled.load(file)


def test_edit_answer_no_keeps_the_original_and_the_edited_copy(
    workspace: tuple[Path, Path],
) -> None:
    file, state = workspace
    before = file.read_bytes()
    env = {"VISUAL": "", "EDITOR": editor(file, state, "break")}
    result = RUNNER.invoke(app, ["edit", str(file)], input="n\n", env=env)
    assert result.exit_code == 1
    assert file.read_bytes() == before
    assert "not saved" in result.stderr
    copy = Path((state / "target-1").read_text())
    assert b"cheapo" in copy.read_bytes() and str(copy) in result.stderr


def test_edit_without_an_answer_aborts_and_keeps_the_original(
    workspace: tuple[Path, Path],
) -> None:
    file, state = workspace
    before = file.read_bytes()
    env = {"VISUAL": "", "EDITOR": editor(file, state, "break")}
    result = RUNNER.invoke(app, ["edit", str(file)], input="", env=env)
    assert result.exit_code == 1
    assert file.read_bytes() == before
    assert "Traceback" not in result.output


def test_edit_without_changes_says_so(workspace: tuple[Path, Path]) -> None:
    file, state = workspace
    before = file.read_bytes()
    env = {"VISUAL": editor(file, state, "keep"), "EDITOR": "no-such-editor-anywhere"}
    result = RUNNER.invoke(app, ["edit", str(file)], env=env)
    assert result.exit_code == 0, result.output  # $VISUAL wins over $EDITOR
    assert "no changes" in result.stdout
    assert file.read_bytes() == before


def test_edit_keeps_the_bytes_the_editor_wrote_and_the_file_mode(
    workspace: tuple[Path, Path],
) -> None:
    file, state = workspace
    file.chmod(0o640)
    result = RUNNER.invoke(
        app, ["edit", str(file)], env={"VISUAL": "", "EDITOR": editor(file, state, "crlf")}
    )
    assert result.exit_code == 0, result.output
    data = file.read_bytes()
    assert data.endswith(b"# appended\r\n") and b"\r\n" in data and b"\n\n" not in data
    assert file.stat().st_mode & 0o777 == 0o640


def test_edit_through_a_symlink_replaces_the_target(workspace: tuple[Path, Path]) -> None:
    file, state = workspace
    link = file.parent / "link.yaml"
    link.symlink_to(file)
    env = {"VISUAL": "", "EDITOR": editor(link, state, "break", "fix")}
    result = RUNNER.invoke(app, ["edit", str(link)], input="y\n", env=env)
    assert result.exit_code == 0, result.output
    assert link.is_symlink()
    assert b"# edited" in file.read_bytes()


def test_edit_when_the_editor_fails_leaves_the_file(workspace: tuple[Path, Path]) -> None:
    file, state = workspace
    before = file.read_bytes()
    result = RUNNER.invoke(
        app, ["edit", str(file)], env={"VISUAL": "", "EDITOR": editor(file, state, "fail")}
    )
    assert result.exit_code == 1
    assert "exited with status 3" in result.stderr
    assert file.read_bytes() == before


def test_edit_with_a_missing_editor_is_a_clear_error(workspace: tuple[Path, Path]) -> None:
    file, _ = workspace
    result = RUNNER.invoke(
        app, ["edit", str(file)], env={"VISUAL": "", "EDITOR": "no-such-editor-anywhere --wait"}
    )
    assert result.exit_code == 1
    assert "editor 'no-such-editor-anywhere' (from $EDITOR) not found" in result.stderr


def test_edit_of_a_missing_file_points_to_new(tmp_path: Path) -> None:
    result = RUNNER.invoke(app, ["edit", str(tmp_path / "none.yaml")])
    assert result.exit_code == 1
    assert "no such file" in result.stderr and "fuzzyrled new" in result.stderr
