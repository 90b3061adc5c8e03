"""OMPL's benchmark log format, written from run records: one log per experiment.

Every run is a single-run ``ompl.tools.Benchmark`` in its own process; this module merges the
runs of one experiment into the log one ``Benchmark`` call with all planners and ``runCount``
runs would have written (``Benchmark::saveResultsToStream`` in ompl 2.0.1), which is what
``ompl_benchmark_statistics`` and Planner Arena read::

    OMPL version 2.0.1
    Experiment <name>
    <k> experiment properties            (addExperimentParameter: "<name> <TYPE> = <value>")
    Running on <host>
    Starting at <YYYY-MM-DD HH:MM:SS>
    <<<|  setup information  |>>>
    <<<|  CPU information    |>>>
    <seed> is the random seed
    <t> seconds per run / <m> MB per run / <n> runs per planner
    <total> seconds spent to collect the data
    1 enum type / status|Unknown status|...
    <p> planners
    per planner: its name; "<c> common properties" and "key = value" lines (sorted);
    "<q> properties for each run" and their "name TYPE" (sorted); "<r> runs" and one line per
    run, values in property order each followed by "; "; optional progress data; ".".

Merging rules: runs in run-index order and planners in config order, so the merged log is the
same whatever the number of workers; the setup information is the first run's, with one
"Planner ... specs" block per planner; the total time is the sum of the runs' times; the seed
line carries the benchmark seed (each run's own seed is its ``seed`` column).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path

from ompl_taskspace.benchmark.outdir import atomic_write_text
from ompl_taskspace.benchmark.task import RunRecord

#: what ompl 2.0.1 writes when a worker could not report it (its process died first)
DEFAULT_VERSION_LINE = "OMPL version 2.0.1"
DEFAULT_ENUM_LINES = (
    "1 enum type",
    "status|Unknown status|Invalid start|Invalid goal|Unrecognized goal type|Timeout|Approximate solution"
    "|Exact solution|Crash|Unknown status|Unknown status",
)
_PLANNERS_HEADER = "Properties of benchmarked planners:"


@dataclass
class PlannerLog:
    """One planner's part of a log."""

    name: str
    common: dict[str, str] = field(default_factory=dict)
    runs: list[dict[str, str]] = field(default_factory=list)
    progress: list[list[dict[str, str]]] = field(default_factory=list)


@dataclass
class ExperimentLog:
    """One experiment's log."""

    name: str
    parameters: dict[str, str]
    host: str
    start_time: str
    setup_info: str
    cpu_info: str
    seed: int
    time_limit: float
    mem_limit: float
    run_count: int
    total_time: float
    planners: list[PlannerLog]
    version_line: str = DEFAULT_VERSION_LINE
    enum_lines: tuple[str, ...] = DEFAULT_ENUM_LINES


def _num(x: float) -> str:
    """A number as C++'s ``std::ostream`` writes a double by default (6 significant digits)."""
    return f"{x:g}"


def _block(text: str) -> str:
    return text if not text or text.endswith("\n") else text + "\n"


def format_log(exp: ExperimentLog) -> str:
    """The text of an OMPL benchmark log."""
    out: list[str] = []
    w = out.append
    if exp.version_line:
        w(exp.version_line)
    w(f"Experiment {exp.name or 'NO_NAME'}")
    if exp.parameters:
        w(f"{len(exp.parameters)} experiment properties")
        for key in sorted(exp.parameters):
            w(f"{key} = {exp.parameters[key]}")
    w(f"Running on {exp.host or 'UNKNOWN'}")
    w(f"Starting at {exp.start_time}")
    for block in (exp.setup_info, exp.cpu_info):  # OMPL: "<<<|" endl <text> "|>>>"
        w("<<<|")
        w(_block(block) + "|>>>")
    w(f"{exp.seed} is the random seed")
    w(f"{_num(exp.time_limit)} seconds per run")
    w(f"{_num(exp.mem_limit)} MB per run")
    w(f"{exp.run_count} runs per planner")
    w(f"{_num(exp.total_time)} seconds spent to collect the data")
    out.extend(exp.enum_lines)
    w(f"{len(exp.planners)} planners")
    for p in exp.planners:
        w(p.name)
        w(f"{len(p.common)} common properties")
        for key in sorted(p.common):
            w(f"{key} = {p.common[key]}")
        names = sorted({k for run in p.runs for k in run})
        w(f"{len(names)} properties for each run")
        out.extend(names)
        w(f"{len(p.runs)} runs")
        for run in p.runs:
            w("".join(f"{run.get(k, '')}; " for k in names))
        series = [s for s in p.progress if s]
        if series:
            pnames = sorted(series[0][0])
            w(f"{len(pnames)} progress properties for each run")
            out.extend(pnames)
            w(f"{len(p.progress)} runs")
            for s in p.progress:
                w("".join("".join(f"{sample.get(k, '')}," for k in pnames) + ";" for sample in s))
        w(".")
    return "\n".join(out) + "\n"


