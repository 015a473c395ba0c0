"""Where the chunks of a sweep run, and :func:`run_sweep`, which runs them all.

:func:`run_sweep` runs the chunks (:func:`plant.sweep.run.run_chunk`) in this process, in a pool
of threads (``workers``), on a Dask ``LocalCluster`` (``scheduler="local"``) or on an existing
Dask cluster (``scheduler="tcp://HOST:PORT"``). Each chunk goes to a worker as the plan's JSON
and its index; each finished chunk comes back as a record, checked against the plan's
fingerprint and, with an output folder, written at once (:mod:`plant.sweep.store`), so that
``resume=True`` skips the chunks already there. The results are the same whichever scheduler
runs the chunks.
"""

from __future__ import annotations

import json
import os
import re
import threading
from collections.abc import Callable, Iterator, Sequence
from contextlib import contextmanager
from pathlib import Path
from typing import TYPE_CHECKING, Any

from plant.sweep.errors import SweepError
from plant.sweep.plan import SweepPlan
from plant.sweep.run import SweepResult, run_chunk
from plant.sweep.store import atomic_write, chunk_path, prepare_output

__all__ = ["check_scheduler", "dask_client", "map_chunks", "run_sweep"]

if TYPE_CHECKING:
    from distributed import Client

ChunkCallback = Callable[[dict[str, Any]], None]
"""What receives each finished chunk's record."""
ChunkRunner = Callable[[str, int], dict[str, Any]]
"""``runner(plan_json, chunk) -> record`` (:func:`plant.sweep.run.run_chunk`)."""


def run_sweep(
    plan: SweepPlan,
    out: str | os.PathLike[str] | None = None,
    *,
    workers: int | None = None,
    scheduler: str | None = None,
    resume: bool = False,
    progress: Callable[[int, int], None] | None = None,
    sample_progress: Callable[[int, int], None] | bool | None = None,
) -> SweepResult:
    """Run every chunk of a plan (those not yet written, with ``resume``).

    Parameters
    ----------
    plan : SweepPlan
    out : path-like, optional
        Folder for ``plan.json`` and ``chunks/chunk_XXXX.json`` (each written as soon as its
        chunk completes); None keeps everything in memory.
    workers : int, optional
        Threads of this process (or Dask workers of a LocalCluster); default
        ``os.cpu_count()``. With 1 and no scheduler the chunks run one after the other.
    scheduler : str, optional
        None (this machine), ``"local"`` (a Dask LocalCluster) or ``"tcp://HOST:PORT"`` (an
        existing Dask scheduler; its workers need this package installed).
    resume : bool
        Reuse the chunks of the same plan already in ``out``; without it an ``out`` that already
        holds a sweep is refused.
    progress : callable, optional
        Called as ``progress(done, total)`` (chunks) when one completes (resumed ones count at
        the start).
    sample_progress : callable, optional
        Called as ``sample_progress(done, total)`` (samples) as each sample's run ends (the
        samples of resumed chunks count at the start; on Dask, a chunk's samples count when the
        chunk comes back). From the worker threads: it must be quick and thread-safe. ``True``
        shows a bar over the samples (a notebook's bar in Jupyter, see
        :class:`fuzzyrled.progress.Progress`).

    Returns
    -------
    SweepResult

    Raises
    ------
    SweepError
        A bad scheduler or worker count, dask missing, an ``out`` holding another sweep (all
        checked before anything runs), an unreachable scheduler.

    Examples
    --------
    >>> from plant.scenario import Scenario
    >>> plan = SweepPlan.create(Scenario(name="x"), samples=2, seed=0, duration=0.02)
    >>> [row["status"] for row in run_sweep(plan, workers=1).rows]
    ['timeout', 'timeout']
    """
    if workers is not None and not (isinstance(workers, int) and workers >= 1):
        raise SweepError(f"--workers: expected a whole number >= 1, got {workers!r}")
    if sample_progress is True:
        from fuzzyrled.progress import Progress

        label = f"sweep {plan.scenario.name} ({plan.scenario.controller.kind})"
        with Progress(plan.samples, label, unit="samples") as bar:
            return run_sweep(
                plan, out, workers=workers, scheduler=scheduler, resume=resume,
                progress=progress, sample_progress=lambda done, _total: bar.update_to(done),
            )
    check_scheduler(scheduler)
    folder = Path(out) if out is not None else None
    found = prepare_output(plan, folder, resume) if folder is not None else None
    records = found.records if found is not None else {}
    resumed = len(records)
    total = plan.chunks
    if progress is not None and records:
        progress(len(records), total)
    fingerprint = plan.fingerprint()
    counter = _SampleCounter(sample_progress, plan.samples) if callable(sample_progress) else None
    if counter is not None and records:
        counter.add(sum(len(r["rows"]) for r in records.values()))

    def done(record: dict[str, Any]) -> None:
        if record["fingerprint"] != fingerprint:  # a worker running other code
            raise SweepError(f"chunk {record['chunk']}: came back from a different plan")
        records[record["chunk"]] = record
        if folder is not None:
            atomic_write(chunk_path(folder, record["chunk"]), json.dumps(record) + "\n")
        if progress is not None:
            progress(len(records), total)

    pending = [c for c in range(total) if c not in records]
    if pending:
        _dispatch(
            plan.to_json(), pending, done, workers or os.cpu_count() or 1, scheduler, counter
        )
    return SweepResult(
        plan=plan,
        rows=[row for c in range(total) for row in records[c]["rows"]],
        wall_time_s=float(sum(r["wall_time_s"] for r in records.values())),
        resumed=resumed,
        notes=found.notes if found is not None else [],
        chunk_files=[chunk_path(folder, c) for c in range(total)] if folder else [],
    )


