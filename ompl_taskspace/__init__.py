"""ompl-taskspace: TS-RRT, RG-RRT and BoundingRRT as OMPL planners, with Pinocchio/coal robots and benchmarks.

Where things are (``docs/architecture.md`` draws the layers and the data flow):

* :mod:`~ompl_taskspace.core`: parameters, exceptions, goals, dynamics, collision, worlds, the
  :class:`~ompl_taskspace.core.problem.Problem` type and its registry;
* :mod:`~ompl_taskspace.spaces` (state and task spaces, numpy conversions) and
  :mod:`~ompl_taskspace.robots` (robot models on Pinocchio and coal);
* :mod:`~ompl_taskspace.controllers`: task-space controllers (J⁺ with null space, one prioritized
  solver, PFL, the quadruped's whole-body control);
* :mod:`~ompl_taskspace.planners`: the algorithms (TSRRT, KinodynamicTSRRT, RGRRT, BoundingRRT), on
  any user's ``oc.SpaceInformation``;
* :mod:`~ompl_taskspace.locomotion` (the quadruped crawl, LittleDog bounding) and
  :mod:`~ompl_taskspace.problems` (the built-in problems: ``make_problem``);
* :mod:`~ompl_taskspace.setup` (``make_setup``), :mod:`~ompl_taskspace.planner_registry`
  (planners by name), :mod:`~ompl_taskspace.config` (``.cfg`` files), :mod:`~ompl_taskspace.plan`
  (one query end to end), :mod:`~ompl_taskspace.trajectory` (``Trajectory``);
* :mod:`~ompl_taskspace.replay` (Rerun), :mod:`~ompl_taskspace.benchmark` (OMPL's ``Benchmark``)
  and :mod:`~ompl_taskspace.cli` (the ``ompl-taskspace`` command).
"""

from __future__ import annotations

from pathlib import Path

__version__ = "0.1.0"

# The repository keeps planners/, spaces/ and robots/ as top-level folders (the design card) and
# installs them as subpackages of this package. When this package is imported from a source
# checkout (for example `python -m ompl_taskspace` run in the repository root, which puts the
# checkout ahead of an installed copy), those folders are not below this file: look for the
# subpackages next to it as well. An installed package has them below itself and is unaffected.
_here = Path(__file__).resolve().parent
if not (_here / "spaces").is_dir() and (_here.parent / "spaces" / "__init__.py").is_file():
    __path__.append(str(_here.parent))  # noqa: F821 (the package's own __path__)
