"""Each run in its own process, watched: time and memory limits, crashes recorded, never lost.

:func:`run_isolated` starts a fresh worker process for one :class:`RunTask`
(:func:`ompl_taskspace.benchmark.worker.child_main`) and waits for its record while watching it:

* a process that uses more memory than the limit (resident memory above what it had when the
  run started, plus ``mem_limit``) is killed, and the run is recorded as a crash with
  ``memory exceeded = 1``; inside the worker the address space is also capped
  (``RLIMIT_AS``), so a large allocation fails at once (a Python planner turns the
  ``MemoryError`` into status Crash) and OMPL's own termination condition stops planners
  that grow slowly;
* a process still running ``kill_after`` seconds after its run started is killed (a planner
  that ignores its termination condition);
* a process that dies (segmentation fault, abort, ``os._exit``) without a record is recorded
  as a crash with its signal or exit code and the last lines it printed;
* a run that finished but whose resident memory, as the watchdog sampled it, grew beyond
  ``mem_limit`` is recorded as over the memory limit even if the worker's own peak was not
  available (the worker reads the kernel's high-water mark, which sees every peak).

No worker outlives the runner (:func:`ompl_taskspace.benchmark.guard.guard_worker`): each is
its own process group, which the runner kills (and kills all that are left at exit); it dies
with its parent (``PR_SET_PDEATHSIG``, and a thread that watches the runner's pid); and it ends
itself by an alarm at its run's ``kill_after`` plus a grace. A worker's console (what it
prints) goes to a temporary file without a name (``O_TMPFILE``, handed to the worker as an
open descriptor), so no file is left behind however the runner ends.

Two ways to start the process, same child code:

* ``"forkserver"`` (the default): ``multiprocessing``'s fork server, started once and
  preloaded with the package's modules, forks a clean child per run. Measured on this
  project's machine: about 0.05 s per run after the first, against about 0.8 s with ``spawn``
  (a fresh interpreter importing ompl, Pinocchio, coal). Nothing OMPL creates (RNGs, nanobind
  objects) exists in the fork server: it only imports modules, so each child starts as fresh as
  a spawned one (``RNG.setSeed`` works in it). Plain ``fork`` of the runner is never used.
* ``"subprocess"``: ``python -m ompl_taskspace.benchmark.worker`` with a pipe; used where
  ``multiprocessing`` may not start children: a daemonic process, e.g. a Dask worker started
  by a nanny with the default ``distributed.worker.daemon: true``. It costs a fresh
  interpreter per run (1-2.5 s measured here); Dask workers with
  ``distributed.worker.daemon: false`` (or started with ``--no-nanny``) use the fork server.
"""

from __future__ import annotations

import atexit
import contextlib
import multiprocessing as mp
import os
import pickle
import signal
import subprocess
import sys
import tempfile
import threading
import time
import types
from collections.abc import Iterator
from multiprocessing.connection import Connection
from typing import Any

from ompl_taskspace.benchmark.guard import SETUP_TIMEOUT
from ompl_taskspace.benchmark.stats import CRASH
from ompl_taskspace.benchmark.task import RunRecord, RunTask
from ompl_taskspace.benchmark.worker import MEMORY_EXCEEDED_PROPERTY, SEED_PROPERTY, rss_bytes

#: modules the fork server imports once (imports only: no OMPL object may be created by them;
#: the worker checks that OMPL's RNG still takes its seed). A module that fails to import is
#: skipped by multiprocessing and imported by each run instead.
PRELOAD = ["ompl_taskspace.benchmark.worker", "ompl_taskspace.problems", "ompl_taskspace.planners", "pinocchio", "coal"]
#: resident memory a process may reach while it builds its problem, beyond the run's limit [MB]
SETUP_MEMORY_ALLOWANCE = 2048.0
#: resident memory above the limit tolerated before the watchdog kills a run [MB]
WATCHDOG_SLACK = 64.0

