"""The planner registry and the planners' public API.

The registry is the only place that knows both problems and planners: importing it registers
every package planner by name, while the planners import nothing of the application and no
longer register themselves. ``ompl_taskspace.planners`` exports its planners and options in
``__all__``. A planner built without a seed takes one from OMPL's seed alone, so the same OMPL
seed gives the same stream however many planners the process built before.
"""

from __future__ import annotations

import math
import subprocess
import sys
import textwrap

import numpy as np
import pytest
from ompl import util as ou

import ompl_taskspace.planners
from ompl_taskspace.core.exceptions import OmplTaskspaceError, UnknownNameError
from ompl_taskspace.planner_registry import PLANNERS, make_planner, planner_spec
from ompl_taskspace.problems import make_problem
from ompl_taskspace.setup import make_setup

PACKAGE_PLANNERS = ("tsrrt", "tsrrt_pfl", "rgrrt", "bounding_rrt")
OMPL_PLANNERS = ("rrt", "kpiece", "est")
PUBLIC_PLANNERS = (
    "TSRRT",
    "TSRRTOptions",
    "RGRRT",
    "RGRRTOptions",
    "BoundingRRT",
    "BoundingRRTOptions",
    "KinodynamicTSRRT",
)


def _python(code: str) -> subprocess.CompletedProcess[str]:
    return subprocess.run(
        [sys.executable, "-c", textwrap.dedent(code)], capture_output=True, text=True, timeout=120, check=False
    )


def test_importing_the_registry_alone_registers_every_planner() -> None:
    proc = _python(
        f"""
        import sys
        import ompl_taskspace.planner_registry as registry
        names = {PACKAGE_PLANNERS + OMPL_PLANNERS!r}
        missing = [n for n in names if n not in registry.PLANNERS]
        assert not missing, missing
        assert all(registry.PLANNERS[n].python for n in {PACKAGE_PLANNERS!r})
        assert "ompl_taskspace.planners.ts_rrt" in sys.modules
        """
    )
    assert proc.returncode == 0, proc.stderr


def test_the_planners_do_not_register_themselves() -> None:
    """Importing the planners loads neither the registry nor the problems."""
    proc = _python(
        """
        import sys
        import ompl_taskspace.planners
        loaded = [m for m in ("ompl_taskspace.planner_registry", "ompl_taskspace.problems", "ompl_taskspace.setup")
                  if m in sys.modules]
        assert not loaded, loaded
        """
    )
    assert proc.returncode == 0, proc.stderr


def test_registry_lists_the_package_planners_in_this_process() -> None:
    for name in PACKAGE_PLANNERS + OMPL_PLANNERS:
        assert planner_spec(name).name == name
    assert list(PLANNERS)[:3] == list(OMPL_PLANNERS)
    with pytest.raises(UnknownNameError, match="tsrrt"):
        planner_spec("no-such-planner")


def test_planners_all_exports_the_planners_and_their_options() -> None:
    exported = ompl_taskspace.planners.__all__
    for name in PUBLIC_PLANNERS:
        assert name in exported
        assert isinstance(getattr(ompl_taskspace.planners, name), type), name
    for name in exported:
        getattr(ompl_taskspace.planners, name)


@pytest.mark.parametrize("name", ["rgrrt", "tsrrt"])
def test_default_seed_depends_only_on_ompls_seed(name: str) -> None:
    """Two planners built one after the other without a seed get the same seed and stream."""
    problem = "arm" if name == "tsrrt" else "pendulum"
    setup = make_setup(make_problem(problem, {}))
    first = make_planner(name, setup)
    second = make_planner(name, setup)
    expected = (int(ou.RNG.getSeed()) * 1_000_003) % 2**63
    assert first.seed == second.seed == expected
    np.testing.assert_array_equal(first.rng.random(8), second.rng.random(8))
    explicit = make_planner(name, setup, {"seed": "5"})
    assert explicit.seed == 5


def test_default_seed_follows_ompls_seed_across_processes() -> None:
    """After ``RNG.setSeed(s)`` the default seed is a function of ``s``, the same every time."""
    code = """
        from ompl import util as ou
        ou.RNG.setSeed({seed})
        from ompl_taskspace.planner_registry import make_planner
        from ompl_taskspace.problems import make_problem
        from ompl_taskspace.setup import make_setup
        setup = make_setup(make_problem("pendulum", {{}}))
        make_planner("rgrrt", setup)  # an earlier planner must not shift the next one's seed
        print(make_planner("rgrrt", setup).seed)
        """
    seeds = []
    for seed in (11, 11, 12):
        proc = _python(code.format(seed=seed))
        assert proc.returncode == 0, proc.stderr
        seeds.append(int(proc.stdout.split()[-1]))
    assert seeds[0] == seeds[1] == (11 * 1_000_003) % 2**63
    assert seeds[2] == (12 * 1_000_003) % 2**63


@pytest.mark.parametrize(
    ("planner", "key", "value"),
    [
        ("tsrrt", "max_extension_steps", "1e308"),
        ("tsrrt", "task_step", "inf"),
        ("rgrrt", "seed", "1e308"),
        ("rgrrt", "seed", "-1"),
        ("tsrrt_pfl", "horizon", "nan"),
    ],
)
def test_planner_numbers_must_be_finite_and_in_range(planner: str, key: str, value: str) -> None:
    """As a problem's, a planner's numbers are refused with the key's name when not finite or out of range."""
    with pytest.raises(OmplTaskspaceError, match=rf"'{key}'"):
        planner_spec(planner).parse({key: value}, "--param")


