"""The bounding benchmark configs read as intended; the bounding report combines per-terrain runs.

``bounding.cfg`` (issue 8: the full planner and its three ablations, 20 runs of up to 300 s on each
of five terrains) takes many hours, so it is run one terrain at a time (``--set terrain=T``) and
``benchmarks/bounding_report.py`` puts the runs side by side. Here the configs are only read, and
one tiny per-terrain run goes through the real benchmark pipeline into the report.
"""

from __future__ import annotations

import json
import shutil
import sqlite3
from contextlib import closing
from pathlib import Path

import numpy as np
import pytest
from conftest import benchmark_script

from ompl_taskspace.planners.bounding_rrt import BoundingRRTOptions

ROOT = Path(__file__).resolve().parents[1]
BENCH = ROOT / "benchmarks"
PLANNERS = ["BoundingRRT", "BoundingRRT-noRG", "BoundingRRT-noTS", "BoundingRRT-neither"]


def test_bounding_config_has_the_terrain_suite_the_ablations_and_the_issue_targets():
    from ompl_taskspace.benchmark.spec import read_benchmark

    spec = read_benchmark(BENCH / "bounding.cfg")
    assert [e.label for e in spec.experiments] == [f"terrain={t}" for t in ("flat", "steps", "gaps", "slope", "rough")]
    assert [p.label for p in spec.planners] == PLANNERS
    assert spec.run_count >= 20 and spec.time_limit == 300
    keys = {t.key for t in spec.targets}
    assert "target.BoundingRRT.success" in keys
    assert {f"target.{p}.time_median_ratio_min" for p in PLANNERS[1:]} <= keys
    one = read_benchmark(BENCH / "bounding.cfg", sets=[("terrain", "gaps")])
    assert len(one.experiments) == 1 and one.seed == spec.seed


