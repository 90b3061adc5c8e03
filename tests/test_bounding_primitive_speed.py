"""The pieces of the faster primitive simulation, and the speed benchmark's script on a tiny run.

The speed itself is measured by ``benchmarks/bounding_primitive_speed.py``, never here; these
tests check what the speed-ups must keep: the solve helper gives ``np.linalg.solve``'s answer
(and its error on a singular system), the vectorised terrain queries the scalar ones' numbers,
the terrain checker's cached placement views follow the robot, the simulator's step counter
counts, and the script writes its report from what it measured.
"""

from __future__ import annotations

import json
import math
import os
import subprocess
import sys

import numpy as np
import pytest
from conftest import benchmark_script

from ompl_taskspace.locomotion.bounding.contact_dynamics import solve
from ompl_taskspace.problems import make_problem


@pytest.mark.parametrize("n", [2, 4, 9, 12])
def test_solve_is_numpys_solve(n: int) -> None:
    rng = np.random.default_rng(n)
    for _ in range(20):
        a = rng.normal(size=(n, n)) + n * np.eye(n)
        b1, b2 = rng.normal(size=n), rng.normal(size=(n, 2))
        assert np.array_equal(solve(a, b1), np.linalg.solve(a, b1))
        assert np.array_equal(solve(a, b2), np.linalg.solve(a, b2))


def test_solve_refuses_a_singular_system() -> None:
    a = np.array([[1.0, 2.0], [2.0, 4.0]])
    with pytest.raises(np.linalg.LinAlgError):
        solve(a, np.ones(2))


def test_checker_views_follow_the_robot() -> None:
    problem = make_problem("bounding", {"terrain": "steps"})
    checker = problem.dynamics.checker
    rng = np.random.default_rng(3)
    lo, hi = problem.dynamics.q_low, problem.dynamics.q_high
    start = problem.start[:7]
    for _ in range(30):
        q = start + rng.uniform(-1.0, 1.0, 7) * np.array([0.6, 0.12, 0.6, 1.0, 1.0, 1.0, 1.0])
        q = np.clip(q, lo, hi)
        free = checker.is_free(q)
        oMg = checker.geometry_data.oMg
        fresh = np.array([oMg[i].translation for i in checker.checked])
        assert np.array_equal(np.array(checker._translations), fresh)
        assert free == checker.is_free_reference(q)


@pytest.mark.parametrize("name", ["flat", "steps", "gaps", "slope", "rough"])
def test_vectorised_terrain_queries_are_the_scalar_ones(name: str) -> None:
    """Terrain.heights and max_heights give height's and max_height's numbers, bit for bit, on
    random points, on every vertex (the faces' two heights) and beside it, and beyond both ends."""
    problem = make_problem("bounding", {"terrain": name})
    ft = problem.dynamics.simulator.foot_targets
    terrain = ft.terrain
    rng = np.random.default_rng(5)
    xs = np.array(terrain.vertices[:, 0])
    x = np.concatenate(
        [rng.uniform(xs[0] - 0.5, xs[-1] + 0.5, 2000), xs, np.nextafter(xs, -1e9), np.nextafter(xs, 1e9)]
    )
    assert terrain.heights(x).tobytes() == np.array([terrain.height(float(p)) for p in x]).tobytes()
    assert terrain.heights(x[:6].reshape(2, 3)).shape == (2, 3)
    width = rng.uniform(0.0, 0.3, x.size)
    expected = [terrain.max_height(float(a), float(a + w)) for a, w in zip(x, width, strict=True)]
    assert terrain.max_heights(x, x + width).tolist() == expected
    # a foothold's excess, many at once (FootTargets._excesses) and one at a time (_excess)
    for lo, hi in ((-0.04, 0.2), (-0.2, 0.04), (0.0, 0.01)):
        feet = [*rng.uniform(xs[0], xs[-1], 100).tolist(), *xs.tolist(), *(xs - lo).tolist()]
        assert ft._excesses(feet, lo, hi) == [ft._excess(c, lo, hi) for c in feet]
    assert ft._excesses([], -0.04, 0.2) == []


