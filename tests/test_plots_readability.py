"""Figures a reader can read: first-order Sugeno consequents drawn, panels that do not shrink,
3-D ticks that do not crowd, no ``-0`` anywhere."""

from __future__ import annotations

import re
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.image import imread

import fuzzyrled
from fuzzyrled import plots
from fuzzyrled.plots.rule_table import consequent_text
from fuzzyrled.plots.style import format_number
from fuzzyrled.terms import Constant, Linear

TRI = {"type": "triangle"}


def first_order_table() -> fuzzyrled.Ruleset:
    """Two inputs, a 2 x 3 rule table of linear and constant consequents."""
    return fuzzyrled.Ruleset.model_validate(
        {
            "name": "lin_table",
            "inputs": {
                "x": {
                    "range": [-5, 5],
                    "terms": {
                        "N": {**TRI, "a": -10, "b": -5, "c": 0},
                        "Z": {**TRI, "a": -5, "b": 0, "c": 5},
                        "P": {**TRI, "a": 0, "b": 5, "c": 10},
                    },
                },
                "v": {
                    "range": [-1, 1],
                    "terms": {
                        "S": {**TRI, "a": -2, "b": -1, "c": 1},
                        "F": {**TRI, "a": -1, "b": 1, "c": 2},
                    },
                },
            },
            "outputs": {
                "y": {
                    "range": [-10, 10],
                    "terms": {
                        "up": {
                            "type": "linear",
                            "coefficients": {"x": 1.0, "v": 0.5},
                            "constant": -2.0,
                        },
                        "flat": {"type": "linear", "coefficients": {"x": 0.2}},
                        "down": {
                            "type": "linear",
                            "coefficients": {"x": -1.0, "v": -0.5},
                            "constant": 2.0,
                        },
                        "zero": {"type": "constant", "value": -0.0},
                    },
                }
            },
            "defuzzifier": "weighted_average",
            "rules": {
                "table": {
                    "rows": "v",
                    "columns": "x",
                    "output": "y",
                    "cells": {"S": ["up", "flat", "down"], "F": ["zero", "flat", None]},
                }
            },
        }
    )


def save(fig: Any, path: Path) -> np.ndarray:
    fig.savefig(path, dpi=80)
    assert path.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    pixels = imread(path)
    assert pixels[..., :3].std() > 0.05, "image looks blank"
    return pixels


@pytest.mark.parametrize(
    ("term", "text"),
    [
        (Linear(coefficients={"x": 1.0, "v": 0.5}, constant=-2.0), "= x + 0.5·v − 2"),
        (Linear(coefficients={"x": -1.0, "v": -0.5}, constant=2.0), "= −x − 0.5·v + 2"),
        (Linear(coefficients={"x": 0.2}), "= 0.2·x"),
        (Linear(coefficients={"d": 0.0}, constant=0.0), "= 0"),
        (Linear(coefficients={}, constant=-3.0), "= −3"),
        (Constant(value=-0.0), "= 0"),
        (Constant(value=-0.25), "= -0.25"),
    ],
)
def test_consequent_text_reads_as_the_formula_is_written(term: Any, text: str) -> None:
    assert consequent_text(term) == text


def test_format_number_never_writes_minus_zero() -> None:
    assert [format_number(v) for v in (-0.0, 0.0, -1e-17, 1e-17)] == ["0", "0", "-1e-17", "1e-17"]
    assert format_number(-1e-17, ".2f") == "0.00" and format_number(-0.004, ".2f") == "0.00"
    assert format_number(-0.5, ".2f") == "-0.50"


def test_first_order_rule_table_writes_each_cell_formula_and_has_no_colour_bar(
    tmp_path: Path,
) -> None:
    ax = plots.plot_rule_table(first_order_table())
    texts = {t.get_gid(): t.get_text() for t in ax.texts}
    assert texts["cell S 0"] == "up" and texts["formula S 0"] == "y = x + 0.5·v − 2"
    assert texts["formula S 2"] == "y = −x − 0.5·v + 2"
    assert texts["formula F 0"] == "y = 0"  # value -0.0 in the file
    assert texts["cell F 2"] == "~" and "formula F 2" not in texts
    fig = ax.figure
    assert fig.axes == [ax], "no colour bar: levels of linear terms are not numbers"
    assert "first-order Sugeno" in ax.get_title()
    save(fig, tmp_path / "table.png")