_start_lock = threading.Lock()
_preload_done = False
#: set to stop every running isolated run (Ctrl-C, SIGTERM, SIGHUP)
STOP = threading.Event()
#: the failure of a run stopped because the benchmark was interrupted (never journaled: it did not finish)
INTERRUPTED = "interrupted"
#: pids of the worker processes running now (each the leader of its own process group)
_LIVE: set[int] = set()
_live_lock = threading.Lock()


def kill_group(pid: int) -> None:
    """SIGKILL the process group of worker ``pid`` (the worker alone if it has no group yet)."""
    try:
        os.killpg(pid, signal.SIGKILL)
    except (ProcessLookupError, PermissionError):
        pass
    try:
        os.kill(pid, signal.SIGKILL)
    except (ProcessLookupError, PermissionError):
        pass


def kill_all_workers() -> list[int]:
    """SIGKILL every worker still running (the runner calls it when it ends); the pids killed."""
    with _live_lock:
        pids = sorted(_LIVE)
    for pid in pids:
        kill_group(pid)
    return pids


atexit.register(kill_all_workers)


class _InheritedFd:
    """An open file descriptor handed to a fork-server child, the way ``multiprocessing`` hands pipes."""

    def __init__(self, fd: int) -> None:
        self.fd = fd

    def __reduce__(self) -> tuple[Any, tuple[Any, ...]]:
        from multiprocessing import reduction

        return (_detach_fd, (reduction.DupFd(self.fd),))


def _detach_fd(dup: Any) -> int:
    return int(dup.detach())


def _forkserver_context() -> Any:
    global _preload_done
    ctx = mp.get_context("forkserver")
    with _start_lock:
        if not _preload_done:
            ctx.set_forkserver_preload(PRELOAD)
            _preload_done = True
    return ctx


@contextlib.contextmanager
def _main_hidden() -> Iterator[None]:
    """Start children without re-running the caller's ``__main__`` script in them.

    ``multiprocessing`` re-imports the main script in every forkserver/spawn child (so that
    objects defined there can be unpickled); the worker needs nothing from it, and a script
    without an ``if __name__ == "__main__"`` guard would fail (or rerun its benchmark) in every
    child. The runner's threads start children under one lock, so the swap is not seen by them.
    """
    main = sys.modules.get("__main__")
    sys.modules["__main__"] = types.ModuleType("__main__")
    try:
        yield
    finally:
        if main is not None:
            sys.modules["__main__"] = main


def default_method() -> str:
    """``"subprocess"`` in a daemonic process (which may not have children), else ``"forkserver"``."""
    return "subprocess" if mp.current_process().daemon else "forkserver"


class _Child:
    """A started worker process: its pid, its message pipe, how to kill and reap it."""

    def __init__(self, task: RunTask, method: str, console: Any, keep_log: str | None) -> None:
        self.method = method
        runner = os.getpid()
        if method == "forkserver":
            ctx = _forkserver_context()
            reader, writer = ctx.Pipe(duplex=False)
            args = (task, writer, _InheritedFd(console.fileno()), keep_log, runner)
            self.proc: Any = ctx.Process(target=_child_entry, args=args, daemon=False)
            with _start_lock, _main_hidden():
                self.proc.start()
                self.pid = int(self.proc.pid)
                with _live_lock:
                    _LIVE.add(self.pid)
            writer.close()
            self.conn: Connection = reader
        elif method == "subprocess":
            rfd, wfd = os.pipe()
            try:
                with _start_lock:
                    self.proc = subprocess.Popen(
                        [sys.executable, "-m", "ompl_taskspace.benchmark.worker", str(wfd), str(runner)],
                        stdin=subprocess.PIPE,
                        stdout=console,
                        stderr=subprocess.STDOUT,
                        pass_fds=(wfd,),
                        close_fds=True,
                    )
                    self.pid = int(self.proc.pid)
                    with _live_lock:
                        _LIVE.add(self.pid)
            finally:
                os.close(wfd)
            self.conn = Connection(rfd, writable=False)
            assert self.proc.stdin is not None
            try:
                pickle.dump((task, keep_log), self.proc.stdin)
                self.proc.stdin.close()
            except BrokenPipeError:
                pass
        else:
            raise ValueError(f"unknown isolation method '{method}' (forkserver or subprocess)")

    def alive(self) -> bool:
        if self.method == "forkserver":
            return bool(self.proc.is_alive())
        return self.proc.poll() is None

    def kill(self) -> None:
        kill_group(self.pid)

    def reap(self, timeout: float = 10.0) -> int | None:
        """Wait for the process; its exit code (negative: the signal that ended it)."""
        if self.method == "forkserver":
            self.proc.join(timeout)
            if self.proc.is_alive():
                self.kill()
                self.proc.join(timeout)
            code = self.proc.exitcode
        else:
            try:
                code = self.proc.wait(timeout)
            except subprocess.TimeoutExpired:
                self.kill()
                code = self.proc.wait(timeout)
        if code is None:  # could not be reaped: kill it again
            kill_group(self.pid)
        else:  # reaped; what it started in its process group goes with it
            _kill_group_only(self.pid)
        with _live_lock:
            _LIVE.discard(self.pid)
        self.conn.close()
        return code


