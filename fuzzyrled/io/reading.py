"""Reading untrusted text files with bounds: size first, regular files only, located decoding.

Every ruleset format (YAML, FLL, FIS, FCL) and the scenario files are read through
:func:`read_text_file`, so the same promises hold for all of them:

- the file must be a regular file: a FIFO (which would block), a device such as ``/dev/zero``
  (which never ends) or a folder is refused by name, before a byte is read;
- its size is compared with :attr:`~fuzzyrled.io.located.Limits.max_bytes` before it is read, and
  at most that many bytes (plus one) are ever read, so a file that grows while it is read cannot
  exceed the bound;
- text is UTF-8 (a BOM is allowed) or BOM-marked UTF-16; any other byte is an error that names the
  file, the line, the column and the byte.

:func:`check_text_size` applies the same size bound to text given directly (``loads``).
"""

from __future__ import annotations

import codecs
import os
import stat

from fuzzyrled.errors import Issue, RulesetError
from fuzzyrled.io.located import DEFAULT_LIMITS, Limits

__all__ = ["check_text_size", "decode", "read_text_file", "too_big"]

_KINDS = (
    (stat.S_ISFIFO, "a FIFO (named pipe)"),
    (stat.S_ISCHR, "a character device"),
    (stat.S_ISBLK, "a block device"),
    (stat.S_ISSOCK, "a socket"),
    (stat.S_ISDIR, "a folder"),
)


def too_big(size: int, limits: Limits, what: str, filename: str | None) -> RulesetError:
    """The error for an input over :attr:`Limits.max_bytes`, naming both numbers."""
    message = (
        f"{what} is {size:,} bytes, more than the limit of {limits.max_bytes:,} bytes "
        "(Limits.max_bytes)"
    )
    return RulesetError([Issue(message, file=filename)])


def check_text_size(text: str, filename: str | None, limits: Limits = DEFAULT_LIMITS) -> None:
    """Refuse a text longer than :attr:`Limits.max_bytes` bytes of UTF-8.

    Examples
    --------
    >>> check_text_size("x" * 10, "a.fis", Limits(max_bytes=4))
    Traceback (most recent call last):
    ...
    fuzzyrled.errors.RulesetError: a.fis: document is 10 bytes, more than the limit of 4 bytes ...
    """
    size = len(text)
    if limits.max_bytes // 4 < size <= limits.max_bytes:  # only then can the UTF-8 size matter
        size = len(text.encode("utf-8", "surrogatepass"))
    if size > limits.max_bytes:
        raise too_big(size, limits, "document", filename)


def _kind(mode: int) -> str | None:
    """What a file that is not regular is, in words; ``None`` for a regular file."""
    if stat.S_ISREG(mode):
        return None
    for test, words in _KINDS:
        if test(mode):
            return words
    return "not a regular file"


def _refuse_kind(mode: int, filename: str) -> None:
    kind = _kind(mode)
    if kind is not None:
        message = f"cannot read the file: it is {kind}, not a regular file"
        raise RulesetError([Issue(message, file=filename)])


def read_text_file(path: str | os.PathLike[str], *, limits: Limits = DEFAULT_LIMITS) -> str:
    r"""Read a regular text file of at most :attr:`Limits.max_bytes` bytes and decode it.

    Parameters
    ----------
    path : str or path-like
        The file; its name as given is used in error messages.
    limits : Limits
        ``max_bytes`` bounds the size (compared with ``os.stat`` before any byte is read).

    Returns
    -------
    str
        The decoded text (see :func:`decode`).

    Raises
    ------
    fuzzyrled.errors.RulesetError
        If the file does not exist or cannot be read, is not a regular file (a FIFO, a device),
        is too large, or is not UTF-8 text (the issue names the line, column and byte).

    Examples
    --------
    >>> read_text_file("/dev/zero")
    Traceback (most recent call last):
    ...
    fuzzyrled.errors.RulesetError: /dev/zero: cannot read the file: it is a character device, ...
    """
    filename = os.fspath(path)
    try:
        info = os.stat(filename)
        _refuse_kind(info.st_mode, filename)  # before open(): opening a FIFO blocks
        if info.st_size > limits.max_bytes:
            raise too_big(info.st_size, limits, "file", filename)
        with open(filename, "rb") as handle:
            _refuse_kind(os.fstat(handle.fileno()).st_mode, filename)  # swapped since stat()
            raw = handle.read(limits.max_bytes + 1)
    except OSError as exc:
        message = f"cannot read the file: {exc.strerror or exc}"
        raise RulesetError([Issue(message, file=filename)]) from exc
    if len(raw) > limits.max_bytes:
        raise too_big(len(raw), limits, "file", filename)
    return decode(raw, filename)


def decode(raw: bytes, filename: str | None) -> str:
    r"""UTF-8 (optionally with a BOM) or BOM-marked UTF-16 text; a located error otherwise.

    Examples
    --------
    >>> decode(b"name: x\nunits: \xb0C\n", "a.fll")
    Traceback (most recent call last):
    ...
    fuzzyrled.errors.RulesetError: a.fll:2:8: invalid UTF-8 byte 0xb0 (save the file as UTF-8)
    """
    if raw.startswith((codecs.BOM_UTF16_LE, codecs.BOM_UTF16_BE)):
        try:
            return raw.decode("utf-16")
        except UnicodeDecodeError as exc:
            message = f"invalid UTF-16 text ({exc.reason})"
            raise RulesetError([Issue(message, file=filename)]) from exc
    try:
        return raw.decode("utf-8-sig")
    except UnicodeDecodeError as exc:
        before = raw[: exc.start]
        line_start = before.rfind(b"\n") + 1
        column = len(before[line_start:].decode("utf-8-sig", "replace")) + 1
        message = f"invalid UTF-8 byte 0x{raw[exc.start]:02x} (save the file as UTF-8)"
        issue = Issue(message, (), filename, before.count(b"\n") + 1, column, value=raw[exc.start])
        raise RulesetError([issue]) from exc