def test_mamdani_table_colour_bar_reads_zero_not_minus_zero() -> None:
    # a term symmetric about 0: its centroid on the sampled universe is 0 up to rounding, -0.0
    terms = {
        "N": {**TRI, "a": -2, "b": -1, "c": 0},
        "Z": {**TRI, "a": -1, "b": 0, "c": 1},
        "P": {**TRI, "a": 0, "b": 1, "c": 2},
    }
    rs = fuzzyrled.Ruleset.model_validate(
        {
            "name": "m",
            "inputs": {
                "a": {"range": [-1, 1], "terms": terms},
                "b": {"range": [-1, 1], "terms": terms},
            },
            "outputs": {"y": {"range": [-1, 1], "terms": terms}},
            "rules": {
                "table": {
                    "rows": "a",
                    "columns": "b",
                    "output": "y",
                    "cells": {"N": ["N", "Z", "P"], "Z": ["Z", "Z", "Z"], "P": ["P", "Z", "N"]},
                }
            },
        }
    )
    levels = plots.output_levels(rs.outputs["y"])
    assert levels["Z"] == 0.0 and str(levels["Z"]) == "0.0"
    ax = plots.plot_rule_table(rs)
    bar = ax.figure.axes[1]
    labels = [t.get_text() for t in bar.get_yticklabels()]
    assert "Z (0)" in labels and not any(re.search(r"\(-0\)", text) for text in labels)


def test_first_order_output_panel_shows_each_consequent_over_the_inputs_ranges(
    tmp_path: Path,
) -> None:
    rs = fuzzyrled.load_builtin("sugeno_linear")  # x in [-5, 5], v in [-1, 1]
    fig = plots.plot_variables(rs)
    out = fig.axes[2]
    assert [t.get_text() for t in out.get_yticklabels()] == ["left", "flat", "right", "brake"]
    bars = [seg for c in out.collections for seg in getattr(c, "get_segments", list)()]
    spans = sorted((round(s[0][0], 9), round(s[1][0], 9)) for s in bars if s[0][1] == s[1][1])
    # left = x + 0.5 v - 2: [-5 - 0.5 - 2, 5 + 0.5 - 2]; flat = 0.2 x: [-1, 1];
    # right = x - 0.5 v + 2: [-5 - 0.5 + 2, 5 + 0.5 + 2]
    assert spans == [(-7.5, 3.5), (-3.5, 7.5), (-1.0, 1.0)]
    dots = sorted(tuple(np.ravel(line.get_data())) for line in out.get_lines())
    assert dots == [(-2.0, 0.0), (0.0, 1.0), (0.0, 3.0), (2.0, 2.0)]  # (value, row) at mid-range
    assert out.get_ylabel() == "output consequent"
    assert not [t for t in out.texts if t.get_text() == "brake"], "no singleton stem panel"
    save(fig, tmp_path / "variables.png")


def test_rule_viewer_panels_keep_their_height_when_one_rule_fires(tmp_path: Path) -> None:
    ctl = fuzzyrled.compile(first_order_table())
    fig = plots.plot_rules(ctl, {"x": -5.0, "v": -1.0})  # only S and N fire: rule 1
    assert [ax.get_ylabel() for ax in fig.axes if ax.get_ylabel().startswith("rule")] == ["rule 1"]
    FigureCanvasAgg(fig).draw()
    heights = [
        ax.get_position().height * fig.get_figheight()
        for ax in fig.axes
        if ax.get_visible() and ax.axison
    ]
    assert min(heights) >= 0.6  # [in]: 48 px at 80 dpi, where 25 px squashed the text
    save(fig, tmp_path / "rules.png")
    many = plots.plot_rules(
        fuzzyrled.compile(fuzzyrled.load_builtin("tipper")), {"service": 3.0, "food": 8.0}
    )
    assert many.get_figheight() > fig.get_figheight()  # more rules: the figure grows


def test_3d_surface_ticks_are_few_and_do_not_overlap(tmp_path: Path) -> None:
    s = plots.surface(fuzzyrled.compile(fuzzyrled.load_builtin("rled_avoidance")), n=41)
    fig = plots.plot_surface(s)
    canvas = FigureCanvasAgg(fig)
    save(fig, tmp_path / "surface.png")
    renderer = canvas.get_renderer()
    three = fig.axes[2]
    for axis in (three.xaxis, three.yaxis, three.zaxis):  # type: ignore[attr-defined]
        lo, hi = sorted(axis.get_view_interval())
        at = axis.get_majorticklocs()
        labels = [t for t, v in zip(axis.get_ticklabels(), at, strict=True) if lo <= v <= hi]
        assert 3 <= len(labels) <= 6
        boxes = [t.get_window_extent(renderer) for t in labels]
        for i, a in enumerate(boxes):
            for b in boxes[i + 1 :]:
                assert not a.overlaps(b), [t.get_text() for t in labels]
    heat = fig.axes[0]
    contour_labels = [t.get_text() for t in heat.texts]
    assert "0" in contour_labels and not any(t in ("-0", "−0") or "e-" in t for t in contour_labels)
