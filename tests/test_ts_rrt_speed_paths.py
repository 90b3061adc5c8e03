"""TSRRT's shortcuts of its per-command overhead compute what the general code computes, bit for bit.

* the small dense solves (``_eigvalsh``, ``_solve``: LAPACK's gufuncs without numpy.linalg's checks) give
  numpy.linalg's numbers on well-posed systems and numpy.linalg's own outcome (its LinAlgError, its NaNs) on a
  singular or non-finite one;
* a command of the planner's own kinematic controller, returned as it is, equals what ``as_command`` makes of it
  (the same control values and duration), and a custom controller's result still goes through ``as_command``
  (clipped, refused when malformed);
* the task-space memo answers an equal state with the value computed for it.
"""

from __future__ import annotations

import numpy as np
import pytest
from conftest import check_budget

import ompl_taskspace.planners.ts_rrt as ts
from ompl_taskspace.controllers.base import Command, as_command
from ompl_taskspace.core.exceptions import ControllerError
from ompl_taskspace.planner_registry import make_planner
from ompl_taskspace.problems import make_problem
from ompl_taskspace.setup import make_setup


def test_small_solves_equal_numpy_linalg_bit_for_bit() -> None:
    rng = np.random.default_rng(33)
    for p in (1, 2, 3, 6):
        for _ in range(200):
            J = rng.normal(size=(p, 9)) * rng.lognormal(0.0, 2.0)
            A = J @ J.T + rng.uniform(0.0, 1e-3) * np.eye(p)
            b = rng.normal(size=p)
            assert np.array_equal(ts._eigvalsh(A), np.linalg.eigvalsh(A))
            assert np.array_equal(ts._solve(A, b), np.linalg.solve(A, b))
            window = J[:, 3:]  # a column window: a strided view, as the planner's window commands pass
            assert np.array_equal(ts._eigvalsh(window @ window.T), np.linalg.eigvalsh(window @ window.T))


@pytest.mark.filterwarnings("ignore:invalid value encountered:RuntimeWarning")
def test_small_solves_fail_as_numpy_linalg_does() -> None:
    singular = np.array([[1.0, 2.0], [2.0, 4.0]])
    with pytest.raises(np.linalg.LinAlgError):
        np.linalg.solve(singular, np.ones(2))
    with pytest.raises(np.linalg.LinAlgError):
        ts._solve(singular, np.ones(2))
    nan = np.array([[np.nan, 0.0], [0.0, 1.0]])
    for ours, theirs in ((ts._eigvalsh, np.linalg.eigvalsh), (lambda a: ts._solve(a, np.ones(2)), None)):
        reference = theirs if theirs is not None else (lambda a: np.linalg.solve(a, np.ones(2)))
        try:
            expected = reference(nan)
        except np.linalg.LinAlgError:
            with pytest.raises(np.linalg.LinAlgError):
                ours(nan)
        else:
            assert np.array_equal(ours(nan), expected, equal_nan=True)
    eye = ts._eye(3)
    assert np.array_equal(eye, np.eye(3)) and not eye.flags.writeable and ts._eye(3) is eye


@pytest.fixture(scope="module")
def corridor10():
    return make_setup(make_problem("corridor", {"n_links": "10"}))


def test_the_own_controller_s_commands_are_what_as_command_makes_of_them(corridor10) -> None:
    planner = make_planner("tsrrt", corridor10, {"seed": "3"})
    corridor10.setPlanner(planner)
    corridor10.setup()
    sysm = planner.system
    own = planner.controller
    assert planner._own_controller is own
    rng = np.random.default_rng(4)
    x0 = corridor10.problem.start
    for _ in range(50):
        x = x0 + rng.normal(0.0, 0.3, x0.shape)
        target = planner._memo_task.project(x) + rng.normal(0.0, 0.2, 2)  # steps of every size: some clipped
        result = own(x, target)
        cmd = planner._as_command(result, own)
        ref = as_command(
            result,
            sysm.min_steps,
            sysm.control_dim,
            sysm.control_low,
            sysm.control_high,
            sysm.min_steps,
            sysm.max_steps,
        )
        assert np.array_equal(cmd.control, ref.control) and cmd.steps == ref.steps
    # not the own controller: clipped and checked as before
    wide = Command(np.full(sysm.control_dim, 5.0), 99)
    clipped = planner._as_command(wide, object())
    assert np.array_equal(clipped.control, sysm.control_high) and clipped.steps == sysm.max_steps
    with pytest.raises(ControllerError, match="non-finite"):
        planner._as_command(Command(np.full(sysm.control_dim, np.nan), 1), own)


def test_the_same_seed_grows_the_same_tree_through_the_shortcuts(corridor10) -> None:
    trees = []
    for _ in range(2):
        planner = make_planner("tsrrt", corridor10, {"seed": "5"})
        corridor10.setPlanner(planner)
        corridor10.setup()
        corridor10.solve(check_budget(400))
        assert planner.last_error is None and planner.stats["window extensions"] > 0
        trees.append((planner.X.view.copy(), planner.U.view.copy(), planner.parent.view.copy()))
    assert all(np.array_equal(a, b) for a, b in zip(*trees, strict=True))


def test_the_task_memo_answers_an_equal_state_with_its_value(corridor10) -> None:
    planner = make_planner("tsrrt", corridor10, {"seed": "3"})
    memo = planner._memo_task
    x = corridor10.problem.start + 0.1
    y = memo.project(x)
    y[:] = 7.0  # the caller's own copy
    again = memo.project(x.copy())
    assert np.array_equal(again, memo.base.project(x)) and not np.array_equal(again, y)
    other = x.copy()
    other[-1] += 1e-9
    assert np.array_equal(memo.project(other), memo.base.project(other))
