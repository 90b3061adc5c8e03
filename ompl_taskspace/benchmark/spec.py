"""Benchmark configs (OMPL.app's ``.cfg`` format) -> a :class:`BenchmarkSpec` of experiments.

A config has three sections (see ``benchmarks/README.md`` for every key):

* ``[problem]``: a problem and its parameters (:mod:`ompl_taskspace.config`); parameters with
  several values are swept (:mod:`ompl_taskspace.benchmark.sweep`), one experiment per value;
* ``[benchmark]``: ``time_limit``, ``mem_limit``, ``run_count``, ``output``, ``seed``, ``seed_set``,
  ``name``, ``baseline``, ``plugins``, ``kill_after`` and targets (:mod:`ompl_taskspace.benchmark.targets`);
* ``[planner]``: ``rrt =``, ``kpiece =``, ``est =``, ``tsrrt =``, ``rgrrt =`` (or any registered
  planner), the value an optional display name; ``NAME.PARAM = value`` sets a parameter of the
  last planner of that kind above it (OMPL.app's rule).

Every malformed case is a :class:`~ompl_taskspace.core.exceptions.ConfigError` naming the file, the
line and the key; ``--set`` overrides name ``--set`` instead of a line.
"""

from __future__ import annotations

import numbers
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from ompl_taskspace.benchmark.plugins import PluginError, load_plugins, resolve_plugin
from ompl_taskspace.benchmark.seeds import run_seed
from ompl_taskspace.benchmark.sweep import MAX_EXPERIMENTS, split_sweep, sweep_points, sweep_size
from ompl_taskspace.benchmark.targets import Target, TargetError, parse_target
from ompl_taskspace.benchmark.task import RunTask
from ompl_taskspace.config import Config, Entry, read_config
from ompl_taskspace.core.exceptions import ConfigError, OmplTaskspaceError, UnknownNameError
from ompl_taskspace.core.params import Param

#: the ``[benchmark]`` keys besides ``target.*``
from ompl_taskspace.core.problem import ProblemSpec
from ompl_taskspace.planner_registry import PLANNERS, planner_spec
from ompl_taskspace.problems import problem_spec

#: longest time limit of a run [s] (a week): a finite limit, so every run ends
MAX_TIME_LIMIT = 7 * 24 * 3600.0
#: most runs per planner and experiment
MAX_RUN_COUNT = 100_000
#: the seed sets a benchmark names (``[benchmark] seed_set``); targets count as met only on ``evaluation``
SEED_SETS = ("development", "evaluation")
#: most runs of one benchmark (experiments x planners x runs), checked before any list of runs exists
MAX_RUNS = 1_000_000

BENCHMARK_PARAMS: tuple[Param, ...] = (
    Param("name", "str", None, "experiment name in the log and database (default: the config file's name)"),
    Param("time_limit", "float", 10.0, "time limit per run [s]", low=1e-3, high=MAX_TIME_LIMIT),
    Param(
        "mem_limit", "float", 4096.0, "memory limit per run [MB]: growth during the run, as in OMPL", low=1.0, high=1e9
    ),
    Param("run_count", "int", 10, "runs per planner and experiment", low=1, high=MAX_RUN_COUNT),
    Param("output", "path", None, "output folder, relative to the config file (default results/<config name>)"),
    Param("seed", "int", 1, "benchmark seed; every run's seed is derived from it", low=0, high=2**63 - 1),
    Param(
        "seed_set",
        "choice",
        "development",
        "which set the seed (and the problem's scene, terrain or family members) belongs to: development "
        "(where defaults and settings are chosen; targets are not evaluated as met) or evaluation (no choice "
        "was made on it; targets count)",
        choices=SEED_SETS,
    ),
    Param("baseline", "str", None, "planner the others are compared with (default: the first planner)"),
    Param("plugins", "str", "", "modules or .py files (space-separated) that register more planners"),
    Param(
        "kill_after",
        "float",
        None,
        "wall time after a run started at which its process is killed [s] (default 2 x time_limit + 30)",
        low=1e-3,
        high=2 * MAX_TIME_LIMIT + 30,
    ),
)
_BENCHMARK_KEYS = {p.name: p for p in BENCHMARK_PARAMS}

#: display names of OMPL's planners (``getName()``); other planners default to their upper-case kind
DEFAULT_LABELS = {"rrt": "RRT", "kpiece": "KPIECE1", "est": "EST", "tsrrt": "TSRRT", "rgrrt": "RGRRT"}


