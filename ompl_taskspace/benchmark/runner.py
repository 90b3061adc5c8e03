"""``run_benchmark``: a config in, logs, a Planner Arena database, plots and ``RESULTS.md`` out.

Steps: read the config (:mod:`~ompl_taskspace.benchmark.spec`), check the output folder
(:mod:`~ompl_taskspace.benchmark.outdir`: a folder, writable, with space, not another
benchmark's), build every problem and planner once (:mod:`~ompl_taskspace.benchmark.preflight`),
run every (experiment, planner, run) in its own process, locally or on Dask
(:mod:`~ompl_taskspace.benchmark.executors`), appending each finished run to the journal
(:mod:`~ompl_taskspace.benchmark.journal`, fsync'd) the moment it finishes; then, from the journal
read back from disk, merge each experiment's runs into one OMPL log
(:mod:`~ompl_taskspace.benchmark.ompl_log`), make the database with OMPL's code
(:mod:`~ompl_taskspace.benchmark.database`), then the statistics, targets, plots and report.
Every output is written under a temporary name and renamed once complete; files of an earlier run
of the benchmark that are not written again are removed by the exact names its ``summary.json``
lists, after the new outputs are complete.

Outputs are written even when runs failed. When the benchmark is stopped (Ctrl-C, SIGTERM,
SIGHUP) the running workers are killed, and the finished runs are in the journal; the outputs are
built from them, unless the folder holds the complete results of an earlier run, which are then
left as they were. ``resume=True`` (``bench --resume``) runs only what the journal lacks.
"""

from __future__ import annotations

import contextlib
import json
import numbers
import os
import shlex
import signal
import threading
import time as _time
from collections.abc import Callable, Iterator, Mapping, Sequence
from pathlib import Path
from typing import Any

from ompl_taskspace.benchmark import plots as _plots
from ompl_taskspace.benchmark.database import make_database
from ompl_taskspace.benchmark.executors import run_dask, run_local
from ompl_taskspace.benchmark.isolation import INTERRUPTED, kill_all_workers
from ompl_taskspace.benchmark.journal import Journal, journal_path, latest, read_journal, read_resumable
from ompl_taskspace.benchmark.machine import machine_info
from ompl_taskspace.benchmark.ompl_log import merge_records, write_log
from ompl_taskspace.benchmark.outdir import (
    JOURNAL_SUFFIX,
    check_output_dir,
    fsync_dir,
    owner_of,
    remove_exact,
    temporary_name,
)
from ompl_taskspace.benchmark.preflight import preflight
from ompl_taskspace.benchmark.report import write_report, write_summary
from ompl_taskspace.benchmark.results import BenchmarkResult, ExperimentResult
from ompl_taskspace.benchmark.spec import BenchmarkSpec, read_benchmark
from ompl_taskspace.benchmark.stats import planner_stats
from ompl_taskspace.benchmark.targets import evaluate_targets
from ompl_taskspace.benchmark.task import RunRecord, RunTask
from ompl_taskspace.core.exceptions import InvalidValueError

#: show a progress bar when the benchmark may take longer than this [s]
PROGRESS_AFTER = 5.0


def _pairs(overrides: Mapping[str, str] | Sequence[str | tuple[str, str]] | None) -> list[tuple[str, str]]:
    if overrides is None:
        return []
    if isinstance(overrides, Mapping):
        return [(str(k), str(v)) for k, v in overrides.items()]
    out = []
    for item in overrides:
        if isinstance(item, tuple):
            out.append((str(item[0]), str(item[1])))
            continue
        key, eq, value = item.partition("=")
        if not eq or not key.strip():
            raise InvalidValueError("--set", item, "KEY=VALUE")
        out.append((key.strip(), value.strip()))
    return out


