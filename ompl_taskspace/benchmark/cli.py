"""``ompl-taskspace bench``: the benchmark subcommand (added to the CLI by :func:`add_bench_subparser`).

::

    ompl-taskspace bench CONFIG.cfg [--runs N] [--time T] [--jobs K] [--scheduler ADDRESS]
                                    [--out DIR] [--set KEY=VALUE ...] [--resume] [--no-plots] [--dry-run]

Every finished run is in ``<out>/<name>.journal.jsonl`` the moment it finishes; ``--resume`` runs
only the runs the journal lacks. Stopped by Ctrl-C, SIGTERM or SIGHUP, ``bench`` kills its workers,
says on one line where the finished runs are, and exits with 128 + the signal's number.
"""

from __future__ import annotations

import argparse
import re
import sys
from typing import Any

from ompl_taskspace.core.exceptions import OmplTaskspaceError
from ompl_taskspace.core.exit_noise import silence_exit_noise


def _positive_float(text: str) -> float:
    try:
        v = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"invalid number: {text!r}") from None
    if not v > 0:
        raise argparse.ArgumentTypeError(f"must be positive: {text!r}")
    return v


def _positive_int(text: str) -> int:
    try:
        v = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"invalid integer: {text!r}") from None
    if v < 1:
        raise argparse.ArgumentTypeError(f"must be at least 1: {text!r}")
    return v


def _jobs(text: str) -> int:
    try:
        v = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"invalid integer: {text!r}") from None
    if v < 0:
        raise argparse.ArgumentTypeError(f"must be >= 0 (0: one per core): {text!r}")
    return v


_ADDRESS = re.compile(
    r"(?:(?P<scheme>[A-Za-z][A-Za-z0-9+.-]*)://)?(?P<host>\[[0-9A-Fa-f:.]+\]|[^\s/:\[\]]+):(?P<port>\d{1,5})"
)


def _scheduler(text: str) -> str:
    """A Dask scheduler address ``[tcp://]host:port`` (other schemes with ``://`` are left to Dask)."""
    m = _ADDRESS.fullmatch(text.strip())
    scheme = text.split("://", 1)[0].lower() if "://" in text else None
    if m is None and scheme in (None, "tcp", "tls", "ws", "wss", "ucx"):
        raise argparse.ArgumentTypeError(f"{text!r} is not a scheduler address like tcp://host:8786 (host and port)")
    if m is not None and not 1 <= int(m.group("port")) <= 65535:
        raise argparse.ArgumentTypeError(f"{text!r}: the port must be in [1, 65535]")
    return text.strip()


def add_bench_subparser(subparsers: Any) -> argparse.ArgumentParser:
    """Add ``bench`` to an ``argparse`` subparsers object; its handler is ``args.func(args) -> int``."""
    p = subparsers.add_parser(
        "bench",
        help="run a benchmark config (OMPL Benchmark logs, Planner Arena database, plots, RESULTS.md)",
        description="Run every planner of a benchmark config on its problem (and on every point of its sweeps), "
        "each run in its own process, and write the OMPL logs, a Planner Arena database, plots and RESULTS.md.",
    )
    p.add_argument("config", metavar="CONFIG.cfg", help="benchmark config ([problem], [benchmark], [planner])")
    p.add_argument("--runs", type=_positive_int, metavar="N", help="runs per planner and experiment (run_count)")
    p.add_argument("--time", type=_positive_float, metavar="T", help="time limit per run in seconds (time_limit)")
    p.add_argument(
        "--jobs", type=_jobs, default=1, metavar="K", help="runs at a time on this machine (default 1; 0: one per core)"
    )
    p.add_argument(
        "--scheduler", type=_scheduler, metavar="ADDRESS", help="run on an existing Dask cluster (e.g. tcp://host:8786)"
    )
    p.add_argument("--out", metavar="DIR", help="output folder (default: [benchmark] output)")
    p.add_argument(
        "--set",
        action="append",
        default=[],
        metavar="KEY=VALUE",
        help="override a [problem] parameter (KEY or problem.KEY) or a [benchmark] key (benchmark.KEY); repeatable",
    )
    p.add_argument(
        "--resume",
        action="store_true",
        help="keep the runs already in the output folder's journal (same config and seeds) and run the rest",
    )
    p.add_argument("--no-plots", action="store_true", help="skip the PNG plots")
    p.add_argument("--no-progress", action="store_true", help="no progress bar")
    p.add_argument(
        "--dry-run", action="store_true", help="read the config, build every problem and planner, run nothing"
    )
    p.set_defaults(func=cmd_bench)
    return p