@dataclass(frozen=True)
class PlannerEntry:
    """A planner of the ``[planner]`` section.

    Attributes:
        kind: Registered planner name (``rrt``).
        label: Display name (unique in the benchmark; the name in the log).
        params: ``(parameter, text)`` in file order.
        python: Whether it is a Python planner.
        line: Line of its ``kind =`` entry.
    """

    kind: str
    label: str
    params: tuple[tuple[str, str], ...]
    python: bool
    line: int


@dataclass(frozen=True)
class Experiment:
    """One experiment: the problem with one combination of swept values.

    Attributes:
        index: Position in the benchmark (0-based).
        label: Swept values as text (``"n_links=10"``), ``""`` without a sweep.
        slug: The label as a file-name part.
        overrides: All problem overrides ``(key, text)``, swept values substituted.
        parameters: ``(name, sql type, value)`` tags for ``addExperimentParameter``.
        values: Swept values, ``(name, typed value)``.
        resolved: Every problem parameter's typed value (what targets' ``@`` selects on).
    """

    index: int
    label: str
    slug: str
    overrides: tuple[tuple[str, str], ...]
    parameters: tuple[tuple[str, str, str], ...]
    values: tuple[tuple[str, Any], ...]
    resolved: tuple[tuple[str, Any], ...] = ()

    def title(self, name: str) -> str:
        return f"{name} ({self.label})" if self.label else name


@dataclass(frozen=True)
class BenchmarkSpec:
    """A benchmark read from a config: experiments x planners x runs.

    Attributes:
        path: The config file.
        text: Its text.
        name: Experiment name.
        problem: Problem name.
        experiments: The experiments (one without a sweep).
        planners: The planners, in config order.
        sweep: Names of the swept parameters.
        time_limit: [s] per run.
        mem_limit: [MB] per run.
        run_count: Runs per planner and experiment.
        seed: Benchmark seed.
        output: Output folder.
        seed_set: The set the seed belongs to (:data:`SEED_SETS`); targets count as met on ``evaluation`` only.
        baseline: Display name of the baseline planner.
        targets: Declared targets.
        plugins: Resolved plugin modules / files.
        kill_after: [s] after a run started, its process is killed.
        sets: The ``--set`` overrides that were applied.
    """

    path: Path
    text: str
    name: str
    problem: str
    experiments: tuple[Experiment, ...]
    planners: tuple[PlannerEntry, ...]
    sweep: tuple[str, ...]
    time_limit: float
    mem_limit: float
    run_count: int
    seed: int
    output: Path
    baseline: str
    targets: tuple[Target, ...] = ()
    plugins: tuple[str, ...] = ()
    kill_after: float = 0.0
    sets: tuple[tuple[str, str], ...] = field(default_factory=tuple)
    seed_set: str = "development"

    def __post_init__(self) -> None:
        if self.seed_set not in SEED_SETS:
            raise UnknownNameError("seed set", self.seed_set, SEED_SETS)

    @property
    def targets_count(self) -> bool:
        """Whether a target that holds counts as met: only on the evaluation set."""
        return self.seed_set == "evaluation"

    @property
    def base_dir(self) -> Path:
        return self.path.parent.resolve()

    @property
    def run_total(self) -> int:
        return len(self.experiments) * len(self.planners) * self.run_count

    def planner(self, label: str) -> PlannerEntry:
        for p in self.planners:
            if p.label == label:
                return p
        raise UnknownNameError("planner", label, [p.label for p in self.planners])

    def tasks(self) -> list[RunTask]:
        """Every run, experiment by experiment, run index by run index, planner by planner."""
        out = []
        for e in self.experiments:
            for r in range(self.run_count):
                seed = run_seed(self.seed, e.index, r)
                for k, p in enumerate(self.planners):
                    out.append(
                        RunTask(
                            experiment=e.index,
                            planner=k,
                            run=r,
                            seed=seed,
                            experiment_name=self.name,
                            parameters=e.parameters,
                            problem=self.problem,
                            overrides=e.overrides,
                            config_path=str(self.path),
                            base_dir=str(self.base_dir),
                            planner_kind=p.kind,
                            label=p.label,
                            planner_params=p.params,
                            python=p.python,
                            time_limit=self.time_limit,
                            mem_limit=self.mem_limit,
                            kill_after=self.kill_after,
                            plugins=self.plugins,
                        )
                    )
        return out


#: characters a benchmark name may have: it names the files of the output folder
NAME_CHARACTERS = frozenset("abcdefghijklmnopqrstuvwxyzABCDEFGHIJKLMNOPQRSTUVWXYZ0123456789-_.")
#: longest benchmark name [characters]: a file name (255 bytes) also holds a sweep point's part and a suffix
NAME_MAX = 100


