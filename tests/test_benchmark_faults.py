"""A benchmark that loses nothing: faults injected into ``ompl-taskspace bench`` and its workers.

* SIGTERM to a running ``bench``: every finished run is in the journal and in the log and
  database rebuilt from it, the report says it was interrupted, no worker survives (checked by
  pid), no temporary file is left, and the exit code is 128 + 15 with one line saying where the
  runs are;
* SIGKILL to a running ``bench``: the journal keeps every finished run, the workers die with it,
  and ``--resume`` runs exactly the missing runs; a changed config is refused with what changed;
* Ctrl-C during a re-run into a folder of complete results leaves those results as they were;
* benchmark names are plain file names, an output folder holds one benchmark, files are
  removed by exact name and only inside it, ``--out`` is checked before any run;
* a run stopped by OMPL's memory condition that frees its memory before returning is recorded
  as over the memory limit;
* a worker ends itself (its own alarm) and dies with its parent.

The runs take a fraction of a second (the pendulum, a test planner that never reaches a goal of
radius 0.001, 0.3 s per run).
"""

from __future__ import annotations

import json
import os
import signal
import sqlite3
import subprocess
import sys
import time
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import pytest

from ompl_taskspace.benchmark import read_benchmark, run_benchmark, run_seed
from ompl_taskspace.benchmark.isolation import failed_record, run_isolated
from ompl_taskspace.benchmark.journal import JournalError, read_journal
from ompl_taskspace.benchmark.outdir import OutputError, check_output_dir, remove_exact
from ompl_taskspace.benchmark.runner import BenchmarkInterrupted, write_outputs
from ompl_taskspace.benchmark.spec import check_name
from ompl_taskspace.core.exceptions import ConfigError
from ompl_taskspace.planner_registry import PLANNERS

ROOT = Path(__file__).resolve().parent.parent
PLUGIN = Path(__file__).resolve().parent / "bench_planners.py"
RUNS = 8  # one planner, one experiment
HANG = run_seed(11, 0, 2)  # the third run never returns: killed 1.5 s after it started
CONFIG = f"""\
[problem]
name = pendulum
goal_radius = 0.001

[benchmark]
name = faults
time_limit = 0.3
mem_limit = 300
run_count = {RUNS}
seed = 11
kill_after = 1.5
plugins = {PLUGIN}

[planner]
testtree =
testtree.hang_seed = {HANG}
"""


@pytest.fixture(scope="module", autouse=True)
def testtree_registered() -> Iterator[None]:
    """The test planner is registered in this process by the configs' plugins: removed afterwards."""
    yield
    PLANNERS.pop("testtree", None)


# ---------------------------------------------------------------------------- helpers
def config(folder: Path, text: str = CONFIG) -> Path:
    folder.mkdir(parents=True, exist_ok=True)
    cfg = folder / "faults.cfg"
    cfg.write_text(text)
    return cfg


def journal_runs(path: Path) -> int:
    """Finished runs in a journal file (lines after the header), 0 while it does not exist."""
    try:
        return max(0, path.read_bytes().count(b"\n") - 1)
    except OSError:
        return 0


def descendants(pid: int) -> set[int]:
    """Every process below ``pid`` (the fork server, its workers, the resource tracker)."""
    children: dict[int, list[int]] = {}
    for entry in os.listdir("/proc"):
        if not entry.isdigit():
            continue
        try:
            stat = Path(f"/proc/{entry}/stat").read_text()
        except OSError:
            continue
        ppid = int(stat.rsplit(")", 1)[1].split()[1])
        children.setdefault(ppid, []).append(int(entry))
    out: set[int] = set()
    todo = [pid]
    while todo:
        for c in children.get(todo.pop(), []):
            if c not in out:
                out.add(c)
                todo.append(c)
    return out


def group_leaders(pids: set[int]) -> set[int]:
    """The processes of ``pids`` that lead their own process group: the benchmark's workers."""
    out = set()
    for pid in pids:
        try:
            fields = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()
        except OSError:
            continue
        if int(fields[2]) == pid:
            out.add(pid)
    return out


def running(pid: int) -> bool:
    """Whether ``pid`` is a live process (not gone, not a zombie)."""
    try:
        stat = Path(f"/proc/{pid}/stat").read_text()
    except OSError:
        return False
    return stat.rsplit(")", 1)[1].split()[0] != "Z"


