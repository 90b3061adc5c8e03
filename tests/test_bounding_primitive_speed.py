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
from pathlib import Path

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
    # each primitive's outcome, duration and (valid ones) end velocities, compared statistically too
    assert len(r["statuses"]) == len(r["durations"]) == 3 and len(r["end_velocities"]) == r["statuses"].count("ok")
    assert r["control_every"] == 1 and r["control_steps_per_primitive"] == r["steps_per_primitive"]
    assert "### Outcomes beside" in (tmp_path / "b" / "SPEED.md").read_text()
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
        line
        for line in (tmp_path / "b" / "SPEED.md").read_text().split("### Outcomes")[0].splitlines()[::-1]
        if line.startswith("| flat")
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


# ---------------------------------------------------------------- the control period (BoundOptions.control_every)


class _Calls:
    """A task-space controller that records each call's ``hold`` and the torques it returned."""

    def __init__(self, controller) -> None:
        self._controller = controller
        self.calls: list[tuple[bool, np.ndarray]] = []

    def torques(self, q, v, *args, hold: bool = False, **kwargs):
        tau, lengths = self._controller.torques(q, v, *args, hold=hold, **kwargs)
        self.calls.append((hold, np.array(tau)))
        return tau, lengths


@pytest.mark.parametrize(("settle", "every"), [("false", 3), ("true", 2), ("false", 1)])
def test_the_controller_runs_every_control_period_and_after_each_contact_event(settle: str, every: int) -> None:
    """With ``control_every = k`` the torques are held for k steps, or fewer when a contact event (a
    touchdown or a liftoff at the end of a step) comes first; the primitive still ends where its own
    re-simulation does (same start, same parameters, same bits)."""
    problem = make_problem("bounding", {"settle": settle, "control_every": str(every)})
    dyn = problem.dynamics
    assert dyn.options.control_every == every
    calls = _Calls(dyn.controller)
    sim = dyn.simulator_for(calls)  # type: ignore[arg-type]
    u = np.array([0.7, 0.4, 0.1])
    res = sim.run(problem.start, u, record=True)
    assert res.ok, res.status
    steps = len(res.times) - 1
    assert len(calls.calls) == steps  # one call per step (the execution's torque recorder relies on it)
    controls = [j for j, (hold, _) in enumerate(calls.calls) if not hold]
    assert sim.control_steps == len(controls)
    events = {round(t, 12) for t, _, _ in res.events}
    assert controls[0] == 0 and len(events) >= 2
    for a, b in zip(controls, [*controls[1:], steps], strict=True):
        assert 1 <= b - a <= every
        if b - a < every and b < steps:  # cut short: an event ended the step before
            assert round(res.times[b], 12) in events
        assert all(np.array_equal(calls.calls[j][1], calls.calls[a][1]) for j in range(a, b))
    assert (len(controls) < steps) == (every > 1)
    again = dyn.simulate(problem.start, u)
    assert again.status == res.status and np.array_equal(again.x, res.x) and again.duration == res.duration


@pytest.mark.parametrize("bad", [0, -1, 1.5, True, "2"])
def test_control_every_is_validated(bad) -> None:
    from ompl_taskspace.core.exceptions import InvalidValueError
    from ompl_taskspace.locomotion.bounding.bound_options import BoundOptions

    with pytest.raises(InvalidValueError, match="control_every"):
        BoundOptions(control_every=bad)


def test_outcome_statistics_tell_changed_outcomes_from_unchanged() -> None:
    speed = benchmark_script("bounding_primitive_speed")
    rng = np.random.default_rng(2)
    same = ["ok"] * 150 + ["slip"] * 40 + ["collision"] * 10 + ["timeout"] * 2
    stat, dof, p = speed.outcome_test(same, list(same))
    assert stat == 0.0 and dof == 3 and p == pytest.approx(1.0)  # (timeout, 2 + 2 < 5: a pooled column of one)
    other = ["ok"] * 80 + ["slip"] * 110 + ["collision"] * 10 + ["timeout"] * 2
    assert speed.outcome_test(same, other)[2] < 1e-6
    assert speed.outcome_test(["ok"] * 5, ["ok"] * 7) == (0.0, 0, 1.0)
    a, b = rng.normal(0.0, 1.0, 300).tolist(), rng.normal(0.0, 1.0, 300).tolist()
    assert speed.distribution_test(a, b)[2] > 0.01
    assert speed.distribution_test(a, (np.array(b) + 1.0).tolist())[2] < 1e-6
    assert all(math.isnan(x) for x in speed.distribution_test([], b))


