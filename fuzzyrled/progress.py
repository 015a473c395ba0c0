"""Progress of long work: a bar on a terminal or in a notebook, a line every few seconds otherwise.

:class:`Progress` is what every long command (``simulate``, ``sweep``, ``bench``) and the Python
API's ``progress=True`` report through. Its mode:

- ``"bar"``: a `tqdm <https://tqdm.github.io>`_ bar on the stream (a terminal);
- ``"notebook"``: tqdm's notebook widget when ``ipywidgets`` is installed, else tqdm's text bar
  on the stream, which a notebook redraws in place;
- ``"lines"``: one plain line every ``interval`` seconds (a log, CI, a pipe), and a last one if
  any was written; a run shorter than ``interval`` writes nothing;
- ``"none"``: nothing (``--quiet``);
- ``"auto"``: ``"notebook"`` inside a Jupyter kernel, ``"bar"`` when the stream is a terminal,
  ``"lines"`` otherwise.

Updates may come from several threads (a sweep's workers): :meth:`Progress.advance` and
:meth:`Progress.update_to` take a lock.

Examples
--------
>>> import io
>>> out = io.StringIO()
>>> with Progress(8, "sweep", unit="samples", mode="lines", stream=out, interval=0.0) as p:
...     p.advance(3)
...     p.update_to(8)
>>> print(out.getvalue().strip())
sweep: 3/8 samples (38 %)
sweep: 8/8 samples (100 %)
sweep: done, 8/8 samples in 0 s
"""

from __future__ import annotations

import importlib.util
import sys
import threading
import time
from typing import IO, Any, Literal

__all__ = ["Mode", "Progress", "in_notebook"]

Mode = Literal["auto", "bar", "notebook", "lines", "none"]

LINE_INTERVAL = 5.0
"""Seconds between two plain lines (mode ``"lines"``)."""


def in_notebook() -> bool:
    """Whether this process is a Jupyter kernel (IPython's ``ZMQInteractiveShell``)."""
    ipython = sys.modules.get("IPython")
    if ipython is None:
        return False
    shell = ipython.get_ipython()
    return shell is not None and type(shell).__name__ == "ZMQInteractiveShell"


class Progress:
    """Report ``done`` out of ``total`` (samples, seconds of simulated time, ...).

    Parameters
    ----------
    total : float
        What "done" is at the end (> 0).
    label : str
        Shown in front: ``"simulating paper_case1"``.
    unit : str
        Of ``total``: ``"s"``, ``"samples"``.
    mode : {"auto", "bar", "notebook", "lines", "none"}
        See the module's description.
    stream : file, optional
        Where bars and lines go (default: ``sys.stderr``, so that ``--json`` output on stdout
        stays clean).
    interval : float
        Seconds between lines in mode ``"lines"``.
    """

    def __init__(
        self,
        total: float,
        label: str,
        *,
        unit: str = "",
        mode: Mode = "auto",
        stream: IO[str] | None = None,
        interval: float = LINE_INTERVAL,
    ) -> None:
        self.total, self.label, self.unit = float(total), label, unit
        self.stream = stream if stream is not None else sys.stderr
        self.interval = interval
        self.done = 0.0
        self.mode = self._resolve(mode)
        self._lock = threading.Lock()
        self._started = time.perf_counter()
        self._last_line = self._started
        self._lines = 0
        self._bar: Any = None
        if self.mode in ("bar", "notebook"):
            self._bar = self._new_bar()

    def _resolve(self, mode: Mode) -> Mode:
        if mode != "auto":
            return mode
        if in_notebook():
            return "notebook"
        isatty = getattr(self.stream, "isatty", None)
        return "bar" if isatty is not None and isatty() else "lines"

    def _new_bar(self) -> Any:
        whole = float(self.total).is_integer()
        counts = "{n:.0f}/{total:.0f}" if whole else "{n:.1f}/{total:.1f}"
        options: dict[str, Any] = {
            "total": self.total,
            "desc": self.label,
            "bar_format": "{l_bar}{bar}| " + counts + f" {self.unit} " + "[{elapsed}<{remaining}]",
            "dynamic_ncols": True,
            "leave": True,
        }
        if self.mode == "notebook" and importlib.util.find_spec("ipywidgets") is not None:
            from tqdm.notebook import tqdm as widget_bar  # needs ipywidgets

            return widget_bar(**options)
        from tqdm.std import tqdm as text_bar

        return text_bar(file=self.stream, **options)

    def update_to(self, done: float) -> None:
        """Set what is done (a value below the last one is ignored)."""
        with self._lock:
            if done <= self.done:
                return
            step, self.done = done - self.done, min(float(done), self.total)
            if self._bar is not None:
                self._bar.update(step)
            elif self.mode == "lines":
                now = time.perf_counter()
                if now - self._last_line >= self.interval:
                    self._last_line = now
                    self._write_line()

    def advance(self, step: float = 1.0) -> None:
        """Add ``step`` to what is done."""
        with self._lock:
            target = self.done + step
        self.update_to(target)

    def _write_line(self) -> None:
        percent = 100.0 * self.done / self.total if self.total > 0 else 100.0
        self.stream.write(
            f"{self.label}: {self._count(self.done)}/{self._count(self.total)} {self.unit} "
            f"({percent:.0f} %)\n"
        )
        self.stream.flush()
        self._lines += 1

    def _count(self, value: float) -> str:
        return f"{value:.0f}" if float(self.total).is_integer() else f"{value:.1f}"

    def finish(self) -> None:
        """The work is complete at what is done (a run that stopped at its goal before ``total``).

        The total becomes what was done, so the bar ends at 100 % and the last line reads
        ``done, 15.4/15.4 s``.
        """
        with self._lock:
            if self.done <= 0.0 or self.done >= self.total:
                return
            self.total = self.done
            if self._bar is not None:
                self._bar.total = self.total
                self._bar.refresh()

    def close(self) -> None:
        """End the bar; in mode ``"lines"``, a last line if any was written."""
        if self._bar is not None:
            self._bar.close()
            self._bar = None
        elif self.mode == "lines" and self._lines:
            elapsed = time.perf_counter() - self._started
            self.stream.write(
                f"{self.label}: done, {self._count(self.done)}/{self._count(self.total)} "
                f"{self.unit} in {elapsed:.0f} s\n"
            )
            self.stream.flush()
            self._lines = 0

    def __enter__(self) -> Progress:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()
