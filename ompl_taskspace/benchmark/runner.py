"""``run_benchmark``: a config in, logs, a Planner Arena database, plots and ``RESULTS.md`` out.

Steps: read the config (:mod:`~ompl_taskspace.benchmark.spec`), build every problem and planner
once (:mod:`~ompl_taskspace.benchmark.preflight`), run every (experiment, planner, run) in its
own process, locally or on Dask (:mod:`~ompl_taskspace.benchmark.executors`), merge each
experiment's runs into one OMPL log (:mod:`~ompl_taskspace.benchmark.ompl_log`), make the
database with OMPL's code (:mod:`~ompl_taskspace.benchmark.database`), then the statistics,
targets, plots and report. Outputs are written even when runs failed, and when the benchmark is
interrupted (Ctrl-C) for the runs that finished.
"""

from __future__ import annotations

import os
import shlex
import time as _time
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

from ompl_taskspace.benchmark import plots as _plots
from ompl_taskspace.benchmark.database import make_database
from ompl_taskspace.benchmark.executors import run_dask, run_local
from ompl_taskspace.benchmark.machine import machine_info
from ompl_taskspace.benchmark.ompl_log import merge_records, write_log
from ompl_taskspace.benchmark.preflight import preflight
from ompl_taskspace.benchmark.report import write_report, write_summary
from ompl_taskspace.benchmark.results import BenchmarkResult, ExperimentResult
from ompl_taskspace.benchmark.spec import BenchmarkSpec, read_benchmark
from ompl_taskspace.benchmark.stats import planner_stats
from ompl_taskspace.benchmark.targets import evaluate_targets
from ompl_taskspace.benchmark.task import RunRecord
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


def _clean(out_dir: Path, spec: BenchmarkSpec) -> None:
    """Remove what an earlier benchmark of the same name generated here (logs, plots)."""
    for p in out_dir.glob(f"{spec.name}*.log"):
        p.unlink()
    plots = out_dir / "plots"
    if plots.is_dir():
        for p in plots.glob("*.png"):
            p.unlink()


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
) -> BenchmarkResult:
    """Merge the records into logs and write the database, plots, summary and report."""
    out_dir.mkdir(parents=True, exist_ok=True)
    _clean(out_dir, spec)
    labels = [p.label for p in spec.planners]
    experiments: list[ExperimentResult] = []
    logs: list[Path] = []
    for e in spec.experiments:
        mine = [r for r in records if r.task.experiment == e.index]
        if not mine:
            continue
        exp_log = merge_records(mine, labels, spec.run_count, spec.seed)
        path = write_log(exp_log, out_dir / (f"{spec.name}_{e.slug}.log" if e.slug else f"{spec.name}.log"))
        logs.append(path)
        stats = {label: planner_stats(label, p.runs) for label, p in zip(labels, exp_log.planners, strict=True)}
        params = problem_params[e.index] if e.index < len(problem_params) else {}
        experiments.append(ExperimentResult(e, path, stats, sorted(mine, key=lambda r: r.task.key), params))
    database = make_database(logs, out_dir / f"{spec.name}.db") if logs else None
    targets = evaluate_targets(
        spec.targets, [(x.experiment.label, dict(x.experiment.resolved), x.stats) for x in experiments]
    )
    png: list[Path] = []
    if plots and experiments and _plots.available():
        folder = out_dir / "plots"
        for x in experiments:
            png += _plots.experiment_plots(spec.name, x, folder, spec.time_limit)
        if spec.sweep and len(experiments) > 1:
            png = _plots.sweep_plots(spec.name, experiments, spec.sweep, folder) + png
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
    )
    machine = machine_info()
    write_summary(result, machine, result.summary)
    write_report(result, machine)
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

    Raises:
        ConfigError: A malformed config or override (file, line and key in the message).
        ClusterError: ``scheduler`` cannot be used.
    """
    started = _time.monotonic()
    if jobs < 0:
        raise InvalidValueError("--jobs", jobs, "a number of parallel runs >= 1 (0: one per core)")
    jobs = jobs or os.cpu_count() or 1
    sets = _pairs(overrides)
    spec = read_benchmark(config_path, runs=runs, time=time, out=out, sets=sets)
    problem_params = preflight(spec)
    tasks = spec.tasks()
    out_dir = spec.output
    out_dir.mkdir(parents=True, exist_ok=True)
    command = command or equivalent_command(config_path, runs, time, jobs, scheduler, out, sets)
    width = 1 if scheduler is not None else jobs
    bar = _Progress(len(tasks), len(tasks) * spec.time_limit / width, progress, spec.name)
    records: list[RunRecord] = []

    def collect(record: RunRecord) -> None:
        records.append(record)
        bar.update(record)

    interrupted = False
    try:
        if scheduler is not None:
            run_dask(tasks, scheduler, collect)
            where = f"Dask scheduler {getattr(scheduler, 'scheduler_address', scheduler)}"
        else:
            run_local(tasks, jobs, collect)
            where = f"{jobs} local job{'s' if jobs > 1 else ''} (forkserver processes)"
    except KeyboardInterrupt:
        interrupted = True
        where = "interrupted"
    finally:
        bar.close()
    result = write_outputs(
        spec,
        records,
        out_dir,
        command=command,
        jobs=where,
        elapsed=_time.monotonic() - started,
        problem_params=problem_params,
        interrupted=interrupted,
        plots=plots,
    )
    if interrupted:
        raise KeyboardInterrupt(f"benchmark interrupted; the finished runs are in {result.report}")
    return result
