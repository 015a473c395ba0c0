"""The one way fuzzyrled and plant compile a kernel: numba's ``njit``, cached on disk.

A kernel is a plain Python function on floats, integers, float arrays and records of those
(``typing.NamedTuple`` of them): it runs as Python when called undecorated (``fn.py_func``) and
as machine code through the decorator. Arithmetic is IEEE-754 as written (no ``fastmath``), so
a compiled kernel gives the bits its own Python source gives, up to libm's ``sin``/``cos``/
``tanh`` (which may differ by an ulp from numpy's SIMD versions).

Importing this module imports numba; import it only from modules that hold kernels, and import
those only where a computation needs them (``validate`` and ``--help`` never do).

numba's on-disk cache is keyed on the stamp of the file that defines each kernel, not of the
files whose kernels it calls: a package whose kernels call across files guards its cache with
:func:`guard_cache` (see :mod:`plant.kernels`).

Examples
--------
>>> import tempfile
>>> folder = Path(tempfile.mkdtemp())
>>> source = folder / "k.py"
>>> _ = source.write_text("x = 1")
>>> (folder / "k.f-1.py311.nbi").touch()
>>> guard_cache([source], folder), guard_cache([source], folder)
(True, False)
"""

from __future__ import annotations

import hashlib
from collections.abc import Callable, Iterable
from pathlib import Path
from typing import Any, TypeVar

from numba import njit

__all__ = ["guard_cache", "inline_kernel", "kernel", "parallel_kernel"]

F = TypeVar("F", bound=Callable[..., Any])


def kernel(fn: F) -> F:
    """Compile ``fn`` with numba (``nopython``, no GIL held, cached on disk)."""
    compiled: F = njit(cache=True, nogil=True)(fn)  # type: ignore[assignment]
    return compiled


def inline_kernel(fn: F) -> F:
    """Compile ``fn`` as :func:`kernel` does, and inline it into every kernel that calls it.

    For the small functions a kernel calls once per point of a batch: a call that is not
    inlined passes each array argument with an atomic reference-count increment and decrement
    (a few nanoseconds each), which is most of the cost of a table look-up
    (``benchmarks/bench_engine.py``: 3 to 4 times the inlined loop). Read the fields of a
    record argument into local names at the top of the function, before any loop, so that
    numba can drop those counts. Called from Python it runs as any kernel.
    """
    compiled: F = njit(cache=True, nogil=True, inline="always")(fn)  # type: ignore[assignment]
    return compiled


def parallel_kernel(fn: F) -> F:
    """Compile ``fn`` as :func:`kernel` does, with numba's ``prange`` loops run on all cores."""
    compiled: F = njit(cache=True, nogil=True, parallel=True)(fn)  # type: ignore[assignment]
    return compiled


def guard_cache(sources: Iterable[Path], cache_dir: Path) -> bool:
    """Drop numba's cached kernels in ``cache_dir`` when any of ``sources`` changed.

    numba checks only the stamp of a kernel's own file; a kernel that calls kernels of other
    files would otherwise load a stale machine code after those files change. The fingerprint
    (SHA-1 of the sources' bytes) is kept in ``cache_dir / "kernels.fingerprint"``. Nothing is
    done where ``cache_dir`` is missing or read-only (an installed package, whose files change
    only all together on an update, and numba's own stamps see that).

    Parameters
    ----------
    sources : iterable of Path
        Every source file whose kernels the cached ones may call.
    cache_dir : Path
        The ``__pycache__`` folder where numba writes the cache of those kernels.

    Returns
    -------
    bool
        Whether stale cache files were removed.
    """
    digest = hashlib.sha1(usedforsecurity=False)
    for path in sorted(sources):
        digest.update(path.name.encode())
        digest.update(path.read_bytes())
    stamp = cache_dir / "kernels.fingerprint"
    try:
        if stamp.read_text() == digest.hexdigest():
            return False
    except OSError:
        pass
    if not cache_dir.is_dir():
        return False
    removed = False
    try:
        for stale in [*cache_dir.glob("*.nbi"), *cache_dir.glob("*.nbc")]:
            stale.unlink(missing_ok=True)
            removed = True
        stamp.write_text(digest.hexdigest())
    except OSError:
        return removed
    return removed
