"""An index of every benchmark result under ``benchmarks/results/``: its seed set, its success rates with
their 95 % intervals, and whether its config changed since it ran.

Reads every ``summary.json`` that ``ompl-taskspace bench`` wrote (one per benchmark run) and writes
``benchmarks/results/INDEX.md`` with one section per run:

* the command, the config, the seed and the **seed set** the run recorded (``development``: settings
  were chosen on it, its targets are not counted as met; ``evaluation``: nothing was chosen on it).
  Runs made before configs declared their seed set recorded none; for those the index says so and
  gives the seed set the config declares now, which is where the run's seed belongs if the seed is
  unchanged;
* whether the config file still sets what it set when the run was made (``RESULTS.md`` embeds the
  config's text; comments and the ``seed_set`` label are not compared): a run whose config changed since is
  **stale**: its figures describe another
  setting and must be regenerated with its command before they are quoted;
* the source revision the run recorded (the package's git commit: which code it measured; a config
  that did not change says nothing of the code's defaults);
* per experiment and planner the exact solutions ``k/n`` with Wilson's 95 % score interval
  (:func:`ompl_taskspace.benchmark.stats.format_rate`) and the median time.

Reports written by other scripts (``*.md`` next to no ``summary.json``) are listed with whether
their text names a seed set. Nothing is typed by hand; regenerate with::

    python benchmarks/results_index.py [--results benchmarks/results] [--out FILE]
"""

from __future__ import annotations

import argparse
import json
import re
import sys
from pathlib import Path
from typing import Any

from ompl_taskspace.benchmark.stats import format_rate

HERE = Path(__file__).resolve().parent
REPO = HERE.parent
#: the report files of a bench run (listed under their run, not as separate reports)
BENCH_FILES = {"RESULTS.md"}


def _embedded_config(results_md: Path) -> str | None:
    """The config text RESULTS.md embeds in its ``## Config`` block (None: no file or no block)."""
    if not results_md.exists():
        return None
    text = results_md.read_text(encoding="utf-8")
    block = re.search(r"^## Config\n.*?^```ini\n(.*?)^```", text, re.M | re.S)
    return block.group(1) if block else None


def _declared_seed_set(config_text: str) -> str | None:
    found = re.search(r"^\s*seed_set\s*=\s*(\S+)", config_text, re.M)
    return found.group(1) if found else None


def _settings(config_text: str) -> list[str]:
    """The lines of a config that set something: comments, blank lines and the ``seed_set`` label dropped."""
    lines = (line.strip() for line in config_text.splitlines())
    return [line for line in lines if line and line[0] not in "#;" and not re.match(r"seed_set\s*=", line)]


def _config_file(name: str, roots: tuple[Path, ...]) -> Path | None:
    """The config a summary names, relative to the first of ``roots`` that has it."""
    for base in roots:
        if name and (base / name).is_file():
            return base / name
    return None


def _config_state(summary: dict[str, Any], results_md: Path, roots: tuple[Path, ...]) -> tuple[str, str | None]:
    """``(state, seed set the config declares now)``; state: unchanged, stale, missing or unknown."""
    path = _config_file(str(summary.get("config", "")), roots)
    if path is None:
        return "config file missing", None
    now = path.read_text(encoding="utf-8")
    then = _embedded_config(results_md)
    declared = _declared_seed_set(now)
    if then is None:
        return "unknown (RESULTS.md embeds no config)", declared
    same = _settings(then) == _settings(now)
    return ("unchanged" if same else "stale: the config changed since this run"), declared


def _experiment_rows(summary: dict[str, Any]) -> list[str]:
    rows = [
        "| experiment | planner | exact / runs | success [95 % interval] | median time [s] | crashes |",
        "|---|---|---:|---:|---:|---:|",
    ]
    for e in summary.get("experiments", []):
        label = ", ".join(f"{k}={v}" for k, v in e.get("values", {}).items()) or e.get("label") or "–"
        for planner, s in e.get("planners", {}).items():
            runs, solved = int(s.get("runs", 0)), int(s.get("solved", 0))
            t = s.get("time_median")
            rows.append(
                f"| {label} | {planner} | {solved}/{runs} | {format_rate(solved, runs)} "
                f"| {'–' if t is None else f'{t:.3g}'} | {s.get('crashes', 0)} |"
            )
    return rows


