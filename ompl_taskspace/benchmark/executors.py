"""Where the isolated runs execute: K local worker processes, or an existing Dask cluster.

* Local (``--jobs K``): K threads of the runner each start one isolated worker process at a
  time (:func:`~ompl_taskspace.benchmark.isolation.run_isolated`) and wait for it; the threads
  only wait on pipes, so they cost no CPU. ``K = 1`` is a serial benchmark with the same
  per-run isolation.
* Dask (``--scheduler ADDRESS``, the optional extra ``cluster``): every run is submitted to the
  cluster's scheduler as a task that runs the same isolated process on a worker; a worker with
  T threads runs T at a time. The workers need this package (and the config's plugins)
  installed at the same paths. Workers with ``distributed.worker.daemon: false`` start runs
  through a fork server (fast); daemonic workers (Dask's default) through a subprocess per run.

Either way the records come back keyed by ``(experiment, planner, run)`` and are merged in
that order, so the logs do not depend on K or on which worker finished first.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from concurrent.futures import FIRST_COMPLETED, Future, ThreadPoolExecutor, wait
from typing import Any

from ompl_taskspace.benchmark.isolation import INTERRUPTED, STOP, execute_remote, failed_record, run_isolated
from ompl_taskspace.benchmark.task import RunRecord, RunTask
from ompl_taskspace.core.exceptions import OmplTaskspaceError


class ClusterError(OmplTaskspaceError):
    """The Dask cluster cannot be used (the extra is not installed, or the scheduler is unreachable)."""


def _run_guarded(task: RunTask) -> RunRecord:
    """An isolated run; a failure of the runner itself (no process could start) is that run's record."""
    try:
        return run_isolated(task)
    except Exception as exc:  # noqa: BLE001 - recorded, the other runs go on
        # while the benchmark stops, a process that cannot start is a consequence of the stop
        reason = INTERRUPTED if STOP.is_set() else f"runner error: {type(exc).__name__}: {exc}"
        return failed_record(task, reason, 0.0, 0.0, False)


def run_local(
    tasks: Sequence[RunTask], jobs: int, on_record: Callable[[RunRecord], None] | None = None
) -> list[RunRecord]:
    """Run every task in its own process, ``jobs`` at a time.

    ``on_record`` gets each record as its run finishes. When the runner is stopped (Ctrl-C, or
    the benchmark's SIGTERM/SIGHUP handler raising in the main thread), the running children are
    killed, and the runs that had finished but were not handed over yet are handed over before
    the exception goes on (a run killed because of the stop is not: it did not finish).
    """
    records: list[RunRecord] = []
    delivered: set[Future[RunRecord]] = set()

    def deliver(f: Future[RunRecord]) -> None:
        delivered.add(f)
        record = f.result()
        records.append(record)
        if on_record:
            on_record(record)

    STOP.clear()
    pool = ThreadPoolExecutor(max_workers=max(1, jobs), thread_name_prefix="ompl-taskspace-run")
    futures: list[Future[RunRecord]] = []
    try:
        futures = [pool.submit(_run_guarded, t) for t in tasks]
        pending = set(futures)
        while pending:
            done, pending = wait(pending, timeout=0.5, return_when=FIRST_COMPLETED)
            for f in done:
                deliver(f)
    except BaseException:  # Ctrl-C: stop the running children, keep what finished
        STOP.set()
        pool.shutdown(wait=True, cancel_futures=True)
        for f in futures:
            if f not in delivered and f.done() and not f.cancelled() and f.exception() is None:
                if f.result().failure != INTERRUPTED:
                    deliver(f)
        raise
    finally:
        pool.shutdown(wait=True, cancel_futures=True)
        STOP.clear()
    return records


def run_dask(
    tasks: Sequence[RunTask], scheduler: Any, on_record: Callable[[RunRecord], None] | None = None
) -> list[RunRecord]:
    """Run every task on a Dask cluster (``scheduler``: an address, or a ``distributed.Client``)."""
    try:
        from distributed import Client, as_completed
    except ImportError:
        raise ClusterError("--scheduler needs Dask distributed: pip install 'ompl-taskspace[cluster]'") from None
    own = not isinstance(scheduler, Client)
    try:
        client = Client(scheduler, timeout=30) if own else scheduler
    except (OSError, TimeoutError, ValueError) as exc:  # unreachable, or an address Dask cannot parse
        raise ClusterError(f"cannot reach the Dask scheduler at {scheduler}: {exc}") from None
    records: list[RunRecord] = []
    try:
        futures = {
            client.submit(
                execute_remote, t, key=f"ompl-taskspace-run-{t.experiment}-{t.planner}-{t.run}-{t.seed}", pure=False
            ): t
            for t in tasks
        }
        try:
            for future in as_completed(list(futures)):
                try:
                    record = future.result()
                except Exception as exc:  # noqa: BLE001 - a lost worker (KilledWorker...) fails this run only
                    record = failed_record(futures[future], f"Dask: {type(exc).__name__}: {exc}", 0.0, 0.0, False)
                records.append(record)
                if on_record and record.failure != INTERRUPTED:
                    on_record(record)
        except BaseException:
            client.cancel(list(futures))
            raise
    finally:
        if own:
            client.close()
    return records
