"""The repository documents itself: nothing in it cites a file it does not contain, and docs/ agree
with the tree (docs/architecture.md's table of moved modules, the tests docs/ompl_bindings.md names,
every relative link of docs/)."""

from __future__ import annotations

import ast
import re
import subprocess
from functools import cache
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
DOCS = ROOT / "docs"
RESULTS = ROOT / "benchmarks" / "results"
#: a markdown file named in any text: ``NOTES.md``, ``../benchmarks/README.md``, ``flat/RESULTS.md``
MD_NAME = re.compile(r"[\w./-]+\.md\b")
#: a test named as ``tests/test_x.py::test_name``
TEST_REF = re.compile(r"(tests/[\w/]+\.py)::(\w+)")
MOVED_HEADING = "old path -> new path"


@cache
def tracked_files() -> tuple[Path, ...]:
    """The repository's .py, .md, .cfg and .toml files (git's list: generated and stray files excluded)."""
    try:
        out = subprocess.run(
            ["git", "ls-files", "--cached", "--others", "--exclude-standard", "*.py", "*.md", "*.cfg", "*.toml"],
            cwd=ROOT,
            capture_output=True,
            text=True,
            check=True,
        ).stdout
    except (OSError, subprocess.CalledProcessError):
        pytest.skip("not a git checkout: the repository's file list is unknown")
    return tuple(ROOT / line for line in out.splitlines() if line and (ROOT / line).is_file())


@cache
def generated_names() -> frozenset[str]:
    """Names of the reports the code writes (RESULTS.md, BOUNDING_REPORT.md, ...): a text may name
    one without a path (``each run's RESULTS.md``). README.md is not among them: a bare README.md
    must be a real file."""
    return frozenset(p.name for p in RESULTS.rglob("*.md") if p.name != "README.md")


def names_an_existing_file(token: str, source: Path) -> bool:
    candidates = (source.parent / token, ROOT / token)
    if any(c.is_file() for c in candidates):
        return True
    return Path(token).name in generated_names()


def test_no_file_names_a_markdown_file_the_repository_does_not_contain() -> None:
    missing = []
    for path in tracked_files():
        if path == Path(__file__).resolve():  # names missing files on purpose (the counter-examples below)
            continue
        for n, line in enumerate(path.read_text(encoding="utf-8", errors="replace").splitlines(), 1):
            for token in MD_NAME.findall(line):
                if not names_an_existing_file(token, path):
                    missing.append(f"{path.relative_to(ROOT)}:{n}: {token}")
    assert not missing, "files cited that the repository does not contain:\n" + "\n".join(missing)


def test_the_citation_check_catches_a_missing_file(tmp_path: Path) -> None:
    source = ROOT / "README.md"
    assert names_an_existing_file("docs/ompl_bindings.md", source)
    assert names_an_existing_file("benchmarks/results/bounding/BOUNDING_REPORT.md", source)
    assert names_an_existing_file("flat/RESULTS.md", source)  # a generated report's name
    assert not names_an_existing_file("NO_SUCH_NOTES.md", source)
    assert not names_an_existing_file("docs/README.md", source)


def _moved_modules() -> list[tuple[list[str], list[str]]]:
    """The rows of docs/architecture.md's last table, ``old path -> new path``: (old paths, new paths)."""
    text = (ROOT / "docs/architecture.md").read_text(encoding="utf-8")
    head = next((m for m in re.finditer(r"^#+ .*$", text, re.M) if MOVED_HEADING in m.group()), None)
    assert head is not None, f"docs/architecture.md has no section '{MOVED_HEADING}'"
    rest = text[head.end() :]
    assert not re.search(r"^#", rest, re.M), "the table of moved modules must end docs/architecture.md"
    rows = []
    for line in rest.splitlines():
        cells = [c.strip() for c in line.strip().strip("|").split("|")] if line.startswith("|") else []
        if len(cells) != 2 or set(cells[0]) <= set("-: ") or cells[0] == "old path":
            continue
        paths = [[t for t in re.findall(r"`([^`]+)`", c) if "/" in t] for c in cells]
        rows.append((paths[0], paths[1]))
    return rows


def test_moved_modules_table_points_from_gone_paths_to_existing_ones() -> None:
    rows = _moved_modules()
    assert len(rows) >= 10
    problems = []
    for old, new in rows:
        if not old or not new:
            problems.append(f"a row without paths: {old} -> {new}")
        problems += [f"old path still exists: {p}" for p in old if (ROOT / p).exists()]
        problems += [f"new path does not exist: {p}" for p in new if not (ROOT / p).exists()]
    assert not problems, "\n".join(problems)


def _test_functions(path: Path) -> set[str]:
    tree = ast.parse(path.read_text(encoding="utf-8"), str(path))
    return {
        node.name
        for node in ast.walk(tree)
        if isinstance(node, ast.FunctionDef | ast.AsyncFunctionDef) and node.name.startswith("test")
    }


def test_every_test_named_in_the_bindings_notes_exists() -> None:
    text = (ROOT / "docs/ompl_bindings.md").read_text(encoding="utf-8")
    refs = sorted(set(TEST_REF.findall(text)))
    assert len(refs) >= 10, "docs/ompl_bindings.md names the tests that pin its workarounds"
    missing = []
    for file, name in refs:
        path = ROOT / file
        if not path.is_file() or name not in _test_functions(path):
            missing.append(f"{file}::{name}")
    assert not missing, f"docs/ompl_bindings.md names tests that do not exist: {missing}"


@pytest.mark.parametrize("doc", sorted(p.name for p in DOCS.glob("*.md")))
def test_docs_links_point_at_files(doc: str) -> None:
    path = DOCS / doc
    targets = re.findall(r"\]\(([^)\s]+)\)", path.read_text(encoding="utf-8"))
    local = [t.split("#")[0] for t in targets if not re.match(r"[a-z]+://", t) and not t.startswith("#")]
    missing = [t for t in local if not (path.parent / t).exists()]
    assert not missing, f"docs/{doc} links files that do not exist: {missing}"
