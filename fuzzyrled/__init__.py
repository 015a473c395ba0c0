"""fuzzyrled: a fuzzy-logic toolkit (YAML rulesets, compiled vectorised inference).

The everyday calls:

>>> import fuzzyrled
>>> ruleset = fuzzyrled.load("rled_avoidance")   # a built-in name, or any .yaml/.fll/.fis/.fcl
>>> ctl = fuzzyrled.compile(ruleset)
>>> ctl({"d": [-2.8, 0.2], "e": [-2.0, 0.1]})["F"].round(3).tolist()
[0.5, 0.73]

Names are imported on first use, so ``import fuzzyrled`` costs nothing until one is needed.
"""

from __future__ import annotations

import importlib
from typing import TYPE_CHECKING, Any

__version__ = "0.1.0"

_EXPORTS = {
    "Controller": "fuzzyrled.engine",
    "Evaluation": "fuzzyrled.engine",
    "compile": "fuzzyrled.engine",
    "FuzzyError": "fuzzyrled.errors",
    "InputError": "fuzzyrled.errors",
    "Issue": "fuzzyrled.errors",
    "NoRuleFiredError": "fuzzyrled.errors",
    "RangeWarning": "fuzzyrled.errors",
    "RuleSyntaxError": "fuzzyrled.errors",
    "RulesetError": "fuzzyrled.errors",
    "FitResult": "fuzzyrled.fitting.api",
    "fit": "fuzzyrled.fitting.api",
    "TuneResult": "fuzzyrled.fitting.tuner",
    "TuneSettings": "fuzzyrled.fitting.tuner",
    "tune": "fuzzyrled.fitting.tuner",
    "builtin_names": "fuzzyrled.io.yaml",
    "dump": "fuzzyrled.files",
    "dumps": "fuzzyrled.io.yaml",
    "load": "fuzzyrled.files",
    "load_builtin": "fuzzyrled.io.yaml",
    "loads": "fuzzyrled.io.yaml",
    "InputVariable": "fuzzyrled.model",
    "Operators": "fuzzyrled.model",
    "OutputVariable": "fuzzyrled.model",
    "Ruleset": "fuzzyrled.model",
}

__all__ = [
    "Controller",
    "Evaluation",
    "FitResult",
    "FuzzyError",
    "InputError",
    "InputVariable",
    "Issue",
    "NoRuleFiredError",
    "Operators",
    "OutputVariable",
    "RangeWarning",
    "RuleSyntaxError",
    "Ruleset",
    "RulesetError",
    "TuneResult",
    "TuneSettings",
    "builtin_names",
    "compile",
    "dump",
    "dumps",
    "fit",
    "load",
    "load_builtin",
    "loads",
    "tune",
]

if TYPE_CHECKING:
    from fuzzyrled.engine import Controller, Evaluation, compile
    from fuzzyrled.errors import (
        FuzzyError,
        InputError,
        Issue,
        NoRuleFiredError,
        RangeWarning,
        RulesetError,
        RuleSyntaxError,
    )
    from fuzzyrled.files import dump, load
    from fuzzyrled.fitting.api import FitResult, fit
    from fuzzyrled.fitting.tuner import TuneResult, TuneSettings, tune
    from fuzzyrled.io.yaml import builtin_names, dumps, load_builtin, loads
    from fuzzyrled.model import InputVariable, Operators, OutputVariable, Ruleset


def __getattr__(name: str) -> Any:
    module = _EXPORTS.get(name)
    if module is None:
        raise AttributeError(f"module 'fuzzyrled' has no attribute '{name}'")
    value = getattr(importlib.import_module(module), name)
    globals()[name] = value
    return value
