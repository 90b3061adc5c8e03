"""The report of ``benchmarks/pfl_family_energy.py`` (no planning: given run outcomes) and its variants.

The paired comparison against the ``energy`` variant is checked against outcomes built here, so a swapped
column or a lost pair fails; the variants are the parameters the script says they are.
"""

from __future__ import annotations

import pytest
from conftest import benchmark_script

script = benchmark_script("pfl_family_energy")
sign_test = benchmark_script("pfl_family_passive_rate").sign_test


def test_variants_are_the_rate_bound_on_the_base_or_not_and_the_energy_bound() -> None:
    assert script.variant_params("unsteered", 0.3) == {"max_state_rate": 12.0, "rate_joints": "unsteered"}
    assert script.variant_params("held", 0.3) == {"max_state_rate": 12.0, "rate_joints": "held"}
    assert script.variant_params("energy", 0.3) == {"max_state_rate": 12.0, "rate_joints": "held", "energy_margin": 0.3}
    with pytest.raises(ValueError, match="unknown variant"):
        script.variant_params("none", 0.3)


def test_summary_pairs_each_run_with_the_energy_variant_once() -> None:
    seeds = [5, 6]
    # member 0: energy alone at 5, all three at 6; member 1: unsteered alone at 5, held alone at 6; uniform: none
    outcomes = {
        "0": {5: (True, False, False), 6: (True, True, True)},
        "1": {5: (False, True, False), 6: (False, False, True)},
        "uniform": {5: (False, False, False), 6: (False, False, False)},
    }
    runs = {}
    for label, by_seed in outcomes.items():
        for seed, flags in by_seed.items():
            for which, flag in zip(("energy", "unsteered", "held"), flags, strict=True):
                runs[f"{label}/{which}/{seed}"] = {"solved": flag}
    lines = script.summary_lines(5, runs, ["0", "1", "uniform"], ["unsteered", "held", "energy"], seeds)
    counts = next(line for line in lines if line.startswith("| members |"))
    cells = [c.strip() for c in counts.split("|")[2:-1]]
    assert [c.split(",")[0] for c in cells] == ["2 of 4", "2 of 4", "2 of 4"]
    rows = [line for line in lines if line.startswith("| members | ")][1:]
    by_other = {r.split("|")[2].strip(): [c.strip() for c in r.split("|")[3:-1]] for r in rows}
    assert by_other["unsteered"] == ["1", "1", "1", "1", f"{sign_test(1, 1):.3f}"]
    assert by_other["held"] == ["1", "1", "1", "1", "1.000"]
    uniform = [line for line in lines if line.startswith("| uniform arm | ")][1:]
    assert [c.strip() for c in uniform[0].split("|")[3:-1]] == ["0", "0", "0", "2", "1.000"]
