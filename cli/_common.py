"""What every command shares: error reporting, exit codes, loading rulesets by path or name.

The command modules (``cli/*_cmds.py``) import from here and from :mod:`cli._figures`, never
from each other (``tests/test_startup.py`` checks it): what two commands need lives here.
"""

from __future__ import annotations

import contextlib
import math
import os
import sys
from collections.abc import Iterator
from typing import TYPE_CHECKING, Annotated, Any, NoReturn

import typer

if TYPE_CHECKING:
    from fuzzyrled.model import Ruleset
    from fuzzyrled.progress import Progress
    from plant.scenario import Scenario

EXIT_OK = 0
EXIT_INVALID = 1
EXIT_USAGE = 2
EXIT_INTERRUPTED = 130
EXIT_GOAL_NOT_REACHED = 3
"""``simulate``: the run ended without reaching the goal (timeout, collision, divergence)."""

DEFAULT_DPI = 110
"""Resolution of the PNG files the commands draw, unless ``--dpi`` says otherwise."""

Quiet = Annotated[
    bool,
    typer.Option(
        "--quiet", "-q",
        help="No progress (by default a bar on a terminal, a line every few seconds when piped; "
        "on stderr).",
    ),
]

Dpi = Annotated[
    int, typer.Option("--dpi", min=20, max=600, help="Resolution of the PNG [dots per inch].")
]

Workers = Annotated[
    int | None,
    typer.Option("--workers", min=1, help="Threads / Dask workers (default: the CPU count)."),
]

Scheduler = Annotated[
    str | None,
    typer.Option(
        "--scheduler",
        help="Run on Dask: 'local' (a LocalCluster) or tcp://HOST:PORT (a running cluster).",
    ),
]

_state = {"debug": False}

_PLUGINS_VARIABLE = "PYDANTIC_DISABLE_PLUGINS"


def set_debug(value: bool) -> None:
    """Show tracebacks for user errors (``--debug``)."""
    _state["debug"] = value


def fail(message: str, code: int = EXIT_INVALID) -> NoReturn:
    """Print ``message`` to stderr and exit with ``code``."""
    typer.echo(message, err=True)
    raise typer.Exit(code)


@contextlib.contextmanager
def user_errors() -> Iterator[None]:
    """Turn the package's own errors (and unreadable files) into a message and exit code 1."""
    import warnings

    from fuzzyrled.errors import FuzzyError, NonFiniteWarning

    try:
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always", NonFiniteWarning)
            try:
                yield
            finally:
                _echo_warnings([w for w in caught if issubclass(w.category, NonFiniteWarning)])
    except (FuzzyError, OSError, UnicodeDecodeError) as exc:
        if _state["debug"]:
            raise
        message = str(exc)
        if isinstance(exc, OSError) and exc.filename is not None:
            message = f"{exc.filename}: {exc.strerror or exc}"
        fail(message)


def _echo_warnings(caught: list[Any]) -> None:
    """Print each distinct warning once on stderr, with how often it came."""
    counts: dict[str, int] = {}
    for w in caught:
        counts[str(w.message)] = counts.get(str(w.message), 0) + 1
    for message, n in counts.items():
        typer.echo(f"warning: {message}" + (f" [{n} times]" if n > 1 else ""), err=True)


def json_safe(value: Any) -> Any:
    """``value`` with every non-finite float as ``None`` (JSON has no NaN); warns with the count.

    ``json.dumps`` would write ``NaN`` and ``Infinity``, which JSON parsers refuse.

    Examples
    --------
    >>> json_safe({"F": [1.0, float("nan")]})
    {'F': [1.0, None]}
    """
    count = 0

    def clean(v: Any) -> Any:
        nonlocal count
        if isinstance(v, float) and not math.isfinite(v):
            count += 1
            return None
        if isinstance(v, dict):
            return {k: clean(x) for k, x in v.items()}
        if isinstance(v, (list, tuple)):
            return [clean(x) for x in v]
        return v

    out = clean(value)
    if count:
        typer.echo(
            f"warning: {count} non-finite number{'s' * (count != 1)} (NaN or infinite) written "
            "as null (JSON has no NaN)",
            err=True,
        )
    return out


@contextlib.contextmanager
def no_pydantic_plugins() -> Iterator[None]:
    """Build pydantic validators without looking for pydantic plugins, unless the user chose.

    The first validator pydantic builds looks for plugins (entry points of the ``pydantic``
    group), reading the metadata of every installed distribution: about 10 ms of a
    ``fuzzyrled validate`` run, for plugins no command uses. Inside this block the variable
    ``PYDANTIC_DISABLE_PLUGINS`` says so; a value the user set is left as it is (set it empty
    to have pydantic load every plugin).
    """
    if _PLUGINS_VARIABLE in os.environ:
        yield
        return
    os.environ[_PLUGINS_VARIABLE] = "__all__"
    try:
        yield
    finally:
        os.environ.pop(_PLUGINS_VARIABLE, None)


def load_ruleset(source: str) -> Ruleset:
    """Load a ruleset from a path (any supported format, by extension) or a built-in name."""
    from fuzzyrled.files import load

    with no_pydantic_plugins():
        return load(source)


def summary(rs: Ruleset) -> str:
    """One line: name, variables with their term counts, rules, defuzzifier."""

    def variables(group: dict[str, Any]) -> str:
        return ", ".join(f"{n}: {len(v.terms)} terms" for n, v in group.items())

    n_rules = len(rs.parsed_rules)
    return (
        f"ruleset '{rs.name}': inputs ({variables(rs.inputs)}), outputs "
        f"({variables(rs.outputs)}), {n_rules} rule{'s' * (n_rules != 1)}, "
        f"{rs.defuzzifier.type}"
    )


def parse_point(text: str, option: str = "--at") -> dict[str, float]:
    """``"d=0.5,e=-1"`` -> ``{"d": 0.5, "e": -1.0}``; a malformed text is a usage error."""
    point: dict[str, float] = {}
    for item in text.split(","):
        name, sep, value = item.partition("=")
        name = name.strip()
        if not sep or not name:
            fail(
                f"{option}: expected name=value pairs separated by commas, got '{item}'",
                EXIT_USAGE,
            )
        try:
            number = float(value)
        except ValueError:
            fail(f"{option}: {name}: expected a number, got '{value.strip()}'", EXIT_USAGE)
        if not math.isfinite(number):
            fail(f"{option}: {name}: expected a finite number, got '{value.strip()}'", EXIT_USAGE)
        if name in point:
            fail(f"{option}: {name} given twice ({point[name]:g} and {number:g})", EXIT_USAGE)
        point[name] = number
    return point


def tell_compiling(scenario: Scenario) -> None:
    """Say on stderr when a run of ``scenario`` starts by compiling the simulator's kernels."""
    from plant.kernels import compile_note

    note = compile_note()
    if note is not None:
        typer.echo(note, err=True)


def progress(total: float, label: str, *, unit: str, quiet: bool) -> Progress:
    """The progress of a long command on stderr (see :class:`fuzzyrled.progress.Progress`)."""
    from fuzzyrled.progress import Progress

    return Progress(total, label, unit=unit, mode="none" if quiet else "auto")


def stdout_is_terminal() -> bool:
    """Whether progress bars should be drawn."""
    return sys.stdout.isatty()
