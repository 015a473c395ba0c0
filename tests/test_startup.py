"""Start-up cost: what ``fuzzyrled --help`` and ``fuzzyrled validate`` import and do.

Structural, not timing: each case runs in a fresh interpreter (a subprocess) and reports which of
the heavy packages ended up in ``sys.modules``. ``validate`` needs pydantic and PyYAML; it must not
need matplotlib, scipy, the plant, or numpy (numpy is imported when something is evaluated), nor
the other command modules, the formula parser, or pydantic's search for plugins. Run as a program,
the application tunes the garbage collector; called from Python, it leaves it alone.
"""

import ast
import gc
import importlib
import json
import os
import subprocess
import sys
from pathlib import Path
from typing import Any

import pytest
import typer
from typer.testing import CliRunner

from cli.main import COMMANDS, GC_THRESHOLD, app

ROOT = Path(__file__).resolve().parents[1]
DATA = Path(__file__).resolve().parent / "data"

HEAVY = ("matplotlib", "scipy", "numba", "plant")
WATCHED = (*HEAVY, "numpy", "pydantic", "yaml", "fuzzyrled")

_PROBE = """
import json, sys
{setup}
print("MODULES=" + json.dumps(sorted({{m.partition(".")[0] for m in sys.modules}} & {watched})))
print("OURS=" + json.dumps(sorted(m for m in sys.modules if m.startswith(("cli.", "fuzzyrled.")))))
"""

_RUN_APP = """
from cli.main import app
try:
    app({argv!r}, prog_name="fuzzyrled")
except SystemExit as exc:
    print("EXIT=" + str(exc.code))
"""


def _run(code: str, env: dict[str, str] | None = None) -> str:
    """Run ``code`` in a fresh interpreter from the project root; its stdout."""
    proc = subprocess.run(
        [sys.executable, "-c", code], cwd=ROOT, capture_output=True, text=True, check=True, env=env
    )
    return proc.stdout


def _line(out: str, key: str) -> Any:
    """The JSON value printed as ``KEY=value``."""
    line = next(x for x in out.splitlines() if x.startswith(key + "="))
    return json.loads(line.removeprefix(key + "="))


def _loaded(setup: str) -> tuple[set[str], str]:
    """Run ``setup`` in a fresh interpreter; the watched top-level packages it imported."""
    out = _run(_PROBE.format(setup=setup, watched=set(WATCHED)))
    return set(_line(out, "MODULES")), out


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


def test_validate_imports_no_other_command_module_and_no_formula_parser(
    validate_run: tuple[set[str], str],
) -> None:
    _, out = validate_run
    ours = set(_line(out, "OURS"))
    assert "cli.ruleset_cmds" in ours
    assert {m for m in COMMANDS.values() if m in ours} == {"cli.ruleset_cmds"}
    assert ours.isdisjoint({"fuzzyrled.formula", "fuzzyrled.engine", "fuzzyrled.plots"}), ours


def test_a_formula_term_still_imports_the_formula_parser(tmp_path: Path) -> None:
    ruleset = tmp_path / "formula.yaml"
    ruleset.write_text(
        "name: f\n"
        "inputs: {x: {range: [0, 1], terms: {t: {type: function, formula: '1 - x'}}}}\n"
        "outputs: {y: {range: [0, 1], terms: {c: {type: constant, value: 1}}}}\n"
        "defuzzifier: weighted_average\n"
        "rules: {list: ['if x is t then y is c']}\n",
        encoding="utf-8",
    )
    _, out = _run_app("validate", str(ruleset))
    assert "formula.yaml: ok" in out
    assert "fuzzyrled.formula" in _line(out, "OURS")


def test_command_table_names_every_command_of_each_module_in_registration_order() -> None:
    registered = []
    for module in dict.fromkeys(COMMANDS.values()):
        registry = typer.Typer()
        importlib.import_module(module).register(registry)
        registered += [(info.name, module) for info in registry.registered_commands]
    assert registered == list(COMMANDS.items())


