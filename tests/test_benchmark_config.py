"""Benchmark configs: experiments, planners, sweeps, overrides, targets, seeds; and every malformed
case ending in a ConfigError that names the file, the line and the key. No planner runs here."""

from __future__ import annotations

import math
from pathlib import Path

import pytest

from ompl_taskspace.benchmark import read_benchmark, run_seed
from ompl_taskspace.benchmark.preflight import preflight
from ompl_taskspace.benchmark.stats import PlannerStats, format_rate, planner_stats, wilson_interval
from ompl_taskspace.benchmark.targets import evaluate_targets
from ompl_taskspace.core.exceptions import ConfigError

ROOT = Path(__file__).resolve().parent.parent

GOOD = """\
[problem]
name = pendulum
torque_limit = 5, 2
goal = 3.14159 0 | 3.1 0

[benchmark]
time_limit = 1.5
run_count = 4
seed = 7
baseline = kpiece
target.rrt.success = 95%
target.rrt.nodes_median_ratio_max = 0.5 vs kpiece, est @ torque_limit=2
target.Fast.time_median_max = 10

[planner]
rrt =
rrt.goal_bias = 0.2
kpiece =
est =
rrt = Fast
rrt.goal_bias = 0.5
"""


def _write(tmp_path: Path, text: str, name: str = "b.cfg") -> Path:
    path = tmp_path / name
    path.write_text(text)
    return path


def test_experiments_planners_and_targets(tmp_path: Path) -> None:
    spec = read_benchmark(_write(tmp_path, GOOD))
    # sweeps: a comma list of a scalar, a |-list of a vector; Cartesian product, first slowest
    assert spec.sweep == ("torque_limit", "goal")
    assert [e.label for e in spec.experiments] == [
        "torque_limit=5, goal=3.14159 0",
        "torque_limit=5, goal=3.1 0",
        "torque_limit=2, goal=3.14159 0",
        "torque_limit=2, goal=3.1 0",
    ]
    assert spec.experiments[2].parameters == (
        ("torque_limit", "REAL", "2"),
        ("goal", "TEXT", "3.14159 0"),
        ("seed_set", "TEXT", "development"),
    )
    # OMPL.app semantics: NAME.PARAM applies to the last planner of that kind
    assert [(p.kind, p.label, p.params) for p in spec.planners] == [
        ("rrt", "RRT", (("goal_bias", "0.2"),)),
        ("kpiece", "KPIECE1", ()),
        ("est", "EST", ()),
        ("rrt", "Fast", (("goal_bias", "0.5"),)),
    ]
    assert (spec.time_limit, spec.run_count, spec.seed, spec.baseline) == (1.5, 4, 7, "KPIECE1")
    t = {x.key: x for x in spec.targets}
    assert t["target.rrt.success"].value == pytest.approx(0.95) and t["target.rrt.success"].kind == "min"
    ratio = t["target.rrt.nodes_median_ratio_max"]
    assert ratio.versus == ("KPIECE1", "EST") and ratio.where == (("torque_limit", 2.0),)
    assert t["target.Fast.time_median_max"].planner == "Fast"
    assert spec.output == tmp_path / "results" / "b"
    tasks = spec.tasks()
    assert len(tasks) == spec.run_total == 4 * 4 * 4
    # common random numbers: every planner of an experiment gets the same seed per run index
    assert {t.seed for t in tasks if t.experiment == 1 and t.run == 2} == {run_seed(7, 1, 2)}


def test_cli_overrides_replace_config_values(tmp_path: Path) -> None:
    spec = read_benchmark(
        _write(tmp_path, GOOD),
        runs=2,
        time=0.5,
        out=tmp_path / "o",
        sets=[("torque_limit", "3"), ("benchmark.seed", "11"), ("problem.damping", "0.2")],
    )
    assert spec.sweep == ("goal",) and spec.run_count == 2 and spec.time_limit == 0.5 and spec.seed == 11
    assert ("damping", "0.2") in spec.experiments[0].overrides and spec.output == tmp_path / "o"


def test_duplicate_display_names_are_numbered(tmp_path: Path) -> None:
    spec = read_benchmark(
        _write(tmp_path, "[problem]\nname = pendulum\n[planner]\nrrt =\nrrt =\nrrt.goal_bias = 0.3\n")
    )
    assert [(p.label, p.params) for p in spec.planners] == [("RRT", ()), ("RRT_2", (("goal_bias", "0.3"),))]