def test_speed_report_compares_outcome_statistics_with_a_baseline() -> None:
    """Per terrain and pooled: the outcome counts' chi-square test and the valid primitives' durations and end
    velocities beside the baseline's; a baseline without the per-primitive records gets no such section."""
    speed = benchmark_script("bounding_primitive_speed")

    def run(name: str, statuses: list[str], shift: float) -> dict:
        ok = statuses.count("ok")
        vel = [[0.3 + shift + 0.01 * k, -0.05, 0.1] for k in range(ok)]
        durations = [0.3 + 0.001 * k for k in range(len(statuses))]
        return {"terrain": name, "statuses": statuses, "durations": durations, "end_velocities": vel}

    mix = ["ok"] * 40 + ["slip"] * 15 + ["collision"] * 5
    base = {"terrains": [run("flat", mix, 0.0), run("gaps", mix, 0.0)]}
    same = speed._outcome_section([run("flat", mix, 0.0), run("gaps", mix, 0.0)], "b.json", base)
    rows = [line for line in same if line.startswith("| ")][1:]
    assert [row.split(" | ")[0] for row in rows] == ["| flat", "| gaps", "| pooled"]
    assert all(row.count(", 1.00") == 5 for row in rows)  # the same samples: every p-value 1
    assert "| pooled | ok 80, slip 30, collision 10 |" in rows[2]
    worse = ["ok"] * 20 + ["slip"] * 35 + ["collision"] * 5
    moved = speed._outcome_section([run("flat", worse, 0.5), run("gaps", mix, 0.0)], "b.json", base)
    flat = next(line for line in moved if line.startswith("| flat"))
    assert ", 1.00" not in flat.split(" | ")[3] and ", 0.00 | " in flat  # the counts and the end x' differ
    old = {"terrains": [{k: v for k, v in r.items() if k != "statuses"} for r in base["terrains"]]}
    assert speed._outcome_section([run("flat", mix, 0.0)], "old.json", old) == []


def test_a_step_from_a_given_forward_result_is_the_step() -> None:
    """ContactDynamics.step with its forward result given (the touchdown search's part steps) gives the
    step's numbers bit for bit, in flight, in single and in double stance, for any step length."""
    problem = make_problem("bounding", {})
    cd = problem.dynamics.contact
    rng = np.random.default_rng(11)
    q0, v0 = problem.start[:7], problem.start[7:]
    contacts = cd.contacts_of(q0, v0)
    assert len(contacts) == 2
    for k in range(30):
        q = q0 + rng.normal(scale=1e-3, size=7)
        v = v0 + rng.normal(scale=0.2, size=7)
        tau = rng.uniform(-3.0, 3.0, 4)
        subset = (contacts, contacts[:1], contacts[1:], ())[k % 4]
        h = float(rng.uniform(0.0, 0.004))
        fw = cd.forward(q, v, tau, subset)
        q1, v1, fw1 = cd.step(q, v, tau, subset, h)
        q2, v2, fw2 = cd.step(q, v, tau, subset, h, fw)
        assert q1.tobytes() == q2.tobytes() and v1.tobytes() == v2.tobytes()
        assert fw1.a.tobytes() == fw2.a.tobytes() and fw1.contacts == fw2.contacts


