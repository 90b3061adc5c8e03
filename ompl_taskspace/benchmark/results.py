"""What a benchmark produced: per-experiment statistics, targets, and the files written."""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from ompl_taskspace.benchmark.spec import BenchmarkSpec, Experiment
from ompl_taskspace.benchmark.stats import PlannerStats
from ompl_taskspace.benchmark.targets import TargetResult
from ompl_taskspace.benchmark.task import RunRecord


@dataclass
class ExperimentResult:
    """One experiment's outcome.

    Attributes:
        experiment: The experiment.
        log: Its OMPL log file.
        stats: Statistics by planner display name (config order).
        records: Its runs' records.
        problem_params: The problem's resolved parameters (every value used, defaults included).
    """

    experiment: Experiment
    log: Path
    stats: dict[str, PlannerStats]
    records: list[RunRecord]
    problem_params: dict[str, Any] = field(default_factory=dict)

    @property
    def values(self) -> dict[str, Any]:
        return dict(self.experiment.values)


@dataclass
class BenchmarkResult:
    """Everything :func:`~ompl_taskspace.benchmark.runner.run_benchmark` produced.

    Attributes:
        spec: The benchmark that ran.
        out_dir: The output folder.
        experiments: Per-experiment results.
        targets: Every target on every experiment it applies to.
        logs: OMPL log files (one per experiment).
        database: The Planner Arena database.
        plots: PNG files.
        report: ``RESULTS.md``.
        summary: ``summary.json`` (the report's numbers, for scripts).
        command: The command line recorded in the report.
        jobs: Parallel runs used (local) or the scheduler address.
        elapsed: Wall time of the benchmark [s].
        interrupted: Whether it was stopped before every run finished.
        journal: The journal the outputs were built from (``None``: built from records in memory).
    """

    spec: BenchmarkSpec
    out_dir: Path
    experiments: list[ExperimentResult]
    targets: list[TargetResult]
    logs: list[Path]
    database: Path | None
    plots: list[Path]
    report: Path
    summary: Path
    command: str
    jobs: str
    elapsed: float
    interrupted: bool = False
    journal: Path | None = None

    def files(self) -> list[str]:
        """Every file written, relative to :attr:`out_dir` (summary, report and journal included)."""
        paths = [*self.logs, *([self.database] if self.database else []), *self.plots, self.report, self.summary]
        if self.journal is not None:
            paths.append(self.journal)
        out = []
        for p in paths:
            try:
                out.append(p.relative_to(self.out_dir).as_posix())
            except ValueError:
                continue
        return out

    @property
    def records(self) -> list[RunRecord]:
        return [r for e in self.experiments for r in e.records]

    @property
    def failures(self) -> list[RunRecord]:
        return [r for r in self.records if r.failed]

    @property
    def missed_targets(self) -> list[TargetResult]:
        return [t for t in self.targets if not t.met]