def wait_until(condition: Any, timeout: float, what: str) -> None:
    end = time.monotonic() + timeout
    while not condition():
        if time.monotonic() > end:
            raise AssertionError(f"timed out waiting for {what}")
        time.sleep(0.05)


def start_bench(cfg: Path, out: Path, tmp: Path, *extra: str) -> subprocess.Popen[str]:
    tmp.mkdir(parents=True, exist_ok=True)
    env = {**os.environ, "TMPDIR": str(tmp)}
    return subprocess.Popen(
        [
            sys.executable,
            "-m",
            "ompl_taskspace.cli.main",
            "bench",
            str(cfg),
            "--out",
            str(out),
            "--jobs",
            "2",
            "--no-progress",
            "--no-plots",
            *extra,
        ],
        env=env,
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        start_new_session=True,
    )


def stop_when_runs_are_in_flight(
    proc: subprocess.Popen[str], journal: Path, sig: int
) -> tuple[set[int], set[int], int]:
    """Send ``sig`` once two runs are journaled and a worker runs; the descendants and the workers
    just before, and the runs journaled then."""
    wait_until(
        lambda: (journal_runs(journal) >= 2 and group_leaders(descendants(proc.pid))) or proc.poll() is not None,
        90,
        "two journaled runs and a running worker",
    )
    assert proc.poll() is None, proc.communicate()
    below = descendants(proc.pid)
    workers = group_leaders(below)
    finished = journal_runs(journal)
    proc.send_signal(sig)
    return below, workers, finished


def log_runs(log: Path) -> int:
    lines = log.read_text().splitlines()
    return int(next(line for line in lines if line.endswith(" runs") and "per planner" not in line).split()[0])


def db_runs(db: Path) -> int:
    con = sqlite3.connect(db)
    try:
        return int(con.execute("SELECT COUNT(*) FROM runs").fetchone()[0])
    finally:
        con.close()


# ---------------------------------------------------------------------------- signals
def test_sigterm_keeps_every_finished_run_and_leaves_no_worker(tmp_path: Path) -> None:
    cfg = config(tmp_path)
    out, tmp = tmp_path / "out", tmp_path / "tmp"
    proc = start_bench(cfg, out, tmp)
    journal = out / "faults.journal.jsonl"
    below, workers, before = stop_when_runs_are_in_flight(proc, journal, signal.SIGTERM)
    try:
        _, err = proc.communicate(timeout=60)
    finally:
        if proc.poll() is None:
            os.killpg(proc.pid, signal.SIGKILL)
    assert proc.returncode == 128 + signal.SIGTERM, err
    line = err.strip().splitlines()[-1]
    assert "stopped by SIGTERM" in line and str(journal) in line and "--resume runs the other" in line, err
    assert "Traceback" not in err

    records = read_journal(journal).records
    assert before <= len(records) < RUNS
    assert len({r.task.run for r in records}) == len(records)
    # the log and the database are rebuilt from the journal: every finished run is in both
    assert log_runs(out / "faults.log") == len(records) == db_runs(out / "faults.db")
    summary = json.loads((out / "summary.json").read_text())
    assert summary["interrupted"] is True and "faults.journal.jsonl" in summary["files"]
    assert "**interrupted**" in (out / "RESULTS.md").read_text()
    # no worker, fork server or resource tracker survives; no temporary file is left
    assert workers, "the benchmark had no worker processes to check"
    wait_until(lambda: not any(running(p) for p in below), 4, f"the processes {sorted(below)} to end")
    assert sorted(p.name for p in tmp.iterdir()) == []
    assert not [p for p in out.iterdir() if ".tmp-" in p.name]


