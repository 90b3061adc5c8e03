"""The ``ompl-taskspace`` command line: list, plan, demo, replay, crawl, bench, arena.

Every error a user can cause ends with one line ``ompl-taskspace: error: ...`` on stderr and
exit code 2 (``--debug`` shows the traceback instead); nothing is ever half-written silently.
"""

from __future__ import annotations

import argparse
import json
import sys
import traceback
from collections.abc import Sequence
from pathlib import Path
from typing import Any, NoReturn

from ompl_taskspace.core.exceptions import InvalidValueError, OmplTaskspaceError
from ompl_taskspace.core.exit_noise import silence_exit_noise

PROG = "ompl-taskspace"
DEFAULT_DEMO_OUT = "ompl_taskspace_demo"


def _key_values(items: Sequence[str] | None, what: str) -> dict[str, str]:
    out: dict[str, str] = {}
    for item in items or []:
        if "=" not in item:
            raise InvalidValueError(what, item, "key=value")
        key, value = item.split("=", 1)
        key = key.strip()
        if not key:
            raise InvalidValueError(what, item, "key=value with a non-empty key")
        out[key] = value.strip()
    return out


def _first_existing(path: Path) -> Path:
    """``path`` or its nearest ancestor that exists."""
    p = path.absolute()
    while not p.exists() and p != p.parent:
        p = p.parent
    return p


def _probe_folder(option: str, given: str, folder: Path) -> None:
    """Create and remove a file in ``folder``: the only test of writability that also holds on
    read-only and pseudo filesystems, for any user (``os.access`` says yes to root on ``/proc``)."""
    import tempfile

    try:
        with tempfile.NamedTemporaryFile(dir=folder, prefix=".ompl_taskspace_probe_"):
            pass
    except OSError as exc:
        raise OmplTaskspaceError(f"{option} {given}: cannot write in {folder}: {exc.strerror or exc}") from None


def check_output_file(option: str, given: str) -> Path:
    """Check, before any work, that the file ``given`` of ``option`` (``--rrd``, ``--npz``) can be written.

    Raises:
        OmplTaskspaceError: It is a folder, a path component is a file, or the folder is not writable.
    """
    path = Path(given)
    if not given or given.endswith(("/", "\\")) or path.is_dir():
        raise OmplTaskspaceError(f"{option} {given}: is a folder; {option} needs a file name")
    anchor = _first_existing(path.parent)
    if not anchor.is_dir():
        raise OmplTaskspaceError(f"{option} {given}: {anchor} is a file, so nothing can be created under it")
    _probe_folder(option, given, anchor)
    return path


def check_output_folder(option: str, given: str) -> Path:
    """Create the folder ``given`` of ``option`` (``--out``) if needed and check it is writable, before any work.

    Raises:
        OmplTaskspaceError: It is a file, cannot be created, or is not writable.
    """
    path = Path(given)
    if path.exists() and not path.is_dir():
        raise OmplTaskspaceError(f"{option} {given}: is a file, not a folder")
    anchor = _first_existing(path)
    if not anchor.is_dir():
        raise OmplTaskspaceError(f"{option} {given}: {anchor} is a file, so no folder can be created under it")
    try:
        path.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise OmplTaskspaceError(f"{option} {given}: cannot create the folder: {exc.strerror or exc}") from None
    _probe_folder(option, given, path)
    return path


def _write(option: str, given: str, write: Any) -> Path:
    """``write()``, an ``OSError`` of it reported as the option's error."""
    try:
        return Path(write())
    except OSError as exc:
        raise OmplTaskspaceError(f"{option} {given}: cannot write the file: {exc.strerror or exc}") from None


def _quiet_ompl(level: str) -> None:
    from ompl import util as ou

    ou.setLogLevel({"debug": ou.LOG_DEBUG, "info": ou.LOG_INFO, "warn": ou.LOG_WARN, "none": ou.LOG_NONE}[level])


# ---------------------------------------------------------------------------- list
def cmd_list(args: argparse.Namespace) -> int:
    from ompl_taskspace.planner_registry import PLANNERS
    from ompl_taskspace.problems import PROBLEMS
    from ompl_taskspace.robots import ROBOTS

    what = args.what
    if what in (None, "problems"):
        print("problems:")
        for name, spec in PROBLEMS.items():
            print(f"  {name:14s} {spec.description}")
            if args.params:
                for p in spec.params:
                    default = "" if p.default is None else f" (default {p.default})"
                    print(f"      {p.name:20s} {p.doc}{default}")
    if what in (None, "robots"):
        print("robots:")
        for name, fn in ROBOTS.items():
            doc = (fn.__doc__ or "").strip().splitlines()[0]
            print(f"  {name:14s} {doc}")
        print(f"  {'<file>.urdf':14s} any URDF file (fixed base), via the 'urdf' problem: robot = path")
    if what in (None, "planners"):
        print("planners:")
        for name, planner in PLANNERS.items():
            print(f"  {name:14s} {planner.description}")
            if args.params:
                for p in planner.params:
                    print(f"      {p.name:20s} {p.doc} (default {p.default})")
    return 0


