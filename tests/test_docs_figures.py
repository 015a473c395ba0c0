"""docs/make_figures.py redraws every picture the README shows, with the README's commands."""

from __future__ import annotations

import importlib.util
import re
from pathlib import Path
from types import ModuleType

ROOT = Path(__file__).resolve().parents[1]


def make_figures() -> ModuleType:
    spec = importlib.util.spec_from_file_location("make_figures", ROOT / "docs" / "make_figures.py")
    assert spec is not None and spec.loader is not None
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def test_every_png_the_readme_shows_is_made_by_the_script_and_exists() -> None:
    script = make_figures()
    readme = (ROOT / "README.md").read_text(encoding="utf-8")
    shown = set(re.findall(r"docs/([\w.-]+\.png)", readme))
    made = {name for _, name in script.COMMANDS} | set(script.SIMULATION.values())
    made |= set(script.CLAIMS) | set(script.STUDIO)
    assert shown == made
    assert all((ROOT / "docs" / name).is_file() for name in made)


def test_the_scripts_commands_are_the_readmes() -> None:
    script = make_figures()
    readme = (ROOT / "README.md").read_text(encoding="utf-8")
    for args, _ in script.COMMANDS:
        if args[0] in ("plot", "surface"):  # the gallery names these two word for word
            assert "fuzzyrled " + " ".join(args) in readme
