"""fuzzyrled.plots: surfaces against the controller, figures against the ruleset they draw."""

from __future__ import annotations

import math
import subprocess
import sys
from typing import Any

import numpy as np
import pytest
import yaml
from hypothesis import given, settings
from hypothesis import strategies as st
from matplotlib.collections import LineCollection
from matplotlib.figure import Figure

import fuzzyrled
from fuzzyrled import plots
from fuzzyrled.errors import InputError
from fuzzyrled.io.yaml import builtin_path


@pytest.fixture(scope="module")
def paper() -> fuzzyrled.Controller:
    return fuzzyrled.compile(fuzzyrled.load_builtin("rled_avoidance"))


@pytest.fixture(scope="module")
def tipper() -> fuzzyrled.Controller:
    return fuzzyrled.compile(fuzzyrled.load_builtin("tipper"))


def three_inputs() -> fuzzyrled.Controller:
    tri = {
        "lo": {"type": "triangle", "a": 0, "b": 0, "c": 1},
        "hi": {"type": "triangle", "a": 0, "b": 1, "c": 1},
    }
    rs = fuzzyrled.Ruleset.model_validate(
        {
            "name": "three",
            "inputs": {
                "a": {"range": [0, 1], "terms": tri},
                "b": {"range": [0, 1], "terms": tri},
                "c": {"range": [0, 1], "terms": tri},
            },
            "outputs": {
                "y": {
                    "range": [0, 1],
                    "terms": {
                        "off": {"type": "constant", "value": 0},
                        "on": {"type": "constant", "value": 1},
                    },
                }
            },
            "defuzzifier": "weighted_average",
            "rules": {"list": ["if c is lo then y is off", "if c is hi then y is on"]},
        }
    )
    return fuzzyrled.compile(rs)


# ------------------------------------------------------------------------------ surface


def test_surface_grid_spans_the_input_ranges(paper: fuzzyrled.Controller) -> None:
    s = plots.surface(paper, x="d", y="e", output="F", n=5)
    assert s.x.shape == s.y.shape == s.z.shape == (5, 5)
    np.testing.assert_allclose(s.x[0], [-2.8, -1.4, 0.0, 1.4, 2.8])
    np.testing.assert_allclose(s.y[:, 0], np.linspace(-3.1416, 3.1416, 5))
    assert (s.x_units, s.y_units, s.z_units) == ("m", "rad", "F_max")
    assert s.z_range == (-1.0, 1.0)


@settings(max_examples=30, deadline=None)
@given(i=st.integers(0, 40), j=st.integers(0, 40))
def test_surface_values_equal_the_controller_at_sample_points(i: int, j: int) -> None:
    ctl = fuzzyrled.compile(fuzzyrled.load_builtin("tipper"))
    s = plots.surface(ctl, n=41)
    alone = ctl({"service": float(s.x[i, j]), "food": float(s.y[i, j])})["tip"]
    assert s.z[i, j] == pytest.approx(alone, rel=1e-12, abs=1e-12)


def test_surface_with_swapped_axes_is_the_transpose(paper: fuzzyrled.Controller) -> None:
    de = plots.surface(paper, x="d", y="e", n=31)
    ed = plots.surface(paper, x="e", y="d", n=31)
    np.testing.assert_allclose(ed.z, de.z.T, rtol=0, atol=1e-12)


def test_surface_in_blocks_with_progress_gives_the_same_numbers(
    paper: fuzzyrled.Controller,
) -> None:
    done: list[int] = []
    one = plots.surface(paper, n=700)
    blocks = plots.surface(paper, n=700, progress=done.append)
    np.testing.assert_array_equal(blocks.z, one.z)
    assert len(done) > 1 and done[-1] == 700 and done == sorted(done)


def test_surface_holds_unfixed_inputs_at_mid_range_and_fixed_ones_where_told() -> None:
    ctl = three_inputs()
    middle = plots.surface(ctl, x="a", y="b", n=3)
    assert middle.fixed == {"c": 0.5}
    np.testing.assert_allclose(middle.z, 0.5)  # c = 0.5: lo and hi both 0.5
    high = plots.surface(ctl, x="a", y="b", fixed={"c": 0.8}, n=3)
    np.testing.assert_allclose(high.z, 0.8)  # weights 0.2 (off = 0), 0.8 (on = 1)
    assert high.title == "y(a, b) | c = 0.8"


@pytest.mark.parametrize(
    ("kwargs", "message"),
    [
        ({"x": "dd"}, r"unknown input 'dd' \(expected one of d, e; did you mean 'd'\?\)"),
        ({"x": "d", "y": "d"}, "x and y are both 'd'"),
        ({"output": "G"}, "unknown output 'G'"),
        ({"n": 1}, "at least 2 grid points"),
        ({"fixed": {"d": 1.0}}, "'d' is an axis of the surface"),
    ],
)
def test_surface_rejects_bad_arguments(
    paper: fuzzyrled.Controller, kwargs: dict[str, Any], message: str
) -> None:
    with pytest.raises(InputError, match=message):
        plots.surface(paper, **kwargs)