# ---------------------------------------------------------------------------- plan
#: ``plan --rrd`` draws the planner's tree up to this many nodes unless told (``--tree``, ``--no-tree``)
TREE_NODE_LIMIT = 20_000


def _write_replay(result: Any, path: str, tree: bool | None = None) -> Path:
    """The replay of a plan: its motion (exact, approximate, or the start state alone) and the planner's tree.

    Args:
        result: The :class:`~ompl_taskspace.plan.PlanResult`.
        path: The ``.rrd`` file.
        tree: Draw the tree (True), not (False), or when it has at most :data:`TREE_NODE_LIMIT` nodes (None).
    """
    import logging

    from ompl_taskspace.plan import planner_tree
    from ompl_taskspace.replay import TreeSnapshot, write_problem_replay

    snapshot = None
    if tree is not False:
        arrays = planner_tree(result.setup, result.planner_object)
        if arrays is not None and (tree or len(arrays[0]) <= TREE_NODE_LIMIT):
            snapshot = TreeSnapshot(*arrays)
        elif arrays is not None:
            logging.getLogger("ompl_taskspace").warning(
                "replay: the tree has %d nodes, more than %d: not drawn (--tree draws it)",
                len(arrays[0]),
                TREE_NODE_LIMIT,
            )
    if result.exact:
        solution = "exact: the motion reaches the goal"
    elif result.solved:
        solution = f"APPROXIMATE, not solved: the motion ends {result.goal_distance:.4g} from the goal"
    else:
        solution = "NONE: no motion was found, the robot is drawn at its start"
    extra = {"solution": solution, "planner": result.planner, "seed": result.seed, "time [s]": round(result.time, 6)}
    return write_problem_replay(path, result.setup.problem, result.trajectory, tree=snapshot, extra=extra)


def cmd_plan(args: argparse.Namespace) -> int:
    from ompl_taskspace.plan import plan

    if args.json:
        _quiet_ompl("none")
    overrides = _key_values(args.set, "--set")
    params = _key_values(args.param, "--param")
    for option, given in (("--rrd", args.rrd), ("--npz", args.npz)):  # before planning, not after
        if given is not None:
            check_output_file(option, given)
    result = plan(args.problem, overrides, planner=args.planner, planner_params=params, time=args.time, seed=args.seed)
    written: list[str] = []
    if args.rrd:
        written.append(str(_write("--rrd", args.rrd, lambda: _write_replay(result, args.rrd, args.tree))))
    unwritten = None
    if args.npz and result.trajectory is not None:
        traj = result.trajectory
        Path(args.npz).parent.mkdir(parents=True, exist_ok=True)
        written.append(str(_write("--npz", args.npz, lambda: traj.save(args.npz))))
    elif args.npz:  # said, not silent: a file of an earlier run there is not this run's
        unwritten = f"--npz: no path (not even an approximate one), so {args.npz} was not written"
    if args.json:
        print(json.dumps(result.as_json()))
    else:
        print(result.summary())
        for w in written:
            print(f"wrote {w}")
    if unwritten:
        print(unwritten, file=sys.stderr)
    return 0 if not args.require_solution or result.exact else 1  # an approximate path is no solution


# ---------------------------------------------------------------------------- demo
def cmd_demo(args: argparse.Namespace) -> int:
    from ompl_taskspace.plan import plan
    from ompl_taskspace.problems import problem_spec

    out = check_output_folder("--out", args.out)
    problem, overrides, planner = "arm", {"n_links": str(args.n_links)}, "tsrrt"
    problem_spec(problem).param("n_links").parse(overrides["n_links"], "--n-links")  # named as the user gave it
    print(f"demo: planning '{problem}' {overrides} with {planner} (limit {args.time:g} s, seed {args.seed})")
    result = plan(problem, overrides, planner=planner, time=args.time, seed=args.seed)
    print(result.summary())
    if result.trajectory is None:
        raise OmplTaskspaceError(f"the demo found no solution in {args.time:g} s; try --time {2 * args.time:g}")
    traj = result.trajectory
    rrd = _write("--out", args.out, lambda: _write_replay(result, str(out / f"{problem}_{planner}.rrd")))
    npz = _write("--out", args.out, lambda: traj.save(out / f"{problem}_{planner}.npz"))
    print(f"wrote the replay to {rrd.resolve()}")
    print(f"wrote the trajectory to {npz.resolve()}")
    print(f"open the replay with: {PROG} replay {rrd}")
    return 0


