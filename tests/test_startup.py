"""Start-up cost: what ``fuzzyrled --help`` and ``fuzzyrled validate`` import.

Structural, not timing: each case runs in a fresh interpreter (a subprocess) and reports which of
the heavy packages ended up in ``sys.modules``. ``validate`` needs pydantic and PyYAML; it must not
need matplotlib, scipy, the plant, or numpy (numpy is imported when something is evaluated).
"""

import json
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
DATA = Path(__file__).resolve().parent / "data"

HEAVY = ("matplotlib", "scipy", "plant")
WATCHED = (*HEAVY, "numpy", "pydantic", "yaml", "fuzzyrled")

_PROBE = """
import json, sys
{setup}
print("MODULES=" + json.dumps(sorted({{m.partition(".")[0] for m in sys.modules}} & {watched})))
"""

_RUN_APP = """
from cli.main import app
try:
    app({argv!r}, prog_name="fuzzyrled")
except SystemExit as exc:
    print("EXIT=" + str(exc.code))
"""


def _loaded(setup: str) -> tuple[set[str], str]:
    """Run ``setup`` in a fresh interpreter; the watched top-level packages it imported."""
    code = _PROBE.format(setup=setup, watched=set(WATCHED))
    proc = subprocess.run(
        [sys.executable, "-c", code], cwd=ROOT, capture_output=True, text=True, check=True
    )
    line = next(x for x in proc.stdout.splitlines() if x.startswith("MODULES="))
    return set(json.loads(line.removeprefix("MODULES="))), proc.stdout


def _run_app(*argv: str) -> tuple[set[str], str]:
    return _loaded(_RUN_APP.format(argv=list(argv)))


def _validate_args() -> list[str]:
    """What ``validate`` reads: a built-in name, valid and broken files, every format."""
    broken = sorted(str(p) for p in (DATA / "broken").glob("*.yaml"))
    foreign = sorted(str(p) for p in (DATA / "broken_foreign").iterdir())
    rulesets = sorted(str(p) for p in (ROOT / "rulesets").glob("*.yaml"))
    return ["validate", "rled_avoidance", *rulesets, *broken, *foreign]


@pytest.fixture(scope="module")
def validate_run() -> tuple[set[str], str]:
    return _run_app(*_validate_args())


def test_importing_the_app_imports_no_heavy_package() -> None:
    loaded, _ = _loaded("import cli.main")
    assert loaded.isdisjoint({*HEAVY, "numpy", "pydantic", "yaml"}), loaded


def test_help_imports_no_heavy_package() -> None:
    loaded, out = _run_app("--help")
    assert "EXIT=0" in out
    assert "validate" in out
    assert loaded.isdisjoint({*HEAVY, "numpy", "pydantic", "yaml"}), loaded


def test_validate_reads_valid_and_broken_files(validate_run: tuple[set[str], str]) -> None:
    loaded, out = validate_run
    assert "rled_avoidance: ok, ruleset 'rled_avoidance'" in out
    assert "EXIT=1" in out  # the broken files were reported
    assert {"fuzzyrled", "pydantic", "yaml"} <= loaded


def test_validate_imports_no_matplotlib_scipy_or_plant(
    validate_run: tuple[set[str], str],
) -> None:
    loaded, _ = validate_run
    assert loaded.isdisjoint(HEAVY), loaded & set(HEAVY)


def test_validate_does_not_import_numpy(validate_run: tuple[set[str], str]) -> None:
    loaded, _ = validate_run
    assert "numpy" not in loaded


def test_evaluating_a_ruleset_still_imports_numpy() -> None:
    """The lazy imports are lazy, not missing: the first evaluation brings numpy in."""
    loaded, out = _run_app("eval", "rled_avoidance", "--at", "d=0.5,e=-1")
    assert "F = " in out
    assert "numpy" in loaded