def equivalent_command(
    config: str | Path,
    runs: int | None,
    time: float | None,
    jobs: int,
    scheduler: Any,
    out: str | Path | None,
    sets: Sequence[tuple[str, str]],
) -> str:
    """The ``ompl-taskspace bench`` command line that reproduces a call."""
    args = ["ompl-taskspace", "bench", str(config)]
    if runs is not None:
        args += ["--runs", str(runs)]
    if time is not None:
        args += ["--time", f"{time:g}"]
    if scheduler is not None:
        args += ["--scheduler", str(getattr(scheduler, "scheduler_address", scheduler))]
    elif jobs != 1:
        args += ["--jobs", str(jobs)]
    if out is not None:
        args += ["--out", str(out)]
    for k, v in sets:
        args += ["--set", f"{k}={v}"]
    return shlex.join(args)


class _Progress:
    """A tqdm bar over runs (optional extra ``bench``), or nothing."""

    def __init__(self, total: int, estimate: float, enabled: bool, desc: str) -> None:
        self.bar: Any = None
        if enabled and estimate > PROGRESS_AFTER:
            try:
                from tqdm import tqdm
            except ImportError:
                return
            self.bar = tqdm(total=total, desc=desc, unit="run", dynamic_ncols=True, leave=True)

    def update(self, record: RunRecord) -> None:
        if self.bar is not None:
            if record.failed:
                self.bar.set_postfix_str(f"{record.task.label}: {record.failure[:40]}", refresh=False)
            self.bar.update(1)

    def close(self) -> None:
        if self.bar is not None:
            self.bar.close()


class BenchmarkInterrupted(KeyboardInterrupt):
    """The benchmark was stopped (Ctrl-C, SIGTERM, SIGHUP) after its workers were killed.

    Attributes:
        signum: The signal (``SIGINT`` for Ctrl-C).
        finished: Runs that finished and are in the journal.
        remaining: Runs that did not.
        journal: The journal.
        report: The report built from the finished runs, or ``None`` when an earlier complete
            report was left in place.
    """

    def __init__(
        self, message: str, signum: int, finished: int, remaining: int, journal: Path, report: Path | None
    ) -> None:
        super().__init__(message)
        self.signum = signum
        self.finished = finished
        self.remaining = remaining
        self.journal = journal
        self.report = report

    @property
    def exit_code(self) -> int:
        """The shell's code for a process ended by the signal (128 + its number)."""
        return 128 + int(self.signum)


class _Stopped(KeyboardInterrupt):
    """Raised in the main thread by the SIGINT/SIGTERM/SIGHUP handler."""

    def __init__(self, signum: int) -> None:
        super().__init__(signal.Signals(signum).name)
        self.signum = signum


class _SignalGuard:
    """Ctrl-C (SIGINT), SIGTERM and SIGHUP stop the benchmark, but never inside a journal write or
    while the outputs are renamed into place.

    The handler raises :class:`_Stopped` in the main thread, or, inside :meth:`critical` (a
    record being written to the journal), when the critical part ends. A second signal while the
    benchmark stops changes nothing (the workers are being killed; SIGKILL loses no finished run).
    """

    SIGNALS = tuple(
        s for s in (signal.SIGINT, getattr(signal, "SIGTERM", None), getattr(signal, "SIGHUP", None)) if s is not None
    )

    def __init__(self) -> None:
        self.signum: int | None = None
        self._depth = 0
        self._pending = False
        self._old: dict[int, Any] = {}

    def _handle(self, signum: int, _frame: Any) -> None:
        if self.signum is not None:
            return
        self.signum = signum
        if self._depth:
            self._pending = True
            return
        raise _Stopped(signum)

    @contextlib.contextmanager
    def critical(self, raise_pending: bool = True) -> Iterator[None]:
        """Defer the signal to the end of the block (and then raise it, or only keep it in :attr:`signum`)."""
        self._depth += 1
        try:
            yield
        finally:
            self._depth -= 1
        if raise_pending and not self._depth and self._pending:
            self._pending = False
            assert self.signum is not None
            raise _Stopped(self.signum)

    def __enter__(self) -> _SignalGuard:
        if threading.current_thread() is threading.main_thread():
            for s in self.SIGNALS:
                self._old[s] = signal.signal(s, self._handle)
        return self

    def __exit__(self, *exc: object) -> None:
        for s, old in self._old.items():
            signal.signal(s, old)
        self._old.clear()


