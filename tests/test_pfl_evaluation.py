"""E3's seed discipline (issue 34): development and evaluation configs, fair baselines, the report."""

from __future__ import annotations

from pathlib import Path

import pytest
from conftest import benchmark_script

from ompl_taskspace.benchmark.spec import read_benchmark
from ompl_taskspace.problems.passive_arm_family import DEVELOPMENT, EVALUATION, family_arm
from ompl_taskspace.robots.chain import rod
from ompl_taskspace.robots.passive_arm import damping_step_bound

BENCH = Path(__file__).resolve().parents[1] / "benchmarks"
EVAL = sorted(BENCH.glob("pfl_swingup_eval_*.cfg"))
DEV = sorted(set(BENCH.glob("pfl_*.cfg")) - set(EVAL))


def _members(spec) -> list[int]:
    return [dict(e.resolved)["member"] for e in spec.experiments if "member" in dict(e.resolved)]


def test_every_e2_and_e3_config_declares_its_seed_set():
    assert len(EVAL) == 5 and len(DEV) >= 12
    for path in [*DEV, *EVAL, *(BENCH / f"{n}.cfg" for n in ("pendulum", "acrobot", "car"))]:
        spec = read_benchmark(path)
        assert f"seed_set = {spec.seed_set}" in path.read_text(), path.name  # declared, not defaulted
        assert spec.seed_set == ("evaluation" if path in EVAL else "development"), path.name
        assert not any(t.key.startswith("target.rrt.") for t in spec.targets), path.name  # no target on a failure


def test_evaluation_configs_use_evaluation_members_and_seeds_no_setting_was_chosen_on():
    dev_seeds = {read_benchmark(p).seed for p in DEV}
    for path in EVAL:
        spec = read_benchmark(path)
        assert spec.seed not in dev_seeds, path.name
        assert spec.time_limit == 120
        members = _members(spec)
        runs = len(spec.experiments) * spec.run_count
        assert runs == 40, path.name
        assert all(k in EVALUATION for k in members), path.name
    for path in DEV:
        assert all(k in DEVELOPMENT for k in _members(read_benchmark(path))), path.name


def test_every_family_config_integrates_below_the_damping_bound_of_all_its_members():
    specs = [(p, read_benchmark(p)) for p in [*DEV, *EVAL]]
    family = [(p, spec) for p, spec in specs if spec.problem == "passive-arm-family"]
    assert len(family) == 8  # development n2, n5, n10, n20; evaluation n2, n5, n10, n20
    for path, spec in family:
        for e in spec.experiments:
            v = dict(e.resolved)
            arm = family_arm(v["n_links"], v["member"])
            links = [rod(length, m, damping=v["damping"]) for m, length in zip(arm.masses, arm.lengths, strict=True)]
            assert v["integration_step"] < damping_step_bound(links, v["integrator"]), (path.name, v["member"])


def test_report_puts_evaluation_beside_development_with_intervals(tmp_path):
    """The report from the committed development runs (no evaluation runs yet): it says which sets it read,
    gives each success with its Wilson interval, the energy drift of the setting, and no target as met."""
    report = benchmark_script("pfl_swingup_report")
    out = tmp_path / "PFL_SWINGUP_REPORT.md"
    assert report.main(["--eval", str(tmp_path / "none"), "--out", str(out)]) == 0
    text = out.read_text()
    assert "No evaluation results" in text
    assert "seed set: development" in text
    assert "| N = 20 | TSRRT+PFL | – | 18/20 = 90% [70%, 97%] |" in text  # evaluation, uniform arm, family
    assert "## Development, family" in text and "| N = 10 | RRT-bias0.2 | 3 |" in text
    assert "not evaluated (no runs)" in text and "| met |" not in text
    energy = report._energy_rows(BENCH / "results" / "energy" / "ENERGY_DRIFT.md")
    assert {"5", "10", "20"} <= set(energy)
    assert energy["20"]["sub-step [s]"] == "0.0005"  # the evaluation's setting where it differs


@pytest.mark.parametrize(("k", "n", "text"), [(18, 20, "18/20 = 90% [70%, 97%]"), (0, 3, "0/3 = 0% [0%, 56%]")])
def test_success_cells_carry_the_wilson_interval(k, n, text):
    report = benchmark_script("pfl_swingup_report")
    assert report._success([{"exact": i < k} for i in range(n)]) == text
