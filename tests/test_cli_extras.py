"""The application's own options and ``fuzzyrled list``."""

from __future__ import annotations

from typer.testing import CliRunner

import fuzzyrled
from cli.main import app

RUNNER = CliRunner()


def test_version_prints_the_package_version() -> None:
    result = RUNNER.invoke(app, ["--version"])
    assert result.exit_code == 0 and result.stdout == f"fuzzyrled {fuzzyrled.__version__}\n"


def test_dash_h_is_help_for_the_app_and_every_command() -> None:
    assert RUNNER.invoke(app, ["-h"]).stdout == RUNNER.invoke(app, ["--help"]).stdout
    result = RUNNER.invoke(app, ["eval", "-h"])
    assert result.exit_code == 0 and "--at" in result.stdout


def test_help_offers_shell_completion() -> None:
    assert "--install-completion" in RUNNER.invoke(app, ["--help"]).stdout


def test_list_names_every_built_in_ruleset_scenario_controller_and_term_family() -> None:
    from plant.baselines import CONTROLLER_HELP
    from plant.scenario import builtin_scenarios

    result = RUNNER.invoke(app, ["list"])
    assert result.exit_code == 0, result.output
    lines = [line.split()[0] for line in result.stdout.splitlines() if line.startswith("  ")]
    expected = [*fuzzyrled.builtin_names(), *builtin_scenarios(), *CONTROLLER_HELP]
    assert lines[: len(expected)] == expected
    assert "  triangle" in result.stdout and "  gaussian            mean, sigma" in result.stdout


def test_list_one_kind_and_an_unknown_kind() -> None:
    result = RUNNER.invoke(app, ["list", "controllers"])
    assert result.exit_code == 0 and result.stdout.startswith("controllers")
    assert "rulesets" not in result.stdout
    wrong = RUNNER.invoke(app, ["list", "scenario"])
    assert wrong.exit_code == 2
    assert "unknown list 'scenario'" in wrong.stderr and "did you mean 'scenarios'" in wrong.stderr