def _previous_files(out_dir: Path, spec: BenchmarkSpec) -> tuple[set[str], bool]:
    """The files an earlier run of this benchmark wrote here (from its ``summary.json``), and
    whether that run was complete."""
    if owner_of(out_dir) != spec.name:
        return set(), False
    try:
        data = json.loads((out_dir / "summary.json").read_text(encoding="utf-8"))
    except (OSError, ValueError):
        return set(), False
    names: set[str] = set()
    files = data.get("files")
    if isinstance(files, list):
        names = {f for f in files if isinstance(f, str)}
    else:  # a summary written before the list existed: its logs and database
        for e in data.get("experiments", []):
            log = Path(str(e.get("log", "")))
            # named relative to the output folder (today's summaries) or as given (older ones)
            if log.name and out_dir.resolve() in ((out_dir / log).parent.resolve(), log.parent.resolve()):
                names.add(log.name)
        names.add(f"{spec.name}.db")
    return names, data.get("interrupted") is False


def write_outputs(
    spec: BenchmarkSpec,
    records: Sequence[RunRecord],
    out_dir: Path,
    *,
    command: str,
    jobs: str,
    elapsed: float,
    problem_params: Sequence[dict[str, Any]] = (),
    interrupted: bool = False,
    plots: bool = True,
    journal: Path | None = None,
    critical: Callable[[], contextlib.AbstractContextManager[Any]] = contextlib.nullcontext,
) -> BenchmarkResult:
    """Merge the records into logs and write the database, plots, summary and report.

    Every file is first written complete under a temporary name (``NAME.tmp-PID``, the plots in
    ``plots.tmp-PID/``); only then are they all renamed over the final names, one after the other
    inside ``critical()`` (the runner defers SIGTERM/SIGHUP there), so the folder never mixes a new
    log with an old database. Then the files of an earlier run of this benchmark in ``out_dir``
    that were not written again are removed, by the exact names its ``summary.json`` lists. A
    failure (or a stop) before the renames removes the temporary files and leaves the folder as
    it was.

    Args:
        journal: The journal the records were read from (listed in the report).
        critical: A context manager factory around the renames.
    """
    out_dir.mkdir(parents=True, exist_ok=True)
    previous, _ = _previous_files(out_dir, spec)
    labels = [p.label for p in spec.planners]
    staged: list[tuple[Path, Path]] = []  # (temporary, final)
    plot_tmp = out_dir / f"plots.tmp-{os.getpid()}"

    def stage(final: Path) -> Path:
        tmp = temporary_name(final)
        staged.append((tmp, final))
        return tmp

    try:
        experiments: list[ExperimentResult] = []
        logs: list[Path] = []
        for e in spec.experiments:
            mine = [r for r in records if r.task.experiment == e.index]
            if not mine:
                continue
            exp_log = merge_records(mine, labels, spec.run_count, spec.seed)
            final = out_dir / (f"{spec.name}_{e.slug}.log" if e.slug else f"{spec.name}.log")
            write_log(exp_log, stage(final))
            logs.append(final)
            stats = {label: planner_stats(label, p.runs) for label, p in zip(labels, exp_log.planners, strict=True)}
            params = problem_params[e.index] if e.index < len(problem_params) else {}
            experiments.append(ExperimentResult(e, final, stats, sorted(mine, key=lambda r: r.task.key), params))
        database = None
        if logs:
            database = out_dir / f"{spec.name}.db"
            make_database([tmp for tmp, final in staged if final in logs], stage(database))
        targets = evaluate_targets(
            spec.targets,
            [(x.experiment.label, dict(x.experiment.resolved), x.stats) for x in experiments],
            counts=spec.seed_set == "evaluation",
        )
        png: list[Path] = []
        if plots and experiments and _plots.available():
            drawn: list[Path] = []
            for x in experiments:
                drawn += _plots.experiment_plots(spec.name, x, plot_tmp, spec.time_limit)
            if spec.sweep and len(experiments) > 1:
                drawn = _plots.sweep_plots(spec.name, experiments, spec.sweep, plot_tmp) + drawn
            for p in drawn:
                final = out_dir / "plots" / p.name
                staged.append((p, final))
                png.append(final)
        result = BenchmarkResult(
            spec=spec,
            out_dir=out_dir,
            experiments=experiments,
            targets=targets,
            logs=logs,
            database=database,
            plots=png,
            report=out_dir / "RESULTS.md",
            summary=out_dir / "summary.json",
            command=command,
            jobs=jobs,
            elapsed=elapsed,
            interrupted=interrupted,
            journal=journal,
        )
        machine = machine_info()
        write_summary(result, machine, stage(result.summary))
        write_report(result, machine, stage(result.report))
        with critical():
            if png:
                (out_dir / "plots").mkdir(exist_ok=True)
            for tmp, final in staged:
                os.replace(tmp, final)
            for folder in {final.parent for _, final in staged}:
                fsync_dir(folder)
            staged.clear()
            # a journal is data, not an output: never removed here, even by a caller that passes none
            kept = {*result.files(), f"{spec.name}{JOURNAL_SUFFIX}"}
            remove_exact(out_dir, sorted(previous - kept))
    finally:
        for tmp, _ in staged:
            with contextlib.suppress(OSError):
                tmp.unlink()
        with contextlib.suppress(OSError):
            plot_tmp.rmdir()
    return result