def _bench_section(summary_path: Path, results: Path, roots: tuple[Path, ...]) -> tuple[list[str], dict[str, str]]:
    summary = json.loads(summary_path.read_text(encoding="utf-8"))
    folder = summary_path.parent
    rel = folder.relative_to(results).as_posix()
    results_md = folder / "RESULTS.md"
    state, declared = _config_state(summary, results_md, roots)
    recorded = summary.get("seed_set")
    if recorded:
        seed_set = recorded
    elif declared:
        seed_set = f"not recorded (run before seed sets); the config now declares `{declared}`"
    else:
        seed_set = "not recorded"
    lines = [
        f"### [{rel}]({rel}/RESULTS.md)",
        "",
        f"- command: `{summary.get('command', '?')}`",
        f"- seed {summary.get('seed', '?')}, seed set: {seed_set}",
        f"- config: {state}",
        f"- source revision: {summary.get('machine', {}).get('source') or 'not recorded (run before revisions were)'}",
        "",
        *_experiment_rows(summary),
        "",
    ]
    kind = recorded or (f"{declared} (not recorded)" if declared else "not recorded")
    return lines, {"run": rel, "seed set": kind, "config": state.split(":")[0]}


def _other_reports(results: Path, bench_folders: set[Path]) -> list[str]:
    rows = ["| report | names a seed set | names an interval |", "|---|---|---|"]
    for md in sorted(results.rglob("*.md")):
        if md.name in BENCH_FILES and md.parent in bench_folders or md.name == "INDEX.md":
            continue
        text = md.read_text(encoding="utf-8").lower()
        seeds = "yes" if re.search(r"seed set|development|evaluation", text) else "no"
        interval = "yes" if re.search(r"interval|wilson", text) else "no"
        rel = md.relative_to(results).as_posix()
        rows.append(f"| [{rel}]({rel}) | {seeds} | {interval} |")
    return rows


def build_index(results: Path, roots: tuple[Path, ...] = (REPO, HERE)) -> str:
    """The text of INDEX.md for the result folder ``results``.

    Args:
        results: The folder searched for ``summary.json`` files (at any depth).
        roots: Where a summary's config path is looked up, in order (the repository, then this folder: a
            run made inside ``benchmarks/`` names its config relative to it).
    """
    summaries = sorted(results.rglob("summary.json"))
    sections: list[str] = []
    overview = ["| run | seed set | config |", "|---|---|---|"]
    for path in summaries:
        try:
            lines, row = _bench_section(path, results, roots)
        except (json.JSONDecodeError, KeyError, TypeError) as exc:
            rel = path.relative_to(results).as_posix()
            sections += [f"### {rel}", "", f"- unreadable summary: {exc}", ""]
            overview.append(f"| {rel} | unreadable | – |")
            continue
        sections += lines
        overview.append(f"| [{row['run']}]({row['run']}/RESULTS.md) | {row['seed set']} | {row['config']} |")
    stale = sum(1 for r in overview if "| stale |" in r)
    unrecorded = sum(1 for r in overview if "not recorded" in r)
    head = [
        "# Benchmark results: index",
        "",
        "Generated by `python benchmarks/results_index.py`. Do not edit: rerun the command to regenerate it.",
        "",
        f"{len(summaries)} benchmark runs; {unrecorded} recorded no seed set (made before configs declared one); "
        f"{stale} are stale (their config changed since they ran: regenerate them with their command before "
        "quoting them). A target counts as met only on a run whose seed set is `evaluation`. Success rates are exact "
        "solutions with Wilson's 95 % score interval.",
        "",
        "## Runs",
        "",
        *overview,
        "",
        "## Per run",
        "",
    ]
    tail = [
        "## Reports written by scripts",
        "",
        *_other_reports(results, {p.parent for p in summaries}),
        "",
    ]
    return "\n".join(head + sections + tail)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--results", type=Path, default=HERE / "results", help="the results folder")
    parser.add_argument("--out", type=Path, default=None, help="output file (default: RESULTS/INDEX.md)")
    args = parser.parse_args(argv)
    if not args.results.is_dir():
        print(f"error: {args.results} is not a folder", file=sys.stderr)
        return 2
    out = args.out or args.results / "INDEX.md"
    out.write_text(build_index(args.results), encoding="utf-8")
    print(f"wrote {out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
