"""``fuzzyrled edit``: edit a ruleset in the user's editor, saving it only when it is valid."""

import os
import shutil
import subprocess
import tempfile
from pathlib import Path
from typing import TYPE_CHECKING, Annotated

import typer

from cli._common import fail, summary, user_errors

if TYPE_CHECKING:
    from fuzzyrled.model import Ruleset


def register(app: typer.Typer) -> None:
    """Add this group's commands to ``app``."""
    app.command("edit")(edit)


def editor_command() -> list[str]:
    """The editor to run: ``$VISUAL``, else ``$EDITOR`` (split like a shell), else nano, else vi."""
    import shlex

    for variable in ("VISUAL", "EDITOR"):
        value = os.environ.get(variable, "").strip()
        if not value:
            continue
        try:
            argv = shlex.split(value)
        except ValueError as exc:
            fail(f"${variable}: cannot split '{value}' into a command ({exc})")
        if not argv or shutil.which(argv[0]) is None:
            fail(
                f"editor '{argv[0] if argv else value}' (from ${variable}) not found; set "
                "$VISUAL or $EDITOR to an installed editor, e.g. EDITOR=nano or "
                'EDITOR="code --wait"'
            )
        return argv
    for fallback in ("nano", "vi"):
        if shutil.which(fallback):
            return [fallback]
    fail('no editor found: set $VISUAL or $EDITOR (e.g. EDITOR=nano or EDITOR="code --wait")')


def _problems(data: bytes, file: Path, fmt: str) -> "tuple[list[str], Ruleset | None]":
    """Every problem of an edited ruleset, messages naming ``file``; or the valid ruleset."""
    from fuzzyrled.errors import FuzzyError, RulesetError
    from fuzzyrled.io.formats import loads

    try:
        text = data.decode("utf-8")
    except UnicodeDecodeError as exc:
        return [f"{file}: not UTF-8 text ({exc.reason} at byte {exc.start})"], None
    try:
        return [], loads(text, fmt, filename=str(file))
    except RulesetError as exc:
        return [str(issue.located(str(file), None, None)) for issue in exc.issues], None
    except FuzzyError as exc:
        return [f"{file}: {exc}"], None


def _run_editor(argv: list[str], path: Path, file: Path, keep: Path) -> None:
    try:
        status = subprocess.run([*argv, str(path)], check=False).returncode
    except OSError as exc:
        fail(f"cannot run the editor '{argv[0]}': {exc.strerror or exc}")
    if status != 0:
        fail(
            f"{file}: the editor exited with status {status}; file left unchanged (your copy: "
            f"{keep})"
        )


def edit(
    file: Annotated[Path, typer.Argument(help="The ruleset file to edit.")],
) -> None:
    """Edit a ruleset in $VISUAL / $EDITOR; save it only if it is valid (re-open otherwise)."""
    if not file.is_file():
        fail(f"{file}: no such file (create one with `fuzzyrled new {file} --inputs ...`)")
    from fuzzyrled.io.formats import format_of

    target = file.resolve()
    with user_errors():
        fmt = format_of(file)
    argv = editor_command()
    with user_errors():
        original = target.read_bytes()
        workdir = Path(tempfile.mkdtemp(prefix="fuzzyrled-edit-"))
        copy = workdir / target.name
        copy.write_bytes(original)
    while True:
        _run_editor(argv, copy, file, copy)
        with user_errors():
            edited = copy.read_bytes()
        if edited == original:
            shutil.rmtree(workdir, ignore_errors=True)
            typer.echo(f"{file}: no changes")
            return
        problems, rs = _problems(edited, file, fmt)
        if rs is not None:
            _save(target, original, edited, file, copy)
            shutil.rmtree(workdir, ignore_errors=True)
            typer.echo(f"{file}: saved, {summary(rs)}")
            return
        for line in problems:
            typer.echo(line, err=True)
        if not _again():
            fail(f"{file}: not saved, it would be invalid; file left unchanged (your copy: {copy})")


def _save(target: Path, original: bytes, edited: bytes, file: Path, copy: Path) -> None:
    """Replace ``target`` by ``edited``, unless it changed on disk since it was read."""
    from fuzzyrled.io.atomic import write_bytes

    with user_errors():
        if target.read_bytes() != original:
            fail(
                f"{file}: changed on disk while you were editing; not overwritten "
                f"(your version: {copy})"
            )
        write_bytes(target, edited)  # atomic, keeping the file's permissions


def _again() -> bool:
    """Ask whether to re-open the editor (yes by default; no when there is no one to ask)."""
    try:
        return typer.confirm("Re-open the editor?", default=True, err=True)
    except (typer.Abort, EOFError):
        return False