def run_benchmark(
    config_path: str | Path,
    *,
    runs: int | None = None,
    time: float | None = None,
    jobs: int = 1,
    scheduler: Any = None,
    out: str | Path | None = None,
    overrides: Mapping[str, str] | Sequence[str | tuple[str, str]] | None = None,
    progress: bool = True,
    plots: bool = True,
    command: str | None = None,
    resume: bool = False,
    on_record: Callable[[RunRecord], None] | None = None,
) -> BenchmarkResult:
    """Run the benchmark of a config and write its outputs.

    Args:
        config_path: The ``.cfg`` file.
        runs: Overrides ``[benchmark] run_count``.
        time: Overrides ``[benchmark] time_limit`` [s].
        jobs: Runs at a time on this machine (0: one per core).
        scheduler: A Dask scheduler address (or ``distributed.Client``); replaces ``jobs``.
        out: Output folder (default ``[benchmark] output``).
        overrides: ``--set`` overrides: ``{"n_links": "10, 20"}``, ``["benchmark.seed=3"]``...
        progress: Show a progress bar on benchmarks longer than a few seconds.
        plots: Write PNG plots (needs matplotlib).
        command: The command line to record (default: the equivalent ``ompl-taskspace bench`` line).
        resume: Keep the runs of the output folder's journal that match this config and seeds,
            and run only the others (a journal of a changed config is refused).
        on_record: Called with each finished run once it is in the journal.

    Raises:
        ConfigError: A malformed config or override (file, line and key in the message).
        OutputError: The output folder cannot take the outputs (checked before any run).
        JournalError: ``resume`` with a journal of a changed config (the message says what changed).
        ClusterError: ``scheduler`` cannot be used.
        BenchmarkInterrupted: Ctrl-C, SIGTERM or SIGHUP stopped it (the finished runs are on disk).
    """
    started = _time.monotonic()
    if isinstance(jobs, bool) or not isinstance(jobs, numbers.Integral) or jobs < 0:
        raise InvalidValueError("--jobs", jobs, "a number of parallel runs >= 1 (0: one per core)")
    jobs = jobs or os.cpu_count() or 1
    sets = _pairs(overrides)
    spec = read_benchmark(config_path, runs=runs, time=time, out=out, sets=sets)
    out_dir = spec.output
    longest = max((f"_{e.slug}.log" for e in spec.experiments if e.slug), key=len, default="")
    check_output_dir(out_dir, spec.name, spec.run_total, longest)
    problem_params = preflight(spec)
    tasks = spec.tasks()
    path = journal_path(spec)
    if resume and path.exists():
        journal, earlier = Journal.resume(path, spec)
        done = list(latest(earlier, tasks))
    else:
        journal, done = Journal.create(path, spec), []
    done_keys = {(*r.task.key, r.task.seed) for r in done}
    todo = [t for t in tasks if (*t.key, t.seed) not in done_keys]
    command = command or equivalent_command(config_path, runs, time, jobs, scheduler, out, sets)
    if resume:
        command += " --resume"
    width = 1 if scheduler is not None else jobs
    bar = _Progress(len(todo), len(todo) * spec.time_limit / width, progress, spec.name)
    guard = _SignalGuard()
    finished = len(done)

    def collect(record: RunRecord) -> None:
        nonlocal finished
        if record.failure == INTERRUPTED:  # stopped with the benchmark: it did not finish
            return
        with guard.critical():
            journal.append(record)
            finished += 1
        bar.update(record)
        if on_record is not None:
            on_record(record)

    stopped: int | None = None
    where = ""
    try:
        with guard:
            try:
                if scheduler is not None:
                    run_dask(todo, scheduler, collect)
                    where = f"Dask scheduler {getattr(scheduler, 'scheduler_address', scheduler)}"
                else:
                    run_local(todo, jobs, collect)
                    where = f"{jobs} local job{'s' if jobs > 1 else ''} (forkserver processes)"
            except _Stopped as exc:
                stopped = exc.signum
            except KeyboardInterrupt:
                stopped = int(signal.SIGINT)
    finally:
        kill_all_workers()
        journal.close()
        bar.close()
    # the outputs are built from what is on disk
    records = list(latest(read_journal(path).records, tasks))
    elapsed = _time.monotonic() - started
    remaining = len(tasks) - len(records)
    writing = _SignalGuard()
    report: Path | None = None
    result: BenchmarkResult | None = None
    stopped_writing: int | None = None
    try:
        with writing:
            complete = _previous_files(out_dir, spec)[1] if stopped is not None else False
            if not complete:  # a stopped re-run leaves an earlier complete result as it was
                result = write_outputs(
                    spec,
                    records,
                    out_dir,
                    command=command,
                    jobs="interrupted" if stopped is not None else where,
                    elapsed=elapsed,
                    problem_params=problem_params,
                    interrupted=stopped is not None,
                    plots=plots,
                    journal=path,
                    critical=lambda: writing.critical(raise_pending=False),
                )
                report = result.report
        if writing.signum is not None and stopped is None:  # it came while the outputs were renamed: all written
            stopped = writing.signum
    except _Stopped as exc:
        stopped_writing = exc.signum
    except KeyboardInterrupt:
        stopped_writing = int(signal.SIGINT)
    if stopped_writing is not None:
        raise BenchmarkInterrupted(
            _stopped_message(spec, stopped_writing, len(records), remaining, path, None, writing=True),
            stopped_writing,
            len(records),
            remaining,
            path,
            None,
        )
    if stopped is not None:
        raise BenchmarkInterrupted(
            _stopped_message(spec, stopped, len(records), remaining, path, report),
            stopped,
            len(records),
            remaining,
            path,
            report,
        )
    assert result is not None
    return result


