"""One benchmark run inside a fresh worker process: a single-run ``ompl.tools.Benchmark``.

:func:`run_task` seeds OMPL's RNG first (``ompl.util.RNG.setSeed`` only takes effect before any
OMPL RNG exists, one reason why every run gets its own process), then numpy's and Python's global
generators and the Python planner (``set_seed``); builds the problem, the setup and the planner;
runs ``Benchmark.benchmark(Request(time, mem, 1))`` and returns what the benchmark recorded as a
:class:`~ompl_taskspace.benchmark.task.RunRecord`, after writing into it what ompl 2.0.1's
bindings cannot report themselves (docs/ompl_bindings.md, "The post-run event sees a copy of the run properties"):

* a Python planner's counters (``graph states``, ``graph motions``, ``iterations``,
  ``propagations``, ``collision checks``, ``nearest neighbour queries``, ...) read in the post-run
  event (the planner is cleared after it), its parameter registry (``parameters()``) as common
  properties;
* an OMPL planner's ``propagations`` and ``collision checks`` from the setup's counters (reset in
  the pre-run event);
* the run's ``seed`` and whether it went over the memory limit;

written with the verified ``getRecordedExperimentData`` workaround (edit the run properties,
assign them back), so that ``saveResultsToFile`` writes them too.

Run as ``python -m ompl_taskspace.benchmark.worker FD`` it reads a pickled task from stdin and
sends its messages through the inherited pipe ``FD`` (the subprocess launcher, used where
``multiprocessing`` cannot start children, e.g. inside a Dask worker).
"""

from __future__ import annotations

import os
import random
import re
import sys
import tempfile
import traceback
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np
from ompl import tools as ot
from ompl import util as ou

from ompl_taskspace.benchmark.guard import SETUP_TIMEOUT, WORKER_GRACE, guard_worker
from ompl_taskspace.benchmark.plugins import load_plugins
from ompl_taskspace.benchmark.task import RunRecord, RunTask
from ompl_taskspace.planner_registry import make_planner, planner_spec
from ompl_taskspace.problems import problem_spec
from ompl_taskspace.setup import make_setup

#: extra run properties every row of the package's logs has
SEED_PROPERTY = "seed INTEGER"
MEMORY_EXCEEDED_PROPERTY = "memory exceeded BOOLEAN"


def property_name(counter: str, value: float) -> str:
    """A counter's OMPL run-property name: words and a type (``"nearest neighbour queries INTEGER"``).

    ``ompl_benchmark_statistics`` turns the words into an SQL column name by joining them with
    ``_``; characters other than letters, digits and ``_`` would make that column invalid SQL.
    """
    words = re.sub(r"[^A-Za-z0-9_]+", " ", counter).split()
    # typed by the value's type, not its value: a float counter that happens to be integral in
    # one run (0.0) must keep its column type, or merged logs get two columns of one name
    kind = "REAL" if isinstance(value, float | np.floating) else "INTEGER"
    return " ".join(words) + " " + kind


def format_value(value: float) -> str:
    return str(int(value)) if float(value).is_integer() else f"{value:g}"


def rss_bytes(pid: int | str = "self") -> int:
    """Resident memory of a process [bytes] (0 where ``/proc`` is not available)."""
    try:
        with open(f"/proc/{pid}/status") as f:
            for line in f:
                if line.startswith("VmRSS:"):
                    return int(line.split()[1]) * 1024
    except OSError:
        pass
    return 0


def peak_rss_bytes() -> int:
    """Peak resident memory of this process since the last :func:`reset_peak_rss` [bytes] (0: unknown).

    The kernel's high-water mark (``VmHWM``): every page the process ever had resident counts,
    however briefly, which a sampling watcher cannot promise.
    """
    try:
        with open("/proc/self/status") as f:
            for line in f:
                if line.startswith("VmHWM:"):
                    return int(line.split()[1]) * 1024
    except OSError:
        pass
    return 0


def reset_peak_rss() -> bool:
    """Restart the high-water mark of :func:`peak_rss_bytes` at the current resident memory.

    Linux resets ``VmHWM`` when ``5`` is written to ``/proc/self/clear_refs``. Returns whether it
    did (elsewhere the peak includes the problem's setup and cannot be used for the run alone).
    """
    try:
        with open("/proc/self/clear_refs", "w") as f:
            f.write("5")
    except OSError:
        return False
    return True


def _vm_bytes() -> int:
    try:
        with open("/proc/self/statm") as f:
            return int(f.read().split()[0]) * os.sysconf("SC_PAGE_SIZE")
    except (OSError, ValueError):
        return 0


#: address space allowed beyond the memory limit (thread stacks and malloc arenas reserve some)
ADDRESS_SPACE_SLACK = 512 * 2**20


