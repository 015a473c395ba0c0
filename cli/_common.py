"""What every command shares: error reporting, exit codes, loading rulesets by path or name."""

from __future__ import annotations

import contextlib
import os
import sys
from collections.abc import Iterator
from pathlib import Path
from typing import TYPE_CHECKING, NoReturn

import typer

if TYPE_CHECKING:
    from fuzzyrled.model import Ruleset

EXIT_OK = 0
EXIT_INVALID = 1
EXIT_USAGE = 2

_state = {"debug": False}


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
    from fuzzyrled.errors import FuzzyError

    try:
        yield
    except (FuzzyError, OSError, UnicodeDecodeError) as exc:
        if _state["debug"]:
            raise
        message = str(exc)
        if isinstance(exc, OSError) and exc.filename is not None:
            message = f"{exc.filename}: {exc.strerror or exc}"
        fail(message)


def load_ruleset(source: str) -> Ruleset:
    """Load a ruleset from a path (any supported format, by extension) or a built-in name."""
    from fuzzyrled.io.formats import load
    from fuzzyrled.io.yaml import builtin_names, load_builtin
    from fuzzyrled.io.yaml import load as load_yaml

    path = Path(source)
    if path.exists() or os.sep in source or path.suffix:
        return load(path)
    if source in builtin_names():
        return load_builtin(source)
    return load_yaml(path)  # raises the file-not-found error with the name the user gave


def stdout_is_terminal() -> bool:
    """Whether progress bars should be drawn."""
    return sys.stdout.isatty()
