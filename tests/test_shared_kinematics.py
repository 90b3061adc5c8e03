"""One forward-kinematics evaluation per state, shared by collision, task projection and Jacobian.

``PlanarChain`` remembers the cosines and sines (and points, end effector, Jacobian) of the last
few single configurations it was asked about; the properties: every value equals the one computed without the memo bit for bit (the
batch path, which never uses it), whatever the order of the questions; a state asked for by the
validity check, the task projection and the Jacobian in a row costs one evaluation of ``cos``
over its angles; a caller changing its array afterwards, or the returned end effector, changes
nothing the memo returns later; a state asked for again after a few others is not evaluated again.
"""

from __future__ import annotations

import numpy as np
import pytest

import ompl_taskspace.robots.planar_kinematics as pk
from ompl_taskspace.robots.planar_kinematics import PlanarChain
from ompl_taskspace.spaces.task_space import PlanarEndEffector


def _chain(n: int) -> PlanarChain:
    return PlanarChain(np.full(n, 1.0 / n), base=(0.1, -0.2), base_angle=0.3)


@pytest.mark.parametrize("order", ["points first", "end effector first", "jacobian first"])
def test_memo_values_equal_the_batch_values_bit_for_bit(order: str) -> None:
    rng = np.random.default_rng(33)
    chain = _chain(257)
    for _ in range(5):
        q = rng.uniform(-np.pi, np.pi, chain.n_links)
        if order == "end effector first":
            ee = chain.end_effector(q)
            pts = chain.points(q)
        else:
            if order == "jacobian first":
                chain.jacobian(q)
            pts = chain.points(q)
            ee = chain.end_effector(q)
        batch_pts = chain.points(q[None, :])[0]
        batch_ee = chain.end_effector(q[None, :])[0]
        assert np.array_equal(pts, batch_pts) and np.array_equal(ee, batch_ee)
        assert np.array_equal(chain.jacobian(q), chain.jacobian(q[None, :])[0])


def test_a_state_asked_in_a_row_costs_one_cosine_evaluation(monkeypatch: pytest.MonkeyPatch) -> None:
    chain = _chain(300)
    task = PlanarEndEffector(chain)
    calls = [0]
    cos = np.cos

    def counting_cos(x, *args, **kwargs):  # noqa: ANN001, ANN002, ANN003, ANN202 (a numpy ufunc's stand-in)
        calls[0] += 1
        return cos(x, *args, **kwargs)

    fake_np = type(np)("numpy_counting")
    fake_np.__dict__.update(np.__dict__)
    fake_np.cos = counting_cos
    monkeypatch.setattr(pk, "np", fake_np)
    rng = np.random.default_rng(1)
    for k in range(4):
        x = rng.uniform(-1, 1, chain.n_links)
        chain.points(x)  # the validity check
        task.project(x)  # the task projection
        task.jacobian(x)  # the controller's Jacobian
        chain.points(x.copy())  # equal values, another array
        assert calls[0] == k + 1


def test_the_memo_is_not_changed_by_its_callers() -> None:
    chain = _chain(50)
    q = np.linspace(-1, 1, 50)
    expected_pts = chain.points(q[None, :])[0]
    expected_ee = chain.end_effector(q[None, :])[0]
    ee = chain.end_effector(q)
    ee += 1.0  # the returned end effector is the caller's own
    pts = chain.points(q)
    assert not pts.flags.writeable
    q_used = q.copy()
    q += 0.5  # the caller's array changes after the calls
    assert np.array_equal(chain.end_effector(q_used), expected_ee)
    assert np.array_equal(chain.points(q_used), expected_pts)
    assert not np.array_equal(chain.end_effector(q), expected_ee)


def test_a_state_asked_again_after_a_few_others_is_not_evaluated_again(monkeypatch: pytest.MonkeyPatch) -> None:
    """The memo keeps the last ``MEMO_SIZE`` configurations (a retry from a node after its blocked states)."""
    chain = _chain(40)
    calls = [0]
    cos = np.cos

    def counting_cos(x, *args, **kwargs):  # noqa: ANN001, ANN002, ANN003, ANN202 (a numpy ufunc's stand-in)
        calls[0] += 1
        return cos(x, *args, **kwargs)

    fake_np = type(np)("numpy_counting")
    fake_np.__dict__.update(np.__dict__)
    fake_np.cos = counting_cos
    monkeypatch.setattr(pk, "np", fake_np)
    rng = np.random.default_rng(7)
    states = [rng.uniform(-1, 1, chain.n_links) for _ in range(pk.MEMO_SIZE)]
    expected = [(chain.points(q[None, :])[0], chain.jacobian(q[None, :])[0]) for q in states]
    calls[0] = 0
    for q in states:
        chain.jacobian(q)
    assert calls[0] == pk.MEMO_SIZE
    for q, (pts, jac) in zip(reversed(states), reversed(expected), strict=True):  # each one still remembered
        assert np.array_equal(chain.points(q.copy()), pts) and np.array_equal(chain.jacobian(q), jac)
    assert calls[0] == pk.MEMO_SIZE
    chain.end_effector(rng.uniform(-1, 1, chain.n_links))  # one more: the least recently asked goes
    chain.points(states[-1])
    assert calls[0] == pk.MEMO_SIZE + 2
    same_last = states[0].copy()
    same_last[0] += 0.25  # equal in the last coordinate only: another state
    assert not np.array_equal(chain.points(same_last), expected[0][0])
    nan = np.full(chain.n_links, np.nan)
    before = calls[0]
    chain.points(nan)
    chain.points(nan)
    assert calls[0] == before + 2  # a NaN never equals what the memo holds


def test_the_memo_jacobian_is_the_caller_s_own() -> None:
    chain = _chain(12)
    q = np.linspace(-0.5, 0.7, 12)
    jac = chain.jacobian(q)
    expected = jac.copy()
    jac[:] = 0.0
    assert np.array_equal(chain.jacobian(q), expected)
    assert np.array_equal(chain.jacobian(q), chain.jacobian(q[None, :])[0])
