"""Before any run starts: build every experiment's problem and every planner once.

A problem that cannot be built (a start state in collision, a goal out of reach) or a planner
that cannot run on it (``tsrrt`` on a problem without a task space) would fail every run of
the benchmark the same way; :func:`preflight` finds it in a second and reports it as a
:class:`~ompl_taskspace.core.exceptions.ConfigError` naming the file, the line and the key.
"""

from __future__ import annotations

from typing import Any

from ompl_taskspace.benchmark.spec import BenchmarkSpec
from ompl_taskspace.config import read_config
from ompl_taskspace.core.exceptions import ConfigError, OmplTaskspaceError
from ompl_taskspace.planner_registry import make_planner
from ompl_taskspace.problems import problem_spec
from ompl_taskspace.setup import make_setup


def _line_of(spec: BenchmarkSpec, section: str, key: str | None) -> int | None:
    try:
        cfg = read_config(spec.path)
    except ConfigError:
        return None
    for e in cfg.section(section):
        if key is None or e.key == key:
            return e.line
    return None


def preflight(spec: BenchmarkSpec, planners: bool = True) -> list[dict[str, Any]]:
    """Build each experiment's problem and setup (and each planner on the first): their parameters.

    Returns:
        Each experiment's resolved problem parameters.

    Raises:
        ConfigError: A problem or planner that cannot be built.
    """
    pspec = problem_spec(spec.problem)
    out = []
    for e in spec.experiments:
        where = f" (experiment {e.label})" if e.label else ""
        try:
            problem = pspec.make(dict(e.overrides), where=str(spec.path), base_dir=str(spec.base_dir))
            setup = make_setup(problem)
        except OmplTaskspaceError as exc:
            key = getattr(exc, "key", None)
            key = key if isinstance(key, str) and key in dict(e.overrides) else None
            message = f"the problem cannot be built{where}: {exc}"
            set_keys = {k.removeprefix("problem.") for k, _ in spec.sets}
            if key is not None and key in set_keys:
                raise ConfigError(message, "--set", None, key) from None
            raise ConfigError(message, spec.path, _line_of(spec, "problem", key or "name"), key) from None
        out.append(dict(problem.params))
        if planners and e.index == 0:
            for p in spec.planners:
                try:
                    make_planner(p.kind, setup, dict(p.params))
                except OmplTaskspaceError as exc:
                    raise ConfigError(
                        f"planner '{p.label}' cannot run on this problem{where}: {exc}", spec.path, p.line, p.kind
                    ) from None
                except Exception as exc:  # a plugin's builder: its own error, named with where it was asked for
                    raise ConfigError(
                        f"planner '{p.label}' could not be built{where}: {type(exc).__name__}: {exc}",
                        spec.path,
                        p.line,
                        p.kind,
                    ) from None
    return out