def test_sigkill_loses_no_finished_run_and_resume_completes_it(tmp_path: Path) -> None:
    cfg = config(tmp_path)
    out, tmp = tmp_path / "out", tmp_path / "tmp"
    proc = start_bench(cfg, out, tmp)
    journal = out / "faults.journal.jsonl"
    below, workers, before = stop_when_runs_are_in_flight(proc, journal, signal.SIGKILL)
    assert workers
    proc.communicate(timeout=30)
    # the workers die with the runner (their fork server ends with it; PR_SET_PDEATHSIG, the pid watch)
    wait_until(lambda: not any(running(p) for p in below), 4, f"the processes {sorted(below)} to end")
    assert not [p for p in tmp.rglob("ompl_taskspace_run_*")]
    kept = read_journal(journal).records
    assert before <= len(kept) < RUNS

    ran: list[int] = []
    result = run_benchmark(
        cfg, out=out, jobs=2, progress=False, plots=False, resume=True, on_record=lambda r: ran.append(r.task.run)
    )
    assert sorted(ran) == sorted(set(range(RUNS)) - {r.task.run for r in kept})  # exactly the missing runs
    assert sorted(r.task.run for r in result.records) == list(range(RUNS))
    assert [r.task.seed for r in sorted(result.records, key=lambda r: r.task.run)] == [
        run_seed(11, 0, k) for k in range(RUNS)
    ]
    assert log_runs(out / "faults.log") == RUNS == db_runs(out / "faults.db")
    assert json.loads((out / "summary.json").read_text())["interrupted"] is False

    # resuming a complete benchmark runs nothing; a changed config is refused with what changed
    again: list[int] = []
    run_benchmark(cfg, out=out, progress=False, plots=False, resume=True, on_record=lambda r: again.append(1))
    assert again == []
    with pytest.raises(JournalError, match=r"time_limit: 0\.3 -> 0\.25"):
        run_benchmark(cfg, out=out, time=0.25, progress=False, plots=False, resume=True)
    changed = tmp_path / "changed" / "faults.cfg"
    changed.parent.mkdir()
    changed.write_text(CONFIG.replace(f"hang_seed = {HANG}", "hang_seed = 5"))
    with pytest.raises(JournalError, match=rf"planner TESTTREE parameters \(hang_seed {HANG} -> 5\)"):
        run_benchmark(changed, out=out, progress=False, plots=False, resume=True)
    from ompl_taskspace.cli import main

    assert main(["bench", str(cfg), "--out", str(out), "--resume", "--set", "torque_limit=3", "--no-progress"]) == 2
    # --dry-run --resume says the same as the run would, not a count of runs the run then refuses
    assert main(["bench", str(cfg), "--out", str(out), "--resume", "--set", "torque_limit=3", "--dry-run"]) == 2
    assert main(["bench", str(cfg), "--out", str(out), "--resume", "--dry-run"]) == 0

    # Ctrl-C during a re-run into this complete folder: the complete results stay as they were
    before_files = {p.name: p.read_bytes() for p in out.iterdir() if p.suffix in (".log", ".db", ".md", ".json")}

    def interrupt(_record: Any) -> None:
        raise KeyboardInterrupt

    with pytest.raises(BenchmarkInterrupted) as stopped:
        run_benchmark(cfg, out=out, progress=False, plots=False, on_record=interrupt)
    assert stopped.value.report is None and "left as they were" in str(stopped.value)
    assert stopped.value.exit_code == 128 + signal.SIGINT
    assert {p.name: p.read_bytes() for p in out.iterdir() if p.name in before_files} == before_files
    assert len(read_journal(journal).records) >= 1  # the new run's finished run is journaled


# ---------------------------------------------------------------------------- names and folders
@pytest.mark.parametrize("name", ["../victim/x", "a/b", "?", "p*", "[p]", ".hidden", "a b", "x" * 101, ""])
def test_unsafe_benchmark_names_are_refused(tmp_path: Path, name: str) -> None:
    assert check_name(name)
    cfg = config(tmp_path, CONFIG.replace("name = faults", f"name = {name}"))
    if not name:  # an empty value means the default: the config file's name, which is safe
        assert read_benchmark(cfg).name == "faults"
        return
    with pytest.raises(ConfigError, match="name"):
        read_benchmark(cfg)


def test_safe_names_pass() -> None:
    assert [check_name(n) for n in ("p", "p_tight", "pfl-n20.v2", "A1")] == ["", "", "", ""]