def test_surface_of_a_one_input_ruleset_is_an_error() -> None:
    rs = fuzzyrled.Ruleset.model_validate(
        {
            "name": "one",
            "inputs": {
                "x": {
                    "range": [0, 1],
                    "terms": {"lo": {"type": "triangle", "a": 0, "b": 0, "c": 1}},
                }
            },
            "outputs": {"y": {"range": [0, 1], "terms": {"a": {"type": "constant", "value": 1}}}},
            "defuzzifier": "weighted_average",
            "rules": {"list": ["if x is lo then y is a"]},
        }
    )
    with pytest.raises(InputError, match="needs two inputs; ruleset 'one' has 1"):
        plots.surface(fuzzyrled.compile(rs))


def test_heatmap_and_3d_are_labelled_with_units(paper: fuzzyrled.Controller) -> None:
    s = plots.surface(paper, n=21)
    fig = plots.plot_surface(s)
    heat, bar, three = fig.axes
    assert (heat.get_xlabel(), heat.get_ylabel()) == ("d [m]", "e [rad]")
    assert bar.get_ylabel() == "F [F_max]"
    assert three.get_zlabel() == "F [F_max]"  # type: ignore[attr-defined]
    mesh = heat.collections[0]
    assert mesh.norm.vmin == -1.0 and mesh.norm.vmax == 1.0  # diverging, centred at 0
    assert mesh.get_cmap().name == "RdBu_r"


def test_levels_without_zero_use_a_sequential_map() -> None:
    cmap, norm = plots.level_norm(0.0, 30.0)
    assert cmap.name == "viridis" and (norm.vmin, norm.vmax) == (0.0, 30.0)
    cmap, norm = plots.level_norm(0.0, 1.0, [1.5, np.nan])
    assert norm.vmax == 1.5


# ------------------------------------------------------------------------------ rule table


def cell_texts(ax: Any) -> dict[str, str]:
    return {t.get_gid(): t.get_text() for t in ax.texts if str(t.get_gid()).startswith("cell ")}


def test_rule_table_cell_texts_equal_the_table_in_the_file() -> None:
    raw = yaml.safe_load(builtin_path("rled_avoidance").read_text(encoding="utf-8"))
    cells = raw["rules"]["table"]["cells"]
    ax = plots.plot_rule_table(fuzzyrled.load_builtin("rled_avoidance"))
    texts = cell_texts(ax)
    expected = {
        f"cell {row} {j}": name for row, names in cells.items() for j, name in enumerate(names)
    }
    assert texts == expected
    assert [t.get_text() for t in ax.get_xticklabels()] == ["FL", "L", "CL", "CR", "R", "FR"]
    assert [t.get_text() for t in ax.get_yticklabels()] == ["BN", "SN", "Z", "SP", "BP"]
    assert ax.get_xlabel() == "d [m]" and ax.get_ylabel() == "e [rad]"


def test_rule_table_colours_are_the_output_levels() -> None:
    ax = plots.plot_rule_table(fuzzyrled.load_builtin("rled_avoidance"))
    grid = np.ma.filled(ax.images[0].get_array(), np.nan)
    # row BN: LS, Z, RS, LVB, LVB, LS = level / 4 (the file's constants)
    np.testing.assert_allclose(grid[0], [0.5, 0.0, -0.5, 1.0, 1.0, 0.5])
    # antisymmetric table: mirroring rows and columns flips the sign
    np.testing.assert_allclose(grid[::-1, ::-1], -grid)