def write_log(exp: ExperimentLog, path: str | Path) -> Path:
    """Write the log (under a temporary name, renamed once complete: never half a log at ``path``)."""
    p = Path(path)
    p.parent.mkdir(parents=True, exist_ok=True)
    return atomic_write_text(p, format_log(exp))


def _split_setup(info: str) -> tuple[str, str]:
    """(the problem part, the planners part) of OMPL's setup information."""
    head, sep, tail = info.partition(_PLANNERS_HEADER)
    return (head, tail) if sep else (info, "")


def record_log(record: RunRecord, seed: int | None = None) -> ExperimentLog:
    """The log of a single run, as its worker's ``saveResultsToFile`` wrote it."""
    t = record.task
    return ExperimentLog(
        name=t.experiment_name,
        parameters={f"{n} {k}": v for n, k, v in t.parameters},
        host=record.host,
        start_time=record.start_time,
        setup_info=record.setup_info,
        cpu_info=record.cpu_info,
        seed=t.seed if seed is None else seed,
        time_limit=t.time_limit,
        mem_limit=t.mem_limit,
        run_count=1,
        total_time=record.duration,
        planners=[PlannerLog(record.planner_name, dict(record.common), [dict(record.run)], [list(record.progress)])],
        version_line=record.version_line or DEFAULT_VERSION_LINE,
        enum_lines=record.enum_lines or DEFAULT_ENUM_LINES,
    )


def merge_records(
    records: Sequence[RunRecord], planner_labels: Sequence[str], run_count: int, seed: int
) -> ExperimentLog:
    """The log of one experiment from its runs' records (any order; all from one experiment).

    Args:
        records: The experiment's records.
        planner_labels: Display names of the planners, in config order.
        run_count: Runs per planner.
        seed: The benchmark seed (the log's seed line).
    """
    if not records:
        raise ValueError("an experiment log needs at least one run record")
    ordered = sorted(records, key=lambda r: (r.task.planner, r.task.run))
    reported = [r for r in ordered if not r.failed or r.setup_info]
    first = min(reported or ordered, key=lambda r: (r.task.run, r.task.planner))
    task = first.task
    head, _ = _split_setup(first.setup_info)
    planner_blocks = []
    planners = []
    for k, label in enumerate(planner_labels):
        mine = [r for r in ordered if r.task.planner == k]
        with_info = [r for r in mine if r.setup_info]
        if with_info:
            planner_blocks.append(_split_setup(with_info[0].setup_info)[1].strip("\n"))
        common = next((r.common for r in mine if r.common), {})
        name = next((r.planner_name for r in mine if r.planner_name), f"control_{label}")
        runs = [dict(r.run) for r in mine]
        progress = [list(r.progress) for r in mine]
        planners.append(PlannerLog(name, dict(common), runs, progress))
    setup = head
    if first.setup_info:
        blocks = "\n".join(b for b in planner_blocks if b)
        setup = f"{head}{_PLANNERS_HEADER}\n{blocks}\n" if blocks else head
    starts = [r.start_time for r in ordered if r.start_time]
    return ExperimentLog(
        name=task.experiment_name,
        parameters={f"{n} {k}": v for n, k, v in task.parameters},
        host=first.host or next((r.host for r in ordered if r.host), ""),
        start_time=min(starts) if starts else "",
        setup_info=setup,
        cpu_info=first.cpu_info,
        seed=seed,
        time_limit=task.time_limit,
        mem_limit=task.mem_limit,
        run_count=run_count,
        total_time=sum(r.duration if r.duration else r.wall_time for r in ordered),
        planners=planners,
        version_line=first.version_line or DEFAULT_VERSION_LINE,
        enum_lines=first.enum_lines or DEFAULT_ENUM_LINES,
    )