def test_a_planner_number_whose_default_is_unbounded_keeps_inf() -> None:
    assert planner_spec("tsrrt_pfl").parse({"max_joint_rate": "inf"}) == {"max_joint_rate": math.inf}
    assert planner_spec("rgrrt").parse({"seed": str(2**53)}) == {"seed": 2**53}


# ---------------------------------------------------------------------------- EST's range
@pytest.fixture(scope="module")
def scene20():
    problem = make_problem("arm-scene", {"scene": "0", "n_links": "20", "goal_radius": "0.01"})
    return problem, make_setup(problem)


def test_est_range_bounds_the_states_it_grows_toward(scene20):
    from ompl_taskspace.planner_registry.ompl import NearValidStateSampler
    from ompl_taskspace.spaces.conversions import Buffer

    problem, setup = scene20
    make_planner("est", setup, {"range": "0.3"})
    si = setup.getSpaceInformation()
    sampler = si.allocValidStateSampler()
    assert isinstance(sampler, NearValidStateSampler) and sampler.radius == 0.3
    space = si.getStateSpace()
    buf, near, state = Buffer(space), space.allocState(), space.allocState()
    buf.write(problem.start, near)
    found = 0
    for _ in range(20):
        if sampler.sampleNear(state, near, 10.0):  # OMPL's range would be a fifth of the extent
            found += 1
            assert si.isValid(state)
            assert np.linalg.norm(buf.read(state) - problem.start) <= 0.3 + 1e-12
    assert found > 0


def test_est_with_its_range_grows_a_tree_on_a_20_link_scene(scene20):
    """With OMPL's own range (a fifth of the extent) EST made 51 nodes in 10 s here; with its
    range nearly every iteration's near state is valid and the tree grows."""
    from conftest import check_budget
    from ompl import base as ob

    _, setup = scene20
    planner = make_planner("est", setup, {})
    setup.setPlanner(planner)
    setup.clear()
    setup.solve(check_budget(200))
    data = ob.PlannerData(setup.getSpaceInformation())
    planner.getPlannerData(data)
    assert data.numVertices() > 100 or setup.haveExactSolutionPath()


# ---------------------------------------------------------------------------- the projection grid of KPIECE1 and EST
@pytest.mark.parametrize("name", ["kpiece", "est"])
def test_cell_scale_scales_the_registered_grid_once_and_survives_setup(name: str) -> None:
    """``cell_scale`` multiplies the cell sizes the setup registered; a second planner on the same
    setup scales those again (not the last scaled ones), and OMPL's setup keeps them through a solve."""
    from conftest import check_budget

    problem = make_problem("arm-scene", {"scene": "1", "n_links": "10", "goal_radius": "0.01"})
    setup = make_setup(problem)
    projection = setup.getStateSpace().getDefaultProjection()
    base = np.array(projection.getCellSizes(), dtype=float)
    make_planner(name, setup, {"cell_scale": "0.25"})
    planner = make_planner(name, setup, {"cell_scale": "2"})
    np.testing.assert_allclose(projection.getCellSizes(), 2.0 * base)
    setup.setPlanner(planner)
    setup.solve(check_budget(50))
    np.testing.assert_allclose(setup.getStateSpace().getDefaultProjection().getCellSizes(), 2.0 * base)
    make_planner(name, setup, {})
    np.testing.assert_allclose(projection.getCellSizes(), base)


def test_cell_scale_on_a_hand_built_setup_without_a_projection() -> None:
    """Left at 1, ``cell_scale`` touches nothing on a plain ``oc.SimpleSetup`` (no projection yet);
    any other value is refused with the parameter's name."""
    from ompl import base as ob
    from ompl import control as oc

    space = ob.RealVectorStateSpace(2)
    space.setBounds(-1.0, 1.0)
    controls = oc.RealVectorControlSpace(space, 2)
    controls.setBounds(ob.RealVectorBounds(2))
    setup = oc.SimpleSetup(controls)
    assert not space.hasDefaultProjection()
    make_planner("kpiece", setup, {})
    make_planner("est", setup, {"range": "0"})
    with pytest.raises(OmplTaskspaceError, match="cell_scale"):
        make_planner("kpiece", setup, {"cell_scale": "2"})


@pytest.mark.parametrize("name", ["TSRRTOptions", "RGRRTOptions", "BoundingRRTOptions"])
def test_an_unknown_option_lists_the_options_there_are(name):
    # Python's own TypeError named the keyword only; the error is still a TypeError
    import ompl_taskspace.planners as planners
    from ompl_taskspace.core.exceptions import UnknownOptionError

    cls = getattr(planners, name)
    with pytest.raises(TypeError) as info:
        cls(goal_bais=0.1)
    assert isinstance(info.value, UnknownOptionError)
    assert f"unknown {name} option 'goal_bais'" in str(info.value) and "goal_bias" in str(info.value)
    assert cls(goal_bias=0.1).goal_bias == 0.1