def _kill_group_only(pgid: int) -> None:
    """SIGKILL what is left of a reaped worker's process group (processes its planner started)."""
    try:
        os.killpg(pgid, signal.SIGKILL)
    except (ProcessLookupError, PermissionError):
        pass


def _child_entry(task: RunTask, conn: Any, console: int, keep_log: str | None, runner_pid: int) -> None:
    from ompl_taskspace.benchmark.worker import child_main

    child_main(task, conn, console, keep_log, runner_pid)


def _describe_exit(code: int | None) -> str:
    if code is None:
        return "did not exit"
    if code < 0:
        try:
            return f"was killed by signal {signal.Signals(-code).name}"
        except ValueError:
            return f"was killed by signal {-code}"
    return f"exited with code {code} without a result"


def _tail(console: Any, lines: int = 15) -> str:
    try:
        console.seek(0)
        text = console.read().decode("utf-8", errors="replace")
    except (OSError, ValueError):
        return ""
    kept = [ln for ln in text.splitlines() if "leaked" not in ln and "nanobind" not in ln]
    return "\n".join(kept[-lines:])


def failed_record(task: RunTask, reason: str, elapsed: float, peak_mb: float, memory_exceeded: bool) -> RunRecord:
    """The record of a run whose process gave no result: status Crash, no solution."""
    run = {
        "status ENUM": str(CRASH),
        "solved BOOLEAN": "0",
        "approximate solution BOOLEAN": "0",
        "correct solution BOOLEAN": "0",
        "time REAL": f"{elapsed:g}",
        "memory REAL": f"{peak_mb:g}" if peak_mb else "",
        SEED_PROPERTY: str(task.seed),
        MEMORY_EXCEEDED_PROPERTY: "1" if memory_exceeded else "0",
    }
    return RunRecord(task=task, planner_name=f"control_{task.label}", run=run, failure=reason)