def _cli_imports(path: Path) -> set[str]:
    """The ``cli.*`` modules a file imports, at its top or inside its functions."""
    found: set[str] = set()
    for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
        if isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
            found.add(node.module)
        elif isinstance(node, ast.Import):
            found.update(alias.name for alias in node.names)
    return {name for name in found if name.startswith("cli.")}


def test_command_modules_import_the_shared_modules_only_never_each_other() -> None:
    shared = {"cli._common", "cli._figures", "cli._output"}
    for path in sorted((ROOT / "cli").glob("*.py")):
        imported = _cli_imports(path)
        assert imported <= shared, f"{path.name} imports {sorted(imported - shared)}"
    assert _cli_imports(ROOT / "cli" / "_common.py") == set()
    assert _cli_imports(ROOT / "cli" / "_figures.py") == {"cli._common", "cli._output"}
    assert _cli_imports(ROOT / "cli" / "_output.py") == {"cli._common"}


def test_help_lists_the_commands_in_table_order() -> None:
    result = CliRunner().invoke(app, ["--help"])
    assert result.exit_code == 0
    rows = result.output.partition("Commands:")[2].splitlines()
    assert [row.split()[0] for row in rows if row.strip()] == list(COMMANDS)


_PLUGIN_PROBE = """
import importlib.metadata, json, os
groups = []
entry_points = importlib.metadata.entry_points
def recording(**params):
    groups.append(params.get("group"))
    return entry_points(**params)
importlib.metadata.entry_points = recording
from cli.main import app
try:
    app(["validate", "rled_avoidance"], prog_name="fuzzyrled")
except SystemExit:
    pass
print("GROUPS=" + json.dumps(groups))
print("VARIABLE=" + json.dumps(os.environ.get("PYDANTIC_DISABLE_PLUGINS")))
"""


def test_loading_a_ruleset_does_not_look_for_pydantic_plugins() -> None:
    env = {k: v for k, v in os.environ.items() if k != "PYDANTIC_DISABLE_PLUGINS"}
    out = _run(_PLUGIN_PROBE, env)
    assert "pydantic" not in _line(out, "GROUPS")
    assert _line(out, "VARIABLE") is None  # the variable is set only while loading


def test_pydantic_plugins_are_looked_for_when_the_user_enables_them() -> None:
    out = _run(_PLUGIN_PROBE, {**os.environ, "PYDANTIC_DISABLE_PLUGINS": ""})
    assert "pydantic" in _line(out, "GROUPS")
    assert _line(out, "VARIABLE") == ""


def test_importing_the_model_builds_no_validator() -> None:
    out = _run(
        "import json\n"
        "from fuzzyrled import model\n"
        "names = ['Ruleset', 'Operators', 'Activation', 'Defuzzifier', 'Rules', 'InputVariable']\n"
        "built = [n for n in names if getattr(model, n).__pydantic_complete__]\n"
        "print('BUILT=' + json.dumps(built))\n"
    )
    assert _line(out, "BUILT") == []


def test_run_as_a_program_the_collector_waits_longer_and_is_frozen_at_exit() -> None:
    out = _run(
        "import atexit, gc, json, sys\n"
        "atexit.register(lambda: print('GC=' + json.dumps("
        "[gc.get_threshold()[0], gc.get_freeze_count() > 0])))\n"
        "sys.argv = ['fuzzyrled', 'validate', 'rled_avoidance']\n"
        "from cli.main import app\n"
        "app()\n"
    )
    assert "rled_avoidance: ok" in out
    assert _line(out, "GC") == [GC_THRESHOLD, True]


def test_called_from_python_the_app_leaves_the_collector_alone() -> None:
    threshold, frozen = gc.get_threshold(), gc.get_freeze_count()
    with pytest.raises(SystemExit) as exc:
        app(["validate", "rled_avoidance"], prog_name="fuzzyrled")
    assert exc.value.code == 0
    assert (gc.get_threshold(), gc.get_freeze_count()) == (threshold, frozen)
