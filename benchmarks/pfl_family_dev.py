"""The development setting of E3's passive-arm family, for the scripts next to this file.

The scripts that study TSRRT+PFL on development members of ``passive-arm-family``
(``pfl_family_rate_joints.py``, ``pfl_family_torque.py``) plan with the problem and the TSRRT+PFL
settings of ``pfl_family_dev_n<N>.cfg``, read from the config itself (its ``[problem]`` keys but
the swept ``member``, and its first ``tsrrt_pfl`` entry), so a script cannot drift from the
benchmark it explains. Each run is limited by a count of termination-condition calls, not a
clock: the figures depend on the seed alone. The scripts import this module as ``pfl_family_dev``
(run as ``python benchmarks/X.py``, the folder is on ``sys.path``).
"""

from __future__ import annotations

import argparse
import json
import sys
from collections.abc import Callable
from pathlib import Path
from typing import Any

from ompl_taskspace.benchmark.spec import read_benchmark
from ompl_taskspace.core.termination import call_count_condition
from ompl_taskspace.planner_registry import make_planner
from ompl_taskspace.problems import make_problem
from ompl_taskspace.problems.passive_arm_family import DEVELOPMENT, E3_TORQUE
from ompl_taskspace.setup import make_setup

HERE = Path(__file__).resolve().parent


def dev_settings(n: int) -> tuple[dict[str, str], dict[str, str]]:
    """``(problem keys, TSRRT+PFL parameters)`` of ``pfl_family_dev_n<n>.cfg``, as the config's text."""
    spec = read_benchmark(HERE / f"pfl_family_dev_n{n}.cfg")
    problem = {k: v for k, v in spec.experiments[0].overrides if k != "member"}
    entry = next(p for p in spec.planners if p.kind == "tsrrt_pfl")
    return problem, dict(entry.params)


def plan_member(n: int, member: int, calls: int, params: dict[str, Any]) -> tuple[Any, Any, Any]:
    """Plan development ``member`` at ``n`` links with the config's TSRRT+PFL and ``params`` on top.

    Returns:
        ``(problem, setup, planner)`` after the solve.
    """
    problem_settings, planner_settings = dev_settings(n)
    problem = make_problem("passive-arm-family", {"member": member, **problem_settings})
    return _solve(problem, planner_settings, calls, params)


def plan_uniform(n: int, calls: int, params: dict[str, Any]) -> tuple[Any, Any, Any]:
    """Plan the uniform ``passive-arm`` of ``n`` links (the arm the settings were chosen on) the same way.

    The config's problem keys, with the uniform arm's own torque bound (``E3_TORQUE`` N m on the
    1 kg, 1 m arm) in place of a member's drawn one.

    Returns:
        ``(problem, setup, planner)`` after the solve.
    """
    problem_settings, planner_settings = dev_settings(n)
    problem = make_problem("passive-arm", {**problem_settings, "effort_limit": E3_TORQUE})
    return _solve(problem, planner_settings, calls, params)


#: ``tsrrt_pfl``'s defaults before issue 34's round 7, beneath the config's settings: the reports of rounds 2-6
#: were planned with them (the same seed grows the same tree), and round 7's script gives every variant's own
PRE_ROUND7 = {"rate_joints": "unsteered", "capture_time": "0"}


def _solve(problem: Any, planner_settings: dict[str, str], calls: int, params: dict[str, Any]) -> tuple[Any, Any, Any]:
    setup = make_setup(problem)
    merged = {**PRE_ROUND7, **planner_settings, **{k: str(v) for k, v in params.items()}}
    planner = make_planner("tsrrt_pfl", setup, merged)
    setup.setPlanner(planner)
    setup.solve(call_count_condition(calls))
    return problem, setup, planner


def changed_options(parser: argparse.ArgumentParser, args: argparse.Namespace, *dests: str) -> str:
    """The options among ``dests`` whose value is not the parser's default, as typed on a command line.

    For a report's reproducing command: in the order given, each as its first option string, a flag
    alone when true, a list's items after it, a float in ``:g`` form.
    """
    actions = {a.dest: a for a in parser._actions}
    out = ""
    for dest in dests:
        value, action = getattr(args, dest), actions[dest]
        if value == action.default:
            continue
        flag = action.option_strings[0]
        if value is True:
            out += f" {flag}"
        elif isinstance(value, list | tuple):
            out += f" {flag} " + " ".join(map(str, value))
        elif isinstance(value, float):
            out += f" {flag} {value:g}"
        else:
            out += f" {flag} {value}"
    return out


def development_member(text: str) -> int:
    """An argparse type: a development member of the family (settings are chosen here, never on evaluation members)."""
    try:
        member = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"not a member number: {text!r}") from None
    if member not in DEVELOPMENT:
        raise argparse.ArgumentTypeError(
            f"{member} is not a development member ({DEVELOPMENT.start}-{DEVELOPMENT.stop - 1})"
        )
    return member


def read_journal(
    journal: Path, setting: dict[str, Any] | Callable[[str], dict[str, Any]], keep: bool
) -> dict[str, dict[str, Any]]:
    """The runs a script's journal holds for this setting, by key; with ``keep`` false, none (the journal deleted).

    The journal (``runs.jsonl``) holds one JSON record a line, ``{"key", "setting", "run"}``, appended by
    :func:`journal_run` as each run finishes; a record is kept only if its setting is this invocation's, so a
    resumed script never mixes runs of other calls, radii or configs into its report.

    Args:
        journal: The journal file (it need not exist).
        setting: The setting the runs must have been planned with, or a function of a record's key giving it.
        keep: Read the journal (``--resume``); false: delete it, the runs start afresh.

    Returns:
        The kept records' runs by key, in the journal's order (a later record of a key replaces an earlier one).
    """
    runs: dict[str, dict[str, Any]] = {}
    if keep and journal.exists():
        for line in journal.read_text(encoding="utf-8").splitlines():
            rec = json.loads(line)
            if rec["setting"] == (setting(rec["key"]) if callable(setting) else setting):
                runs[rec["key"]] = rec["run"]
    elif journal.exists():
        journal.unlink()
    return runs


def journal_run(journal: Path, key: str, setting: dict[str, Any], run: dict[str, Any]) -> None:
    """Append run ``key`` (planned with ``setting``) to the journal and echo it (:func:`read_journal` reads it)."""
    with journal.open("a", encoding="utf-8") as f:
        f.write(json.dumps({"key": key, "setting": setting, "run": run}) + "\n")
    print(key, run, flush=True)


def write_report(folder: Path, name: str, lines: list[str]) -> Path:
    """Write the report ``lines`` to ``folder/name`` (the folder made), echo it, and return its path.

    An output folder that cannot be made or written ends the script with one line and exit code 2.
    """
    path = folder / name
    try:
        folder.mkdir(parents=True, exist_ok=True)
        path.write_text("\n".join(lines), encoding="utf-8")
    except OSError as exc:
        print(f"error: cannot write {path} ({exc.strerror or exc})", file=sys.stderr)
        raise SystemExit(2) from None
    print("\n".join(lines))
    print(f"wrote {path}")
    return path
