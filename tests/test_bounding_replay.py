"""The bounding replay: a plan's primitives re-simulated with their contact phases, written for Rerun.

``ompl-taskspace plan bounding --rrd`` writes it (the problem's ``replay_scene``); the generic
replay of the same problem draws no goal it cannot place and names the goal in its info document.
"""

from __future__ import annotations

import warnings
from pathlib import Path

import numpy as np
import pytest

from ompl_taskspace.cli import main as cli_main
from ompl_taskspace.core.problem import Problem
from ompl_taskspace.locomotion.bounding.plan_record import motion_duration, record_plan
from ompl_taskspace.plan import plan
from ompl_taskspace.problems import make_problem
from ompl_taskspace.replay import write_problem_replay, write_rrd
from ompl_taskspace.replay.bounding import main as replay_main
from ompl_taskspace.trajectory import Trajectory

pytest.importorskip("rerun")
from rrd_contents import read_rrd  # noqa: E402

#: a bound from the standing start (push speed, launch angle, front touchdown angle)
GOOD_LAUNCH = np.array([0.9, 0.6, 0.1])


@pytest.fixture(scope="module")
def problem() -> Problem:
    return make_problem("bounding", {"terrain": "flat"})


@pytest.fixture(scope="module")
def two_bounds(problem: Problem) -> Trajectory:
    """The standing start, one good bound, then the first valid random bound from there."""
    dyn = problem.dynamics
    x1 = dyn.propagate(problem.start, GOOD_LAUNCH, 1.0)
    assert np.all(np.isfinite(x1))
    rng = np.random.default_rng(3)
    for _ in range(50):
        u2 = rng.uniform(dyn.control_low, dyn.control_high)
        x2 = dyn.propagate(x1, u2, 1.0)
        if np.all(np.isfinite(x2)):
            break
    else:
        raise AssertionError("no valid second bound in 50 random primitives")
    states = np.array([problem.start, x1, x2])
    return Trajectory(
        states, np.array([GOOD_LAUNCH, u2]), np.ones(2), 1.0, problem.task_space.project_batch(states),
        list(problem.layout.names),
    )  # fmt: skip


def test_record_plan_re_simulates_each_edge_and_refuses_one_that_does_not_end_where_stored(
    problem: Problem, two_bounds: Trajectory
) -> None:
    results = record_plan(problem, list(two_bounds.states), list(two_bounds.controls))
    assert len(results) == 2
    for k, res in enumerate(results):
        assert res.ok and np.array_equal(res.x, two_bounds.states[k + 1])
        assert "flight" in res.modes and res.states[0].tolist() == two_bounds.states[k].tolist()
    moved = two_bounds.states.copy()
    moved[2, 0] += 1e-9
    with pytest.raises(ValueError, match="edge 1 does not re-propagate"):
        record_plan(problem, list(moved), list(two_bounds.controls))


def test_a_plans_duration_is_its_primitives_simulated_time(problem: Problem, two_bounds: Trajectory) -> None:
    """One propagation step is one primitive: the motion lasts what the primitives simulate, not 1 s each."""
    recorded = record_plan(problem, list(two_bounds.states), list(two_bounds.controls))
    seconds = motion_duration(problem, two_bounds.states, two_bounds.controls)
    assert seconds == pytest.approx(sum(r.times[-1] - r.times[0] for r in recorded), abs=1e-9)
    assert seconds == sum(r.duration for r in recorded) and 0 < seconds < two_bounds.duration
    assert problem.motion_duration is motion_duration


def test_plan_reports_the_motions_seconds_on_the_bounding_problem() -> None:
    problem = make_problem("bounding", {"terrain": "flat", "goal_x": 0.3})  # two or three bounds ahead
    result = plan(problem, planner="bounding_rrt", time=60.0, seed=1)
    assert result.solved and result.trajectory is not None
    assert result.path_duration == motion_duration(problem, result.trajectory.states, result.trajectory.controls)
    assert result.path_duration < result.trajectory.duration == result.path_controls
    assert f"lasting {result.path_duration:.3f} s" in result.summary()


def test_the_problems_replay_has_the_terrain_and_the_contact_phases(
    problem: Problem, two_bounds: Trajectory, tmp_path: Path
) -> None:
    assert problem.replay_scene == "bounding"
    file = write_problem_replay(tmp_path / "sub" / "bound.rrd", problem, two_bounds)
    assert file.is_absolute() and file.is_file()
    c = read_rrd(file)
    for entity in ("world/terrain", "world/goal", "world/robot/body", "world/robot/feet", "mode", "info"):
        assert entity in c.entities, entity
    assert c.under("contact")
    assert "2 primitives" in c.static["info"]["TextDocument:text"][0]


def test_the_generic_replay_names_a_goal_it_cannot_draw(
    problem: Problem, two_bounds: Trajectory, tmp_path: Path
) -> None:
    # the goal is a region of the body's x alone, not of the problem's task space (x, z, pitch)
    assert problem.goal.task_space is not problem.task_space
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # Rerun warns (and logs nothing) on a batch of the wrong shape
        file = write_rrd(tmp_path / "generic.rrd", problem, two_bounds, dense=False)
    c = read_rrd(file)
    assert not any(e.endswith("goal") for e in c.entities)
    assert "goal: within 0.5 of [1.7] in the task space BodyXTaskSpace" in c.static["info"]["TextDocument:text"][0]


def test_plan_rrd_writes_the_bounding_replay(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    out = tmp_path / "plan.rrd"
    args = ["plan", "bounding", "--planner", "bounding_rrt", "--time", "3", "--seed", "1", "--rrd", str(out)]
    assert cli_main(args) == 0  # exact or approximate, a path is replayed
    assert f"wrote {out}" in capsys.readouterr().out
    assert {"mode", "world/terrain"} <= read_rrd(out).entities


@pytest.mark.parametrize(
    ("argv", "message"),
    [
        (["--terrain", "moon"], "argument --terrain: invalid choice: 'moon'"),  # argparse lists the choices
        (["--time", "0"], "argument --time: expected a positive time limit [s], got 0"),
        (["--seed", "-2"], "argument --seed: expected a non-negative integer, got -2"),
    ],
)
def test_replay_script_refuses_bad_input_in_one_line(
    argv: list[str], message: str, capsys: pytest.CaptureFixture[str]
) -> None:
    with pytest.raises(SystemExit) as stop:
        replay_main(argv)
    assert stop.value.code == 2
    err = capsys.readouterr().err
    assert f"python -m ompl_taskspace.replay.bounding: error: {message}" in err and "Traceback" not in err


@pytest.mark.parametrize(("flag", "settle"), [([], False), (["--settle"], True)])
def test_replay_script_plans_chaining_bounds_unless_settle_is_asked(
    flag: list[str], settle: bool, monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    import ompl_taskspace.replay.bounding as replay

    seen = {}

    def fake(terrain, seed, time_limit, out, options=None, settle=False):
        seen["settle"] = settle
        return Path(out), True, 3

    monkeypatch.setattr(replay, "plan_and_write", fake)
    assert replay_main(["--terrain", "flat", "--out", "x.rrd", *flag]) == 0
    assert seen["settle"] is settle and "wrote x.rrd" in capsys.readouterr().out


def test_every_execution_method_has_its_own_colour_in_the_replay() -> None:
    from ompl_taskspace.locomotion.bounding.execution import METHODS
    from ompl_taskspace.replay.bounding_execution import METHOD_COLORS

    assert set(METHODS) <= set(METHOD_COLORS)
    colours = [METHOD_COLORS[m] for m in METHODS]
    assert len(set(colours)) == len(colours)