def test_the_mass_matrix_comes_symmetric() -> None:
    """The task-space controller takes crba's M as the full matrix: Pinocchio's binding fills its
    lower triangle from the upper one (were it not, the controller's system would change)."""
    import pinocchio as pin

    problem = make_problem("bounding", {})
    model = problem.robot.model
    data = model.createData()
    rng = np.random.default_rng(7)
    for _ in range(50):
        q = problem.start[:7] + rng.uniform(-1.0, 1.0, 7)
        M = pin.crba(model, data, q)
        assert np.array_equal(M, M.T)


def test_step_counter_and_bound_primitive() -> None:
    problem = make_problem("bounding", {})
    dyn = problem.dynamics
    res = dyn.simulate(problem.start, np.array([0.6, 0.3, 0.2]), record=True)
    # every recorded sample after the first is one integration step or one touchdown
    touchdowns = sum(1 for _, kind, _ in res.events if kind == "touchdown")
    assert dyn.simulator.integration_steps >= len(res.times) - 1 - touchdowns
    assert dyn.simulator.integration_steps > 0


def test_median_interval_covers_the_median() -> None:
    speed = benchmark_script("bounding_primitive_speed")
    rng = np.random.default_rng(0)
    for n in (1, 5, 40, 301):
        xs = list(rng.exponential(size=n))
        lo, hi = speed.median_interval(xs)
        assert min(xs) <= lo <= float(np.median(xs)) <= hi <= max(xs)
    assert all(math.isnan(v) for v in speed.median_interval([]))


def test_speed_script_writes_its_report(tmp_path) -> None:
    speed = benchmark_script("bounding_primitive_speed")
    assert speed.main(["--primitives", "3", "--warmup", "0", "--terrains", "flat", "--out", str(tmp_path)]) == 0
    data = json.loads((tmp_path / "speed.json").read_text())
    (r,) = data["terrains"]
    assert r["terrain"] == "flat" and r["primitives"] == 3 and len(r["ms"]) == 3
    assert sum(r["outcomes"].values()) == 3 and r["steps_per_primitive"] > 0
    assert r["ms_median_ci95"][0] <= r["ms_median"] <= r["ms_median_ci95"][1]
    assert len(r["cpu_ms"]) == 3 and all(c >= 0 for c in r["cpu_ms"])
    assert r["cpu_ms_median_ci95"][0] <= r["cpu_ms_median"] <= r["cpu_ms_median_ci95"][1]
    assert data["meta"]["machine"]["hash_seed"]
    text = (tmp_path / "SPEED.md").read_text()
    assert "| flat | 3 |" in text and data["meta"]["machine"]["cpu"] in text
    # the same run beside itself as a baseline: a speed-up of 1 with the same outcomes
    assert (
        speed.main(
            [
                "--primitives",
                "3",
                "--warmup",
                "0",
                "--terrains",
                "flat",
                "--out",
                str(tmp_path / "b"),
                "--baseline",
                str(tmp_path / "speed.json"),
            ]
        )
        == 0
    )
    # the same primitives ended the same, bit for bit: same outcomes, same results
    assert "| yes | yes |" in (tmp_path / "b" / "SPEED.md").read_text()
    # two baselines, one section each; a run whose results differ (here, one end state changed) says no
    other = json.loads((tmp_path / "speed.json").read_text())
    other["terrains"][0]["results_sha256"] = "0" * 64
    (tmp_path / "other.json").write_text(json.dumps(other))
    args = ["--primitives", "3", "--warmup", "0", "--terrains", "flat", "--out", str(tmp_path / "c")]
    both = [*args, "--baseline", str(tmp_path / "speed.json"), "--baseline", str(tmp_path / "other.json")]
    assert speed.main(both) == 0
    text = (tmp_path / "c" / "SPEED.md").read_text()
    assert text.count("## Beside the baseline run") == 2
    rows = [line for line in text.splitlines() if line.startswith("| flat |") and "[" in line.split("|")[2]]
    assert [row.endswith("| yes | yes |") for row in rows] == [True, False] and rows[1].endswith("| yes | no |")


def test_speed_script_refuses_bad_input(tmp_path, capsys) -> None:
    speed = benchmark_script("bounding_primitive_speed")
    assert speed.main(["--terrains", "moon", "--out", str(tmp_path)]) == 2
    assert "flat" in capsys.readouterr().err
    (tmp_path / "x.json").write_text("{}")
    assert speed.main(["--baseline", str(tmp_path / "x.json"), "--out", str(tmp_path)]) == 2
    assert "x.json" in capsys.readouterr().err


