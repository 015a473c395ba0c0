"""A corpus of broken rulesets: each gives exit 1 and a message pointing at the right place.

Every file in tests/data/broken starts with ``# expect: LINE:COL: text``: the position and a
piece of the message `fuzzyrled validate` must print (positions checked by hand).
"""

from __future__ import annotations

from pathlib import Path

import pytest
from typer.testing import CliRunner

from cli.main import app

BROKEN = sorted((Path(__file__).parent / "data" / "broken").glob("*.yaml"))


def expectation(path: Path) -> tuple[str, str]:
    first = path.read_text(encoding="utf-8").splitlines()[0]
    assert first.startswith("# expect: "), path
    where, _, text = first[len("# expect: ") :].partition(": ")
    return where, text


def test_the_corpus_is_not_empty() -> None:
    assert len(BROKEN) >= 12


@pytest.mark.parametrize("path", BROKEN, ids=[p.stem for p in BROKEN])
def test_broken_ruleset_fails_with_located_message(path: Path) -> None:
    result = CliRunner().invoke(app, ["validate", str(path)])
    assert result.exit_code == 1, result.output
    where, text = expectation(path)
    assert "Traceback" not in result.output
    lines = [line for line in result.stderr.splitlines() if line.startswith(f"{path}:{where}:")]
    assert lines, f"expected {path}:{where}: in\n{result.stderr}"
    assert any(text in line for line in lines), result.stderr