def _stopped_message(
    spec: BenchmarkSpec,
    signum: int,
    finished: int,
    remaining: int,
    journal: Path,
    report: Path | None,
    *,
    writing: bool = False,
) -> str:
    name = "Ctrl-C" if signum == signal.SIGINT else signal.Signals(signum).name
    if writing:
        return (
            f"benchmark {spec.name} stopped by {name} while writing its outputs (the folder {spec.output} is as it "
            f"was before them): {finished} finished runs are in {journal}; --resume writes the outputs"
            + (f" and runs the other {remaining}" if remaining else "")
        )
    head = f"benchmark {spec.name} stopped by {name}: {finished} finished runs are in {journal}"
    if report is not None:
        head += f" (report: {report})"
    else:
        head += f"; the earlier complete results in {spec.output} were left as they were"
    if remaining:
        head += f"; --resume runs the other {remaining}"
    return head


def pending_tasks(spec: BenchmarkSpec) -> list[RunTask]:
    """The runs of ``spec`` its journal lacks (all of them without a journal)."""
    tasks = spec.tasks()
    path = journal_path(spec)
    if not path.exists():
        return tasks
    done = {(*r.task.key, r.task.seed) for r in latest(read_resumable(path, spec).records, tasks)}
    return [t for t in tasks if (*t.key, t.seed) not in done]
