"""The files of ``examples/``: each ruleset and scenario is valid, the notebook runs top to bottom.

The notebook is executed in a fresh Jupyter kernel by ``nbclient`` (part of the test extra); the
test is skipped only where nbclient, nbformat or ipykernel are not installed.
"""

from __future__ import annotations

import os
import shutil
from pathlib import Path

import pytest

import fuzzyrled
from fuzzyrled.errors import RulesetError

ROOT = Path(__file__).resolve().parents[1]
EXAMPLES = ROOT / "examples"


@pytest.mark.parametrize("name", ["heater_mamdani.yaml", "sugeno_first_order.yaml"])
def test_example_rulesets_are_valid(name: str) -> None:
    fuzzyrled.load(EXAMPLES / name)


def test_the_mamdani_and_sugeno_examples_are_what_they_say() -> None:
    heater = fuzzyrled.load(EXAMPLES / "heater_mamdani.yaml")
    assert heater.defuzzifier.type == "centroid"
    steer = fuzzyrled.load(EXAMPLES / "sugeno_first_order.yaml")
    assert {t.type for t in steer.outputs["steer"].terms.values()} == {"linear"}
    # far left of the line, heading straight: only "back_right" fires, -3 * offset + 0.3
    ctl = fuzzyrled.compile(steer)
    assert ctl(offset=-0.45, heading=0.0)["steer"] == pytest.approx(-3 * -0.45 + 0.3, abs=1e-3)


def test_the_broken_example_fails_with_two_located_issues() -> None:
    with pytest.raises(RulesetError) as caught:
        fuzzyrled.load(EXAMPLES / "broken.yaml")
    assert [(i.line, i.column) for i in caught.value.issues] == [(31, 14), (32, 18)]


def test_the_example_scenario_is_valid() -> None:
    from plant.scenario import load_scenario

    spec = load_scenario(EXAMPLES / "scenario.yaml")
    assert spec.name == "example" and len(spec.obstacles) == 2


def test_the_tour_notebook_runs_top_to_bottom(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    nbformat = pytest.importorskip("nbformat")
    nbclient = pytest.importorskip("nbclient")
    pytest.importorskip("ipykernel")
    folder = tmp_path / "examples"
    shutil.copytree(EXAMPLES, folder)
    # the kernel imports this checkout's packages, whatever is installed
    monkeypatch.setenv("PYTHONPATH", os.pathsep.join([str(ROOT), os.environ.get("PYTHONPATH", "")]))
    monkeypatch.delenv("MPLBACKEND", raising=False)  # the kernel's inline backend shows figures
    notebook = nbformat.read(folder / "tour.ipynb", as_version=4)
    client = nbclient.NotebookClient(
        notebook, timeout=600, kernel_name="python3",
        resources={"metadata": {"path": str(folder)}},
    )
    client.execute()  # raises CellExecutionError, with the cell and its traceback, if one fails
    outputs = [o for cell in notebook.cells if cell.cell_type == "code" for o in cell.outputs]
    html = [o for o in outputs if "text/html" in o.get("data", {})]
    images = [o for o in outputs if "image/png" in o.get("data", {})]
    assert len(html) >= 2  # the ruleset's table, the result's metrics
    # the ruleset, the variables, the rule viewer, the surface, the time series (the result's
    # workspace figure is inside its HTML)
    assert len(images) >= 5
    assert any("data:image/png;base64," in o["data"]["text/html"] for o in html)
    warnings_shown = [o for o in outputs if o.get("name") == "stderr"]
    assert any("clamped to the input's range" in o["text"] for o in warnings_shown)