def test_rule_table_marks_empty_cells_and_uses_mamdani_centroids(tmp_path: Any) -> None:
    rs = fuzzyrled.Ruleset.model_validate(
        {
            "name": "m",
            "inputs": {
                "a": {
                    "range": [0, 1],
                    "terms": {
                        "lo": {"type": "triangle", "a": 0, "b": 0, "c": 1},
                        "hi": {"type": "triangle", "a": 0, "b": 1, "c": 1},
                    },
                },
                "b": {
                    "range": [0, 1],
                    "terms": {
                        "lo": {"type": "triangle", "a": 0, "b": 0, "c": 1},
                        "hi": {"type": "triangle", "a": 0, "b": 1, "c": 1},
                    },
                },
            },
            "outputs": {
                "y": {
                    "range": [0, 10],
                    "terms": {
                        "small": {"type": "triangle", "a": 0, "b": 2, "c": 4},
                        "edge": {"type": "trapezoid", "a": 7, "b": 10, "c": ".inf", "d": ".inf"},
                    },
                }
            },
            "rules": {
                "table": {
                    "rows": "a",
                    "columns": "b",
                    "output": "y",
                    "cells": {"lo": ["small", None], "hi": ["~", "edge"]},
                }
            },
        }
    )
    levels = plots.output_levels(rs.outputs["y"])
    assert levels["small"] == pytest.approx(2.0)  # symmetric triangle: its peak
    # ramp 7..10: centroid 7 + 2/3 * 3, up to the midpoint rule on 2000 samples
    assert levels["edge"] == pytest.approx(9.0, abs=1e-4)
    ax = plots.plot_rule_table(rs)
    assert cell_texts(ax) == {
        "cell lo 0": "small",
        "cell lo 1": "~",
        "cell hi 0": "~",
        "cell hi 1": "edge",
    }
    grid = ax.images[0].get_array()
    assert grid.mask.tolist() == [[False, True], [True, False]]


def test_rule_table_of_a_rule_list_is_an_error() -> None:
    with pytest.raises(InputError, match="ruleset 'tipper' has no rule table"):
        plots.plot_rule_table(fuzzyrled.load_builtin("tipper"))


# ------------------------------------------------------------------------------ variables


def annotations(ax: Any) -> list[str]:
    return [t.get_text() for t in ax.texts]


def test_variable_plot_labels_every_term_at_its_peak() -> None:
    rs = fuzzyrled.load_builtin("rled_avoidance")
    ax = plots.plot_variable(rs.inputs["e"], "e")
    assert annotations(ax) == ["BN", "SN", "Z", "SP", "BP"]
    where = {t.get_text(): t.xy for t in ax.texts}  # type: ignore[attr-defined]
    assert where["Z"][0] == pytest.approx(0.0, abs=0.01) and where["Z"][1] == pytest.approx(1.0)
    assert where["SN"][0] == pytest.approx(-0.02, abs=0.01)
    # the BN shoulder's plateau inside the range is [-3.1416, -1]: label in its middle
    assert where["BN"][0] == pytest.approx((-3.1416 - 1.0) / 2, abs=0.01)
    assert ax.get_xlabel() == "e [rad]"
    lo, hi = ax.get_xlim()
    assert lo < -3.1416 and hi > 3.1416  # the shaded range is visible inside the axes


def test_sugeno_constants_are_drawn_as_stems_at_their_values() -> None:
    rs = fuzzyrled.load_builtin("rled_avoidance")
    ax = plots.plot_variable(rs.outputs["F"], "F")
    stems = [c for c in ax.collections if isinstance(c, LineCollection)]
    xs = sorted(float(seg[0][0]) for c in stems for seg in c.get_segments())
    assert xs == pytest.approx([-1.0, -0.75, -0.5, -0.25, 0.0, 0.25, 0.5, 0.75, 1.0])
    tops = {float(seg[1][1]) for c in stems for seg in c.get_segments()}
    assert tops == {1.0}


def test_linear_terms_are_listed_as_formulas_one_row_each() -> None:
    rs = fuzzyrled.load_builtin("sugeno_linear")
    ax = plots.plot_variable(rs.outputs["y"], "y")
    assert [t.get_text() for t in ax.get_yticklabels()] == ["left", "flat", "right", "brake"]
    (right,) = ax.child_axes
    formulas = [t.get_text() for t in right.get_yticklabels()]
    assert formulas == ["y = x + 0.5·v − 2", "y = 0.2·x", "y = x − 0.5·v + 2", "y = 0"]


def test_plot_variables_draws_one_panel_per_variable_and_rejects_unknown_names() -> None:
    rs = fuzzyrled.load_builtin("tipper")
    fig = plots.plot_variables(rs, ["tip", "food"])
    assert [ax.get_xlabel() for ax in fig.axes] == ["tip [%]", "food [score]"]
    with pytest.raises(InputError, match="did you mean 'tip'"):
        plots.plot_variables(rs, ["tpi"])


# ------------------------------------------------------------------------------ rule viewer


def test_aggregate_of_a_mamdani_output_is_the_max_of_the_clipped_terms(
    tipper: fuzzyrled.Controller,
) -> None:
    agg = tipper.aggregate({"service": 3.0, "food": 8.0})["tip"]
    # hand-derived strengths: poor = exp(-9/4.5), good = exp(-4/4.5), delicious(8) = 0.5
    w = np.array([math.exp(-2.0), math.exp(-4.0 / 4.5), 0.5])
    np.testing.assert_allclose(agg.degree[0], w, rtol=1e-12)
    x = (np.arange(200) + 0.5) * 30 / 200
    tri = [np.clip(np.minimum((x - a) / 5, (a + 10 - x) / 5), 0, 1) for a in (0, 10, 20)]
    implied = np.stack([np.minimum(wi, t) for wi, t in zip(w, tri, strict=True)])
    np.testing.assert_allclose(agg.implied[0], implied, atol=1e-12)
    mu = implied.max(axis=0)
    np.testing.assert_allclose(agg.mu[0], mu, atol=1e-12)
    assert agg.value[0] == pytest.approx(float((x * mu).sum() / mu.sum()), rel=1e-12)
    assert agg.value[0] == tipper({"service": 3.0, "food": 8.0})["tip"]


