"""What keeps a benchmark worker from outliving its runner (standard library only: it runs first in the worker).

:func:`guard_worker` is called first thing in every worker process
(:func:`ompl_taskspace.benchmark.worker.child_main`); the runner's side (killing the process groups,
and every worker left when it ends) is in :mod:`ompl_taskspace.benchmark.isolation`.
"""

from __future__ import annotations

import ctypes
import math
import os
import signal
import sys
import threading
import time

#: how long a worker may take to build its problem and planner before it ends itself [s]
SETUP_TIMEOUT = 600.0
#: a worker ends itself this long after its run's ``kill_after`` (the runner normally kills it first) [s]
WORKER_GRACE = 5.0
#: how often a worker checks that its runner is alive [s]
PARENT_POLL = 0.25
#: exit code of a worker that ended itself because its runner is gone
EXIT_ORPHANED = 75


def _alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:
        return True
    return True


def _die_with_parent() -> None:
    """Ask Linux to SIGKILL this process when its parent ends (``prctl(PR_SET_PDEATHSIG)``)."""
    if not sys.platform.startswith("linux"):
        return
    try:
        libc = ctypes.CDLL(None, use_errno=True)
        libc.prctl(1, int(signal.SIGKILL), 0, 0, 0)  # PR_SET_PDEATHSIG = 1
    except (OSError, AttributeError):
        pass


def _watch_parent(runner_pid: int | None, parent_pid: int) -> None:
    """End this process when its parent (the runner, or the fork server the runner owns) is gone."""

    def watch() -> None:
        while True:
            time.sleep(PARENT_POLL)
            if os.getppid() != parent_pid or (runner_pid is not None and not _alive(runner_pid)):
                os._exit(EXIT_ORPHANED)

    threading.Thread(target=watch, name="ompl-taskspace-parent-watch", daemon=True).start()


def guard_worker(runner_pid: int | None, deadline: float) -> None:
    """What keeps a worker from outliving its runner, set first thing in the worker process.

    * its own process group (the runner kills the group, so processes a planner starts go too);
    * ``PR_SET_PDEATHSIG`` (Linux): the kernel kills it when its parent ends; the parent is the
      runner (subprocess launcher) or the runner's fork server, which exits when the runner does;
    * a thread that ends it when its parent changes or the runner's pid is gone (it runs whenever
      Python code runs: the Python planners, the propagator and validity callbacks);
    * an alarm (``SIGALRM``, default action: the kernel ends the process) ``deadline`` seconds from
      now, moved to the run's ``kill_after`` + :data:`WORKER_GRACE` when the run starts.
    """
    parent = os.getppid()
    try:
        os.setpgid(0, 0)
    except OSError:
        pass
    _die_with_parent()
    if (runner_pid is not None and not _alive(runner_pid)) or os.getppid() != parent:
        os._exit(EXIT_ORPHANED)
    _watch_parent(runner_pid, parent)
    signal.signal(signal.SIGALRM, signal.SIG_DFL)
    signal.alarm(max(1, math.ceil(deadline)))
