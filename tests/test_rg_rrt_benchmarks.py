"""RG-RRT's benchmark configs read as intended; its overhead report and replay scripts run end to end.

The full benchmarks take hours (``ompl-taskspace bench benchmarks/{pendulum,acrobot,car}.cfg``);
here the configs are only read (experiments, planners, targets), and the two scripts run on
tiny budgets.
"""

from __future__ import annotations

from pathlib import Path

import pytest
from conftest import benchmark_script

ROOT = Path(__file__).resolve().parents[1]
BENCH = ROOT / "benchmarks"


@pytest.mark.parametrize(
    ("config", "experiments", "targets"),
    [("pendulum.cfg", 4, 2), ("acrobot.cfg", 1, 2), ("car.cfg", 1, 2)],
)
def test_configs_have_rgrrt_the_three_ompl_planners_and_the_issue_targets(config, experiments, targets):
    from ompl_taskspace.benchmark.spec import read_benchmark

    spec = read_benchmark(BENCH / config)
    assert len(spec.experiments) == experiments
    kinds = [p.kind for p in spec.planners]
    assert kinds == ["rgrrt", "rrt", "kpiece", "est"]
    assert len(spec.targets) == targets
    assert spec.run_count >= 30 and spec.time_limit >= 60


def test_overhead_report_runs(tmp_path):
    overhead = benchmark_script("rgrrt_overhead")
    assert overhead.main(["--runs", "1", "--time", "0.3", "--problems", "car", "--out", str(tmp_path)]) == 0
    text = (tmp_path / "OVERHEAD.md").read_text()
    assert "| rgrrt |" in text and "| rrt |" in text and "overhead per iteration" in text
    assert "Goal met on 1 of 1 problems" in text or "Goal met on 0 of 1 problems; **MISSED** on car." in text
    assert "Goal (RG-RRT's overhead <= 1 x its propagation + validity time): " in text
    assert "Solved (exact solutions, Wilson 95 % interval): rgrrt " in text


def test_overhead_goal_verdict_from_the_committed_measurement():
    """The met/MISSED lines from the committed overhead.json: the pendulum's 1.89 misses the goal of <= 1."""
    import argparse
    import json

    overhead = benchmark_script("rgrrt_overhead")
    data = json.loads((BENCH / "results" / "overhead" / "overhead.json").read_text())
    text = overhead.report(data["results"], data["scenes"], argparse.Namespace(runs=5, time=30.0, seed=1))
    ratios = {name: per["rgrrt"]["overhead / (propagation + validity)"] for name, per in data["results"].items()}
    missed = [name for name, r in ratios.items() if r > 1.0]
    assert "pendulum" in missed
    assert (
        f"Goal met on {len(ratios) - len(missed)} of {len(ratios)} problems; **MISSED** on {', '.join(missed)}." in text
    )
    assert f"**MISSED** ({ratios['pendulum']:.2f})." in text


def test_replay_script_writes_a_pendulum_replay(tmp_path):
    replays = benchmark_script("rgrrt_replays")
    assert replays.main(["--problems", "pendulum", "--time", "1.5", "--out", str(tmp_path)]) == 0
    assert (tmp_path / "pendulum_rgrrt.rrd").stat().st_size > 10_000


def test_counters_report_runs(tmp_path):
    counters = benchmark_script("rg_counters")
    args = ["--cases", "hand:1,double_integrator:0", "--budget", "60", "--rrt", "--out", str(tmp_path)]
    assert counters.main(args) == 0
    text = (tmp_path / "RESULTS.md").read_text()
    assert "| hand:1 |" in text and "| double_integrator:0 |" in text and "known stops" in text
    assert "accepted from a node not the nearest" in text
    assert "Seed set: development (" in text and "Where the validity checks go" in text
    assert "| double_integrator:0 |" in text.split("Where the propagations go")[1] and "RRT per node" in text


def test_variants_report_runs(tmp_path):
    variants = benchmark_script("rg_variants")
    args = ["--cases", "double_integrator:0", "--seeds", "1", "--variants", "RGRRT,corners-2,RRT"]
    assert variants.main([*args, "--budget", "40", "--out", str(tmp_path)]) == 0
    text = (tmp_path / "RESULTS.md").read_text()
    assert "| double_integrator:0 | corners-2 |" in text and "| double_integrator:0 | RRT |" in text
    with pytest.raises(SystemExit):
        variants.main(["--variants", "RGRRT,fast"])


def test_variants_class_table_pools_members_and_pairs_runs_with_the_defaults():
    """Given runs (no planning): per class, medians over every member and seed, over RRT's; paired ratios."""
    variants = benchmark_script("rg_variants")

    def row(case, variant, seed, props, cpu):
        return {"case": case, "variant": variant, "seed": seed, "propagations": props, "cpu time": cpu}

    runs = [
        row("car:0", "RGRRT", 1, 100, 1.0),
        row("car:1", "RGRRT", 1, 300, 3.0),
        row("car:0", "no-spread", 1, 200, 1.0),
        row("car:1", "no-spread", 1, 150, 6.0),
        row("car:0", "RRT", 1, 400, 2.0),
        row("car:1", "RRT", 1, 400, 4.0),
    ]
    lines = variants.class_table(runs, ["RGRRT", "no-spread", "RRT"])
    rgrrt = next(line for line in lines if line.startswith("| car | RGRRT |"))
    # medians 200 / 400 and 2.0 / 3.0; one run per member, so resampling within members changes nothing
    assert rgrrt.startswith("| car | RGRRT | 2 | 0.50 [0.50, 0.50] | 0.67 [0.67, 0.67] |")
    other = next(line for line in lines if line.startswith("| car | no-spread |"))
    # paired: (200/100 * 150/300) ** 0.5 = 1.00, (1/1 * 6/3) ** 0.5 = 1.41, resampled pairs between the two
    # ratios alone; one run fewer, one more
    assert (
        other
        == "| car | no-spread | 2 | 0.44 [0.44, 0.44] | 1.17 [1.17, 1.17] | 1.00 [0.50, 2.00] | 1.41 [1.00, 2.00] | 1 / 1 |"
    )


def test_variants_checks_table_counts_checks_and_the_runs_that_grew_the_defaults_tree():
    variants = benchmark_script("rg_variants")

    def row(variant, seed, props, checks, tree=None):
        r = {"case": "double_integrator:0", "variant": variant, "seed": seed, "propagations": props}
        r |= {"cpu time": 1.0, "validity checks": checks}
        return r | ({"tree hash": tree} if tree else {})

    runs = [
        row("RGRRT", 1, 100, 300, "a"),
        row("RGRRT", 2, 100, 300, "b"),
        row("lazy-validity", 1, 100, 150, "a"),
        row("lazy-validity", 2, 100, 100, "c"),
        row("RRT", 1, 400, 400),
        row("RRT", 2, 400, 400),
    ]
    text = "\n".join(variants.checks_table(runs, ["RGRRT", "lazy-validity", "RRT"]))
    assert "| double_integrator | RGRRT | 2 | 3.00 | 0.75 | 2/2 |" in text
    assert "| double_integrator | lazy-validity | 2 | 1.25 | 0.31 | 1/2 |" in text
    assert "| double_integrator | RRT | 2 | 1.00 |  |  |" in text
    assert variants.checks_table([{k: v for k, v in r.items() if k != "validity checks"} for r in runs], []) == []