# ---------------------------------------------------------------------------- replay
def cmd_replay(args: argparse.Namespace) -> int:
    from ompl_taskspace.replay import open_viewer

    print(open_viewer(args.file))
    return 0


# ---------------------------------------------------------------------------- arena
def cmd_arena(args: argparse.Namespace) -> int:
    from ompl_taskspace.benchmark.arena import open_arena

    open_arena(args.database)
    return 0


# ---------------------------------------------------------------------------- crawl
def cmd_crawl(args: argparse.Namespace) -> int:
    """The crawl of a quadruped over flat or rough blocks (:mod:`ompl_taskspace.locomotion.quadruped.crawl_robot`)."""
    from ompl_taskspace.locomotion.quadruped.crawl_robot import crawl_terrain, run_crawl
    from ompl_taskspace.locomotion.quadruped.quadrupeds import load_quadruped

    if args.cycles < 1:
        raise InvalidValueError("--cycles", args.cycles, "a positive integer")
    if not 0 <= args.seed < 2**63:
        raise InvalidValueError("--seed", args.seed, "an integer in [0, 2^63)")
    if args.rrd is not None:
        check_output_file("--rrd", args.rrd)
    feet = None
    if args.feet is not None:
        feet = [f.strip() for f in args.feet.split(",") if f.strip()]
        if len(feet) != 4:
            raise InvalidValueError("--feet", args.feet, "four foot frame names separated by commas")
    for folder in args.package_dir or ():  # as the urdf problem's package_dirs: a folder that is not there is refused
        if not Path(folder).is_dir():
            raise InvalidValueError("--package-dir", folder, "an existing folder of package:// meshes")
    quadruped = load_quadruped(args.robot, srdf=args.srdf, feet=feet, package_dirs=args.package_dir or ())
    terrain = crawl_terrain(quadruped, args.terrain, args.seed)
    summary, result = run_crawl(quadruped, terrain, kind=args.terrain, seed=args.seed, cycles=args.cycles)
    written = None
    if args.rrd:
        from ompl_taskspace.replay.crawl import write_crawl_replay

        written = _write(
            "--rrd", args.rrd, lambda: write_crawl_replay(args.rrd, quadruped.robot, terrain, result, every=10)
        )
    if args.json:
        out = summary.as_dict()
        out.update(foot_frames=list(quadruped.foot_frames), posture=quadruped.posture_source)
        if written is not None:
            out["rrd"] = str(written)
        print(json.dumps(out))
    else:
        print(f"feet: {', '.join(quadruped.foot_frames)}   standing posture: {quadruped.posture_source}")
        print(summary.text())
        if written is not None:
            print(f"wrote {written}")
    return 0


# ---------------------------------------------------------------------------- parser
class _OneLineErrors(argparse.ArgumentParser):
    """An ``ArgumentParser`` whose usage errors are one line (``argparse`` prints the usage first)."""

    def error(self, message: str) -> NoReturn:
        self.exit(2, f"{self.prog}: error: {message} (see {self.prog} --help)\n")


