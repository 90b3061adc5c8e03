"""The built-in planning problems and the catalogue of every registered one.

Importing this package registers the built-in problems (one module each); :func:`make_problem`
builds one by name with parameter overrides, :func:`problem_spec` returns its schema. A user's
own problem registers itself with :func:`~ompl_taskspace.core.problem.register_problem`.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

import ompl_taskspace.problems.bounding  # noqa: F401  (registers 'bounding')
import ompl_taskspace.problems.builtin  # noqa: F401  (registers the other built-in problems)
from ompl_taskspace.core.exceptions import UnknownNameError
from ompl_taskspace.core.problem import PROBLEMS, Problem, ProblemSpec

__all__ = ["PROBLEMS", "make_problem", "problem_spec"]


def problem_spec(name: str, where: str = "") -> ProblemSpec:
    """The registered problem ``name``; an unknown name lists the registered ones."""
    if name not in PROBLEMS:
        raise UnknownNameError("problem", name, PROBLEMS, where)
    return PROBLEMS[name]


def make_problem(
    name: str, overrides: Mapping[str, Any] | None = None, where: str = "", base_dir: str | None = None
) -> Problem:
    """Build the named problem with parameter overrides (text or typed values)."""
    return problem_spec(name, where).make(overrides or {}, where, base_dir)