def limit_memory(mem_limit_mb: float) -> None:
    """Cap the address space at its current size + the limit (+ slack): allocations beyond fail."""
    import resource

    current = _vm_bytes()
    if not current or not np.isfinite(mem_limit_mb):
        return
    soft = current + int(mem_limit_mb * 2**20) + ADDRESS_SPACE_SLACK
    _, hard = resource.getrlimit(resource.RLIMIT_AS)
    if hard != resource.RLIM_INFINITY:
        soft = min(soft, hard)
    resource.setrlimit(resource.RLIMIT_AS, (soft, hard))


def _read_ompl_log(path: Path) -> tuple[str, tuple[str, ...]]:
    """The version line and the enum block of a log written by ``saveResultsToFile``."""
    lines = path.read_text(encoding="utf-8", errors="replace").splitlines()
    version = lines[0] if lines and " version " in lines[0] else ""
    enums: tuple[str, ...] = ()
    for i, line in enumerate(lines):
        m = re.fullmatch(r"(\d+) enum types?", line)
        if m:
            enums = tuple(lines[i : i + 1 + int(m.group(1))])
            break
    return version, enums


def _save_and_read(bm: Any) -> tuple[str, tuple[str, ...]]:
    """``saveResultsToFile`` into a file without a name (nothing to leave behind if the worker is
    killed while it writes): a nameless temporary file reopened by OMPL through ``/proc/self/fd``
    on Linux, a temporary folder elsewhere."""
    with tempfile.TemporaryFile() as f:
        via_proc = Path(f"/proc/self/fd/{f.fileno()}")
        if via_proc.exists():
            bm.saveResultsToFile(str(via_proc))
            f.seek(0)
            if f.read(1):
                return _read_ompl_log(via_proc)
    with tempfile.TemporaryDirectory() as tmp:
        log_path = Path(tmp) / "run.log"
        bm.saveResultsToFile(str(log_path))
        return _read_ompl_log(log_path)


def run_task(
    task: RunTask,
    *,
    on_ready: Callable[[], None] | None = None,
    keep_log: str | Path | None = None,
) -> RunRecord:
    """Run ``task`` in this process (which must not have created any OMPL RNG yet).

    Args:
        task: The run.
        on_ready: Called just before ``Benchmark.benchmark`` (the launcher sets the memory
            limit and starts its watchdog clocks there).
        keep_log: Where to keep the single-run log OMPL's ``saveResultsToFile`` writes.
    """
    ou.RNG.setSeed(task.seed)
    if int(ou.RNG.getSeed()) != task.seed:
        raise RuntimeError(
            f"OMPL's RNG did not take the seed {task.seed} (it has {ou.RNG.getSeed()}): an OMPL RNG existed "
            "before the run started (a module imported before it creates OMPL objects)"
        )
    # numpy's legacy global generator, for code in the run that uses it (the package's planners own a
    # Generator, seeded through set_seed below); this process exists for this one run only
    np.random.seed(task.seed % 2**32)  # noqa: NPY002
    random.seed(task.seed)
    load_plugins(task.plugins)
    spec = planner_spec(task.planner_kind)
    problem = problem_spec(task.problem).make(dict(task.overrides), where=task.config_path, base_dir=task.base_dir)
    setup = make_setup(problem)
    planner = make_planner(task.planner_kind, setup, dict(task.planner_params))
    planner.setName(task.label)
    python = bool(task.python or spec.python)
    if python and hasattr(planner, "set_seed"):
        planner.set_seed(task.seed)
    bm = ot.Benchmark(setup, task.experiment_name)
    for name, kind, value in task.parameters:
        bm.addExperimentParameter(name, kind, value)
    bm.addPlanner(planner)
    seen: dict[str, Any] = {}

    def pre_run(_planner: Any) -> None:
        setup.reset_counters()

    def post_run(_planner: Any, _run: Any) -> None:  # the planner is cleared after this event
        if python and hasattr(planner, "progress"):
            seen["counters"] = dict(planner.progress())
            seen["error"] = getattr(planner, "last_error", None) or ""
        else:
            seen["counters"] = {
                "propagations": setup.counters.propagations,
                "collision checks": setup.counters.validity_checks,
            }

    bm.setPreRunEvent(pre_run)
    bm.setPostRunEvent(post_run)
    request = ot.Request(task.time_limit, task.mem_limit, 1)
    request.displayProgress = False
    request.saveConsoleOutput = False  # else OMPL writes ompl_<host>_<date>.console into the current folder
    if on_ready is not None:
        on_ready()
    baseline_mb = rss_bytes() / 2**20
    peak_known = reset_peak_rss()
    bm.benchmark(request)
    peak_mb = peak_rss_bytes() / 2**20 if peak_known else 0.0

    # ---- the getRecordedExperimentData workaround (docs/ompl_bindings.md, the post-run event): edit, assign back
    exp = bm.getRecordedExperimentData()
    planners = list(exp.planners)
    pe = planners[0]
    runs = list(pe.runs)
    run = runs[0]
    for counter, value in seen.get("counters", {}).items():
        run[property_name(counter, value)] = format_value(value)
    run[SEED_PROPERTY] = str(task.seed)
    error = seen.get("error", "")
    memory = float(run["memory REAL"]) if "memory REAL" in run.to_dict() else 0.0
    # the growth during the run, from its peak: OMPL's "memory REAL" is the resident memory when
    # the planner returned, and OMPL's benchmark stops a planner once its resident memory is above
    # the start's + mem_limit, so a planner that frees its memory before returning has a "memory
    # REAL" below the limit and a timeout status; its peak (the kernel's high-water mark) is not
    grown = max(memory, peak_mb) - baseline_mb
    exceeded = grown > task.mem_limit or "MemoryError" in error
    run[MEMORY_EXCEEDED_PROPERTY] = "1" if exceeded else "0"
    pe.runs = runs
    if python and hasattr(planner, "parameters"):
        common = pe.common
        for key, value in planner.parameters().items():
            common[key] = value
        pe.common = common
    planners[0] = pe
    exp.planners = planners

    if keep_log:
        bm.saveResultsToFile(str(keep_log))
        version, enums = _read_ompl_log(Path(keep_log))
    else:
        version, enums = _save_and_read(bm)

    exp = bm.getRecordedExperimentData()
    pe = exp.planners[0]
    run_props = pe.runs[0].to_dict()
    failure = ""
    if run_props.get("status ENUM") == "7":
        last = error.strip().splitlines()[-1] if error.strip() else "status Crash"
        failure = f"crash: {last}" + (" (memory limit exceeded)" if exceeded else "")
    elif exceeded:
        failure = f"memory limit exceeded (peak growth {grown:.0f} MB > {task.mem_limit:g} MB)"
    return RunRecord(
        task=task,
        planner_name=pe.name,
        common=pe.common.to_dict(),
        run=run_props,
        progress=[s.to_dict() if hasattr(s, "to_dict") else dict(s) for s in (pe.runsProgressData or [[]])[0]],
        setup_info=exp.setupInfo,
        cpu_info=exp.cpuInfo,
        host=exp.host,
        start_time=exp.startTime.strftime("%Y-%m-%d %H:%M:%S"),
        duration=float(exp.totalDuration),
        version_line=version,
        enum_lines=enums,
        failure=failure,
        console="",
    )