def build_parser() -> argparse.ArgumentParser:
    parser = _OneLineErrors(
        prog=PROG,
        description="Task-space (TS-RRT) and reachability-guided (RG-RRT) planning on OMPL, with Pinocchio/coal robots.",
    )
    parser.add_argument("--debug", action="store_true", help="show tracebacks of errors")
    parser.add_argument(
        "--log-level", choices=("debug", "info", "warn", "none"), default="warn", help="OMPL's log level (default warn)"
    )
    # the same two options after the subcommand (ompl-taskspace plan ... --debug)
    common = _OneLineErrors(add_help=False)
    common.add_argument("--debug", action="store_true", default=argparse.SUPPRESS, help="show tracebacks of errors")
    common.add_argument(
        "--log-level", choices=("debug", "info", "warn", "none"), default=argparse.SUPPRESS, help="OMPL's log level"
    )
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", parser_class=_subparser_class(common))
    sub.required = True

    p = sub.add_parser("list", help="list problems, robots and planners")
    p.add_argument("what", nargs="?", choices=("problems", "robots", "planners"), help="only this kind")
    p.add_argument("--params", action="store_true", help="also list every parameter")
    p.set_defaults(func=cmd_list)

    p = sub.add_parser("plan", help="solve one planning query")
    p.add_argument("problem", help="a problem name (see 'list') or a .cfg file with a [problem] section")
    p.add_argument("--set", action="append", metavar="KEY=VALUE", help="override a problem parameter (repeatable)")
    p.add_argument("--planner", default="rrt", help="planner name (default rrt; see 'list planners')")
    p.add_argument("--param", action="append", metavar="KEY=VALUE", help="set a planner parameter (repeatable)")
    p.add_argument("--time", type=float, default=10.0, help="time limit in seconds (default 10)")
    p.add_argument("--seed", type=int, default=None, help="random seed (OMPL's RNG and the Python planners)")
    p.add_argument(
        "--rrd",
        metavar="FILE",
        help="write a Rerun replay: the motion (the best approximate one when unsolved, marked so), the tree",
    )
    p.add_argument(
        "--tree",
        action=argparse.BooleanOptionalAction,
        default=None,
        help=f"draw the planner's tree in the replay (default: when it has at most {TREE_NODE_LIMIT} nodes)",
    )
    p.add_argument("--npz", metavar="FILE", help="write the trajectory arrays")
    p.add_argument("--json", action="store_true", help="print one JSON object instead of text")
    p.add_argument(
        "--require-solution",
        action="store_true",
        help="exit 1 unless an exact solution was found (an approximate path is not one)",
    )
    p.set_defaults(func=cmd_plan)

    p = sub.add_parser("demo", help="plan a default problem and write a replay file")
    p.add_argument("--out", default=DEFAULT_DEMO_OUT, help=f"output folder (default ./{DEFAULT_DEMO_OUT})")
    p.add_argument("--time", type=float, default=30.0, help="time limit in seconds (default 30)")
    p.add_argument("--seed", type=int, default=1, help="random seed (default 1)")
    p.add_argument("--n-links", type=int, default=200, help="arm links for the TS-RRT demo (default 200)")
    p.set_defaults(func=cmd_demo)

    p = sub.add_parser("replay", help="open a .rrd replay in the Rerun viewer (or say where it is)")
    p.add_argument("file", help="the .rrd file")
    p.set_defaults(func=cmd_replay)

    p = sub.add_parser("crawl", help="a quadruped crawls over flat or rough blocks (thesis ch. 3), with a replay")
    p.add_argument(
        "--robot", default="littledog", help="littledog, an example-robot-data quadruped (solo12, go1, ...) or a URDF"
    )
    p.add_argument("--srdf", metavar="FILE", help="SRDF whose 'standing' configuration is the start posture")
    p.add_argument("--feet", metavar="FL,FR,HL,HR", help="the four foot frames (default: the four leaf links)")
    p.add_argument("--package-dir", action="append", metavar="DIR", help="folder of package:// meshes (repeatable)")
    p.add_argument("--terrain", choices=("flat", "rough"), default="flat", help="block terrain (default flat)")
    p.add_argument("--seed", type=int, default=1000, help="seed of the rough terrain (default 1000)")
    p.add_argument("--cycles", type=int, default=2, help="gait cycles, each moving all four legs (default 2)")
    p.add_argument("--rrd", metavar="FILE", help="write a Rerun replay with the robot's visual meshes")
    p.add_argument("--json", action="store_true", help="print one JSON object instead of text")
    p.set_defaults(func=cmd_crawl)

    p = sub.add_parser("arena", help="serve a benchmark database in Planner Arena (http://127.0.0.1:8888)")
    p.add_argument("database", help="the NAME.db file 'bench' wrote")
    p.set_defaults(func=cmd_arena)

    try:
        from ompl_taskspace.benchmark import add_bench_subparser
    except ImportError:
        pass
    else:
        add_bench_subparser(sub)
    return parser


def _subparser_class(common: argparse.ArgumentParser) -> type[argparse.ArgumentParser]:
    class _Sub(_OneLineErrors):
        def __init__(self, *a: Any, **kw: Any) -> None:
            kw.setdefault("parents", [common])
            super().__init__(*a, **kw)

    return _Sub


def main(argv: Sequence[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    if not args.debug and argv is None:
        silence_exit_noise()
    try:
        _quiet_ompl(args.log_level)
        return int(args.func(args) or 0)
    except OmplTaskspaceError as exc:
        if args.debug:
            traceback.print_exc()
        print(f"{PROG}: error: {exc}", file=sys.stderr)
        return 2
    except BrokenPipeError:  # output piped into a program that stopped reading (| head)
        return 0
    except KeyboardInterrupt:
        print(f"{PROG}: interrupted", file=sys.stderr)
        return 130
    except Exception as exc:  # an internal error: still one readable line without --debug
        if args.debug:
            traceback.print_exc()
        print(
            f"{PROG}: internal error: {type(exc).__name__}: {exc} (run with --debug for the traceback)", file=sys.stderr
        )
        return 3


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
