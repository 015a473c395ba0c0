r"""Atomic file writes: a target is replaced whole or left as it was, never half written.

Every file the commands write goes through :func:`replacing` (or :func:`write_text` /
:func:`write_bytes`): the data go to a temporary file in the target's folder, are flushed to
the disk (``fsync``) and the temporary file is renamed over the target (``os.replace``, atomic
on POSIX and Windows within one file system). A failure at any point (a full disk, a missing
folder, no permission) removes the temporary file and raises an :class:`OSError` whose
``filename`` is the target, so that the message names the file the user asked for; the target
keeps its old contents (or stays absent).

Examples
--------
>>> import tempfile
>>> from pathlib import Path
>>> folder = Path(tempfile.mkdtemp())
>>> write_text(folder / "a.txt", "one\n")
>>> with replacing(folder / "a.txt") as handle:
...     _ = handle.write("two\n")
>>> (folder / "a.txt").read_text(), sorted(p.name for p in folder.iterdir())
('two\n', ['a.txt'])
"""

from __future__ import annotations

import contextlib
import os
import stat
import tempfile
from collections.abc import Iterator
from pathlib import Path
from typing import IO, Any

__all__ = ["replacing", "write_bytes", "write_text"]


def _mode_for(target: Path) -> int:
    """Permissions of the new file: those of the file it replaces, else ``0o666 & ~umask``."""
    try:
        return stat.S_IMODE(target.stat().st_mode)
    except OSError:
        umask = os.umask(0)
        os.umask(umask)
        return 0o666 & ~umask


@contextlib.contextmanager
def replacing(
    path: str | os.PathLike[str], *, binary: bool = False
) -> Iterator[IO[Any]]:
    """Open a temporary file that replaces ``path`` when the block ends without an error.

    Parameters
    ----------
    path : path-like
        The target file.
    binary : bool
        Yield a binary handle (``"wb"``) instead of a UTF-8 text handle (``"w"``).

    Yields
    ------
    file object
        Write the new contents to it.

    Raises
    ------
    OSError
        Creating, writing, syncing or renaming failed; ``filename`` is ``path``, the target is
        untouched and no temporary file is left.
    """
    target = Path(path)
    name: str | None = None
    try:
        fd, name = tempfile.mkstemp(
            dir=target.parent, prefix=f".{target.name}.", suffix=".tmp"
        )
        handle = os.fdopen(fd, "wb") if binary else os.fdopen(fd, "w", encoding="utf-8")
        with handle:
            yield handle
            handle.flush()
            os.fsync(handle.fileno())
        os.chmod(name, _mode_for(target))
        os.replace(name, target)
        name = None
    except OSError as exc:
        reason = exc.strerror or str(exc)
        raise OSError(
            exc.errno, f"cannot write it ({reason}); left as it was", str(target)
        ) from exc
    finally:
        if name is not None:
            with contextlib.suppress(OSError):
                os.unlink(name)


def write_text(path: str | os.PathLike[str], text: str) -> None:
    """Replace ``path`` atomically by ``text`` (UTF-8)."""
    with replacing(path) as handle:
        handle.write(text)


def write_bytes(path: str | os.PathLike[str], data: bytes) -> None:
    """Replace ``path`` atomically by ``data``."""
    with replacing(path, binary=True) as handle:
        handle.write(data)