def test_aggregate_of_a_sugeno_output_has_levels_and_degrees(
    paper: fuzzyrled.Controller,
) -> None:
    agg = paper.aggregate({"d": 0.2, "e": -0.5})["F"]
    fired = np.flatnonzero(agg.degree[0] > 0)
    assert (agg.rule[fired] + 1).tolist() == [4, 10]  # BN & CR, SN & CR (rows of 6)
    # e = -0.5: BN = (-0.02 + 0.5) / 0.98, SN = (-0.5 + 1) / 0.98; d = 0.2: CR = 1
    np.testing.assert_allclose(agg.degree[0, fired], [0.48 / 0.98, 0.5 / 0.98], rtol=1e-12)
    np.testing.assert_allclose(agg.level[0, fired], [1.0, 1.0])
    assert agg.x.size == 0 and agg.mu.shape == (1, 0)
    assert agg.value.tolist() == [1.0]


def row_labels(fig: Figure) -> list[str]:
    return [ax.get_ylabel() for ax in fig.axes if ax.get_ylabel().startswith("rule ")]


def test_rule_viewer_has_one_row_per_fired_rule(paper: fuzzyrled.Controller) -> None:
    fig = plots.plot_rules(paper, {"d": 0.2, "e": -0.5})
    assert row_labels(fig) == ["rule 4", "rule 10"]
    assert len(fig.axes) == 3 * 3  # (2 rules + aggregate) x (d, e, F)
    texts = [t.get_text() for ax in fig.axes for t in ax.texts]
    assert "CR: 1.00" in texts and "BN: 0.49" in texts and "SN: 0.51" in texts
    assert "F = 1" in texts
    assert fig.get_suptitle() == "rled_avoidance at d = 0.2 m, e = -0.5 rad: F = 1 F_max"


def test_rule_viewer_draws_only_the_strongest_rules_when_told(
    tipper: fuzzyrled.Controller,
) -> None:
    fig = plots.plot_rules(tipper, {"service": 3.0, "food": 8.0}, max_rules=2)
    # strengths 0.135, 0.411, 0.5: the two strongest are rules 2 and 3, kept in rule order
    assert row_labels(fig) == ["rule 2", "rule 3"]
    assert "(1 more fired rules not shown)" in fig.get_suptitle()


def test_rule_viewer_leaves_panels_of_inputs_a_rule_does_not_use_empty(
    tipper: fuzzyrled.Controller,
) -> None:
    fig = plots.plot_rules(tipper, {"service": 3.0, "food": 8.0})
    grid = np.array(fig.axes).reshape(4, 3)
    rule2_food = grid[1, 1]  # "if service is good then tip is average"
    assert not rule2_food.lines and not rule2_food.collections


def test_rule_viewer_shows_not_and_hedges_as_the_engine_applies_them() -> None:
    rs = fuzzyrled.Ruleset.model_validate(
        {
            "name": "hedged",
            "inputs": {
                "x": {
                    "range": [0, 1],
                    "terms": {"hi": {"type": "triangle", "a": 0, "b": 1, "c": 1}},
                }
            },
            "outputs": {
                "y": {
                    "range": [0, 1],
                    "terms": {
                        "on": {"type": "constant", "value": 1},
                        "off": {"type": "constant", "value": 0},
                    },
                }
            },
            "defuzzifier": "weighted_average",
            "rules": {"list": ["if x is very hi then y is on", "if not (x is hi) then y is off"]},
        }
    )
    fig = plots.plot_rules(fuzzyrled.compile(rs), {"x": 0.6})
    texts = [t.get_text() for ax in fig.axes for t in ax.texts]
    assert "very hi: 0.36" in texts  # 0.6 ** 2
    assert "not hi: 0.40" in texts  # 1 - 0.6


def test_rule_viewer_needs_one_value_per_input(paper: fuzzyrled.Controller) -> None:
    with pytest.raises(InputError, match="expected one value"):
        plots.plot_rules(paper, {"d": [0.1, 0.2], "e": 0.0})


def test_importing_plots_does_not_import_matplotlib() -> None:
    code = "import sys, fuzzyrled.plots; print('matplotlib' in sys.modules)"
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "False"