def test_one_folder_one_benchmark_and_exact_name_cleanup(tmp_path: Path) -> None:
    out = tmp_path / "shared"
    cfg = config(tmp_path, CONFIG.replace("name = faults", "name = p").replace(f"run_count = {RUNS}", "run_count = 2"))
    spec = read_benchmark(cfg, out=out)
    records = [
        failed_record(t, "the worker process was killed by signal SIGSEGV", 0.1, 10.0, False) for t in spec.tasks()
    ]
    # another benchmark's outputs in the folder: refused before any run, nothing touched
    out.mkdir()
    (out / "summary.json").write_text(json.dumps({"name": "p_tight"}))
    (out / "p_tight.log").write_text("keep")
    with pytest.raises(OutputError, match="'p_tight'"):
        check_output_dir(out, "p", 2)
    with pytest.raises(OutputError, match="p_tight"):
        run_benchmark(cfg, out=out, progress=False, plots=False)
    assert (out / "p_tight.log").read_text() == "keep"

    # an earlier run of the same benchmark: its files no longer written are removed by exact name,
    # files it did not list (or outside the folder) are left
    (out / "p_tight.log").unlink()
    victim = tmp_path / "victim.log"
    victim.write_text("outside")
    (out / "p_old_sweep_point.log").write_text("stale")
    (out / "p_other.log").write_text("not listed")
    listed = ["p_old_sweep_point.log", "../victim.log", str(victim), "p.log"]
    (out / "summary.json").write_text(json.dumps({"name": "p", "interrupted": False, "files": listed}))
    result = write_outputs(spec, records, out, command="test", jobs="test", elapsed=0.1, plots=False)
    assert not (out / "p_old_sweep_point.log").exists()
    assert (out / "p_other.log").read_text() == "not listed" and victim.read_text() == "outside"
    assert (out / "p.log").is_file() and db_runs(out / "p.db") == 2
    assert set(json.loads((out / "summary.json").read_text())["files"]) == set(result.files())
    assert not [p for p in out.iterdir() if ".tmp-" in p.name]


