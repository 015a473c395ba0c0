"""pyfuzzylite, the independent oracle: imported when installed, its tests marked.

Only the tests that compare with pyfuzzylite (or read the example engines its wheel ships) carry
:data:`requires_fuzzylite`; every test of our own code runs without it.
"""

from __future__ import annotations

from pathlib import Path
from types import ModuleType

import pytest

fuzzylite: ModuleType | None
try:
    import fuzzylite
except ModuleNotFoundError:
    fuzzylite = None

requires_fuzzylite = pytest.mark.skipif(
    fuzzylite is None, reason="needs pyfuzzylite (the oracle and its example engines)"
)


def example_engines() -> list[Path]:
    """pyfuzzylite's example engines (``.fll`` beside ``.fld``); none without pyfuzzylite."""
    if fuzzylite is None:
        return []
    return sorted((Path(fuzzylite.__file__ or "").parent / "examples").rglob("*.fll"))