def check_name(name: str) -> str:
    """Why ``name`` cannot name a benchmark's files, or ``""`` when it can.

    A benchmark name is the start of every file the benchmark writes in its output folder
    (``NAME.log``, ``NAME.db``, ``NAME.journal.jsonl``), so it must be a plain file name: letters,
    digits, ``-``, ``_`` and ``.``, not starting with ``.`` (no path separator, no glob character,
    no hidden or relative name), at most :data:`NAME_MAX` characters.
    """
    if not name:
        return "the benchmark name is empty"
    bad = sorted({c for c in name if c not in NAME_CHARACTERS})
    if bad:
        shown = " ".join(repr(c) for c in bad[:8])
        return (
            f"the benchmark name {name[:60]!r} has characters a file name here may not have ({shown}): "
            "use letters, digits, '-', '_' and '.'"
        )
    if name.startswith("."):
        return f"the benchmark name {name[:60]!r} starts with '.': it would make hidden files"
    if len(name) > NAME_MAX:
        return f"the benchmark name is {len(name)} characters long, at most {NAME_MAX} are allowed"
    return ""


# ---------------------------------------------------------------------------- reading
class _Reader:
    """Reads one config; every error names the file, line and key (or ``--set``)."""

    def __init__(self, cfg: Config) -> None:
        self.cfg = cfg

    def error(self, entry: Entry | None, message: str) -> ConfigError:
        if entry is not None and entry.line == 0:
            return ConfigError(message, "--set", None, entry.key)
        return self.cfg.error(entry, message)

    def unique(self, section: str) -> dict[str, Entry]:
        seen: dict[str, Entry] = {}
        for e in self.cfg.section(section):
            if e.key in seen:
                raise self.error(e, f"given twice in [{section}] (first at line {seen[e.key].line})")
            seen[e.key] = e
        return seen


def _apply_sets(cfg: Config, sets: Sequence[tuple[str, str]]) -> None:
    """Replace (or add) the entries that ``--set key=value`` overrides (line 0 marks them)."""
    for key, value in sets:
        section, _, name = key.partition(".")
        if section not in ("problem", "benchmark") or not name:
            section, name = "problem", key
        if section == "problem" and "." in name:
            raise ConfigError(
                "--set sets [problem] parameters (KEY=VALUE or problem.KEY=VALUE) and [benchmark] keys "
                "(benchmark.KEY=VALUE); planner parameters belong in the config's [planner] section",
                "--set",
                None,
                key,
            )
        new = Entry(section, name, value.strip(), 0)
        for i, e in enumerate(cfg.entries):
            if e.section == section and e.key == name:
                cfg.entries[i] = new
                break
        else:
            cfg.entries.append(new)
            cfg._headers.add(section)


def _benchmark_section(r: _Reader) -> tuple[dict[str, Any], dict[str, Entry], list[Entry]]:
    values = {p.name: (None if p.default is None else p.parse(p.default)) for p in BENCHMARK_PARAMS}
    where: dict[str, Entry] = {}
    targets: list[Entry] = []
    for key, e in r.unique("benchmark").items():
        if key.startswith("target."):
            targets.append(e)
            continue
        if key not in _BENCHMARK_KEYS:
            valid = ", ".join([*_BENCHMARK_KEYS, "target.<planner>.<metric>"])
            raise r.error(e, f"unknown [benchmark] key; valid keys are: {valid}")
        try:
            values[key] = _BENCHMARK_KEYS[key].parse(e.value)
        except OmplTaskspaceError as exc:
            raise r.error(e, str(exc)) from None
        where[key] = e
    return values, where, targets


def _problem_section(r: _Reader) -> tuple[ProblemSpec, dict[str, Entry], list[tuple[Param, list[str]]]]:
    cfg = r.cfg
    if not cfg.has_section("problem"):
        raise ConfigError("there is no [problem] section", cfg.path)
    seen = r.unique("problem")
    if "name" in seen:
        name = seen["name"].value
        if "robot" in seen and name != "urdf":
            raise r.error(
                seen["robot"], f"'robot' describes a problem from parts; it cannot be combined with name = {name}"
            )
    elif "robot" in seen:
        name = "urdf"
    else:
        raise ConfigError("[problem] needs 'name = <problem>' or 'robot = <file.urdf>'", cfg.path)
    try:
        spec = problem_spec(name)
    except UnknownNameError as exc:
        raise r.error(seen.get("name"), str(exc)) from None
    swept: list[tuple[Param, list[str]]] = []
    for key, e in seen.items():
        if key == "name":
            continue
        try:
            param = spec.param(key)
        except UnknownNameError as exc:
            raise r.error(e, str(exc)) from None
        try:
            values = split_sweep(param, e.value)
        except ValueError as exc:
            raise r.error(e, str(exc)) from None
        for v in values:
            try:
                param.parse(v)
            except OmplTaskspaceError as exc:
                which = f" (sweep value '{v}')" if len(values) > 1 else ""
                raise r.error(e, f"{exc}{which}") from None
        if len(values) > 1:
            if len(set(values)) != len(values):
                raise r.error(e, f"a sweep value is given twice in '{e.value}'")
            swept.append((param, values))
    return spec, seen, swept


