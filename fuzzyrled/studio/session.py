"""One studio session: the file being edited, its text, and what saving an edited version means.

The page edits the ruleset as plain data (for YAML, the data the located reader read from the
file, so its shorthand forms stay). Every question the page asks goes through
:meth:`Session.candidate`: the text the file would hold if it were saved now (for YAML, the
original text with only the changed values rewritten, comments kept:
:mod:`fuzzyrled.studio.yamledit`),
read back by the format's own reader. Validation messages are thus exactly those
``fuzzyrled validate`` would print for the saved file, with its line numbers.

Files: a session reads and writes only its own file and files named inside that file's folder
(:meth:`Session.inside`); a built-in ruleset or ``new`` is saved to a file in the working
directory.
"""

from __future__ import annotations

import contextlib
import difflib
import hashlib
import math
import os
import tempfile
import threading
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from fuzzyrled.errors import FuzzyError, Issue, RulesetError
from fuzzyrled.model import Ruleset

__all__ = [
    "STARTER",
    "Candidate",
    "PathRefused",
    "Session",
    "from_json",
    "open_session",
    "to_json",
]

STARTER = """\
# A starter ruleset (fuzzyrled studio new): two inputs, a 3 x 3 rule table.
name: untitled
inputs:
  x:
    range: [-1.0, 1.0]
    terms:
      N: {type: trapezoid, a: -.inf, b: -.inf, c: -1.0, d: 0.0}
      Z: {type: triangle, a: -1.0, b: 0.0, c: 1.0}
      P: {type: trapezoid, a: 0.0, b: 1.0, c: .inf, d: .inf}
  y:
    range: [-1.0, 1.0]
    terms:
      N: {type: trapezoid, a: -.inf, b: -.inf, c: -1.0, d: 0.0}
      Z: {type: triangle, a: -1.0, b: 0.0, c: 1.0}
      P: {type: trapezoid, a: 0.0, b: 1.0, c: .inf, d: .inf}
outputs:
  u:
    range: [-1.0, 1.0]
    terms:
      N: {type: constant, value: -1.0}
      Z: {type: constant, value: 0.0}
      P: {type: constant, value: 1.0}
defuzzifier: weighted_average
rules:
  table:
    rows: y
    columns: x
    output: u
    cells:
      N: [N, N, Z]
      Z: [N, Z, P]
      P: [Z, P, P]
"""
"""What ``fuzzyrled studio new`` starts from."""

_NON_FINITE = {".inf": math.inf, "-.inf": -math.inf, ".nan": math.nan}


class PathRefused(FuzzyError):
    """A file name the page sent lies outside the session's folder, or is not a plain name."""


