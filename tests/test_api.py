"""The Python API a new user meets first: one loader, one writer, the controller's call."""

from __future__ import annotations

from pathlib import Path

import pytest

import fuzzyrled
from fuzzyrled.errors import FuzzyError


@pytest.mark.parametrize("suffix", [".yaml", ".fll", ".fis", ".fcl"])
def test_load_reads_every_format_by_extension_and_dump_writes_it(
    tmp_path: Path, suffix: str
) -> None:
    tipper = fuzzyrled.load("tipper")
    path = tmp_path / f"tipper{suffix}"
    fuzzyrled.dump(tipper, path)
    first_line = path.read_text(encoding="utf-8").splitlines()[0]
    assert not (suffix != ".yaml" and first_line.startswith("name:"))  # not YAML by mistake
    again = fuzzyrled.compile(fuzzyrled.load(path))
    # service 3, food 8 -> the same tip whichever file it came through
    expected = fuzzyrled.compile(tipper)(service=3.0, food=8.0)["tip"]
    assert again(service=3.0, food=8.0)["tip"] == pytest.approx(expected, abs=1e-9)


def test_load_takes_a_built_in_name_and_a_path_as_str() -> None:
    assert fuzzyrled.load("rled_avoidance").name == "rled_avoidance"
    assert fuzzyrled.load("rulesets/tipper.yaml").name == "tipper"


def test_load_of_neither_a_file_nor_a_built_in_lists_the_built_ins() -> None:
    message = r"built-ins: rled_avoidance, .*did you mean 'tipper'"
    with pytest.raises(FileNotFoundError, match=message):
        fuzzyrled.load("tiper")


def test_load_of_an_unknown_extension_names_the_valid_ones(tmp_path: Path) -> None:
    path = tmp_path / "tipper.txt"
    path.write_text("x", encoding="utf-8")
    with pytest.raises(FuzzyError, match=r"unknown ruleset file extension '.txt'"):
        fuzzyrled.load(path)
