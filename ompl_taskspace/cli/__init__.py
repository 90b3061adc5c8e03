"""The ``ompl-taskspace`` command (:func:`main`) and the README's generated tables (:mod:`.docs`)."""

from ompl_taskspace.cli.main import main

__all__ = ["main"]
