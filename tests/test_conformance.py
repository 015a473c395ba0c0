"""Conformance: pyfuzzylite's 61 example engines, read by our FLL importer, run by our engine.

The reference data are the ``.fld`` files shipped next to each ``.fll`` in the installed wheel
(read from there, never copied). Tolerances: 1e-9 when every output is weighted, 1e-3 when one
is integral. A second, independent oracle: pyfuzzylite's own evaluation of the same file on the
same inputs, which we match to 1e-9 everywhere. The harness is ``benchmarks/conformance.py``.
"""

from __future__ import annotations

import importlib.util
import sys
from pathlib import Path
from types import ModuleType

import numpy as np
import pytest

pytest.importorskip("fuzzylite")


def _harness() -> ModuleType:
    path = Path(__file__).parents[1] / "benchmarks" / "conformance.py"
    spec = importlib.util.spec_from_file_location("fuzzyrled_conformance", path)
    assert spec is not None and spec.loader is not None
    module = importlib.util.module_from_spec(spec)
    sys.modules[spec.name] = module
    spec.loader.exec_module(module)
    return module


HARNESS = _harness()
EXAMPLES = HARNESS.example_files()
ROOT = HARNESS.examples_root()


def test_the_wheel_ships_61_example_engines() -> None:
    assert len(EXAMPLES) == 61
    assert all(p.with_suffix(".fld").is_file() for p in EXAMPLES)


@pytest.mark.parametrize("path", EXAMPLES, ids=[str(p.relative_to(ROOT)) for p in EXAMPLES])
def test_example_engine_matches_its_reference_data(path: Path) -> None:
    result = HARNESS.run_one(path)
    assert result.status == "pass", result
    assert result.error <= result.tolerance
    # the same .fll evaluated by pyfuzzylite on the same inputs: agreement to 1e-9
    assert result.oracle_error <= 1e-9, result


def test_exact_inputs_undoes_nine_decimal_rounding_of_a_grid_only() -> None:
    grid = np.linspace(-1.0, 2.0, 7)
    printed = np.round(grid, 9)[:, None]
    np.testing.assert_array_equal(HARNESS.exact_inputs(printed)[:, 0], grid)
    irregular = np.array([[0.0], [0.1], [0.5]])
    np.testing.assert_array_equal(HARNESS.exact_inputs(irregular), irregular)


def test_subsampling_keeps_first_last_and_is_deterministic() -> None:
    rows = HARNESS._rows(1024, 10)
    assert rows[0] == 0 and rows[-1] == 1023
    np.testing.assert_array_equal(rows, HARNESS._rows(1024, 10))
    np.testing.assert_array_equal(HARNESS._rows(5, None), np.arange(5))