def test_seeds_are_stable_distinct_and_valid() -> None:
    seeds = {run_seed(1, e, r) for e in range(5) for r in range(50)}
    assert len(seeds) == 250 and all(0 < s < 2**31 for s in seeds)
    assert run_seed(1, 2, 3) == run_seed(1, 2, 3) != run_seed(2, 2, 3)


def _stats(name: str, solved: int, runs: int, times: list[float], nodes: list[float]) -> PlannerStats:
    return PlannerStats(name, runs, solved, 0, 0, 0, tuple(times), tuple(times[:solved]), tuple(nodes), (), ())


def test_targets_met_and_missed(tmp_path: Path) -> None:
    spec = read_benchmark(_write(tmp_path, GOOD))
    stats = {
        "RRT": _stats("RRT", 4, 4, [1.0, 1.0, 2.0, 2.0], [100, 100, 100, 100]),
        "KPIECE1": _stats("KPIECE1", 2, 4, [3.0] * 4, [300, 300, 300, 300]),
        "EST": _stats("EST", 1, 4, [4.0] * 4, [150, 150, 150, 150]),
        "Fast": _stats("Fast", 0, 4, [20.0] * 4, []),
    }
    experiments = [(e.label, dict(e.resolved), stats) for e in spec.experiments]
    results = evaluate_targets(spec.targets, experiments)
    by = {(r.target.key, r.experiment): r for r in results}
    assert all(by[("target.rrt.success", e.label)].met for e in spec.experiments)
    # ratio against the best reference (EST's 150 nodes): 100 / 150 = 0.67 > 0.5; only torque_limit=2 points
    ratio = [r for r in results if r.target.key == "target.rrt.nodes_median_ratio_max"]
    assert len(ratio) == 2 and all(not r.met and math.isclose(r.actual, 100 / 150) for r in ratio)
    assert all(r.reference == 150 for r in ratio)
    fast = [r for r in results if r.target.key == "target.Fast.time_median_max"]
    assert fast and all(not r.met and r.actual == 20.0 for r in fast)
    assert {r.status for r in results} == {"met", "MISSED"}
    # on a development set a bound that holds is not a met target (as summary.json and RESULTS.md say)
    development = evaluate_targets(spec.targets, experiments, counts=False)
    assert [r.met for r in development] == [r.met for r in results]
    assert {r.status for r in development} == {"holds (development set: not evaluated as met)", "MISSED"}


HEAD = "[problem]\nname = pendulum\n"
PLANNERS = "[planner]\nrrt =\n"


