"""Every command of the README runs as written, and prints the lines the README shows.

The ``console``/``bash`` blocks' ``$ fuzzyrled ...`` lines are run in-process (typer's
``CliRunner``) from a temporary folder holding copies of ``examples/`` and ``rulesets/``, as if
from the repository's root. A command's expected exit status is 0, or the one its comment names
(``# exit status 1``); the lines after it (up to the next command), except ``...``, must appear in
its output in that order. The ``python`` blocks run too, in the same kind of folder.
"""

from __future__ import annotations

import re
import shlex
import shutil
from pathlib import Path

import pytest
from typer.testing import CliRunner

from cli.main import app

ROOT = Path(__file__).resolve().parents[1]
README = (ROOT / "README.md").read_text(encoding="utf-8")
FENCE = re.compile(r"^```(\w*)\n(.*?)^```", re.MULTILINE | re.DOTALL)


def _blocks(*languages: str) -> list[str]:
    return [body for lang, body in FENCE.findall(README) if lang in languages]


def _commands() -> list[tuple[str, list[str]]]:
    """Each ``$ fuzzyrled ...`` line and the output lines shown under it."""
    found: list[tuple[str, list[str]]] = []
    for block in _blocks("console", "bash"):
        current: list[str] | None = None
        for line in block.splitlines():
            if line.startswith("$ "):
                current = None
                if line.startswith("$ fuzzyrled "):
                    current = []
                    found.append((line[2:], current))
            elif current is not None and line.strip() and line.strip() != "...":
                current.append(line.rstrip())
    return found


COMMANDS = _commands()


@pytest.fixture
def checkout(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> Path:
    for name in ("examples", "rulesets"):
        shutil.copytree(ROOT / name, tmp_path / name)
    monkeypatch.chdir(tmp_path)
    return tmp_path


def test_the_readme_has_the_tour_commands() -> None:
    assert len(COMMANDS) >= 8
    assert any("examples/points.csv" in c for c, _ in COMMANDS)
    assert any(c.startswith("fuzzyrled validate examples/broken.yaml") for c, _ in COMMANDS)


@pytest.mark.slow  # the tour's simulate runs the closed loop (a few seconds)
@pytest.mark.parametrize(("command", "shown"), COMMANDS, ids=[c.split("#")[0] for c, _ in COMMANDS])
def test_readme_command_runs_as_written(command: str, shown: list[str], checkout: Path) -> None:
    status = re.search(r"#.*exit status (\d)", command)
    args = shlex.split(command, comments=True)
    assert args[0] == "fuzzyrled"
    result = CliRunner().invoke(app, args[1:])
    expected = int(status.group(1)) if status else 0
    assert result.exit_code == expected, result.output
    printed = iter(line.rstrip() for line in result.output.splitlines())
    for line in shown:  # in order, each somewhere after the last one
        assert any(p == line for p in printed), f"not printed: {line!r}\n{result.output}"


def test_readme_batch_command_writes_inputs_and_outputs(checkout: Path) -> None:
    command = next(c for c, _ in COMMANDS if "--csv examples/points.csv" in c)
    result = CliRunner().invoke(app, shlex.split(command, comments=True)[1:])
    assert result.exit_code == 0, result.output
    lines = (checkout / "result.csv").read_text(encoding="utf-8").splitlines()
    assert lines[0] == "d,e,F" and len(lines) == 5
    assert lines[3].startswith("-0.7,-0.01,-0.625")  # the point of the --explain example


@pytest.mark.parametrize("index", range(len(_blocks("python"))))
def test_readme_python_block_runs(index: int, checkout: Path) -> None:
    code = _blocks("python")[index]
    exec(compile(code, f"README.md python block {index}", "exec"), {"__name__": "__readme__"})