def test_the_touchdown_search_takes_the_steps_forward_result(monkeypatch) -> None:
    """touchdown_time given the full step's forward result finds the touchdown it finds alone, bit for bit
    (checked at every touchdown of a few primitives, at the simulator's own calls)."""
    import ompl_taskspace.locomotion.bounding.bound_simulation as bs

    original = bs.touchdown_time
    calls = []

    def both(cd, h, q, v, tau, before, leg, g_lo, g_hi, forward=None):
        alone = original(cd, h, q, v, tau, before, leg, g_lo, g_hi)
        given = original(cd, h, q, v, tau, before, leg, g_lo, g_hi, forward)
        assert forward is not None
        assert alone[0].tobytes() == given[0].tobytes() and alone[1].tobytes() == given[1].tobytes()
        assert alone[2] == given[2]
        calls.append(leg)
        return given

    monkeypatch.setattr(bs, "touchdown_time", both)
    problem = make_problem("bounding", {})
    dyn = problem.dynamics
    rng = np.random.default_rng(4)
    for _ in range(3):
        dyn.simulate(problem.start, rng.uniform(dyn.control_low, dyn.control_high))
    assert calls


def test_speed_script_side_by_side(tmp_path) -> None:
    """--against times the same primitives with another checkout's package in a worker process, in turn:
    beside this checkout itself, the same results, bit for bit; what is neither a checkout nor a revision
    is refused."""
    repo = Path(__file__).resolve().parents[1]
    speed = benchmark_script("bounding_primitive_speed")
    args = ["--primitives", "3", "--warmup", "1", "--terrains", "flat", "--out", str(tmp_path)]
    assert speed.main([*args, "--against", str(repo)]) == 0
    (r,) = json.loads((tmp_path / "speed.json").read_text())["terrains"]
    a = r["against"]
    assert len(a["cpu_ms"]) == len(r["cpu_ms"]) == 3 and a["results_sha256"] == r["results_sha256"]
    assert a["outcomes"] == r["outcomes"]
    text = (tmp_path / "SPEED.md").read_text()
    assert "## Side by side with `--against" in text
    row = next(line for line in text.splitlines() if line.startswith("| flat |") and line.endswith("| yes |"))
    assert row.count("|") == 8
    assert speed.main([*args, "--against", str(tmp_path)]) == 2  # neither a checkout nor a revision
    assert speed.main([*args, "--against", "no-such-revision"]) == 2


@pytest.mark.parametrize("name", ["flat", "steps", "rough"])
def test_closest_keeps_its_answers(name: str) -> None:
    """Terrain.closest answers a repeated query from its memo with the computed answer, on random
    points asked in a random order with repeats, and the memo stays small."""
    from ompl_taskspace.locomotion.bounding.terrain import CLOSEST_MEMO

    terrain = make_problem("bounding", {"terrain": name}).dynamics.terrain
    rng = np.random.default_rng(8)
    xs = terrain.vertices[:, 0]
    points = [
        (float(x), float(z))
        for x, z in zip(rng.uniform(xs[0] - 0.3, xs[-1] + 0.3, 60), rng.uniform(-0.1, 0.2, 60), strict=True)
    ]
    points += [(float(x), 0.0) for x in xs] + [(0.0, 0.05)]
    for k in rng.integers(0, len(points), 400):
        px, pz = points[k]
        assert terrain.closest(px, pz) == terrain._closest(px, pz, 0.1)
        assert len(terrain._closest_memo) <= CLOSEST_MEMO


@pytest.mark.parametrize("name", ["slope", "rough"])
def test_the_checkers_faces_and_extents_keep_its_answers(name: str) -> None:
    """TerrainChecker's broad phase (each shape's exact extents against the pieces' upper faces) passes
    over only pairs coal finds apart: the same answers as Pinocchio's computeCollisions over every pair,
    on configurations near the terrain (about a fifth of them touching it), on ramps and boards."""
    problem = make_problem("bounding", {"terrain": name})
    dyn = problem.dynamics
    checker, terrain = dyn.checker, dyn.terrain
    rng = np.random.default_rng(12)
    xs = terrain.vertices[:, 0]
    touching = 0
    for _ in range(300):
        q = problem.start[:7].copy()
        q[0] = rng.uniform(xs[0] - 0.2, xs[-1] + 0.2)
        q[1] = terrain.height(float(q[0])) + rng.uniform(0.05, 0.3)
        q[2:] += rng.uniform(-1.5, 1.5, 5)
        q = np.clip(q, dyn.q_low, dyn.q_high)
        free = checker.is_free(q)
        touching += not free
        assert free == checker.is_free_reference(q)
    assert 20 < touching < 150