def cmd_bench(args: argparse.Namespace) -> int:
    """Handler of ``bench``: run the benchmark, print where its outputs went."""
    from ompl_taskspace.benchmark.preflight import preflight
    from ompl_taskspace.benchmark.runner import BenchmarkInterrupted, _pairs, pending_tasks, run_benchmark
    from ompl_taskspace.benchmark.spec import read_benchmark

    if args.dry_run:
        spec = read_benchmark(args.config, runs=args.runs, time=args.time, out=args.out, sets=_pairs(args.set))
        preflight(spec)
        print(
            f"{spec.name}: {len(spec.experiments)} experiment(s) x {len(spec.planners)} planner(s) x "
            f"{spec.run_count} run(s) = {spec.run_total} runs of at most {spec.time_limit:g} s; outputs in {spec.output}"
        )
        print(f"  seed set: {spec.seed_set} (seed {spec.seed})")
        for e in spec.experiments:
            print(f"  experiment {e.index + 1}: {e.label or '(no sweep)'}")
        for p in spec.planners:
            print(
                f"  planner {p.label} ({p.kind}{', ' + ', '.join(f'{k}={v}' for k, v in p.params) if p.params else ''})"
            )
        if getattr(args, "resume", False):
            print(f"  --resume: {len(pending_tasks(spec))} of {spec.run_total} runs left to run")
        return 0
    # which seed set runs, before the first run (the runner reads the config again)
    spec = read_benchmark(args.config, runs=args.runs, time=args.time, out=args.out, sets=_pairs(args.set))
    print(
        f"{spec.name}: {spec.seed_set} set (seed {spec.seed})"
        + ("" if spec.targets_count else "; targets are evaluated as met on the evaluation set only")
    )
    try:
        result = run_benchmark(
            args.config,
            runs=args.runs,
            time=args.time,
            jobs=args.jobs,
            scheduler=args.scheduler,
            out=args.out,
            overrides=args.set,
            progress=not args.no_progress,
            plots=not args.no_plots,
            resume=getattr(args, "resume", False),
        )
    except BenchmarkInterrupted as exc:
        print(f"ompl-taskspace bench: {exc}", file=sys.stderr)
        return exc.exit_code
    n = len(result.records)
    failed = len(result.failures)
    print(f"{result.spec.name}: {n} runs in {result.elapsed:.1f} s" + (f", {failed} failed" if failed else ""))
    for x in result.experiments:
        head = f"  {x.experiment.label}: " if x.experiment.label else "  "
        print(head + ", ".join(f"{k} {s.solved}/{s.runs} solved" for k, s in x.stats.items()))
    if result.targets:
        missed = result.missed_targets
        holds = len(result.targets) - len(missed)
        if result.spec.targets_count:
            print(f"targets: {holds} met" + (f", {len(missed)} MISSED" if missed else ""))
        else:
            print(
                f"targets: development set, not evaluated as met ({holds} of {len(result.targets)} hold"
                + (f", {len(missed)} MISSED)" if missed else ")")
            )
    print(f"report:   {result.report}")
    from ompl_taskspace.benchmark.arena import arena_hint

    if result.database is not None:
        print(f"database: {result.database}  (open it in Planner Arena: {arena_hint(result.database)})")
    else:
        print("database: none (no experiment finished a run)")
    print(f"logs:     {', '.join(str(p) for p in result.logs)}")
    if result.plots:
        print(f"plots:    {result.plots[0].parent}/ ({len(result.plots)} PNG)")
    return 0


def main(argv: list[str] | None = None) -> int:
    """``python -m ompl_taskspace.benchmark CONFIG.cfg ...`` (the ``bench`` subcommand alone)."""
    parser = argparse.ArgumentParser(prog="python -m ompl_taskspace.benchmark")
    sub = parser.add_subparsers(dest="command")
    bench = add_bench_subparser(sub)
    if argv is None:
        silence_exit_noise()
    args = bench.parse_args(list(sys.argv[1:] if argv is None else argv))
    try:
        return cmd_bench(args)
    except OmplTaskspaceError as exc:
        print(f"ompl-taskspace bench: error: {exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt as exc:
        print(f"ompl-taskspace bench: {exc or 'interrupted'}", file=sys.stderr)
        return 130
