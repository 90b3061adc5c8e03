"""Plugins: modules that register more planners (or problems) before a benchmark is read.

``[benchmark] plugins = my_package.planners path/to/my_planner.py`` imports each item, in the
runner and again in every worker process (a fresh process knows only what it imports). A module
registers its planners with :func:`ompl_taskspace.planner_registry.register_planner` when it is
imported. A ``.py`` file (relative paths from the config file's folder) is executed afresh each
time it is loaded, so that registering again after a registry was cleaned up works.
"""

from __future__ import annotations

import hashlib
import importlib
import importlib.util
import sys
import traceback
from collections.abc import Iterable
from pathlib import Path

from ompl_taskspace.core.exceptions import OmplTaskspaceError


class PluginError(OmplTaskspaceError):
    """A plugin that cannot be imported."""

    def __init__(self, item: str, detail: str) -> None:
        self.item = item
        super().__init__(f"cannot load plugin '{item}': {detail}")


def resolve_plugin(item: str, base_dir: str | Path) -> str:
    """An absolute path for a file plugin (``*.py`` or containing ``/``); a module name unchanged."""
    if item.endswith(".py") or "/" in item:
        path = Path(item)
        if not path.is_absolute():
            path = Path(base_dir) / path
        return str(path.resolve())
    return item


def load_plugins(items: Iterable[str]) -> None:
    """Import every plugin (module names, or absolute ``.py`` paths from :func:`resolve_plugin`)."""
    for item in items:
        if item.endswith(".py") or "/" in item:
            path = Path(item)
            if not path.is_file():
                raise PluginError(item, "no such file")
            name = "ompl_taskspace_plugin_" + hashlib.sha1(str(path).encode()).hexdigest()[:12]
            spec = importlib.util.spec_from_file_location(name, path)
            if spec is None or spec.loader is None:
                raise PluginError(item, "not a Python file")
            module = importlib.util.module_from_spec(spec)
            sys.modules[name] = module
            try:
                spec.loader.exec_module(module)
            except Exception:
                del sys.modules[name]
                raise PluginError(item, traceback.format_exc(limit=-1).strip().splitlines()[-1]) from None
        else:
            try:
                importlib.import_module(item)
            except Exception:
                raise PluginError(item, traceback.format_exc(limit=-1).strip().splitlines()[-1]) from None
