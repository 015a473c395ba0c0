"""One loader for every ruleset: a file in any supported format, or a built-in name.

:func:`load` is what ``fuzzyrled.load`` is, and what every command of the CLI reads its
``RULESET`` argument with: an existing file (or anything that looks like a path: it has a
directory or an extension) is read in the format its extension names (YAML, FLL, FIS, FCL;
:mod:`fuzzyrled.io.formats`); otherwise the name of a built-in ruleset (``"tipper"``) is
looked up. :func:`dump` writes a ruleset in the format of the path's extension.

Examples
--------
>>> import fuzzyrled
>>> fuzzyrled.load("tipper").name
'tipper'
>>> import tempfile, pathlib
>>> folder = pathlib.Path(tempfile.mkdtemp())
>>> fuzzyrled.dump(fuzzyrled.load("tipper"), folder / "tipper.fis")
>>> fuzzyrled.load(folder / "tipper.fis").name
'tipper'
"""

from __future__ import annotations

import errno
import os
from pathlib import Path

from fuzzyrled.errors import suggest
from fuzzyrled.model import Ruleset

__all__ = ["dump", "load"]


def load(source: str | os.PathLike[str]) -> Ruleset:
    """Load a ruleset from a file (YAML, FLL, FIS or FCL, by extension) or a built-in name.

    Parameters
    ----------
    source : str or path-like
        A file path, or the name of a built-in ruleset (:func:`fuzzyrled.builtin_names`).

    Returns
    -------
    Ruleset

    Raises
    ------
    fuzzyrled.errors.RulesetError
        Every problem in the file, each with ``file:line:column``.
    fuzzyrled.errors.FuzzyError
        An extension no format has (the message lists the valid ones).
    FileNotFoundError
        Neither a file nor a built-in name; the message lists the built-in names.
    OSError, UnicodeDecodeError
        An unreadable file.
    """
    from fuzzyrled.io import formats
    from fuzzyrled.io.yaml import builtin_names, load_builtin

    path = Path(source)
    text = os.fspath(source)
    if path.exists() or os.sep in text or "/" in text or path.suffix:
        return formats.load(path)
    names = builtin_names()
    if text in names:
        return load_builtin(text)
    raise FileNotFoundError(
        errno.ENOENT,
        f"no such file, nor a built-in ruleset (built-ins: {', '.join(names)}"
        f"{suggest(text, names)})",
        text,
    )


def dump(ruleset: Ruleset, path: str | os.PathLike[str]) -> None:
    """Write a ruleset to a file in the format its extension names (``.yaml``, ``.fll``, ...).

    Raises
    ------
    fuzzyrled.errors.FuzzyError
        An extension no format has, or a ruleset the format cannot express.
    """
    from fuzzyrled.io import formats

    formats.dump(ruleset, path)
