"""The Python API a new user meets first: one loader, one writer, the controller's call."""

from __future__ import annotations

from pathlib import Path

import pytest

import fuzzyrled
from fuzzyrled.errors import FuzzyError


@pytest.mark.parametrize("suffix", [".yaml", ".fll", ".fis", ".fcl"])
def test_load_reads_every_format_by_extension_and_dump_writes_it(
    tmp_path: Path, suffix: str
) -> None:
    tipper = fuzzyrled.load("tipper")
    path = tmp_path / f"tipper{suffix}"
    fuzzyrled.dump(tipper, path)
    first_line = path.read_text(encoding="utf-8").splitlines()[0]
    assert not (suffix != ".yaml" and first_line.startswith("name:"))  # not YAML by mistake
    again = fuzzyrled.compile(fuzzyrled.load(path))
    # service 3, food 8 -> the same tip whichever file it came through
    expected = fuzzyrled.compile(tipper)(service=3.0, food=8.0)["tip"]
    assert again(service=3.0, food=8.0)["tip"] == pytest.approx(expected, abs=1e-9)


def test_load_takes_a_built_in_name_and_a_path_as_str() -> None:
    assert fuzzyrled.load("rled_avoidance").name == "rled_avoidance"
    assert fuzzyrled.load("rulesets/tipper.yaml").name == "tipper"


def test_load_of_neither_a_file_nor_a_built_in_lists_the_built_ins() -> None:
    message = r"built-ins: rled_avoidance, .*did you mean 'tipper'"
    with pytest.raises(FileNotFoundError, match=message):
        fuzzyrled.load("tiper")


def test_load_of_an_unknown_extension_names_the_valid_ones(tmp_path: Path) -> None:
    path = tmp_path / "tipper.txt"
    path.write_text("x", encoding="utf-8")
    with pytest.raises(FuzzyError, match=r"unknown ruleset file extension '.txt'"):
        fuzzyrled.load(path)


# ------------------------------------------------------------------ calls

import warnings  # noqa: E402

import numpy as np  # noqa: E402

from fuzzyrled.errors import RangeWarning, RulesetError  # noqa: E402

TIPPER = fuzzyrled.compile(fuzzyrled.load("tipper"))
PAPER = fuzzyrled.compile(fuzzyrled.load("rled_avoidance"))


def test_a_call_on_scalars_returns_python_floats_and_on_arrays_arrays() -> None:
    out = PAPER(d=-2.5, e=-2.0)  # FL and BN: rule 1, LS = 0.5
    assert out == {"F": 0.5} and type(out["F"]) is float
    assert float(PAPER({"d": 1, "e": np.float64(-2.0)})["F"]) == PAPER(d=1.0, e=-2.0)["F"]
    batch = PAPER(d=[-2.5, -2.5], e=np.array([-2.0, -2.0]))["F"]
    assert isinstance(batch, np.ndarray) and batch.tolist() == [0.5, 0.5]
    assert PAPER(d=np.array(-2.5), e=-2.0)["F"].shape == (1,)  # a 0-d array is an array


def test_keywords_and_a_mapping_combine_and_unknown_keywords_are_named() -> None:
    assert PAPER({"d": -2.5}, e=-2.0) == PAPER(d=-2.5, e=-2.0)
    with pytest.raises(fuzzyrled.InputError, match=r"unknown input 'ee'.*did you mean 'e'"):
        PAPER(d=0.0, ee=0.0)


def test_clamped_inputs_warn_once_per_call_with_the_count() -> None:
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        PAPER(d=np.array([-9.0, 0.0, 9.0, 3.0]), e=np.array([0.0, 0.0, 0.0, 5.0]))
    assert len(caught) == 1 and caught[0].category is RangeWarning
    assert str(caught[0].message) == (
        "ruleset 'rled_avoidance': 4 input values clamped to the input's range "
        "(d 3 of 4 outside [-2.8, 2.8]; e 1 of 4 outside [-3.1416, 3.1416])"
    )
    assert caught[0].filename == __file__  # points at the caller's line
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        PAPER(d=np.linspace(-2.8, 2.8, 101), e=0.0)  # within range: no warning