def check_scheduler(scheduler: str | None) -> None:
    """Refuse a scheduler address that is none, or Dask missing (before anything runs).

    Raises
    ------
    SweepError
        Naming ``--scheduler`` and the value.
    """
    if scheduler is None or scheduler == "local":
        pass
    elif not re.match(r"^(tcp|tls)://[^/\s:]+:\d+$", scheduler):
        raise SweepError(
            f"--scheduler: expected 'local' or the address of a Dask scheduler "
            f"(tcp://HOST:PORT), got {scheduler!r}"
        )
    if scheduler is not None:
        try:
            import distributed  # noqa: F401
        except ImportError:
            raise SweepError(
                "--scheduler needs dask.distributed, which is not installed; install the "
                "optional extra: pip install 'fuzzyrled[distributed]'"
            ) from None


class _SampleCounter:
    """Samples done, counted from any thread, reported as ``callback(done, total)``."""

    def __init__(self, callback: Callable[[int, int], None], total: int) -> None:
        self.callback, self.total, self.done = callback, total, 0
        self.lock = threading.Lock()

    def add(self, count: int = 1) -> None:
        with self.lock:
            self.done += count
            self.callback(self.done, self.total)

    def one(self) -> None:
        self.add(1)


def _run_in_process(
    plan_json: str, pending: Sequence[int], done: ChunkCallback,
    on_sample: Callable[[], None] | None = None,
) -> None:
    """Run the chunks ``pending`` one after the other in this process."""
    for chunk in pending:
        done(run_chunk(plan_json, chunk, on_sample=on_sample))


