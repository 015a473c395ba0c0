"""How long validating a large ruleset takes: the name checks must stay linear in its size.

Usage::

    python benchmarks/bench_validate.py [--terms N] [--rules N] [--repeat N] [--out FILE.json]

Builds a Takagi–Sugeno ruleset with two inputs and one output of ``--terms`` terms each, a rule
table of ``--terms`` rows by 4 columns and ``--rules`` rule sentences spread over all the terms
(:func:`large_ruleset_data`; the defaults write about 4 MB of YAML), then measures, best of
``--repeat``:

- ``model_validate``: :meth:`fuzzyrled.model.Ruleset.model_validate` on the plain data (pydantic
  fields, the name and table checks, parsing every sentence);
- ``loads``: :func:`fuzzyrled.loads` on the YAML text (located reading, then the same);
- ``fll_loads``, ``fis_loads``, ``fcl_loads``: the same ruleset read from each foreign format
  (:func:`fuzzyrled.io.formats.loads`), and ``fis_dumps``, writing it as FIS;
- ``compile``: :func:`fuzzyrled.compile` of the validated model (index look-ups by name, the
  piecewise-linear tables bounded by :data:`fuzzyrled.piecewise.MAX_CELLS`);
- all of these at half the size, and their ratios (about 2 for linear work, 4 for quadratic).

Prints seconds and writes ``benchmarks/results/validate.json`` (with the path of the fuzzyrled it
measured: run it with the checkout's root on ``PYTHONPATH`` to measure a work tree rather than the
installed package).
"""

from __future__ import annotations

import argparse
import json
import platform
import sys
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

import yaml

import fuzzyrled
from fuzzyrled.io import formats
from fuzzyrled.model import Ruleset

HERE = Path(__file__).resolve().parent
COLUMNS = 4
FOREIGN = ("fll", "fis", "fcl")
TIMED = ("model_validate", "loads", "compile", "fis_dumps", *(f"{f}_loads" for f in FOREIGN))


def large_ruleset_data(terms: int, rules: int) -> dict[str, Any]:
    """The plain data of a large valid ruleset.

    Parameters
    ----------
    terms : int
        Terms of each input and of the output (at least ``COLUMNS``).
    rules : int
        Rule sentences; rule ``k`` reads term ``k % terms`` of ``x`` and ``(7 k) % terms`` of
        ``y`` and assigns term ``(3 k) % terms`` of ``z``.

    Returns
    -------
    dict
        What a YAML file of it holds; every rule refers to terms far apart in the term lists.
    """

    def triangles(n: int) -> dict[str, Any]:
        return {f"t{i}": {"type": "triangle", "a": i - 1, "b": i, "c": i + 1} for i in range(n)}

    levels = {f"o{i}": {"type": "constant", "value": float(i)} for i in range(terms)}
    sentences = [
        f"if x is t{k % terms} and y is t{(7 * k) % terms} then z is o{(3 * k) % terms}"
        for k in range(rules)
    ]
    cells = {f"t{i}": [f"o{(i + j) % terms}" for j in range(COLUMNS)] for i in range(terms)}
    return {
        "name": "large",
        "inputs": {
            "x": {"range": [0, terms], "terms": triangles(terms)},
            "y": {"range": [0, terms], "terms": triangles(terms)},
        },
        "outputs": {"z": {"range": [0, terms], "terms": levels}},
        "defuzzifier": "weighted_average",
        "rules": {
            "table": {
                "rows": "x",
                "columns": "y",
                "output": "z",
                "column_terms": [f"t{j}" for j in range(COLUMNS)],
                "cells": cells,
            },
            "list": sentences,
        },
    }


def best_of(repeat: int, run: Callable[[], object]) -> float:
    """Shortest wall-clock time of ``repeat`` calls, in seconds."""
    times = []
    for _ in range(repeat):
        start = time.perf_counter()
        run()
        times.append(time.perf_counter() - start)
    return min(times)


def measure(terms: int, rules: int, repeat: int) -> dict[str, Any]:
    """Seconds of ``model_validate`` and ``loads`` on one size."""
    data = large_ruleset_data(terms, rules)
    text = yaml.safe_dump(data, sort_keys=False)
    rs = Ruleset.model_validate(data)
    assert len(rs.parsed_rules) == rules + terms * COLUMNS
    case: dict[str, Any] = {
        "terms": terms,
        "rules": rules,
        "yaml_bytes": len(text.encode("utf-8")),
        "model_validate_s": best_of(repeat, lambda: Ruleset.model_validate(data)),
        "loads_s": best_of(repeat, lambda: fuzzyrled.loads(text, "large.yaml")),
        "compile_s": best_of(repeat, lambda: fuzzyrled.compile(rs)),
        "fis_dumps_s": best_of(repeat, lambda: formats.dumps(rs, "fis")),
    }
    for fmt in FOREIGN:
        foreign = formats.dumps(rs, fmt)
        case[f"{fmt}_loads_s"] = best_of(repeat, lambda t=foreign, f=fmt: formats.loads(t, f))
    return case


def _where(package: Path) -> str:
    """The measured package: ``fuzzyrled`` of this checkout, else the installed one's path."""
    root = HERE.parent
    return str(package.relative_to(root)) if package.is_relative_to(root) else str(package)


def main() -> None:
    """Measure, print, write the JSON report."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--terms", type=int, default=20_000)
    parser.add_argument("--rules", type=int, default=40_000)
    parser.add_argument("--repeat", type=int, default=3)
    parser.add_argument("--out", default=str(HERE / "results" / "validate.json"))
    args = parser.parse_args()
    half = measure(args.terms // 2, args.rules // 2, args.repeat)
    full = measure(args.terms, args.rules, args.repeat)
    report = {
        "python": sys.version.split()[0],
        "fuzzyrled": _where(Path(fuzzyrled.__file__).parent),
        "machine": platform.machine(),
        "repeat": args.repeat,
        "half": half,
        "full": full,
    }
    for name in TIMED:
        report[f"growth_{name}"] = full[f"{name}_s"] / half[f"{name}_s"]
    for case in (half, full):
        times = "  ".join(f"{name} {case[f'{name}_s']:.3f} s" for name in TIMED)
        print(
            f"{case['terms']:>7} terms {case['rules']:>7} rules {case['yaml_bytes'] / 1e6:5.1f} MB:"
            f"  {times}"
        )
    growth = ", ".join(f"{name} x{report[f'growth_{name}']:.2f}" for name in TIMED)
    print(f"growth for twice the size: {growth} (2 is linear, 4 quadratic)")
    print(f"measured {report['fuzzyrled']}")
    out = Path(args.out)
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text(json.dumps(report, indent=2) + "\n")
    print(f"wrote {out}")


if __name__ == "__main__":
    main()