def test_outputs_beyond_their_declared_range_warn_with_the_count() -> None:
    from fuzzyrled import dsl

    x = dsl.Antecedent("x", (0, 10))
    x["all"] = dsl.trapezoid(-np.inf, -np.inf, np.inf, np.inf)
    y = dsl.Consequent("y", (0, 1))
    y["same"] = dsl.linear({"x": 1.0})  # y = x: beyond [0, 1] for x > 1
    rule = dsl.Rule(x["all"], y["same"])
    ctl = dsl.ControlSystem("ident", [rule], defuzzifier="weighted_average").compile()
    message = r"^ruleset 'ident': 2 output values beyond .*\(y 2 of 4 outside \[0, 1\]; "
    with pytest.warns(RangeWarning, match=message):
        assert ctl(x=[0.0, 0.5, 2.0, 10.0])["y"].tolist() == [0.0, 0.5, 2.0, 10.0]
    with pytest.warns(RangeWarning, match=r"1 output value beyond"):
        assert ctl(x=3.0) == {"y": 3.0}


# ------------------------------------------------------------------ display

def test_repr_is_one_line_with_names_term_counts_and_rules() -> None:
    assert repr(TIPPER) == (
        "Controller('tipper': inputs service (3 terms), food (2 terms); outputs tip (3 terms); "
        "3 rules)"
    )
    assert repr(TIPPER.ruleset).startswith("Ruleset('tipper': inputs service (3 terms)")


def test_html_is_a_table_of_the_variables_and_png_a_figure() -> None:
    html = TIPPER._repr_html_()
    assert html.count("<tr>") == 1 + 3 + 1 and "reference path" in html
    assert "<td>service</td><td>input</td><td>[0, 10]</td>" in html
    assert PAPER._repr_html_().count("<tr>") == 1 + 3 + 1 and "table path" in PAPER._repr_html_()
    assert TIPPER.ruleset._repr_png_()[:8] == b"\x89PNG\r\n\x1a\n"


def test_plot_and_view_return_figures() -> None:
    from matplotlib.figure import Figure

    assert isinstance(TIPPER.plot(), Figure) and len(TIPPER.plot().axes) == 3
    fig = TIPPER.view(service=3, food=8)
    assert isinstance(fig, Figure)
    assert "18.01" in fig.get_suptitle()  # the crisp tip at service 3, food 8


def test_a_simulation_result_shows_its_metrics_and_workspace() -> None:
    from plant.scenario import load_scenario
    from plant.simulate import simulate

    result = simulate(load_scenario("no_obstacle"), duration=0.5)
    assert repr(result).startswith("SimResult('no_obstacle': timeout after 0.5 s")
    html = result._repr_html_()
    assert "<td>status</td><td>timeout</td>" in html and "data:image/png;base64," in html
    assert result._repr_png_()[:4] == b"\x89PNG"
    assert len(result.plot("time_series").axes) >= 4
    message = r"unknown figure 'energyy'.*did you mean 'energy'"
    with pytest.raises(fuzzyrled.FuzzyError, match=message):
        result.plot("energyy")


def test_dsl_errors_are_ruleset_errors() -> None:
    from fuzzyrled import dsl

    with pytest.raises(RulesetError, match=r"^trapezoid\(0, 1, 2, 1\)"):
        dsl.trapezoid(0, 1, 2, 1)


def test_a_term_name_the_rule_language_cannot_hold_is_a_ruleset_error() -> None:
    from fuzzyrled import dsl

    x = dsl.Antecedent("x", (0, 1))
    with pytest.raises(RulesetError, match=r"^x\['any'\]: term 'any' is not a valid name"):
        x["any"]