def _run_in_pool(
    plan_json: str, pending: Sequence[int], done: ChunkCallback, workers: int,
    on_sample: Callable[[], None] | None = None,
) -> None:
    """Run the chunks ``pending`` on ``workers`` threads of this process, handing each to ``done``.

    Threads, not processes: the closed loop runs in numba kernels that release the GIL, and a
    thread starts at no cost, where a new process would import numpy and load the kernels
    (about a second) before its first sample; no worker can outlive the sweep.
    """
    import threading
    from concurrent.futures import ThreadPoolExecutor, as_completed

    stop = threading.Event()
    pool = ThreadPoolExecutor(max_workers=min(workers, len(pending)))
    try:
        futures = [pool.submit(run_chunk, plan_json, chunk, stop, on_sample) for chunk in pending]
        for future in as_completed(futures):
            done(future.result())
    except BaseException:  # Ctrl-C or a failed chunk: stop the running ones, drop the queued
        stop.set()
        pool.shutdown(wait=False, cancel_futures=True)
        raise
    pool.shutdown()


@contextmanager
def dask_client(scheduler: str, workers: int) -> Iterator[Client]:
    """A Dask client: of a new LocalCluster (``"local"``, ``workers`` processes) or at an address.

    Raises
    ------
    SweepError
        The scheduler at the address cannot be reached.
    """
    from distributed import Client, LocalCluster

    cluster = None
    try:
        if scheduler == "local":
            cluster = LocalCluster(
                n_workers=workers, threads_per_worker=1, processes=True,
                dashboard_address=None,
            )
            client = Client(cluster)
        else:
            try:
                client = Client(scheduler, timeout="10s")
            except OSError as exc:
                raise SweepError(f"cannot reach the Dask scheduler at {scheduler}: {exc}") from None
        with client:
            yield client
    finally:
        if cluster is not None:
            cluster.close()


def map_chunks(
    jobs: Sequence[tuple[str, int]],
    *,
    workers: int = 1,
    client: Client | None = None,
    runner: ChunkRunner = run_chunk,
) -> list[dict[str, Any]]:
    """Run ``(plan_json, chunk)`` jobs, of one plan or of several; their records in job order.

    Parameters
    ----------
    jobs : sequence of (str, int)
        Each a plan's JSON (:meth:`SweepPlan.to_json`) and a chunk index.
    workers : int
        Threads of this process (without ``client``).
    client : distributed.Client, optional
        Run the jobs on its cluster instead (:func:`dask_client`).
    runner : callable
        What runs one job (:func:`plant.sweep.run.run_chunk`).
    """
    if not jobs:
        return []
    if client is not None:
        futures = [client.submit(runner, plan, chunk, pure=False) for plan, chunk in jobs]
        records: list[dict[str, Any]] = client.gather(futures)
        return records
    if workers == 1 or len(jobs) == 1:
        return [runner(plan, chunk) for plan, chunk in jobs]
    from concurrent.futures import ThreadPoolExecutor

    with ThreadPoolExecutor(max_workers=min(workers, len(jobs))) as pool:
        return list(pool.map(lambda job: runner(*job), jobs))


def _run_on_dask(
    plan_json: str, pending: Sequence[int], done: ChunkCallback, workers: int, scheduler: str
) -> None:
    """Run the chunks ``pending`` on Dask: a new LocalCluster, or the scheduler at an address."""
    from distributed import as_completed

    with dask_client(scheduler, workers) as client:
        futures = [client.submit(run_chunk, plan_json, c, pure=False) for c in pending]
        for future in as_completed(futures):
            done(future.result())


def _dispatch(
    plan_json: str, pending: Sequence[int], done: ChunkCallback, workers: int,
    scheduler: str | None, counter: _SampleCounter | None = None,
) -> None:
    """Run the chunks ``pending`` where asked: on Dask, in this process or in a pool.

    Samples are counted as they end in this process's threads; a Dask chunk's when it is back.
    """
    on_sample = counter.one if counter is not None else None
    if scheduler is not None:
        def done_counted(record: dict[str, Any]) -> None:
            done(record)
            if counter is not None:
                counter.add(len(record["rows"]))

        _run_on_dask(plan_json, pending, done_counted, workers, scheduler)
    elif workers == 1 or len(pending) == 1:
        _run_in_process(plan_json, pending, done, on_sample)
    else:
        _run_in_pool(plan_json, pending, done, workers, on_sample)