def run_isolated(
    task: RunTask,
    *,
    method: str | None = None,
    keep_log: str | None = None,
    poll: float = 0.05,
) -> RunRecord:
    """Run ``task`` in a fresh, watched process and return its record (never raises for run failures).

    Args:
        task: The run.
        method: ``"forkserver"`` or ``"subprocess"`` (default: :func:`default_method`).
        keep_log: Keep the worker's single-run OMPL log at this path (for checks).
        poll: Watchdog period [s].
    """
    method = method or default_method()
    # no name on disk (O_TMPFILE on Linux, unlinked at once elsewhere): nothing to leak
    console = tempfile.TemporaryFile(prefix="ompl_taskspace_run_", suffix=".txt")  # noqa: SIM115 - closed below
    started = time.monotonic()
    try:
        child = _Child(task, method, console, keep_log)
    except BaseException:
        console.close()
        raise
    ready_at: float | None = None
    baseline_mb = 0.0
    peak_mb = 0.0
    record: RunRecord | None = None
    reason = ""
    error_text = ""
    exceeded = False
    try:
        while True:
            if STOP.is_set():
                child.kill()
                reason = INTERRUPTED
                break
            try:
                has_message = child.conn.poll(poll)
            except (EOFError, OSError):
                has_message = False
            if has_message:
                try:
                    kind, payload = child.conn.recv()
                except (EOFError, OSError):  # the child closed the pipe (it died or exited)
                    break
                if kind == "ready":
                    ready_at = time.monotonic()
                    baseline_mb = payload / 2**20
                elif kind == "result":
                    record = payload
                    break
                else:
                    error_text = payload
                    reason = "error: " + payload.strip().splitlines()[-1]
                    break
            elif not child.alive():
                # drain a message sent just before the exit
                try:
                    if child.conn.poll(0):
                        kind, payload = child.conn.recv()
                        if kind == "result":
                            record = payload
                            break
                        if kind == "error":
                            error_text = payload
                            reason = "error: " + payload.strip().splitlines()[-1]
                            break
                except (EOFError, OSError):
                    pass
                break
            now = time.monotonic()
            rss_mb = rss_bytes(child.pid) / 2**20
            peak_mb = max(peak_mb, rss_mb)
            if ready_at is None:
                if rss_mb > task.mem_limit + SETUP_MEMORY_ALLOWANCE:
                    child.kill()
                    reason, exceeded = f"memory limit exceeded while building the problem ({rss_mb:.0f} MB)", True
                    break
                if now - started > SETUP_TIMEOUT:
                    child.kill()
                    reason = f"killed: building the problem took more than {SETUP_TIMEOUT:g} s"
                    break
            else:
                if rss_mb - baseline_mb > task.mem_limit + WATCHDOG_SLACK:
                    child.kill()
                    reason = f"killed: memory limit exceeded ({rss_mb - baseline_mb:.0f} MB > {task.mem_limit:g} MB)"
                    exceeded = True
                    break
                if now - ready_at > task.kill_after:
                    child.kill()
                    reason = f"killed: still running {task.kill_after:g} s after the run started"
                    break
        code = child.reap()
        elapsed = time.monotonic() - (ready_at if ready_at is not None else started)
        if STOP.is_set() and (record is None or record.failed):
            # ended while the benchmark stops (killed by it, or by the signal that stops it): not a
            # finished run, so it is not journaled and --resume runs it again
            record, reason = None, INTERRUPTED
        if record is None:
            if not reason:
                reason = f"the worker process {_describe_exit(code)}"
            record = failed_record(task, reason, elapsed, peak_mb, exceeded)
        elif ready_at is not None and peak_mb - baseline_mb > task.mem_limit:
            mark_memory_exceeded(record, peak_mb - baseline_mb)
        if record.failed:
            record.console = "\n".join(error_text.strip().splitlines()[-15:]) if error_text else _tail(console)
        record.wall_time = time.monotonic() - started
        return record
    finally:
        console.close()


def mark_memory_exceeded(record: RunRecord, grown_mb: float) -> None:
    """Record a finished run as over its memory limit (its resident memory grew by ``grown_mb`` [MB])."""
    if record.run.get(MEMORY_EXCEEDED_PROPERTY) == "1":
        return
    record.run[MEMORY_EXCEEDED_PROPERTY] = "1"
    note = f"memory limit exceeded (peak growth {grown_mb:.0f} MB > {record.task.mem_limit:g} MB)"
    record.failure = f"{record.failure} ({note})" if record.failure else note


def execute_remote(task: RunTask) -> RunRecord:
    """What a Dask worker runs: the same isolated run (a fork server, or a subprocess in a daemonic worker)."""
    return run_isolated(task)