# ---------------------------------------------------------------------------- child processes
def child_main(
    task: RunTask,
    conn: Any,
    console: int | str | None,
    keep_log: str | None = None,
    runner_pid: int | None = None,
) -> None:
    """Entry point of a worker process: run ``task``, send messages through ``conn``, exit.

    Messages: ``("ready", rss_bytes)`` just before the run, then ``("result", RunRecord)`` or
    ``("error", traceback text)``. The process ends with ``os._exit`` (no interpreter teardown:
    it is faster, and nanobind's leak report at exit is noise).

    Args:
        task: The run.
        conn: The message pipe to the runner.
        console: Where stdout and stderr go: an open file descriptor (the runner's nameless
            temporary file), a path, or ``None`` (unchanged).
        keep_log: Keep the single-run OMPL log at this path.
        runner_pid: The runner's pid (the worker ends itself when it is gone).
    """
    import signal

    guard_worker(runner_pid, SETUP_TIMEOUT + WORKER_GRACE)
    if console is not None:
        fd = console if isinstance(console, int) else os.open(console, os.O_WRONLY | os.O_CREAT | os.O_APPEND, 0o644)
        sys.stdout.flush()
        sys.stderr.flush()
        os.dup2(fd, 1)
        os.dup2(fd, 2)
        os.close(fd)
    code = 0
    try:
        import resource

        _, hard = resource.getrlimit(resource.RLIMIT_CORE)
        resource.setrlimit(resource.RLIMIT_CORE, (0, hard))  # a crashing run leaves no core file
        ou.setLogLevel(ou.LOG_WARN)

        def ready() -> None:
            signal.alarm(max(1, int(np.ceil(task.kill_after + WORKER_GRACE))))
            limit_memory(task.mem_limit)
            conn.send(("ready", rss_bytes()))

        record = run_task(task, on_ready=ready, keep_log=keep_log)
        conn.send(("result", record))
    except BaseException:  # noqa: BLE001 - everything is reported to the runner
        code = 1
        try:
            conn.send(("error", traceback.format_exc()))
        except Exception:  # noqa: BLE001 - the runner sees the exit code
            pass
    finally:
        try:
            conn.close()
        finally:
            sys.stdout.flush()
            sys.stderr.flush()
            os._exit(code)


def _subprocess_main(argv: list[str]) -> None:
    import pickle
    from multiprocessing.connection import Connection

    conn = Connection(int(argv[0]), readable=False)
    task, keep_log = pickle.load(sys.stdin.buffer)
    child_main(task, conn, None, keep_log, int(argv[1]) if len(argv) > 1 else os.getppid())


if __name__ == "__main__":
    _subprocess_main(sys.argv[1:])
