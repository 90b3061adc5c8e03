"""TSRRT's failure regions (issue 33, round 7): a failure shared by a neighbourhood of nodes for a region of samples.

Properties and invariants, with fixed seeds and call budgets:

* the option is validated and off by default; off, or without dynamic domains (a warning says so), the tree
  is the planner's own;
* the rule itself on given records: a record's radius starts at ``domain_radius``, halves per failure merged
  into it, doubles per success and opens above 16 radii; it bounds the domain of exactly the nodes its source
  holds, for exactly the samples its target holds;
* in a solve every extended sample goes to the nearest node whose domain *and* failure regions hold it (the
  regions recomputed here from the records with a plain loop), some samples are moved by the regions alone,
  and the tree is valid, re-propagates through OMPL and repeats with the seed.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from conftest import assert_tree_replays, check_budget, solve_tsrrt

from ompl_taskspace.core.exceptions import InvalidValueError
from ompl_taskspace.planner_registry import make_planner
from ompl_taskspace.planners import TSRRTOptions
from ompl_taskspace.problems import make_problem
from ompl_taskspace.setup import make_setup


@pytest.fixture(scope="module")
def constricted20():
    problem = make_problem("constricted", {"n_links": "20"})
    return problem, make_setup(problem)


def _tree(planner):
    return planner.X.view.copy(), planner.parent.view.copy(), planner.U.view.copy()


def test_failure_radius_is_validated_and_off_by_default():
    for bad in (-0.1, math.nan, math.inf, True, "0.1"):
        with pytest.raises(InvalidValueError, match="failure_radius"):
            TSRRTOptions(failure_radius=bad)  # type: ignore[arg-type]
    assert TSRRTOptions().failure_radius == 0.0


def test_off_or_without_domains_the_tree_is_the_planners_own(constricted20, capfd):
    _, setup = constricted20
    trees = {}
    for key, params in (
        ("default", {"seed": "4"}),
        ("zero", {"seed": "4", "failure_radius": "0"}),
        ("no domains", {"seed": "4", "domain_radius": "0"}),
        ("no domains, radius", {"seed": "4", "domain_radius": "0", "failure_radius": "0.05"}),
    ):
        planner = solve_tsrrt(setup, params, 300)
        assert planner.stats["region failures"] == planner.stats["region-held samples"] == 0
        trees[key] = _tree(planner)
    err = capfd.readouterr().err
    assert err.count("failure_radius is on but domain_radius is 0") == 1, err
    for a, b in (("default", "zero"), ("no domains", "no domains, radius")):
        assert all(np.array_equal(p, q) for p, q in zip(trees[a], trees[b], strict=True)), (a, b)


def test_the_region_rule_on_given_records(constricted20):
    _, setup = constricted20
    planner = solve_tsrrt(setup, {"seed": "1", "failure_radius": "0.05"}, 0)  # set up: the start node alone
    r0 = planner.options.domain_radius
    assert planner.tree_size == 1 and len(planner._fail_radius) == 0
    # five nodes on a line 0.03 apart: 0 and 1 within 0.05 of node 0's task value, 2-4 not
    base = planner.nn.points[0].copy()
    u = np.zeros(planner.system.control_dim)
    for k in range(1, 5):
        planner._add_node(planner.X[0].copy(), base + np.array([0.03 * k, 0.0]), 0, u, 1, 1.0)
    y = base + np.array([0.0, 0.08])  # the sample they fail toward
    assert planner._domains_for(y) is None  # no record yet
    planner._region_failed(0, y)
    assert planner._fail_radius.view.tolist() == [r0]
    planner._region_failed(1, y + np.array([0.01, 0.0]))  # within rho of both centres: merged, halved
    planner._region_failed(0, y)
    assert len(planner._fail_radius) == 1 and planner._fail_radius[0] == r0 / 4
    dom = planner._domains_for(y + np.array([0.0, 0.049]))  # a sample the target holds
    assert dom is not None
    assert dom[:2].tolist() == [r0 / 4] * 2 and np.isinf(dom[2:]).all()  # the source holds nodes 0 and 1
    assert planner._domains_for(y + np.array([0.0, 0.051])) is None  # outside the target
    planner.domain.view[1] = r0 / 8  # a node's own smaller domain stays
    assert planner._domains_for(y)[1] == r0 / 8
    planner._region_failed(3, y)  # 0.09 from the source's centre: a record of its own
    assert len(planner._fail_radius) == 2 and planner._fail_radius[1] == r0
    planner._region_extended(4, y + np.array([0.0, 0.06]))  # toward a sample neither target holds
    assert planner._fail_radius.view.tolist() == [r0 / 4, r0]
    planner._region_extended(0, y)  # node 0 is in the first source only
    planner._region_failed(0, y)
    assert planner._fail_radius.view.tolist() == [r0 / 4, r0]
    for expected in (r0 / 2, r0, 2 * r0, 4 * r0, 8 * r0, 16 * r0, math.inf):
        planner._region_extended(1, y)  # node 1 is in the first source only
        assert planner._fail_radius.view.tolist() == [expected, r0]
    planner._region_failed(0, y)  # an open record starts again at domain_radius
    assert planner._fail_radius.view.tolist() == [r0, r0]


def test_every_extended_sample_goes_to_the_nearest_node_its_domain_and_regions_hold(constricted20):
    _, setup = constricted20
    params = {"seed": "2", "failure_radius": "0.05", "goal_bias": "0.3", "goal_visibility": "false"}
    planner = make_planner("tsrrt", setup, params)
    rho = planner.options.failure_radius
    chosen = []
    extend = planner._extend

    def record(i, y, ptc):
        if not planner._detouring:
            chosen.append(
                (
                    i,
                    y.copy(),
                    planner.nn.points.view.copy(),
                    planner.domain.view.copy(),
                    planner._fail_from.view.copy(),
                    planner._fail_to.view.copy(),
                    planner._fail_radius.view.copy(),
                )
            )
        return extend(i, y, ptc)

    planner._extend = record
    setup.setPlanner(planner)
    setup.clear()
    setup.solve(check_budget(500))
    assert planner.last_error is None and len(chosen) > 50
    moved = 0
    visible = planner.task_visible
    for i, y, Y, domain, A, B, R in chosen:
        held = domain.copy()
        for a, b, r in zip(A, B, R, strict=True):  # every record, one at a time
            if np.linalg.norm(y - b) <= rho:
                inside = (np.linalg.norm(Y - a, axis=1) <= rho) & visible(Y, a)  # the nodes that see its centre
                held[inside] = np.minimum(held[inside], r)
        d = np.linalg.norm(Y - y, axis=1)
        ok = d <= held
        assert ok[i] and d[i] == d[ok].min()  # the nearest node whose domain and regions hold the sample
        moved += int(d.argmin() != i and d[d.argmin()] <= domain[d.argmin()])
    assert planner.stats["region failures"] > 10 and len(planner._fail_radius) <= planner.stats["region failures"]
    assert moved > 0 and planner.stats["region-held samples"] > 0
    assert_tree_replays(setup, planner)
    again = solve_tsrrt(setup, params, 500)
    assert all(np.array_equal(p, q) for p, q in zip(_tree(planner), _tree(again), strict=True))


def test_an_extension_ending_where_the_regions_shut_the_sample_out_is_a_failure(constricted20):
    _, setup = constricted20
    planner = solve_tsrrt(setup, {"seed": "1", "failure_radius": "0.05"}, 0)
    r0 = planner.options.domain_radius
    base = planner.nn.points[0].copy()
    u = np.zeros(planner.system.control_dim)
    for k in (1, 2, 5):  # nodes 1, 2, 3 at 0.03, 0.06 and 0.15 from node 0
        planner._add_node(planner.X[0].copy(), base + np.array([0.03 * k, 0.0]), 0, u, 1, 1.0)
    y = base + np.array([0.0, 0.08])
    for _ in range(3):
        planner._region_failed(0, y)  # node 0's neighbourhood (nodes 0 and 1) shut for y: radius r0 / 4
    assert planner._fail_radius.view.tolist() == [r0 / 4]
    # from node 2 (outside that source) an extension ending at node 1 (inside it, 0.085 from y): a failure
    planner._region_judged(2, 1, y)
    assert len(planner._fail_radius) == 2 and planner._fail_radius[1] == r0 and planner.stats["region failures"] == 4
    planner._region_judged(2, 1, y)
    assert planner._fail_radius[1] == r0 / 2
    # ending at node 3 (no record's source holds it, its own domain open): a success, the record doubles
    planner._region_judged(2, 3, y)
    assert planner._fail_radius.view.tolist() == [r0 / 4, r0] and planner.stats["region failures"] == 5
    planner.domain.view[3] = 0.05  # its own domain shut below its distance to y: a failure again
    planner._region_judged(2, 3, y)
    assert planner._fail_radius.view.tolist() == [r0 / 4, r0 / 2]


def test_with_a_visibility_hook_a_source_holds_only_the_nodes_that_see_its_centre(constricted20):
    problem, setup = constricted20
    planner = solve_tsrrt(setup, {"seed": "1", "failure_radius": "0.1"}, 0)
    r0 = planner.options.domain_radius
    u = np.zeros(planner.system.control_dim)
    # the plate is [0.63, 1.0] x [0.065, 0.13] (base coordinates, N = 20): node 1 under it, node 2 above it
    # (0.095 from node 1, within rho, behind the plate), node 3 beside node 1 (0.05 away, in sight)
    for y in ((0.8, 0.05), (0.8, 0.145), (0.85, 0.05)):
        planner._add_node(planner.X[0].copy(), np.array(y), 0, u, 1, 1.0)
    hook = planner.task_visible
    assert hook(planner.nn.points.view[2:4], planner.nn.points[1]).tolist() == [False, True]
    target = np.array([0.8, 0.2])
    for _ in range(3):
        planner._region_failed(1, target)
    dom = planner._domains_for(target)
    assert dom[1] == dom[3] == r0 / 4 and np.isinf(dom[2])
    planner.task_visible = None  # without the hook the ball alone: node 2 is held too
    assert planner._domains_for(target)[2] == r0 / 4
