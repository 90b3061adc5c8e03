"""The report of ``benchmarks/pfl_family_capture.py`` (no planning: given run outcomes) and its variants.

The paired comparison of the capture variants with the others is checked against outcomes built here, so a
swapped column, a lost pair or a missing run counted as unsolved fails; the variants are the parameters the
script says they are.
"""

from __future__ import annotations

import numpy as np
import pytest
from conftest import benchmark_script

script = benchmark_script("pfl_family_capture")
sign_test = benchmark_script("pfl_family_passive_rate").sign_test


def test_variants_are_the_rate_bound_choices_with_and_without_the_capture() -> None:
    assert script.variant_params("unsteered", 0.1) == {
        "max_state_rate": 12.0,
        "rate_joints": "unsteered",
        "capture_time": 0.0,
    }
    assert script.variant_params("held", 0.1) == {"max_state_rate": 12.0, "rate_joints": "held", "capture_time": 0.0}
    assert script.variant_params("capture", 0.1) == {
        "max_state_rate": 12.0,
        "rate_joints": "unsteered",
        "capture_time": 0.1,
    }
    assert script.variant_params("capture-held", 0.2) == {
        "max_state_rate": 12.0,
        "rate_joints": "held",
        "capture_time": 0.2,
    }
    assert script.variant_params("capture-wide", 0.1, 2.5) == {
        "max_state_rate": 12.0,
        "rate_joints": "held",
        "capture_time": 0.1,
        "capture_radius": 2.5,
    }
    assert script.variant_params("capture-wide", 0.1)["capture_radius"] == script.WIDE_RADIUS
    assert script.variant_params("capture-rate", 0.1, rate_weight=2.0) == {
        "max_state_rate": 12.0,
        "rate_joints": "held",
        "capture_time": 0.1,
        "capture_rate_weight": 2.0,
    }
    assert script.variant_params("capture-chain", 0.1, segments=3) == {
        "max_state_rate": 12.0,
        "rate_joints": "held",
        "capture_time": 0.1,
        "capture_rate_weight": script.RATE_WEIGHT,
        "capture_segments": 3,
    }
    with pytest.raises(ValueError, match="unknown variant"):
        script.variant_params("none", 0.1)


def test_summary_pairs_each_capture_run_with_the_others_and_leaves_missing_runs_out() -> None:
    seeds = [5, 6]
    # member 0: capture alone at 5, all three at 6; member 1: unsteered alone at 5, held alone at 6 (and its held
    # run at 5 missing: neither counted nor paired); uniform: none
    flags = {
        "0": {5: (True, False, False), 6: (True, True, True)},
        "1": {5: (False, True, None), 6: (False, False, True)},
        "uniform": {5: (False, False, False), 6: (False, False, False)},
    }
    runs = {}
    for label, by_seed in flags.items():
        for seed, values in by_seed.items():
            for which, flag in zip(("capture", "unsteered", "held"), values, strict=True):
                if flag is not None:
                    runs[f"{label}/{which}/{seed}"] = {"solved": flag}
    lines = script.summary_lines(5, runs, ["0", "1", "uniform"], ["unsteered", "held", "capture"], seeds)
    counts = next(line for line in lines if line.startswith("| members |"))
    cells = [c.strip() for c in counts.split("|")[2:-1]]
    assert [c.split(",")[0] for c in cells] == ["2 of 4", "2 of 3", "2 of 4"]
    rows = [line for line in lines if line.startswith("| members | capture |")]
    by_other = {r.split("|")[3].strip(): [c.strip() for c in r.split("|")[4:-1]] for r in rows}
    assert by_other["unsteered"] == ["1", "1", "1", "1", f"{sign_test(1, 1):.3f}"]
    assert by_other["held"] == ["1", "1", "1", "0", "1.000"]  # the missing pair (member 1, seed 5) left out
    uniform = [line for line in lines if line.startswith("| uniform arm | capture |")]
    assert [c.strip() for c in uniform[0].split("|")[4:-1]] == ["0", "0", "0", "2", "1.000"]


def test_the_rollout_recorder_counts_every_rollout_once_and_leaves_the_tree_as_it_was() -> None:
    """On a 3-link passive arm started near the upright (the capture tests' case) the recorder's ends add up to the
    planner's rollouts, its goal ends to the planner's capture goals, and the tree is the one grown without it."""
    from conftest import check_budget, near_upright_settings

    from ompl_taskspace.planner_registry import make_planner
    from ompl_taskspace.problems import make_problem
    from ompl_taskspace.setup import make_setup

    problem = make_problem("passive-arm", near_upright_settings())

    def solve(record: bool):
        setup = make_setup(problem)
        planner = make_planner("tsrrt_pfl", setup, {"seed": 2, "capture_time": 0.1, "max_extension_steps": 40})
        setup.setPlanner(planner)
        if record:
            with script._Rollouts() as rollouts:
                setup.solve(check_budget(400))
            return planner, rollouts
        setup.solve(check_budget(400))
        return planner, None

    planner, rollouts = solve(True)
    plain, _ = solve(False)
    stats = planner.progress()
    assert stats["capture rollouts"] >= 1, "no rollout: the case does not test the count"
    assert sum(rollouts.ends.values()) == stats["capture rollouts"]
    assert rollouts.ends["goal"] == stats["capture goals"] == 1
    assert stats["capture rollouts"] <= rollouts.commands <= stats["capture steps"]
    np.testing.assert_array_equal(planner.X.view, plain.X.view)
    run = {"rollout ends": rollouts.ends, "rollout saturated": rollouts.saturated, "rollout commands": 4}
    assert script.rollout_ends(run).startswith("goal 1")
    assert script.rollout_ends({}) == "-"
