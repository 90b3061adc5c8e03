"""Benchmarks end to end: runs in their own processes, merged OMPL logs, the Planner Arena database,
plots and RESULTS.md, all agreeing with each other; Python planners' counters in the log; crashes,
dead processes and memory limits recorded without stopping the rest; serial = ``--jobs 2`` =
Dask, run for run.

Every run here takes a fraction of a second: easy problems, few runs, short limits.
"""

from __future__ import annotations

import json
import re
import sqlite3
from pathlib import Path
from typing import Any

import pytest

from ompl_taskspace.benchmark import BenchmarkResult, read_benchmark, run_benchmark, run_seed
from ompl_taskspace.benchmark.isolation import run_isolated
from ompl_taskspace.benchmark.ompl_log import format_log, record_log
from ompl_taskspace.benchmark.report import write_report
from ompl_taskspace.benchmark.stats import format_rate, wilson_interval
from ompl_taskspace.benchmark.targets import Target, TargetResult
from ompl_taskspace.planner_registry import PLANNERS

ROOT = Path(__file__).resolve().parent.parent
PLUGIN = Path(__file__).resolve().parent / "bench_planners.py"
SEED = 5

# the Python planner's misbehaving runs, by seed: experiment 0 runs 1 and 2, experiment 1 run 0
# (time_limit 10: the healthy runs solve in well under a second, but on a loaded machine a starved
# worker needed more than 3 s)
CRASH, ABORT, HOG = run_seed(SEED, 0, 1), run_seed(SEED, 0, 2), run_seed(SEED, 1, 0)
PY_CONFIG = f"""\
[problem]
name = pendulum
torque_limit = 20, 10
goal_radius = 0.5

[benchmark]
name = py
time_limit = 10
mem_limit = 300
run_count = 3
seed = {SEED}
plugins = {PLUGIN}

[planner]
testtree =
testtree.crash_seed = {CRASH}
testtree.abort_seed = {ABORT}
testtree.hog_seed = {HOG}
testtree.hog_mb = 4000
rrt =
"""


# ---------------------------------------------------------------------------- helpers
def parse_log(path: Path) -> dict[str, Any]:
    """A small independent reader of an OMPL log: experiment properties and per-planner rows."""
    lines = path.read_text().splitlines()
    out: dict[str, Any] = {"properties": {}, "planners": {}}
    i = 0
    while i < len(lines):
        m = re.fullmatch(r"(\d+) experiment properties", lines[i])
        if m:
            for line in lines[i + 1 : i + 1 + int(m.group(1))]:
                key, value = line.split(" = ")
                out["properties"][key] = value
        if re.fullmatch(r"\d+ planners", lines[i]):
            i += 1
            break
        i += 1
    while i < len(lines):
        name = lines[i]
        n_common = int(lines[i + 1].split()[0])
        common = dict(line.split(" = ", 1) for line in lines[i + 2 : i + 2 + n_common])
        i += 2 + n_common
        n_props = int(lines[i].split()[0])
        props = lines[i + 1 : i + 1 + n_props]
        i += 1 + n_props
        n_runs = int(lines[i].split()[0])
        rows = [dict(zip(props, line.split("; ")[:-1], strict=True)) for line in lines[i + 1 : i + 1 + n_runs]]
        i += 1 + n_runs
        while lines[i] != ".":
            i += 1
        i += 1
        out["planners"][name] = {"common": common, "runs": rows}
    return out


def exact(row: dict[str, str]) -> bool:
    return row.get("solved BOOLEAN") == "1" and row.get("approximate solution BOOLEAN") == "0"


def results_table(report: str) -> dict[str, dict[str, str]]:
    """Planner rows of the first results table in RESULTS.md."""
    lines = report.splitlines()
    start = next(i for i, line in enumerate(lines) if line.startswith("| planner | runs |"))
    head = [c.strip() for c in lines[start].strip("|").split("|")]
    rows = {}
    for line in lines[start + 2 :]:
        if not line.startswith("|"):
            break
        cells = [c.strip() for c in line.strip("|").split("|")]
        rows[cells[0]] = dict(zip(head, cells, strict=True))
    return rows


