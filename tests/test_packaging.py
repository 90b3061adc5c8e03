"""The installed package: subpackages import under ompl_taskspace.* from a regular and an editable install.

The layout keeps ``planners/``, ``spaces/`` and ``robots/`` as top-level folders of the repository
(the design card) and installs them as ``ompl_taskspace.planners``, ``.spaces`` and ``.robots``.
Each install goes into a fresh virtual environment that sees this environment's dependencies
(a ``.pth`` file lists this environment's site-packages after its own) so that only the package
itself is built and installed.
"""

from __future__ import annotations

import re
import subprocess
import sys
import venv
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent

CHECK = """
import importlib, json, sys
out = {}
for name in ("ompl_taskspace", "ompl_taskspace.planners", "ompl_taskspace.spaces", "ompl_taskspace.robots",
             "ompl_taskspace.robots.planar_arm", "ompl_taskspace.spaces.task_space", "ompl_taskspace.planners.base"):
    out[name] = importlib.import_module(name).__file__
for top in ("planners", "spaces", "robots"):
    try:
        importlib.import_module(top)
        out[top] = "importable"
    except ImportError:
        out[top] = None
import ompl_taskspace, pathlib
out["py.typed"] = (pathlib.Path(ompl_taskspace.__file__).parent / "py.typed").exists()
print(json.dumps(out))
"""


def _install(tmp_path: Path, editable: bool) -> dict[str, object]:
    import json

    env_dir = tmp_path / ("editable" if editable else "regular")
    venv.EnvBuilder(with_pip=True).create(env_dir)
    py = env_dir / "bin" / "python"
    # see this environment's dependencies (after the new environment's own site-packages), but not
    # an ompl_taskspace installed here: its regular copy would shadow an editable install's finder
    site = subprocess.run(
        [str(py), "-c", "import sysconfig; print(sysconfig.get_paths()['purelib'])"],
        capture_output=True,
        text=True,
        check=True,
    ).stdout.strip()
    deps = tmp_path / "deps"
    deps.mkdir(exist_ok=True)
    for entry in [p for p in sys.path if p.startswith(sys.prefix) and "site-packages" in p]:
        for item in Path(entry).iterdir():
            name = item.name.lower()
            if name.startswith(("ompl_taskspace", "__editable__", "_parent_env")) or (deps / item.name).exists():
                continue
            (deps / item.name).symlink_to(item)
    (Path(site) / "_parent_env.pth").write_text(f"{deps}\n")
    args = [str(py), "-m", "pip", "install", "--quiet", "--no-deps"]
    args += ["-e", str(ROOT)] if editable else [str(ROOT)]
    proc = subprocess.run(args, capture_output=True, text=True, timeout=300, cwd=tmp_path)
    assert proc.returncode == 0, proc.stderr
    res = subprocess.run([str(py), "-c", CHECK], capture_output=True, text=True, timeout=120, cwd=tmp_path)
    assert res.returncode == 0, res.stderr
    return json.loads(res.stdout.strip().splitlines()[-1])


@pytest.mark.parametrize("editable", [False, True], ids=["regular", "editable"])
def test_install_imports_subpackages(tmp_path: Path, editable: bool) -> None:
    out = _install(tmp_path, editable)
    for top in ("planners", "spaces", "robots"):
        assert out[top] is None, f"'{top}' must not be importable as a top-level package"
    files = {k: Path(str(v)) for k, v in out.items() if k.startswith("ompl_taskspace")}
    if editable:
        assert files["ompl_taskspace.planners"] == ROOT / "planners" / "__init__.py"
        assert files["ompl_taskspace.robots.planar_arm"] == ROOT / "robots" / "planar_arm.py"
        assert files["ompl_taskspace.spaces"] == ROOT / "spaces" / "__init__.py"
    else:
        for name, f in files.items():
            assert ROOT not in f.parents, f"{name} imported from the source tree: {f}"
            assert tmp_path in f.parents, f"{name} not imported from the new environment: {f}"
        assert files["ompl_taskspace.planners"].parent.name == "planners"
        assert files["ompl_taskspace.planners"].parent.parent.name == "ompl_taskspace"
    assert out["py.typed"] is True


def test_ci_runs_the_readme_commands() -> None:
    readme = (ROOT / "README.md").read_text()
    ci = (ROOT / ".ci" / "run").read_text()
    blocks = [b.split("```", 1)[0].strip() for b in readme.split("```bash\n")[1:3]]
    assert len(blocks) == 2 and all("\n" not in b for b in blocks), "the quick start is exactly two commands"
    assert blocks[0].endswith("ompl-taskspace demo")
    test_cmd = blocks[1].split("&& ", 2)[-1]  # after creating and activating the venv
    assert test_cmd in ci, f"CI must run the README's test command: {test_cmd!r}"


def test_readme_generated_tables_are_current() -> None:
    from ompl_taskspace.cli.docs import render

    text = (ROOT / "README.md").read_text()
    assert render(text) == text, "README is stale: run python -m ompl_taskspace.cli.docs"


def test_readme_links_and_pictures_point_at_files() -> None:
    """Every relative link and image of README.md (reports, pictures, configs) exists in the repo."""
    text = (ROOT / "README.md").read_text()
    targets = re.findall(r"\]\(([^)\s]+)\)", text)
    local = [t.split("#")[0] for t in targets if not re.match(r"[a-z]+://", t) and not t.startswith("#")]
    assert local, "README.md links no local file"
    missing = [t for t in local if not (ROOT / t).exists()]
    assert not missing, f"README.md links files that do not exist: {missing}"
