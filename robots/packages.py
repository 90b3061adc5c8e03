"""Where a URDF's mesh files are: one resolver for ``package://``, ``file://`` and relative URIs.

The same :class:`MeshResolver` serves the collision geometry (the URDF handed to Pinocchio has its
collision meshes rewritten to the files found here, so Pinocchio's own search never decides) and
the replay's drawing of collision and visual meshes, so the two cannot disagree.

A URI ``package://<package>/<inner path>`` is looked up, in this order, in:

1. the folders given explicitly (``package_dirs`` of :func:`~ompl_taskspace.robots.urdf.load_urdf`
   and of the ``urdf`` problem);
2. every folder of the ``ROS_PACKAGE_PATH`` environment variable (ROS 1);
3. the ``share`` folder of every prefix of ``AMENT_PREFIX_PATH`` (ROS 2);
4. the ``share`` folders of the running Python's installed packages: ``<sys.prefix>/share`` and
   ``<site-packages>/cmeel.prefix/share`` (where pip packages built with cmeel, such as
   ``example-robot-data``, install their files);
5. the URDF file's own folder and each of its ancestors.

In a folder ``D`` the candidates are ``D/<package>/<inner path>`` (``D`` holds the package) and
``D/<inner path>`` when ``D`` is itself named ``<package>``. The first existing file wins. A
relative path (no scheme) is resolved from the URDF file's folder, ``file://`` is stripped.
An unresolved URI is an error that names the URI and every folder searched.
"""

from __future__ import annotations

import os
import site
import sys
import sysconfig
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path

from ompl_taskspace.core.exceptions import RobotModelError

PACKAGE_SCHEME = "package://"
FILE_SCHEME = "file://"


def python_share_dirs() -> list[Path]:
    """The ``share`` folders of the running Python's installed packages (existing ones only)."""
    prefixes = {Path(sys.prefix), Path(sys.base_prefix)}
    site_dirs: list[str] = []
    for key in ("purelib", "platlib"):
        try:
            site_dirs.append(sysconfig.get_paths()[key])
        except KeyError:  # pragma: no cover - every CPython has both
            pass
    try:
        site_dirs += site.getsitepackages()
    except AttributeError:  # pragma: no cover - old virtualenv's site module
        pass
    user = site.getusersitepackages() if hasattr(site, "getusersitepackages") else None
    if isinstance(user, str):
        site_dirs.append(user)
    candidates = [p / "share" for p in sorted(prefixes)] + [Path(d) / "cmeel.prefix" / "share" for d in site_dirs]
    return _unique_existing(candidates)


def environment_dirs(env: Mapping[str, str] | None = None) -> list[Path]:
    """The folders of ``ROS_PACKAGE_PATH`` and the ``share`` folders of ``AMENT_PREFIX_PATH`` (existing ones)."""
    env = os.environ if env is None else env
    out = [Path(p) for p in env.get("ROS_PACKAGE_PATH", "").split(os.pathsep) if p]
    out += [Path(p) / "share" for p in env.get("AMENT_PREFIX_PATH", "").split(os.pathsep) if p]
    return _unique_existing(out)


def _unique_existing(paths: Sequence[Path]) -> list[Path]:
    seen: set[Path] = set()
    out: list[Path] = []
    for p in paths:
        try:
            r = p.expanduser().resolve()
        except OSError:
            continue
        if r not in seen and r.is_dir():
            seen.add(r)
            out.append(r)
    return out


@dataclass(frozen=True)
class MeshResolver:
    """Resolves a URDF's mesh URIs to files (see the module docstring for the search order).

    Attributes:
        package_dirs: The explicitly given folders, searched first.
        base_dir: The URDF file's folder (relative paths start there; it and its ancestors are
            searched last for ``package://`` URIs). None for a URDF given as text.
        env: The environment read for ``ROS_PACKAGE_PATH`` and ``AMENT_PREFIX_PATH`` (None: the
            process's environment, read when the resolver is made).
        search_dirs: Every folder searched for ``package://`` URIs, in order (computed).
    """

    package_dirs: tuple[str, ...] = ()
    base_dir: str | None = None
    env: Mapping[str, str] | None = None
    search_dirs: tuple[Path, ...] = field(default=(), init=False)

    def __post_init__(self) -> None:
        explicit = [Path(d) for d in self.package_dirs]
        missing = [str(d) for d in explicit if not d.expanduser().is_dir()]
        if missing:
            raise RobotModelError(f"package_dirs: no such folder: {', '.join(missing)}")
        dirs = [*explicit, *environment_dirs(self.env), *python_share_dirs()]
        if self.base_dir:
            base = Path(self.base_dir).resolve()
            dirs += [base, *base.parents]
        object.__setattr__(self, "search_dirs", tuple(_unique_existing(dirs)))

    def find(self, uri: str) -> Path | None:
        """The file ``uri`` names, or None when none of the candidates exists."""
        for candidate in self.candidates(uri):
            if candidate.is_file():
                return candidate.resolve()
        return None

    def candidates(self, uri: str) -> list[Path]:
        """Every file ``uri`` may name, in the order they are tried."""
        if uri.startswith(PACKAGE_SCHEME):
            package, _, inner = uri[len(PACKAGE_SCHEME) :].partition("/")
            out: list[Path] = []
            for d in self.search_dirs:
                out.append(d / package / inner)
                if d.name == package:
                    out.append(d / inner)
            return out
        path = Path(uri[len(FILE_SCHEME) :] if uri.startswith(FILE_SCHEME) else uri).expanduser()
        if not path.is_absolute() and self.base_dir:
            path = Path(self.base_dir) / path
        return [path]

    def resolve(self, uri: str, what: str = "mesh") -> Path:
        """The file ``uri`` names.

        Raises:
            RobotModelError: No candidate exists; the message names the URI and every folder searched.
        """
        found = self.find(uri)
        if found is not None:
            return found
        if uri.startswith(PACKAGE_SCHEME):
            searched = ", ".join(str(d) for d in self.search_dirs) or "(none)"
            hint = "; give the folder that holds the package with package_dirs (or set ROS_PACKAGE_PATH)"
            raise RobotModelError(f"{what} {uri} not found; folders searched: {searched}{hint}")
        raise RobotModelError(f"{what} {uri} not found (looked for {self.candidates(uri)[0]})")