@pytest.mark.parametrize(
    ("text", "line", "key", "words"),
    [
        (HEAD + "[planers]\nrrt =\n", 3, None, ["unknown section [planers]", "planner"]),
        (HEAD + "[planner]\nrrtx =\n", 4, "rrtx", ["unknown planner 'rrtx'", "kpiece", "rrt"]),
        (HEAD + PLANNERS + "rrt.goalbias = 0.1\n", 5, "rrt.goalbias", ["goalbias", "goal_bias"]),
        (HEAD + PLANNERS + "rrt.goal_bias = 2\n", 5, "rrt.goal_bias", ["invalid value '2'", "[0.0, 1.0]"]),
        (HEAD + "[planner]\nrrt.goal_bias = 0.1\nrrt =\n", 4, "rrt.goal_bias", ["no 'rrt =' line"]),
        (HEAD + "[planner]\n", None, None, ["lists no planners", "rrt"]),
        (HEAD + "[benchmark]\ntime_limt = 2\n" + PLANNERS, 4, "time_limt", ["unknown [benchmark] key", "time_limit"]),
        (HEAD + "[benchmark]\nrun_count = many\n" + PLANNERS, 4, "run_count", ["invalid value 'many'", "integer"]),
        (HEAD + "[benchmark]\nseed = 1\nseed = 2\n" + PLANNERS, 5, "seed", ["given twice", "line 4"]),
        (HEAD + "[benchmark]\nbaseline = sst\n" + PLANNERS, 4, "baseline", ["unknown planner 'sst'"]),
        (
            HEAD + PLANNERS + "rrt.goal_bias = 0.1\nrrt.goal_bias = 0.9\n",
            6,
            "rrt.goal_bias",
            ["given twice", "line 4"],
        ),
        ("[problem]\nname = pendulum\ntorq = 3\n" + PLANNERS, 3, "torq", ["torq", "torque_limit"]),
        ("[problem]\nname = pendulum\ntorque_limit = 1, x\n" + PLANNERS, 3, "torque_limit", ["sweep value 'x'"]),
        ("[problem]\nname = pendulum\ntorque_limit = 1, , 2\n" + PLANNERS, 3, "torque_limit", ["empty sweep value"]),
        ("[problem]\nname = pendulm\n" + PLANNERS, 2, "name", ["unknown problem 'pendulm'", "pendulum"]),
        (
            HEAD + "[benchmark]\ntarget.rrt.speed_max = 1\n" + PLANNERS,
            4,
            "target.rrt.speed_max",
            ["unknown target metric"],
        ),
        (HEAD + "[benchmark]\ntarget.foo.success = 1\n" + PLANNERS, 4, "target.foo.success", ["unknown planner 'foo'"]),
        (HEAD + "[benchmark]\ntarget.rrt.success = fast\n" + PLANNERS, 4, "target.rrt.success", ["not a number"]),
        (
            HEAD + "[benchmark]\ntarget.rrt.success = 1 @ mas=2\n" + PLANNERS,
            4,
            "target.rrt.success",
            ["not a parameter"],
        ),
        (HEAD + "[benchmark]\ntarget.rrt.success = 1 vs est\n" + PLANNERS, 4, "target.rrt.success", ["ratio"]),
        (HEAD + "[benchmark]\nplugins = nowhere/p.py\n" + PLANNERS, 4, "plugins", ["no such file"]),
    ],
)
def test_malformed_config_names_file_line_and_key(
    tmp_path: Path, text: str, line: int | None, key: str | None, words: list[str]
) -> None:
    path = _write(tmp_path, text)
    with pytest.raises(ConfigError) as info:
        read_benchmark(path)
    err = info.value
    assert (err.path, err.line, err.key) == (str(path), line, key), str(err)
    message = str(err)
    assert message.startswith(f"{path}:{line}: " if line else f"{path}: ")
    for w in words:
        assert w in message, message


def test_bad_cli_override_names_set(tmp_path: Path) -> None:
    path = _write(tmp_path, HEAD + PLANNERS)
    with pytest.raises(ConfigError) as info:
        read_benchmark(path, sets=[("torque_limit", "-1")])
    assert info.value.path == "--set" and info.value.key == "torque_limit" and "invalid value" in str(info.value)
    with pytest.raises(ConfigError, match="planner parameters belong"):
        read_benchmark(path, sets=[("rrt.goal_bias", "0.1")])


def test_problem_that_cannot_be_built_is_found_before_any_run(tmp_path: Path) -> None:
    path = _write(tmp_path, "[problem]\nname = pendulum\nstart = 0 50\n" + PLANNERS)
    with pytest.raises(ConfigError) as info:
        preflight(read_benchmark(path))
    assert info.value.path == str(path) and info.value.line is not None and "cannot be built" in str(info.value)


def test_shipped_configs_read() -> None:
    for cfg in sorted((ROOT / "benchmarks").glob("*.cfg")):
        spec = read_benchmark(cfg)
        assert spec.planners and spec.experiments, cfg