def comparable(result: BenchmarkResult) -> list[tuple[Any, ...]]:
    """Every run's logged values except wall-clock time and memory, in log order."""
    out = []
    for log in result.logs:
        parsed = parse_log(log)
        for name, p in parsed["planners"].items():
            for k, row in enumerate(p["runs"]):
                kept = {key: v for key, v in row.items() if key not in ("time REAL", "memory REAL")}
                out.append(
                    (
                        log.name,
                        tuple(sorted(parsed["properties"].items())),
                        name,
                        k,
                        tuple(sorted(p["common"].items())),
                        tuple(sorted(kept.items())),
                    )
                )
    return out


@pytest.fixture(scope="module")
def smoke(tmp_path_factory: pytest.TempPathFactory) -> tuple[int, Path]:
    """benchmarks/smoke.cfg through the CLI, with one target that is met and one that is missed."""
    from ompl_taskspace.cli import main

    out = tmp_path_factory.mktemp("smoke")
    code = main(
        [
            "bench",
            str(ROOT / "benchmarks" / "smoke.cfg"),
            "--out",
            str(out),
            "--no-progress",
            "--set",
            "benchmark.target.rrt.success=0",
            "--set",
            "benchmark.target.kpiece.nodes_median_max=1",
            "--set",
            "benchmark.seed_set=evaluation",
        ]
    )
    return code, out


@pytest.fixture(scope="module")
def testtree_registered() -> Any:
    """The test planner registered in this process for the duration of the module (the workers
    load it from the config's plugins)."""
    yield
    PLANNERS.pop("testtree", None)


@pytest.fixture(scope="module")
def py_serial(tmp_path_factory: pytest.TempPathFactory, testtree_registered: Any) -> BenchmarkResult:
    cfg = tmp_path_factory.mktemp("py") / "py.cfg"
    cfg.write_text(PY_CONFIG)
    return run_benchmark(cfg, jobs=1, out=cfg.parent / "serial", progress=False, plots=False)