def _planner_section(r: _Reader) -> list[PlannerEntry]:
    entries = r.cfg.section("planner")
    raw: list[dict[str, Any]] = []
    for e in entries:
        kind, dot, pname = e.key.partition(".")
        if dot:
            try:
                spec = planner_spec(kind)
            except UnknownNameError as exc:
                raise r.error(e, str(exc)) from None
            target = next((p for p in reversed(raw) if p["kind"] == kind), None)
            if target is None:
                raise r.error(e, f"sets a parameter of '{kind}' but no '{kind} =' line comes before it")
            try:
                spec.param(pname).parse(e.value)
            except OmplTaskspaceError as exc:
                raise r.error(e, str(exc)) from None
            if any(name == pname for name, _ in target["params"]):  # the last would win unseen
                raise r.error(e, f"'{kind}.{pname}' is given twice for the planner of line {target['line']}")
            target["params"].append((pname, e.value))
            continue
        try:
            spec = planner_spec(e.key)
        except UnknownNameError as exc:
            raise r.error(e, str(exc)) from None
        label = e.value or DEFAULT_LABELS.get(e.key, e.key.upper())
        raw.append({"kind": e.key, "label": label, "params": [], "python": spec.python, "line": e.line, "entry": e})
    if not raw:
        valid = ", ".join(sorted(PLANNERS))
        raise ConfigError(f"[planner] lists no planners; valid planners are: {valid}", r.cfg.path)
    counts: dict[str, int] = {}
    for p in raw:  # unique display names: the log, database and tables tell planners apart by name
        counts[p["label"]] = counts.get(p["label"], 0) + 1
        if counts[p["label"]] > 1:
            if p["entry"].value:
                raise r.error(p["entry"], f"the display name '{p['label']}' is used twice")
            p["label"] = f"{p['label']}_{counts[p['label']]}"
    return [PlannerEntry(p["kind"], p["label"], tuple(p["params"]), p["python"], p["line"]) for p in raw]


def resolve_planner(ref: str, planners: Sequence[PlannerEntry]) -> str:
    """A planner reference (display name, or kind with one planner of that kind) -> display name."""
    for p in planners:
        if p.label == ref:
            return p.label
    for p in planners:
        if p.label.lower() == ref.lower():
            return p.label
    of_kind = [p for p in planners if p.kind == ref]
    if len(of_kind) == 1:
        return of_kind[0].label
    if len(of_kind) > 1:
        raise UnknownNameError(
            f"planner (there are {len(of_kind)} '{ref}' planners: use a display name)", ref, [p.label for p in of_kind]
        )
    raise UnknownNameError("planner", ref, [p.label for p in planners] + [p.kind for p in planners])