@pytest.fixture(scope="module")
def flat_run(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """bounding_smoke.cfg's planners on the flat terrain only, 1 run of 1 s each, a short course."""
    from ompl_taskspace.benchmark.runner import run_benchmark

    root = tmp_path_factory.mktemp("bounding")
    run_benchmark(
        BENCH / "bounding_smoke.cfg",
        runs=1,
        time=1.0,
        jobs=2,
        out=root / "flat",
        overrides=["terrain=flat", "goal_x=0.12"],
        progress=False,
        plots=False,
    )
    return root


def test_report_combines_the_per_terrain_runs(flat_run: Path) -> None:
    report = benchmark_script("bounding_report")
    assert report.main(["bounding_report.py", str(flat_run)]) == 0
    text = (flat_run / "BOUNDING_REPORT.md").read_text()
    summary = json.loads((flat_run / "flat" / "summary.json").read_text())
    planners = summary["experiments"][0]["planners"]
    # the task space each planner sampled in, from the planners' parameters in the OMPL log: the
    # default (the body and its feet) unless the ablation has no task-space bias
    feet, off = "body (x, z, pitch) + feet x", "off (state space)"
    spaces = dict(zip(PLANNERS, (feet, feet, off, off), strict=True))
    # and its reachable sets, from its parameters too (the smoke config's are bounding_rrt's defaults)
    lazy = "lazy: 1 random; refills when used up: 8"
    sets = dict(zip(PLANNERS, (lazy, "off", lazy, "off"), strict=True))
    sequence = BoundingRRTOptions().control_sequence  # where a node's primitives came from: the default
    for name in PLANNERS:
        # one row per planner in the ablation table and in the distance table
        assert f"| [flat](flat/RESULTS.md) | {name} | {spaces[name]} | {sets[name]} | {sequence} | 1 |" in text
        assert f"| flat | {name} | 1 |" in text
    assert report.TASK_SPACE_NOTE not in text  # nothing inferred
    base = planners["BoundingRRT"]["time_median"]
    ratio = planners["BoundingRRT-neither"]["time_median"] / base
    assert f"| {ratio:.2f} |" in text  # the ratio to the full planner of the same run
    # the search effort, read from the OMPL log, against the run's database
    (database,) = (flat_run / "flat").glob("*.db")
    with closing(sqlite3.connect(database)) as db:
        rows = db.execute(
            "SELECT p.name, r.primitives, r.time, r.invalid_primitives, r.refills, r.reachable_sets, r.graph_states "
            "FROM runs r JOIN plannerConfigs p ON r.plannerid = p.id"
        ).fetchall()
    effort = text[text.index("## Search effort") : text.index("## Distance covered")]
    prims = {name.removeprefix("control_"): n for name, n, *_ in rows}
    for name, n, seconds, invalid, refills, sets, states in rows:
        name = name.removeprefix("control_")
        ratio = f"{n / prims['BoundingRRT']:.2f}"
        assert f"| flat | {name} | {n} | {ratio} | {1000 * seconds / n:.1f} | {invalid / n:.0%} |" in effort
        # the share of nodes whose reachable set was simulated (none without the guidance)
        assert f"| {refills} | {sets / states:.0%} |" in effort
        assert (sets == 0) == name.endswith(("noRG", "neither"))
    # how sure the ratios are: one run each, so the interval is the ratio itself
    sure = text[text.index("## How sure the ratios are") : text.index("## Search effort")]
    times = {name.removeprefix("control_"): seconds for name, _, seconds, *_ in rows}
    for name in PLANNERS[1:]:
        t, b = times[name], times["BoundingRRT"]
        p = 1.0 if t > b else 0.0 if t < b else 0.5
        assert f"| flat | {name} | 1 | {t / b:.2f} | {t / b:.2f} – {t / b:.2f} | {p:.2f} |" in sure
    assert "| flat | BoundingRRT |" not in sure  # the reference has no row of its own
    n = len(summary["targets"])
    met = sum(t["met"] for t in summary["targets"])
    assert f"{met} of {n} met" in text
    # the smoke config's other terrain has no run here
    assert "Not run yet (terrains of the config without a subfolder here): gaps." in text


def test_report_divides_by_the_baseline_asked_for(flat_run: Path) -> None:
    report = benchmark_script("bounding_report")
    text = report.combined_report(flat_run, "BoundingRRT-noRG")
    planners = json.loads((flat_run / "flat" / "summary.json").read_text())["experiments"][0]["planners"]
    ratio = planners["BoundingRRT"]["time_median"] / planners["BoundingRRT-noRG"]["time_median"]
    assert "--baseline BoundingRRT-noRG` from the runs" in text
    assert "| time / BoundingRRT-noRG |" in text and "primitives / BoundingRRT-noRG" in text
    row = next(line for line in text.splitlines() if line.startswith("| [flat](flat/RESULTS.md) | BoundingRRT |"))
    assert f"| {ratio:.2f} |" in row
    sure = text[text.index("## How sure the ratios are") : text.index("## Search effort")]
    assert "| flat | BoundingRRT | 1 |" in sure and "| flat | BoundingRRT-noRG |" not in sure
    with pytest.raises(SystemExit, match="no planner 'RRT' in the runs; they have: BoundingRRT, "):
        report.main(["bounding_report.py", str(flat_run), "--baseline", "RRT"])


def test_report_reads_a_whole_sweep_run_per_experiment(tmp_path: Path) -> None:
    """A run of bounding.cfg whole (one folder, one experiment per terrain) gives a row per terrain."""
    report = benchmark_script("bounding_report")
    reduced = BENCH / "results" / "bounding_reduced"
    shutil.copytree(reduced, tmp_path / "whole")
    text = report.combined_report(tmp_path)
    summary = json.loads((reduced / "summary.json").read_text())
    for experiment in summary["experiments"]:
        terrain = experiment["values"]["terrain"]
        spaces = ("body (x, z, pitch)*",) * 2 + ("off (state space)",) * 2
        sets = ("eager: corners + 4 random", "off") * 2
        for name, space, reach in zip(PLANNERS, spaces, sets, strict=True):
            # its logs predate the task space property: the task space is inferred, and said so;
            # and the lazy and extremes parameters: its sets were eager, with the corners
            assert f"| [{terrain}](whole/RESULTS.md) | {name} | {space} | {reach} |" in text
    assert report.TASK_SPACE_NOTE in text
    n = len(summary["targets"])
    assert f"{sum(t['met'] for t in summary['targets'])} of {n} met" in text
    assert text.count("| `target.") == n  # each target once, under its own terrain
    assert "Not run yet" not in text
    # bounding.cfg run whole into the folder of runs (its default output): both reports
    for log in reduced.glob("*.log"):
        shutil.copy(log, tmp_path)
    assert report.main(["bounding_report.py", str(tmp_path)]) == 0
    assert (tmp_path / "BOUNDING_REPORT.md").read_text() == text
    assert "| flat | BoundingRRT | 1 |" in (tmp_path / "DISTANCE.md").read_text()


def test_report_on_a_folder_without_runs_says_so(tmp_path: Path) -> None:
    report = benchmark_script("bounding_report")
    (tmp_path / "empty").mkdir()
    with pytest.raises(SystemExit, match="no subfolder holds a benchmark run"):
        report.main(["bounding_report.py", str(tmp_path)])
    assert report.main(["bounding_report.py", str(tmp_path / "missing")]) == 2


def test_ratio_interval_holds_the_ratio_and_separates_what_differs() -> None:
    report = benchmark_script("bounding_report")
    rng = np.random.default_rng(5)
    base = rng.uniform(10.0, 20.0, 20).tolist()
    slow = rng.uniform(30.0, 40.0, 20).tolist()
    ratio, lo, hi = report.ratio_interval(slow, base)
    assert ratio == pytest.approx(np.median(slow) / np.median(base))
    assert 1 < lo <= ratio <= hi  # three times slower, every resample says so
    assert report.ratio_interval(slow, base) == (ratio, lo, hi)  # seeded: the report regenerates the same
    same = rng.uniform(10.0, 20.0, 20).tolist()
    _, lo, hi = report.ratio_interval(same, base)
    assert lo < 1 < hi  # two samples of one distribution are not told apart
    faster, lo, hi = report.ratio_interval(base, slow)
    assert hi < 1 and lo <= faster <= hi
    with pytest.raises(ValueError, match="at least one run"):
        report.ratio_interval([], base)


def test_p_slower_counts_the_pairs() -> None:
    report = benchmark_script("bounding_report")
    times, base = [1.0, 3.0, 3.0, 7.0], [2.0, 3.0, 5.0]
    pairs = [(t > b) + 0.5 * (t == b) for t in times for b in base]
    assert report.p_slower(times, base) == pytest.approx(sum(pairs) / len(pairs))
    assert report.p_slower(base, base) == 0.5
    assert report.p_slower([9.0], base) == 1.0 and report.p_slower([0.5], base) == 0.0


def test_bounding_configs_declare_their_seed_set() -> None:
    """Issue 35: the configs on seed 2011 (where the defaults were chosen) are development sets;
    the evaluation configs have other seeds, and the rough boards of terrain seeds no other config has."""
    from ompl_taskspace.benchmark.spec import read_benchmark

    evaluation = {"bounding_eval", "bounding_eval_settle", "bounding_eval_rough", "bounding_eval_norg"}
    dev_terrain_seeds = set()
    for path in sorted(BENCH.glob("bounding*.cfg")):
        spec = read_benchmark(path)
        assert f"seed_set = {spec.seed_set}" in path.read_text(), path.name  # declared, not defaulted
        seeds = {dict(e.resolved)["terrain_seed"] for e in spec.experiments}
        if path.stem in evaluation:
            assert spec.seed_set == "evaluation" and spec.seed != 2011, path.name
        else:
            assert spec.seed_set == "development" and spec.seed == 2011, path.name
            dev_terrain_seeds |= seeds
    rough = read_benchmark(BENCH / "bounding_eval_rough.cfg")
    assert not {dict(e.resolved)["terrain_seed"] for e in rough.experiments} & dev_terrain_seeds
    # the runs measured before bounds chained keep their primitive; the new ones chain
    assert all(dict(e.resolved)["settle"] for e in read_benchmark(BENCH / "bounding.cfg").experiments)
    assert not any(dict(e.resolved)["settle"] for e in read_benchmark(BENCH / "bounding_eval.cfg").experiments)


@pytest.mark.parametrize(
    ("folder", "terrains"),
    [("bounding_chain_dev", ("flat", "rough")), ("bounding_chain_dev_terrains", ("steps", "gaps", "slope"))],
)
def test_chain_report_regenerates_from_the_committed_logs(tmp_path: Path, folder: str, terrains: tuple) -> None:
    report = benchmark_script("bounding_chain_report")
    committed = BENCH / "results" / folder
    copy = tmp_path / "dev"
    shutil.copytree(committed, copy)
    assert report.main([str(copy)]) == 0
    text = (copy / "CHAIN_REPORT.md").read_text()
    stored = (committed / "CHAIN_REPORT.md").read_text()
    assert text.replace(copy.as_posix(), f"benchmarks/results/{folder}") == stored
    for terrain in terrains:
        assert f"| terrain = {terrain} | false | BoundingRRT | 3 |" in text
        assert f"| terrain = {terrain} | true | BoundingRRT | 3 |" in text
    for terrain in terrains:  # each terrain's targets judged, met or not
        line = next(x for x in text.splitlines() if x.startswith(f"- terrain = {terrain}: speed "))
        assert line.count(": holds") + line.count(": MISSED") == 3
    assert report.main([str(tmp_path / "missing")]) == 2


def test_chain_report_reads_one_terrain_folders_of_the_two_primitives(tmp_path: Path) -> None:
    """The evaluation's layout: each primitive's runs in a folder of their own, one terrain each, neither terrain
    nor settle swept (both from the folder's RESULTS.md); targets judged met or MISSED on the evaluation set,
    with the intervals; the committed report regenerates."""
    report = benchmark_script("bounding_chain_report")
    chain, settle = (BENCH / "results" / name / "steps" for name in ("bounding_eval", "bounding_eval_settle"))
    a, b = tmp_path / "chain", tmp_path / "settle"
    shutil.copytree(chain, a)
    shutil.copytree(settle, b)
    assert report.main([str(a), str(b)]) == 0
    text = (a / "CHAIN_REPORT.md").read_text()
    assert (
        "| terrain = steps | false | BoundingRRT | 20 |" in text
        and "| terrain = steps | true | BoundingRRT | 20 |" in text
    )
    assert "| terrain = steps | false | BoundingRRT-noRG | 20 |" in text
    line = next(x for x in text.splitlines() if x.startswith("- terrain = steps: speed "))
    assert line.count(": met") + line.count(": MISSED") == 3 and line.count(" [") == 2
    stored = (chain / "CHAIN_REPORT.md").read_text()
    rel = "benchmarks/results/bounding_eval/steps benchmarks/results/bounding_eval_settle/steps"
    assert text.replace(f"{a.as_posix()} {b.as_posix()}", rel) == stored


def test_chain_phases_walks_chain_valid_bounds() -> None:
    from ompl_taskspace.problems import make_problem

    phases = benchmark_script("bounding_chain_phases")
    problem = make_problem("bounding", {"terrain": "steps"})
    dyn = problem.dynamics
    ends = phases.walk_ends(dyn, problem.start, np.random.default_rng(35), 1, 2)
    assert 0 < len(ends) <= 2 and all(r.ok for r in ends)
    # the walk goes on from the state its last bound left: replay its draws
    rng, x = np.random.default_rng(35), problem.start
    for end in ends:
        while not (res := dyn.simulate(x, rng.uniform(dyn.control_low, dyn.control_high))).ok:
            pass
        assert np.array_equal(res.x, end.x)
        x = res.x