def test_settle_times_the_hop_and_settle_primitive(tmp_path) -> None:
    """--settle times the primitive the runs before issue 35 timed; the default, chaining bounds."""
    speed = benchmark_script("bounding_primitive_speed")
    for flag, name in (([], "chaining"), (["--settle"], "hop-and-settle")):
        out = tmp_path / name
        args = ["--primitives", "2", "--warmup", "0", "--terrains", "flat", "--out", str(out), *flag]
        assert speed.main(args) == 0
        assert json.loads((out / "speed.json").read_text())["meta"]["settle"] is bool(flag)
        assert f"; {name} bounds)" in (out / "SPEED.md").read_text()


def test_speed_script_compares_with_a_baseline_without_cpu_times(tmp_path) -> None:
    """A baseline from before the CPU-time and results columns: the elapsed-time comparison and the
    outcomes, the CPU and results columns n/a."""
    speed = benchmark_script("bounding_primitive_speed")
    args = ["--primitives", "2", "--warmup", "0", "--terrains", "flat"]
    assert speed.main([*args, "--out", str(tmp_path / "a")]) == 0
    old = json.loads((tmp_path / "a" / "speed.json").read_text())
    for r in old["terrains"]:
        for key in ("cpu_ms", "cpu_ms_median", "cpu_ms_median_ci95", "cpu_ms_mean", "results_sha256"):
            del r[key]
    (tmp_path / "old.json").write_text(json.dumps(old))
    assert speed.main([*args, "--out", str(tmp_path / "b"), "--baseline", str(tmp_path / "old.json")]) == 0
    row = next(
        line for line in (tmp_path / "b" / "SPEED.md").read_text().splitlines()[::-1] if line.startswith("| flat")
    )
    assert row.endswith("| n/a | n/a | yes | n/a |")


def test_repeats_keep_the_fastest_run_of_the_same_work(tmp_path) -> None:
    """--repeats k: the same primitives, steps and outcomes as one run each; k < 1 is refused."""
    speed = benchmark_script("bounding_primitive_speed")
    args = ["--primitives", "2", "--warmup", "0", "--terrains", "flat"]
    assert speed.main([*args, "--out", str(tmp_path / "one")]) == 0
    assert speed.main([*args, "--repeats", "2", "--out", str(tmp_path / "two")]) == 0
    one, two = (json.loads((tmp_path / d / "speed.json").read_text()) for d in ("one", "two"))
    assert two["meta"]["repeats"] == 2 and one["meta"]["repeats"] == 1
    (r1,), (r2,) = one["terrains"], two["terrains"]
    assert r1["steps_per_primitive"] == r2["steps_per_primitive"] and r1["outcomes"] == r2["outcomes"]
    assert r1["results_sha256"] == r2["results_sha256"]
    assert "the fastest of 2 runs of each" in (tmp_path / "two" / "SPEED.md").read_text()
    assert speed.main([*args, "--repeats", "0", "--out", str(tmp_path / "zero")]) == 2


_WALK = """
import hashlib
import numpy as np
from ompl_taskspace.problems import make_problem
p = make_problem("bounding", {"terrain": "gaps", "settle": "false"})
dyn = p.dynamics
rng = np.random.default_rng(123)
x = p.start.copy()
for i in range(13):
    res = dyn.simulate(x, rng.uniform(dyn.control_low, dyn.control_high))
    print(res.status, hashlib.sha1(res.x.tobytes()).hexdigest())
    x = res.x if (res.ok and rng.random() < 0.8) else p.start.copy()
"""


def test_primitives_do_not_depend_on_the_string_hash_seed() -> None:
    """The same walk of primitives, bit for bit, under two string hash seeds: sets of leg names
    iterate in hash order (with CPython 3.11, seeds 0 and 4 gave this walk on the gaps a different
    13th primitive while the lifting legs followed the order of the set of pushing legs); the speed
    benchmark's baseline comparisons rely on it."""
    results = []
    for seed in ("0", "4"):
        env = {**os.environ, "PYTHONHASHSEED": seed}
        run = subprocess.run([sys.executable, "-c", _WALK], env=env, capture_output=True, text=True, check=True)
        results.append(run.stdout.splitlines())
    assert len(results[0]) == 13 and results[0] == results[1]