def read_benchmark(
    path: str | Path,
    *,
    runs: int | None = None,
    time: float | None = None,
    out: str | Path | None = None,
    sets: Sequence[tuple[str, str]] | None = None,
) -> BenchmarkSpec:
    """Read a benchmark config.

    Args:
        path: The ``.cfg`` file.
        runs: Overrides ``run_count``.
        time: Overrides ``time_limit`` [s].
        out: Overrides ``output`` (relative to the current folder).
        sets: ``--set`` overrides ``(key, value)``: ``KEY`` or ``problem.KEY`` for ``[problem]``,
            ``benchmark.KEY`` for ``[benchmark]``.

    Raises:
        ConfigError: Anything malformed, naming the file, line and key.
    """
    cfg = read_config(path)
    text = cfg.path.read_text(encoding="utf-8")
    sets = tuple(sets or ())
    _apply_sets(cfg, sets)
    r = _Reader(cfg)
    bench, bench_where, target_entries = _benchmark_section(r)
    if runs is not None:
        if isinstance(runs, bool) or not isinstance(runs, numbers.Integral) or not 1 <= runs <= MAX_RUN_COUNT:
            raise ConfigError(f"expected an integer run count in [1, {MAX_RUN_COUNT}], not {runs!r}", "--runs")
        bench["run_count"] = runs
    if time is not None:
        if isinstance(time, bool) or not isinstance(time, numbers.Real) or not 0 < time <= MAX_TIME_LIMIT:
            raise ConfigError(f"expected a positive time limit of at most {MAX_TIME_LIMIT:g} s, not {time!r}", "--time")
        bench["time_limit"] = float(time)
    base_dir = cfg.path.parent.resolve()
    plugins = tuple(resolve_plugin(item, base_dir) for item in bench["plugins"].split())
    try:
        load_plugins(plugins)
    except PluginError as exc:
        raise r.error(bench_where.get("plugins"), str(exc)) from None
    spec, problem_entries, swept = _problem_section(r)
    planners = _planner_section(r)
    baseline = planners[0].label
    if bench["baseline"]:
        try:
            baseline = resolve_planner(bench["baseline"], planners)
        except UnknownNameError as exc:
            raise r.error(bench_where["baseline"], str(exc)) from None
    swept_params = {param.name: param for param, _ in swept}
    all_params = {p.name: p for p in spec.params}
    targets = []
    for e in target_entries:
        try:
            targets.append(
                parse_target(e.key, e.value, lambda ref: resolve_planner(ref, planners), all_params, baseline, e.line)
            )
        except (TargetError, UnknownNameError) as exc:
            raise r.error(e, str(exc)) from None
        except OmplTaskspaceError as exc:  # a bad value after '@'
            raise r.error(e, str(exc)) from None
    fixed = tuple((k, e.value) for k, e in problem_entries.items() if k != "name" and k not in swept_params)
    n_experiments = sweep_size(swept)  # checked before any list of experiments or runs is built
    if n_experiments > MAX_EXPERIMENTS:
        sizes = " x ".join(f"{len(values)} ({param.name})" for param, values in swept)
        raise ConfigError(
            f"the sweep makes {sizes} = {n_experiments} experiments, more than the {MAX_EXPERIMENTS} allowed", cfg.path
        )
    if n_experiments * len(planners) * int(bench["run_count"]) > MAX_RUNS:
        raise ConfigError(
            f"{n_experiments} experiment(s) x {len(planners)} planner(s) x {bench['run_count']} run(s) = "
            f"{n_experiments * len(planners) * int(bench['run_count'])} runs, more than the {MAX_RUNS} a benchmark "
            "may have",
            cfg.path,
        )
    experiments = []
    for i, point in enumerate(sweep_points(swept)):
        overrides = fixed + point.overrides
        resolved = tuple(spec.resolve(dict(overrides)).items())
        # the seed set is an experiment parameter of every run: the OMPL log and the database record it
        tags = (*point.parameters, ("seed_set", "TEXT", str(bench["seed_set"])))
        experiments.append(Experiment(i, point.label, point.slug, overrides, tags, point.values, resolved))
    if out is not None:
        if not str(out).strip():  # Path("") is the current folder: outputs would land where the user stands
            raise ConfigError("expected an output folder, not an empty name", "--out")
        output = Path(out)
    elif bench["output"]:
        output = Path(bench["output"])
        output = output if output.is_absolute() else base_dir / output
    else:
        output = base_dir / "results" / cfg.path.stem
    name = bench["name"] or cfg.path.stem
    why_not = check_name(name)
    if why_not:
        if "name" in bench_where:
            raise r.error(bench_where["name"], why_not)
        raise ConfigError(
            f"the benchmark is named after the config file, and {why_not}: set [benchmark] name = ...",
            cfg.path,
        )
    time_limit = float(bench["time_limit"])
    kill_after = bench["kill_after"] if bench["kill_after"] is not None else 2 * time_limit + 30.0
    if kill_after < time_limit:
        raise r.error(
            bench_where.get("kill_after"), f"kill_after ({kill_after:g} s) is below time_limit ({time_limit:g} s)"
        )
    return BenchmarkSpec(
        path=cfg.path,
        text=text,
        name=name,
        problem=spec.name,
        experiments=tuple(experiments),
        planners=tuple(planners),
        sweep=tuple(swept_params),
        time_limit=time_limit,
        mem_limit=float(bench["mem_limit"]),
        run_count=int(bench["run_count"]),
        seed=int(bench["seed"]),
        output=output,
        baseline=baseline,
        targets=tuple(targets),
        plugins=plugins,
        kill_after=float(kill_after),
        sets=sets,
        seed_set=str(bench["seed_set"]),
    )