# ---------------------------------------------------------------------------- seed sets, intervals
@pytest.mark.parametrize("n", [1, 4, 20, 40, 1000])
def test_wilson_interval_closed_forms(n: int) -> None:
    """k = 0: [0, z^2 / (n + z^2)]; k = n: [n / (n + z^2), 1]; k = n / 2: 1/2 -+ z / (2 sqrt(n + z^2))."""
    z2 = 1.959963984540054**2
    assert wilson_interval(0, n) == (0.0, pytest.approx(z2 / (n + z2), rel=1e-12))
    assert wilson_interval(n, n) == (pytest.approx(n / (n + z2), rel=1e-12), 1.0)
    if n % 2 == 0:
        half = math.sqrt(z2) / (2 * math.sqrt(n + z2))
        low, high = wilson_interval(n // 2, n)
        assert low == pytest.approx(0.5 - half, rel=1e-12) and high == pytest.approx(0.5 + half, rel=1e-12)


def test_wilson_interval_properties() -> None:
    """Inside [0, 1], contains the rate, narrows with more runs, mirrors k <-> n - k."""
    for n in (1, 5, 20, 41):
        for k in range(n + 1):
            low, high = wilson_interval(k, n)
            assert 0.0 <= low <= k / n <= high <= 1.0
            mirror = wilson_interval(n - k, n)
            assert mirror[0] == pytest.approx(1 - high, abs=1e-12) and mirror[1] == pytest.approx(1 - low, abs=1e-12)
    assert (
        wilson_interval(18, 20)[1] - wilson_interval(18, 20)[0]
        > wilson_interval(180, 200)[1] - wilson_interval(180, 200)[0]
    )
    assert wilson_interval(0, 0) == (0.0, 1.0)
    assert format_rate(18, 20) == "90% [70%, 97%]"
    with pytest.raises(ValueError):
        wilson_interval(3, 2)


def test_approximate_solutions_are_counted_as_ompl_logs_them() -> None:
    """OMPL logs an approximate solution as approximate solution = 1, solved = 0 (status 5)."""
    runs = [
        {"status ENUM": "6", "solved BOOLEAN": "1", "approximate solution BOOLEAN": "0", "time REAL": "1"},
        {"status ENUM": "5", "solved BOOLEAN": "0", "approximate solution BOOLEAN": "1", "time REAL": "2"},
        {"status ENUM": "4", "solved BOOLEAN": "0", "approximate solution BOOLEAN": "0", "time REAL": "2"},
    ]
    s = planner_stats("P", runs)
    assert (s.runs, s.solved, s.approximate, s.crashes) == (3, 1, 1, 0)
    assert s.success_interval == wilson_interval(1, 3)


def test_seed_set_is_read_recorded_and_checked(tmp_path: Path) -> None:
    spec = read_benchmark(_write(tmp_path, GOOD))
    assert spec.seed_set == "development" and not spec.targets_count
    assert all(("seed_set", "TEXT", "development") in e.parameters for e in spec.experiments)
    assert all(("seed_set", "TEXT", "development") in t.parameters for t in spec.tasks())
    ev = read_benchmark(_write(tmp_path, GOOD.replace("seed = 7\n", "seed = 7\nseed_set = evaluation\n")))
    assert ev.seed_set == "evaluation" and ev.targets_count
    assert read_benchmark(_write(tmp_path, GOOD), sets=[("benchmark.seed_set", "evaluation")]).targets_count
    path = _write(tmp_path, GOOD.replace("seed = 7\n", "seed = 7\nseed_set = test\n"))
    with pytest.raises(ConfigError) as info:
        read_benchmark(path)
    assert info.value.key == "seed_set" and "development" in str(info.value) and "evaluation" in str(info.value)


def test_a_plugin_planner_whose_builder_raises_is_named_before_any_run(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    # the plugin's own error (not one of the package's) is reported with the planner, its line and the file; the
    # registry is restored afterwards (the README's generated planner table is the package's own)
    from ompl_taskspace import planner_registry

    monkeypatch.setattr(planner_registry, "PLANNERS", dict(planner_registry.PLANNERS))
    (tmp_path / "raising_plugin.py").write_text(
        "from ompl_taskspace.planner_registry import PlannerSpec, register_planner\n"
        "def _build(setup, values):\n"
        "    raise RuntimeError('cannot build me')\n"
        "register_planner(PlannerSpec('raising_plugin_planner', 'raises when built', _build, (), python=True))\n"
    )
    path = _write(
        tmp_path, HEAD + "[benchmark]\nplugins = raising_plugin.py\n" + PLANNERS + "raising_plugin_planner =\n"
    )
    with pytest.raises(ConfigError) as info:
        preflight(read_benchmark(path))
    err = info.value
    assert err.path == str(path) and err.line == 7 and err.key == "raising_plugin_planner"
    assert "could not be built: RuntimeError: cannot build me" in str(err)


def test_python_overrides_of_runs_time_and_jobs_must_be_numbers(tmp_path: Path) -> None:
    from ompl_taskspace.benchmark import run_benchmark
    from ompl_taskspace.core.exceptions import InvalidValueError

    path = _write(tmp_path, HEAD + PLANNERS)
    for runs in (1.5, True):  # truncated to a run count before
        with pytest.raises(ConfigError, match="--runs"):
            read_benchmark(path, runs=runs)  # type: ignore[arg-type]
    with pytest.raises(ConfigError, match="--time"):
        read_benchmark(path, time="2")  # type: ignore[arg-type]
    with pytest.raises(InvalidValueError, match="--jobs"):
        run_benchmark(path, jobs="2", out=tmp_path / "out")  # type: ignore[arg-type]