# ---------------------------------------------------------------------------- smoke, end to end
def test_smoke_outputs_exist_and_agree(smoke: tuple[int, Path]) -> None:
    code, out = smoke
    assert code == 0
    log, db, report = out / "smoke.log", out / "smoke.db", out / "RESULTS.md"
    assert log.is_file() and db.is_file() and report.is_file()
    pngs = sorted((out / "plots").glob("*.png"))
    assert {p.stem for p in pngs} == {"time", "nodes", "success"}
    assert all(p.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n" and p.stat().st_size > 2000 for p in pngs)

    parsed = parse_log(log)
    assert list(parsed["planners"]) == ["control_RRT", "control_KPIECE1"]
    in_log = {
        n.removeprefix("control_"): (len(p["runs"]), sum(map(exact, p["runs"]))) for n, p in parsed["planners"].items()
    }
    assert all(runs == 3 for runs, _ in in_log.values())
    # counters of OMPL's planners come from the setup's counters
    for p in parsed["planners"].values():
        assert all(int(r["propagations INTEGER"]) > 0 and int(r["collision checks INTEGER"]) > 0 for r in p["runs"])
        assert len({r["seed INTEGER"] for r in p["runs"]}) == 3

    con = sqlite3.connect(db)
    in_db = {
        name.removeprefix("control_"): (n, s)
        for name, n, s in con.execute(
            "SELECT plannerConfigs.name, COUNT(*), SUM(solved = 1 AND approximate_solution = 0) "
            "FROM runs JOIN plannerConfigs ON runs.plannerid = plannerConfigs.id GROUP BY plannerConfigs.name"
        )
    }
    assert con.execute("SELECT COUNT(*), MAX(runcount) FROM experiments").fetchone() == (1, 3)
    con.close()

    table = results_table(report.read_text())
    in_report = {name: (int(row["runs"]), int(row["exact solutions"])) for name, row in table.items()}
    summary = json.loads((out / "summary.json").read_text())
    in_summary = {k: (v["runs"], v["solved"]) for k, v in summary["experiments"][0]["planners"].items()}
    assert in_log == in_db == in_report == in_summary
    # the log is named relative to the summary's folder (no machine path in a committed result) and is that file
    log_name = summary["experiments"][0]["log"]
    assert not Path(log_name).is_absolute() and (out / log_name).is_file()

    text = report.read_text()
    # the problem's parameters, defaults included, in summary.json as in the report's table
    params = summary["experiments"][0]["problem_params"]
    assert params and all(f"| {k} | {v} |" in text for k, v in params.items())
    assert "ompl-taskspace bench" in text and "--set benchmark.target.rrt.success=0" in text  # the command
    assert "[planner]\nrrt =\nrrt.goal_bias = 0.05\nkpiece =" in text  # the config
    assert re.search(r"\| machine \| .+: \d+ \(\d+ usable\) cores, ", text)
    assert f"| source | ompl-taskspace revision {summary['machine']['source']} |" in text  # the code that ran
    # the journal (ignored by git: it records the checkout's path) is named, not linked: committed reports link
    # only files committed beside them
    assert ".journal.jsonl`, beside this report" in text and ".journal.jsonl](" not in text
    for seed in {r["seed INTEGER"] for p in parsed["planners"].values() for r in p["runs"]}:
        assert f"| {seed} |" in text
    # targets: met / MISSED
    assert "`target.rrt.success = 0` | – | RRT success rate ≥ 0 |" in text
    target_rows = [line for line in text.splitlines() if line.startswith("| `target.")]
    assert [row.rsplit("|", 2)[-2].strip() for row in target_rows] == ["met", "**MISSED**"]
    # the seed set: in the report, summary.json and the log (an experiment property); targets count on it
    assert "| seed set | evaluation " in text and "Evaluation set: 1 of 2 met; **1 MISSED**." in text
    assert summary["seed_set"] == "evaluation" and [t["met"] for t in summary["targets"]] == [True, False]
    assert parsed["properties"] == {"seed_set TEXT": "evaluation"}
    # every success rate with its Wilson interval; crashes and unsolved runs listed apart
    for name, row in table.items():
        k, n = int(row["exact solutions"]), int(row["runs"])
        assert row["success [95% interval]"] == format_rate(k, n)
        assert summary["experiments"][0]["planners"][name]["success_interval"] == list(wilson_interval(k, n))
    assert "## Crashed runs" in text and "None: no run crashed or exceeded the memory limit." in text
    unsolved = sum(n - k for n, k in in_log.values())
    section = text.split("## Unsolved runs", 1)[1].split("\n## ", 1)[0]
    assert len([line for line in section.splitlines() if line.startswith("| smoke |")]) == unsolved
    assert "also counts approximate" not in text and "`approximate solution = 1, solved = 0`" in text


def test_database_opens_in_planner_arena(smoke: tuple[int, Path]) -> None:
    database = pytest.importorskip("plannerarena.database")
    _, out = smoke
    data = database.load_database(out / "smoke.db")
    assert data["problem_names"] == ["smoke"]
    assert sorted(data["planner_configs"]["planner"].cast(str).to_list()) == ["KPIECE1", "RRT"]
    assert data["runs"].height == 6
    for attr in ("time", "graph states", "propagations", "collision checks", "seed", "status"):
        assert attr in data["attributes"], data["attributes"]


def test_merged_log_writer_matches_ompl_for_one_run(tmp_path: Path) -> None:
    """The runner writes logs itself (merging processes); for one run it must be OMPL's text exactly."""
    spec = read_benchmark(ROOT / "benchmarks" / "smoke.cfg", runs=1, sets=[("torque_limit", "5, 8")])
    task = spec.tasks()[-1]  # experiment parameters, a planner with parameters
    record = run_isolated(task, keep_log=str(tmp_path / "ompl.log"))
    assert not record.failed, record.failure
    assert format_log(record_log(record)) == (tmp_path / "ompl.log").read_text()


# ---------------------------------------------------------------------------- Python planners
def test_python_planner_counters_parameters_and_failures(py_serial: BenchmarkResult) -> None:
    result = py_serial
    assert [e.experiment.label for e in result.experiments] == ["torque_limit=20", "torque_limit=10"]
    logs = [parse_log(p) for p in result.logs]
    assert logs[1]["properties"] == {"torque_limit REAL": "10", "seed_set TEXT": "development"}
    tree = [log["planners"]["control_TESTTREE"] for log in logs]
    # the parameter registry is in the planner's common properties
    assert tree[0]["common"]["crash_seed"] == str(CRASH) and tree[0]["common"]["hog_mb"] == "4000"
    by_seed = {int(r["seed INTEGER"]): r for t in tree for r in t["runs"]}
    healthy = [r for s, r in by_seed.items() if s not in (CRASH, ABORT, HOG)]
    assert len(healthy) == 3 and all(exact(r) for r in healthy)
    # getRecordedExperimentData workaround: the planner's own counters, not OMPL's 0
    for r in healthy:
        assert (
            int(r["graph states INTEGER"]) > 1 and int(r["graph motions INTEGER"]) == int(r["graph states INTEGER"]) - 1
        )
        assert int(r["iterations INTEGER"]) > 0 and int(r["propagations INTEGER"]) > 0
        assert int(r["collision checks INTEGER"]) > 0 and "nearest neighbour queries INTEGER" in r
    # an exception in solve, a process that aborts, an allocation over the memory limit: all Crash
    assert [by_seed[s]["status ENUM"] for s in (CRASH, ABORT, HOG)] == ["7", "7", "7"]
    assert by_seed[HOG]["memory exceeded BOOLEAN"] == "1" and by_seed[CRASH]["memory exceeded BOOLEAN"] == "0"
    failures = {r.task.seed: r.failure for r in result.failures}
    assert set(failures) == {CRASH, ABORT, HOG}
    assert "crash requested" in failures[CRASH]
    assert "SIGABRT" in failures[ABORT]
    assert "memory limit exceeded" in failures[HOG]
    # ... and every other run completed: RRT solved all six
    assert all(exact(r) for log in logs for r in log["planners"]["control_RRT"]["runs"])
    assert [e.stats["TESTTREE"].crashes for e in result.experiments] == [2, 1]
    report = result.report.read_text()
    assert "SIGABRT" in report and "crash requested" in report
    con = sqlite3.connect(result.database)  # type: ignore[arg-type]
    assert con.execute("SELECT COUNT(*) FROM runs WHERE status = 7").fetchone() == (3,)
    assert con.execute("SELECT DISTINCT torque_limit FROM experiments ORDER BY torque_limit").fetchall() == [
        (10.0,),
        (20.0,),
    ]
    con.close()


def test_development_set_targets_are_not_counted_as_met(py_serial: BenchmarkResult, tmp_path: Path) -> None:
    """On the development set (the default) a target that holds is reported as holding, not as met."""
    import dataclasses

    result = py_serial
    assert result.spec.seed_set == "development"
    target = Target("target.rrt.success", "RRT", "success", "min", 0.0, text="0")
    e = result.experiments[0]
    rows = [TargetResult(target, e.experiment.label, e.stats["RRT"].success_rate, None, True)]
    redone = dataclasses.replace(result, spec=dataclasses.replace(result.spec, targets=(target,)), targets=rows)
    machine = {k: "x" for k in ("host", "cores", "cpu", "memory", "os", "python", "ompl", "ompl-taskspace")}
    machine.update({"numpy": "x", "pin": "x", "coal": "x"})
    text = write_report(redone, machine, tmp_path / "RESULTS.md").read_text()
    assert "Development set: targets not evaluated as met" in text and "1 of 1 hold on these seeds." in text
    row = next(line for line in text.splitlines() if line.startswith("| `target.rrt.success"))
    assert row.rsplit("|", 2)[-2].strip() == "holds (development set: not evaluated as met)"
    s = e.stats["RRT"]
    assert f"{s.solved}/{s.runs}: {format_rate(s.solved, s.runs)}" in row
    # the crashes of the test planner are listed as crashes, not among the unsolved runs
    crashed = text.split("## Crashed runs", 1)[1].split("\n## ", 1)[0]
    assert str(CRASH) in crashed and str(HOG) in crashed
    unsolved = text.split("## Unsolved runs", 1)[1].split("\n## ", 1)[0]
    assert f"| {CRASH} |" not in unsolved


def test_same_seed_same_runs_serial_and_two_jobs(py_serial: BenchmarkResult) -> None:
    """Same config and seed -> the same per-run results (deterministic planners stop at their first
    solution), and --jobs 2 merges into the same logs as the serial run."""
    cfg = py_serial.spec.path
    parallel = run_benchmark(cfg, jobs=2, out=cfg.parent / "jobs2", progress=False, plots=False)
    assert [p.name for p in parallel.logs] == [p.name for p in py_serial.logs]
    assert comparable(parallel) == comparable(py_serial)


def test_dask_local_cluster_gives_the_same_runs(py_serial: BenchmarkResult) -> None:
    dask = pytest.importorskip("dask")
    distributed = pytest.importorskip("distributed")
    cfg = py_serial.spec.path
    # non-daemonic workers start runs through a fork server (daemonic ones: one subprocess per
    # run, tested below on one run, it costs a fresh interpreter each)
    with (
        dask.config.set({"distributed.worker.daemon": False}),
        distributed.LocalCluster(
            n_workers=1, threads_per_worker=2, processes=True, dashboard_address=None, silence_logs=50
        ) as cluster,
    ):
        result = run_benchmark(
            cfg, scheduler=cluster.scheduler_address, out=cfg.parent / "dask", progress=False, plots=False
        )
    assert comparable(result) == comparable(py_serial)
    assert "Dask scheduler" in result.report.read_text()


def test_subprocess_isolation_gives_the_same_run(py_serial: BenchmarkResult) -> None:
    task = next(r.task for r in py_serial.records if r.task.planner == 1 and r.task.run == 0)
    record = run_isolated(task, method="subprocess")
    reference = next(r for r in py_serial.records if r.task.key == task.key)

    def drop(run: dict[str, str]) -> dict[str, str]:
        return {k: v for k, v in run.items() if k not in ("time REAL", "memory REAL")}

    assert not record.failed and drop(record.run) == drop(reference.run)


def test_log_and_database_written_when_every_run_died(tmp_path: Path) -> None:
    """Runs whose processes gave no record still make a valid log, database and report."""
    from ompl_taskspace.benchmark.isolation import failed_record
    from ompl_taskspace.benchmark.runner import write_outputs

    spec = read_benchmark(ROOT / "benchmarks" / "smoke.cfg", runs=2, out=tmp_path)
    records = [
        failed_record(t, "the worker process was killed by signal SIGSEGV", 0.5, 150.0, False) for t in spec.tasks()
    ]
    result = write_outputs(spec, records, tmp_path, command="test", jobs="test", elapsed=1.0, plots=False)
    con = sqlite3.connect(result.database)  # type: ignore[arg-type]
    assert con.execute("SELECT COUNT(*), SUM(status = 7), SUM(solved) FROM runs").fetchone() == (4, 4, 0)
    con.close()
    assert results_table(result.report.read_text())["RRT"]["crashes"] == "2"
    assert "SIGSEGV" in result.report.read_text()