def test_outputs_are_replaced_all_at_once_or_not_at_all(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    """Stopped while the new outputs are written (here: the report), the folder keeps the old ones
    and no temporary file."""
    import ompl_taskspace.benchmark.runner as runner

    cfg = config(tmp_path, CONFIG.replace(f"run_count = {RUNS}", "run_count = 2"))
    out = tmp_path / "out"
    spec = read_benchmark(cfg, out=out)
    died = [failed_record(t, "the worker process was killed by signal SIGSEGV", 0.1, 10.0, False) for t in spec.tasks()]
    write_outputs(spec, died[:1], out, command="old", jobs="test", elapsed=0.1, plots=False)
    before = {p.name: p.read_bytes() for p in out.iterdir()}

    def stopped(*_args: Any, **_kw: Any) -> None:
        raise KeyboardInterrupt

    monkeypatch.setattr(runner, "write_report", stopped)
    with pytest.raises(KeyboardInterrupt):
        write_outputs(spec, died, out, command="new", jobs="test", elapsed=0.1, plots=False)
    assert {p.name: p.read_bytes() for p in out.iterdir()} == before


def test_remove_exact_stays_inside_the_folder(tmp_path: Path) -> None:
    folder = tmp_path / "out"
    (folder / "plots").mkdir(parents=True)
    (folder / "plots" / "time.png").write_text("x")
    (folder / "a.log").write_text("x")
    outside = tmp_path / "outside.log"
    outside.write_text("x")
    (folder / "link.log").symlink_to(outside)
    removed = remove_exact(folder, ["plots/time.png", "../outside.log", str(outside), "link.log", "*.log", "a.log"])
    assert sorted(p.name for p in removed) == ["a.log", "time.png"]
    assert outside.exists() and (folder / "link.log").is_symlink()


def test_output_folder_checked_before_any_run(tmp_path: Path) -> None:
    afile = tmp_path / "file"
    afile.write_text("x")
    with pytest.raises(OutputError, match="not a folder"):
        check_output_dir(afile, "p", 1)
    with pytest.raises(OutputError, match="cannot create"):
        check_output_dir(afile / "below", "p", 1)
    with pytest.raises(OutputError, match="cannot"):
        check_output_dir(Path("/proc/ompl_taskspace_out"), "p", 1)  # a pseudo file system
    with pytest.raises(OutputError, match="cannot write"):  # a file name too long for the file system
        check_output_dir(tmp_path / "ok", "p" * 100, 1, longest="_" + "s" * 200 + ".log")
    with pytest.raises(OutputError, match="MB free"):
        check_output_dir(tmp_path / "ok", "p", 10**12)
    check_output_dir(tmp_path / "ok", "p", 10)
    assert list((tmp_path / "ok").iterdir()) == []  # the write test leaves nothing
    # a re-run into its own folder: a real output named like the longest name is neither an error nor removed
    real = tmp_path / "ok" / ("p" + "_terrain_steps_settle_0.log")
    real.write_text("run rows")
    check_output_dir(tmp_path / "ok", "p", 10, longest="_terrain_steps_settle_0.log")
    assert real.read_text() == "run rows" and list((tmp_path / "ok").iterdir()) == [real]
    # from the command line: exit 2, one line, before any run
    from ompl_taskspace.cli import main

    cfg = config(tmp_path)
    assert main(["bench", str(cfg), "--out", str(afile), "--no-progress"]) == 2


# ---------------------------------------------------------------------------- workers
def test_memory_spike_freed_before_returning_is_a_memory_failure(tmp_path: Path) -> None:
    """OMPL's benchmark stops a planner whose memory grew beyond mem_limit; the planner frees its
    memory and returns a timeout, so the memory at the end is below the limit: the run is still over it.
    The spike (140 MB over a 100 MB limit) stays under the watchdog's kill threshold."""
    seed = run_seed(11, 0, 0)
    text = (
        CONFIG.replace("goal_radius = 0.001", "goal_radius = 0.5")
        .replace("mem_limit = 300", "mem_limit = 100")
        .replace("time_limit = 0.3", "time_limit = 10")  # far beyond the spike's stop, also on a loaded machine
        .replace("kill_after = 1.5", "kill_after = 30")
        + f"testtree.spike_seed = {seed}\ntesttree.spike_mb = 140\n"
    )
    spec = read_benchmark(config(tmp_path, text), runs=1)
    record = run_isolated(spec.tasks()[0])
    assert record.run["status ENUM"] == "4"  # a timeout as the planner returned it
    assert float(record.run["time REAL"]) < 10  # stopped by OMPL's memory condition, not the clock
    assert record.run["memory exceeded BOOLEAN"] == "1"
    assert "memory limit exceeded" in record.failure


def test_a_run_that_fails_while_the_benchmark_stops_is_not_a_finished_run(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    """A worker that cannot start, or dies, while the benchmark stops is marked interrupted (not
    journaled, run again by --resume), not recorded as a crash."""
    import ompl_taskspace.benchmark.executors as executors
    from ompl_taskspace.benchmark.isolation import INTERRUPTED, STOP

    task = read_benchmark(config(tmp_path), runs=1).tasks()[0]

    def broken(_task: Any) -> Any:
        raise EOFError("unexpected EOF")

    monkeypatch.setattr(executors, "run_isolated", broken)
    assert executors._run_guarded(task).failure == "runner error: EOFError: unexpected EOF"
    STOP.set()
    try:
        assert executors._run_guarded(task).failure == INTERRUPTED
    finally:
        STOP.clear()


def test_a_worker_ends_itself_and_dies_with_its_parent(tmp_path: Path) -> None:
    """The worker's own alarm ends it without the runner; a worker whose runner is gone ends too."""
    alarm = subprocess.run(
        [
            sys.executable,
            "-c",
            "import time; from ompl_taskspace.benchmark.guard import guard_worker as g; g(None, 1); time.sleep(30)",
        ],
        timeout=25,
        capture_output=True,
    )
    assert alarm.returncode == -signal.SIGALRM
    # a parent that starts a guarded child and exits at once: the child must not outlive it
    pidfile = tmp_path / "child.pid"
    code = (
        "import os, sys, time\n"
        "from ompl_taskspace.benchmark.guard import guard_worker\n"
        "pid = os.fork()\n"
        "if pid == 0:\n"
        "    guard_worker(os.getppid(), 60)\n"
        f"    open({str(pidfile)!r}, 'w').write(str(os.getpid()))\n"
        "    time.sleep(60)\n"
        "    os._exit(0)\n"
        f"while not os.path.exists({str(pidfile)!r}): time.sleep(0.01)\n"
        "os._exit(0)\n"
    )
    subprocess.run([sys.executable, "-c", code], timeout=25, check=True)
    wait_until(lambda: pidfile.exists() and pidfile.read_text().strip(), 5, "the child's pid")
    child = int(pidfile.read_text())
    wait_until(lambda: not running(child), 5, "the orphaned worker to end")