def to_json(value: Any) -> Any:
    """Plain data as JSON carries it: infinities and NaN become ``".inf"``, ``"-.inf"``, ``".nan"``.

    Examples
    --------
    >>> to_json({"a": [float("-inf"), 1.5]})
    {'a': ['-.inf', 1.5]}
    """
    if isinstance(value, dict):
        return {str(k): to_json(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [to_json(v) for v in value]
    if isinstance(value, float) and not math.isfinite(value):
        return ".nan" if math.isnan(value) else (".inf" if value > 0 else "-.inf")
    return value


def from_json(value: Any) -> Any:
    """The inverse of :func:`to_json`.

    Examples
    --------
    >>> from_json({"a": ["-.inf", 1.5, "x"]})
    {'a': [-inf, 1.5, 'x']}
    """
    if isinstance(value, dict):
        return {k: from_json(v) for k, v in value.items()}
    if isinstance(value, list):
        return [from_json(v) for v in value]
    if isinstance(value, str) and value in _NON_FINITE:
        return _NON_FINITE[value]
    return value


@dataclass(frozen=True)
class Candidate:
    """What saving edited data would write, and what the format's reader says of it.

    Attributes
    ----------
    text : str
        The file's new text.
    ruleset : Ruleset or None
        The ruleset read back from ``text``; None when it is invalid.
    issues : tuple of Issue
        Every problem, located in ``text`` (file, line, column, field path).
    preserved : bool
        Whether every untouched byte of the original stayed (YAML only; see
        :mod:`fuzzyrled.studio.yamledit`).
    """

    text: str
    ruleset: Ruleset | None
    issues: tuple[Issue, ...]
    preserved: bool


class Session:
    """The file being edited (its last saved text) and the folder the page may name files in.

    Parameters
    ----------
    text : str
        The ruleset's text as last read or saved.
    fmt : str
        Its format (``yaml``, ``fll``, ``fis``, ``fcl``).
    target : Path
        The file saving writes (it may not exist yet, for a built-in or ``new``).
    display : str
        The name messages use (as the user typed it).
    """

    def __init__(self, text: str, fmt: str, target: Path, display: str) -> None:
        self.fmt = fmt
        self.target = target.resolve()
        self.folder = self.target.parent
        self.display = display
        self.lock = threading.Lock()
        self._set_text(text)
        self.on_disk = self._disk_digest()

    def _set_text(self, text: str) -> None:
        from fuzzyrled.io.formats import loads

        self.text = text
        if self.fmt == "yaml":
            from fuzzyrled.io.yamlreader import read_yaml
            from fuzzyrled.studio.yamledit import spans

            self.data: Any = read_yaml(text, self.display).data
            self.spans = spans(text)
        else:
            self.data = loads(text, self.fmt, self.display).to_data()

    def _disk_digest(self) -> str | None:
        try:
            return hashlib.sha256(self.target.read_bytes()).hexdigest()
        except FileNotFoundError:
            return None

    # -- files -------------------------------------------------------------------------------

    def inside(self, name: str) -> Path:
        """The file ``name`` of the session's folder; refused when it would lie elsewhere.

        Raises
        ------
        PathRefused
            For an absolute name, a name with ``..``, or one that resolves (through a symbolic
            link) outside the folder.
        """
        if not name or "\x00" in name or os.path.isabs(name) or ".." in Path(name).parts:
            raise PathRefused(f"'{name}': expected a file name inside {self.folder}")
        resolved = (self.folder / name).resolve()
        if resolved.parent != self.folder and self.folder not in resolved.parents:
            raise PathRefused(f"'{name}': resolves outside {self.folder}")
        return resolved

    # -- the edited state --------------------------------------------------------------------

    def candidate(self, data: Any) -> Candidate:
        """The text saving ``data`` would write, validated as ``fuzzyrled validate`` would."""
        if self.fmt == "yaml":
            from fuzzyrled.studio.yamledit import apply_edits

            edit = apply_edits(self.text, self.data, data, self.spans)
            return self._read_back(edit.text, "yaml", edit.preserved)
        from fuzzyrled.io.formats import dumps
        from fuzzyrled.studio.yamledit import dump_block

        as_yaml = self._read_back(dump_block(data, 0, flow=False) + "\n", "yaml", True)
        if as_yaml.ruleset is None:  # messages name fields only: there is no text of the file
            unplaced = tuple(
                Issue(i.message, i.path, self.display, value=i.value) for i in as_yaml.issues
            )
            return Candidate(self.text, None, unplaced, False)
        return self._read_back(dumps(as_yaml.ruleset, self.fmt), self.fmt, False)

    def check(self, data: Any) -> Candidate:
        """The ruleset ``data`` describes, validated; the same verdict as :meth:`candidate`.

        Quicker when ``data`` is valid (no text is written or read back: the text
        :meth:`candidate` writes reads back as ``data``); an invalid ``data`` takes
        :meth:`candidate`, for its located messages. :attr:`Candidate.text` is then empty.
        """
        import pydantic

        if isinstance(data, dict):
            try:
                return Candidate("", Ruleset.model_validate(data), (), True)
            except (pydantic.ValidationError, RulesetError):
                pass
        return self.candidate(data)

    def _read_back(self, text: str, fmt: str, preserved: bool) -> Candidate:
        from fuzzyrled.io.formats import loads

        try:
            ruleset = loads(text, fmt, self.display)
        except RulesetError as exc:
            located = tuple(i.located(self.display, None, None) for i in exc.issues)
            return Candidate(text, None, located, preserved)
        except FuzzyError as exc:
            return Candidate(text, None, (Issue(str(exc), file=self.display),), preserved)
        return Candidate(text, ruleset, (), preserved)

    def diff(self, text: str) -> str:
        """Unified diff from the last saved text to ``text``."""
        name = self.target.name
        lines = difflib.unified_diff(
            self.text.splitlines(keepends=True),
            text.splitlines(keepends=True),
            fromfile=f"{name} (saved)",
            tofile=f"{name} (edited)",
        )
        return "".join(lines)

    def changed_on_disk(self) -> bool:
        """Whether the file changed since the session read or saved it."""
        return self._disk_digest() != self.on_disk

    def save(self, text: str) -> None:
        """Write ``text`` to the target (atomically) and make it the saved text."""
        replace_atomically(self.target, text.encode("utf-8"))
        self._set_text(text)
        self.on_disk = self._disk_digest()


def replace_atomically(target: Path, data: bytes) -> None:
    """Write ``data`` to a temporary file beside ``target``, then rename it over ``target``."""
    fd, name = tempfile.mkstemp(dir=target.parent, prefix=f".{target.name}.", suffix=".tmp")
    try:
        with os.fdopen(fd, "wb") as handle:
            handle.write(data)
            handle.flush()
            os.fsync(handle.fileno())
        if target.exists():
            os.chmod(name, target.stat().st_mode & 0o7777)
        os.replace(name, target)
    except BaseException:
        with contextlib.suppress(OSError):
            os.unlink(name)
        raise


def open_session(source: str, cwd: Path) -> Session:
    """A session on a ruleset file, a built-in ruleset name, or ``new``.

    Parameters
    ----------
    source : str
        A path (any supported format), a built-in name (saved to ``cwd/NAME.yaml``), or ``new``
        (the :data:`STARTER` ruleset, saved to ``cwd/untitled.yaml``).
    cwd : Path
        Where a built-in or a new ruleset is saved.

    Raises
    ------
    fuzzyrled.errors.FuzzyError
        An unknown name or extension, an unreadable or invalid file, or a file to save to
        that already exists.
    """
    from fuzzyrled.io.formats import format_of
    from fuzzyrled.io.yaml import builtin_names, builtin_path

    path = Path(source)
    if path.exists():  # a YAML file that parses opens even when invalid, to be fixed here
        fmt = format_of(path)
        return Session(path.read_text(encoding="utf-8"), fmt, path, source)
    if source == "new" or source in builtin_names():
        text = STARTER if source == "new" else builtin_path(source).read_text(encoding="utf-8")
        stem = "untitled" if source == "new" else source
        target = cwd / f"{stem}.yaml"
        if target.exists():
            raise FuzzyError(f"{target} exists already: open it with `fuzzyrled studio {target}`")
        return Session(text, "yaml", target, str(target))
    names = ", ".join(["new", *builtin_names()])
    raise FuzzyError(f"{source}: no such file, and no built-in ruleset of that name ({names})")
