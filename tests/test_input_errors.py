"""Every user error ends with exit 2 and one line naming the key or file and the reason; inputs are bounded.

The table reproduces the bad inputs found by trying the CLI with malformed values (each of
them used to end as an internal error, exit 3, or to be accepted silently); each case runs
``ompl-taskspace plan ...`` or ``bench --dry-run`` in-process and fails before any planning.
"""

from __future__ import annotations

import math
import os
from collections.abc import Callable
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from ompl_taskspace.cli import main
from ompl_taskspace.config import parse_config
from ompl_taskspace.core.exceptions import InvalidProblemError, InvalidValueError, RobotModelError
from ompl_taskspace.core.numbers import MAX_DEPTH, MAX_VECTOR_LENGTH, NumberError, eval_number, parse_floats
from ompl_taskspace.core.params import MAX_MAGNITUDE, Param
from ompl_taskspace.core.world import parse_obstacles
from ompl_taskspace.problems import PROBLEMS, make_problem
from ompl_taskspace.robots.chain import chain_urdf, rod
from ompl_taskspace.setup import make_setup

BENCH = """[problem]
name = pendulum
{problem}
[benchmark]
time_limit = 1
run_count = 2
{bench}
[planner]
rrt =
"""


def bench_cfg(tmp: Path, problem: str = "", bench: str = "", replace: tuple[str, str] = ("", "")) -> str:
    path = tmp / "b.cfg"
    text = BENCH.format(problem=problem, bench=bench)
    if replace[0]:
        text = text.replace(*replace)
    path.write_text(text, encoding="utf-8")
    return str(path)


def two_link_urdf(tmp: Path, old: str = "", new: str = "", name: str = "two.urdf") -> str:
    text = chain_urdf("two", [rod(0.5, 1.0), rod(0.5, 1.0)])
    text = text.decode() if isinstance(text, bytes) else text
    if old:
        assert old in text
        text = text.replace(old, new)
    path = tmp / name
    path.write_text(text)
    return str(path)


def zero_mass(text: str) -> str:
    return text.replace('<mass value="1.0"/>', '<mass value="0.0"/>').replace("0.020833333333333332", "0.0")


PLAN = ["plan", "pendulum", "--time", "0.01"]
ARM = ["plan", "arm", "--time", "0.01"]
URDF = ["plan", "urdf", "--time", "0.01", "--set", "goal=1 1 0 0", "--set", "mode=dynamic", "--set"]

#: (case, argv builder from a temporary folder, words the one error line must contain)
CASES: list[tuple[str, Callable[[Path], list[str]], list[str]]] = [
    ("n_links=inf", lambda t: [*ARM, "--set", "n_links=inf"], ["'n_links'", "not a finite integer"]),
    ("complex", lambda t: [*PLAN, "--set", "torque_limit=(-1)**0.5"], ["'torque_limit'", "not a real number"]),
    ("5000 unary minus", lambda t: [*PLAN, "--set", "torque_limit=" + "-" * 5000 + "1"], ["'torque_limit'", "longer"]),
    ("deep nesting", lambda t: [*PLAN, "--set", "torque_limit=" + "(" * 80 + "1" + ")" * 80], ["nested deeper"]),
    ("seed too large", lambda t: [*PLAN, "--seed", "99999999999999999999999"], ["'seed'", "18446744073709551615"]),
    ("seed 0", lambda t: [*PLAN, "--seed", "0"], ["'seed'", "ignores a seed of 0"]),
    ("--time 1e308", lambda t: ["plan", "pendulum", "--time", "1e308"], ["'time'", "604800"]),
    ("--time nan", lambda t: ["plan", "pendulum", "--time", "nan"], ["'time'"]),
    ("seed negative", lambda t: [*PLAN, "--seed", "-1"], ["'seed'"]),
    ("demo --out a file", lambda t: ["demo", "--out", str(t / "f"), "--time", "0.01"], ["--out", "is a file"]),
    ("demo --out /proc", lambda t: ["demo", "--out", "/proc/ompl_taskspace_x", "--time", "0.01"], ["--out"]),
    ("--npz under a file", lambda t: [*PLAN, "--npz", str(t / "f" / "x.npz")], ["--npz", "is a file"]),
    ("--rrd a folder", lambda t: [*PLAN, "--rrd", str(t)], ["--rrd", "is a folder"]),
    (
        "--npz on a pseudo filesystem",
        lambda t: [*PLAN, "--npz", "/proc/ompl_taskspace_x.npz"],
        ["--npz", "cannot write"],
    ),
    ("--scheduler garbage", lambda t: ["bench", bench_cfg(t), "--scheduler", "garbage"], ["--scheduler", "garbage"]),
    ("circle(nan,..)", lambda t: [*ARM, "--set", "obstacles=circle(nan,0,0.1)"], ["'obstacles'", "circle.u", "NaN"]),
    ("circle(inf,..)", lambda t: [*ARM, "--set", "obstacles=circle(inf,0,0.1)"], ["circle.u", "finite"]),
    ("torque_limit=inf", lambda t: [*PLAN, "--set", "torque_limit=inf"], ["'torque_limit'", "1000000000.0"]),
    ("torque_limit=1e308", lambda t: [*PLAN, "--set", "torque_limit=1e308"], ["'torque_limit'", "1000000000.0"]),
    ("acrobot torque inf", lambda t: ["plan", "acrobot", "--set", "torque_limit=inf"], ["'torque_limit'"]),
    ("max_control_steps=1e308", lambda t: [*PLAN, "--set", "max_control_steps=1e308"], ["'max_control_steps'"]),
    ("car speed 1e308", lambda t: ["plan", "car", "--set", "speed_limit=1e308"], ["'speed_limit'"]),
    ("car bounds 1e308", lambda t: ["plan", "car", "--set", "bounds=0 1e308 0 10"], ["'bounds'"]),
    ("n_links=0x10", lambda t: [*ARM, "--set", "n_links=0x10"], ["'n_links'", "hexadecimal"]),
    ("n_links=1_0", lambda t: [*ARM, "--set", "n_links=1_0"], ["'n_links'", "underscores"]),
    ("start=0,,0", lambda t: [*PLAN, "--set", "start=0,,0"], ["'start'", "entry 2 is empty"]),
    ("start=0,", lambda t: [*PLAN, "--set", "start=0,"], ["'start'", "trailing comma"]),
    ("obstacles=;;;", lambda t: [*PLAN, "--set", "obstacles=;;;"], ["'obstacles'", "empty one"]),
    ("repeated keyword", lambda t: [*ARM, "--set", "obstacles=circle(r=0.1,u=0,w=2,r=5)"], ["circle.r", "twice"]),
    ("positional after keyword", lambda t: [*ARM, "--set", "obstacles=circle(u=0,1,0.1)"], ["positional"]),
    ("empty argument", lambda t: [*ARM, "--set", "obstacles=circle(0,,0.1)"], ["argument 2 is empty"]),
    (
        "negative link mass",
        lambda t: [*URDF, "robot=" + two_link_urdf(t, '<mass value="1.0"/>', '<mass value="-1"/>')],
        ["two.urdf", "link 'link0'", "negative"],
    ),
    ("zero link mass, dynamic", lambda t: [*URDF, "robot=" + _zero_mass_urdf(t)], ["'robot'", "joint0", "move none"]),
    (
        "zero joint axis",
        lambda t: [*URDF, "robot=" + two_link_urdf(t, '<axis xyz="0.0 0.0 1.0"/>', '<axis xyz="0 0 0"/>')],
        ["two.urdf", "joint 'joint0'", "zero vector"],
    ),
    (
        "URDF effort 1e308",
        lambda t: [*URDF, "robot=" + two_link_urdf(t, 'effort="1.0"', 'effort="1e308"')],
        ["effort", "joint0"],
    ),
    (
        "URDF NaN origin",
        lambda t: [*URDF, "robot=" + two_link_urdf(t, 'xyz="0.5 0.0 0.0" rpy', 'xyz="nan 0 0" rpy')],
        ["two.urdf", "<origin", "finite"],
    ),
    (
        "target 150%",
        lambda t: ["bench", bench_cfg(t, bench="target.rrt.success = 150%"), "--dry-run"],
        ["b.cfg", "target.rrt.success", "[0, 1]"],
    ),
    (
        "target inf",
        lambda t: ["bench", bench_cfg(t, bench="target.rrt.time_median_max = inf"), "--dry-run"],
        ["target.rrt.time_median_max", "finite"],
    ),
    (
        "ratio target 0",
        lambda t: ["bench", bench_cfg(t, bench="target.rrt.time_median_ratio_max = 0"), "--dry-run"],
        ["ratio target is positive"],
    ),
    (
        "bench time_limit=inf",
        lambda t: ["bench", bench_cfg(t, replace=("time_limit = 1", "time_limit = inf")), "--dry-run"],
        ["b.cfg", "'time_limit'", "604800"],
    ),
    ("bench --time inf", lambda t: ["bench", bench_cfg(t), "--time", "inf", "--dry-run"], ["--time", "604800"]),
    (
        "run_count=1e12",
        lambda t: ["bench", bench_cfg(t, replace=("run_count = 2", "run_count = 1e12")), "--dry-run"],
        ["b.cfg", "'run_count'", "100000"],
    ),
    ("--runs 1e12", lambda t: ["bench", bench_cfg(t), "--runs", "1000000000000", "--dry-run"], ["--runs", "100000"]),
    (
        "sweep too large",
        lambda t: [
            "bench",
            bench_cfg(
                t,
                problem="mass = "
                + ", ".join(f"{1 + i / 1e3}" for i in range(200))
                + "\nlength = "
                + ", ".join(f"{1 + i / 1e3}" for i in range(200)),
            ),
            "--dry-run",
        ],
        ["200 (mass) x 200 (length) = 40000 experiments"],
    ),
    (
        "total runs",
        lambda t: [
            "bench",
            bench_cfg(
                t,
                problem="mass = " + ", ".join(f"{1 + i / 1e3}" for i in range(5000)),
                replace=("run_count = 2", "run_count = 1000"),
            ),
            "--dry-run",
        ],
        ["5000000 runs", "1000000"],
    ),
    (
        "repeat(v, 1e7)",
        lambda t: [*PLAN, "--set", "start=repeat(0,1e7)"],
        ["'start'", f"more than {MAX_VECTOR_LENGTH}"],
    ),
    (
        "repeat(v, 1e7), known length",
        lambda t: [*PLAN, "--set", "goal=repeat(0,1e7)"],
        ["'goal'", "more than 2 values"],
    ),
    (
        "repeat(v, 1e15)",
        lambda t: [*ARM, "--set", "start=repeat(0,1e15)"],
        ["'start'", f"more than {MAX_VECTOR_LENGTH}"],
    ),
    ("vector longer than the robot", lambda t: [*ARM, "--set", "start=repeat(0,50)"], ["'start'", "10 values"]),
    (
        "goal beyond the reach",
        lambda t: [
            "plan",
            "urdf",
            "--set",
            "robot=planar_arm",
            "--set",
            "frame=tip",
            "--set",
            "task_axes=xy",
            "--set",
            "goal_position=0.9 0.9",
        ],
        ["goal", "1.273", "refused before planning"],
    ),
    (
        "goal outside the task bounds",
        lambda t: [
            "plan",
            "urdf",
            "--set",
            "robot=planar_arm",
            "--set",
            "frame=tip",
            "--set",
            "task_axes=xy",
            "--set",
            "goal_position=3.5 0",
        ],
        ["goal", "bounds", "refused before planning"],
    ),
]


def _zero_mass_urdf(tmp: Path) -> str:
    path = Path(two_link_urdf(tmp))
    path.write_text(zero_mass(path.read_text()))
    return str(path)


@pytest.mark.parametrize(("argv", "words"), [(c[1], c[2]) for c in CASES], ids=[c[0] for c in CASES])
def test_user_error_exits_2_with_one_line_naming_the_input(
    argv: Callable[[Path], list[str]], words: list[str], tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    (tmp_path / "f").write_text("a file")
    args = argv(tmp_path)
    try:
        code = main(args)
    except SystemExit as exc:  # argparse's own errors
        code = exc.code
    _, err = capsys.readouterr()
    lines = [line for line in err.strip().splitlines() if line.strip()]
    assert code == 2, err
    assert len(lines) == 1, err
    assert "internal error" not in err and "Traceback" not in err
    for word in words:
        assert word in lines[0], (word, lines[0])


# ---------------------------------------------------------------------------- numbers
@pytest.mark.parametrize(
    ("text", "value"),
    [("2", 2.0), ("-3*pi/4", -3 * math.pi / 4), ("2**-1", 0.5), ("-2**2", -4.0), ("(1+2)*3", 9.0), ("1e-3", 1e-3),
     ("+-1", -1.0), (" 3 ", 3.0), ("-inf", -math.inf), ("tau/2", math.pi), ("(" * MAX_DEPTH + "1" + ")" * MAX_DEPTH, 1.0)],
)  # fmt: skip
def test_numbers_that_are_read(text: str, value: float) -> None:
    assert eval_number(text) == value


@pytest.mark.parametrize(
    ("text", "reason"),
    [("0x10", "hexadecimal"), ("0o7", "hexadecimal"), ("0b1", "hexadecimal"), ("1_000", "underscores"),
     ("(-1)**0.5", "not a real number"), ("1e400", "too large"), ("1e308*10", "too large"), ("10**400", "too large"),
     ("1/0", "division by zero"), ("nan", "NaN"), ("1.2.3", "malformed"), ("2pi", "malformed"), ("abc", "unknown name"),
     ("(1", "not closed"), ("1)", "unexpected"), ("", "empty"), ("-" * (MAX_DEPTH + 1) + "1", "nested deeper"),
     ("(" * (MAX_DEPTH + 1) + "1" + ")" * (MAX_DEPTH + 1), "nested deeper"), ("1" * 2000, "longer")],
)  # fmt: skip
def test_numbers_that_are_refused_say_why(text: str, reason: str) -> None:
    with pytest.raises(NumberError) as info:
        eval_number(text)
    assert reason in info.value.reason


@settings(max_examples=60, deadline=None)
@given(st.lists(st.floats(allow_nan=False, allow_infinity=False), max_size=20), st.sampled_from([" ", ", ", ",", "  "]))
def test_written_floats_read_back_exactly(values: list[float], sep: str) -> None:
    # repr gives the shortest text that reads back to the same double; every such text is a number here
    assert parse_floats(sep.join(repr(v) for v in values)) == values
    for v in values:
        assert eval_number(repr(v)) == v


def test_vectors_separators_and_repeat() -> None:
    assert parse_floats("0 1, 2") == [0.0, 1.0, 2.0]
    assert parse_floats("0,1 ,2") == [0.0, 1.0, 2.0]
    assert parse_floats("repeat( 1 , 3 ),4 pi/2") == [1.0, 1.0, 1.0, 4.0, math.pi / 2]
    assert parse_floats("  ") == []
    for text, reason in [("0,,0", "entry 2 is empty"), (",0", "entry 1 is empty"), ("0,", "trailing comma"),
                         ("repeat(1,2,3)", "two arguments"), ("repeat(1,-1)", "non-negative integer"),
                         ("repeat(1,2.5)", "non-negative integer"), ("1 (2", "not closed"), ("1 2)", "matching")]:  # fmt: skip
        with pytest.raises(NumberError) as info:
            parse_floats(text)
        assert reason in info.value.reason, (text, info.value.reason)


def test_vector_length_is_bounded_before_expansion() -> None:
    # 1e15 copies cannot exist in memory: the count is refused before any list is built
    with pytest.raises(NumberError, match="more than 3 values"):
        parse_floats("repeat(0, 1e15)", max_length=3)
    with pytest.raises(NumberError, match=f"more than {MAX_VECTOR_LENGTH} values"):
        parse_floats("1 repeat(0, 1e15)")
    with pytest.raises(NumberError, match="more than 2 values"):
        parse_floats("1 2 3", max_length=2)
    assert parse_floats("repeat(0.5, 3)", max_length=3) == [0.5] * 3


def test_long_vectors_parse_in_linear_time() -> None:
    # the former splitter rescanned the rest of the text at every separator (10 k values 0.95 s,
    # 40 k 13.2 s); the whole bound of values, plain and as expressions, now reads in one pass
    n = MAX_VECTOR_LENGTH
    assert parse_floats(" ".join(["0.5"] * n)) == [0.5] * n
    assert len(parse_floats(", ".join(["pi/2"] * (n // 4)))) == n // 4


def test_finite_params_refuse_infinity_and_huge_values() -> None:
    p = Param("x", "float", 1.0, "x", low=0.0, finite=True)
    for bad in ("inf", "1e308", str(2 * MAX_MAGNITUDE), "-1"):
        with pytest.raises(InvalidValueError, match="'x'"):
            p.parse(bad)
    assert p.parse(str(MAX_MAGNITUDE)) == MAX_MAGNITUDE
    with_inf = Param("x", "float", 1.0, "x", low=0.0, finite=False)
    assert with_inf.parse("inf") == math.inf
    with pytest.raises(InvalidValueError):
        with_inf.parse("1e308")
    assert Param("x", "float", 1.0, "x").parse("1e308") == 1e308  # a bare Param (planner options) is unchanged
    with pytest.raises(InvalidValueError, match="'n'"):
        Param("n", "int", 1, "n", low=1, finite=True).parse("1e10")
    v = Param("v", "floats", None, "v", finite=True)
    with pytest.raises(InvalidValueError, match="'v'"):
        v.parse("0 inf")
    with pytest.raises(InvalidValueError, match="'v'"):
        Param("v", "floats", None, "v", length=2).parse(np.zeros(10**6))


def test_every_registered_problem_number_is_finite_unless_it_says_so() -> None:
    for name, spec in PROBLEMS.items():
        for p in spec.params:
            if p.kind in ("float", "int", "floats"):
                assert p.finite is not None, (name, p.name)
                if p.finite is False:  # only a joint limit may be inf (a continuous joint)
                    assert p.name == "joint_limit", (name, p.name)


# ---------------------------------------------------------------------------- files
def test_config_with_a_byte_order_mark_is_read(tmp_path: Path) -> None:
    cfg = parse_config("\ufeff[problem]\nname = pendulum\n")
    assert [(e.section, e.key, e.value) for e in cfg] == [("problem", "name", "pendulum")]
    path = tmp_path / "bom.cfg"
    path.write_text("[problem]\nname = pendulum\n[benchmark]\nrun_count = 1\n[planner]\nrrt =\n", encoding="utf-8-sig")
    assert path.read_bytes().startswith(b"\xef\xbb\xbf")
    assert main(["bench", str(path), "--dry-run", "--out", str(tmp_path / "out")]) == 0


@pytest.mark.parametrize(
    ("text", "words"),
    [(";;;", ["empty one"]), ("circle(0,0,0.1);;rect(0,0,1,1)", ["empty one"]), ("circle(0,0,0.1,r=1)", ["twice"]),
     ("circle(r=0.1,u=0,w=2,r=5)", ["circle.r", "twice"]), ("circle(0,,0.1)", ["argument 2 is empty"]),
     ("circle(nan,0,0.1)", ["circle.u", "NaN"]), ("circle(0,inf,0.1)", ["circle.w", "finite"]),
     ("box(0,0,0,1,1,1,yaw=1e999)", ["box.yaw", "too large"])],
)  # fmt: skip
def test_obstacles_refused(text: str, words: list[str]) -> None:
    with pytest.raises(InvalidValueError) as info:
        parse_obstacles(text)
    for word in words:
        assert word in str(info.value), (word, str(info.value))


def test_obstacles_accepted() -> None:
    assert [o.kind for o in parse_obstacles("circle(0.5, 0.3, 0.1);\nrect(0, 0, 1, 2, yaw=pi/4);")] == [
        "circle",
        "rect",
    ]
    assert parse_obstacles("rect(0, 0, 1, 2, yaw=pi/4)")[0]["yaw"] == pytest.approx(math.pi / 4)
    assert parse_obstacles(";") == []


def test_urdf_numbers_are_checked_in_every_mode(tmp_path: Path) -> None:
    for old, new, words in [
        ('<mass value="1.0"/>', '<mass value="-1"/>', "negative"),
        ('<axis xyz="0.0 0.0 1.0"/>', '<axis xyz="0 0 0"/>', "zero vector"),
        ('<axis xyz="0.0 0.0 1.0"/>', '<axis xyz="0 1"/>', "3 finite numbers"),
        ('effort="1.0"', 'effort="inf"', "finite"),
        ('velocity="10.0"', 'velocity="-1"', "negative"),
    ]:
        path = two_link_urdf(tmp_path, old, new)
        with pytest.raises(RobotModelError, match=words):
            make_problem("urdf", {"robot": path, "goal": "1 1"})
    # a massless model is fine for kinematic planning, refused for dynamics
    path = _zero_mass_urdf(tmp_path)
    assert make_problem("urdf", {"robot": path, "goal": "1 1"}).robot.n_dofs == 2
    with pytest.raises(InvalidValueError, match="move none"):
        make_problem("urdf", {"robot": path, "goal": "1 1 0 0", "mode": "dynamic"})


# ---------------------------------------------------------------------------- goals
@pytest.mark.parametrize(("goal", "ok"), [("0.5 0.5", True), ("0.7 0.7", True), ("0.75 0.75", False), ("0 1.2", False)])
def test_task_goal_out_of_reach_is_refused_before_planning(goal: str, ok: bool) -> None:
    # the 10-link arm's tip reaches 1 m: |(0.7, 0.7)| = 0.99 m is reachable, |(0.75, 0.75)| = 1.06 m is not
    # (goal_radius 0.05), and (0, 1.2) is also outside the task space's bounds [-1, 1]^2
    problem = make_problem(
        "urdf", {"robot": "planar_arm", "frame": "tip", "task_axes": "xy", "goal_position": goal, "obstacles": ""}
    )
    if ok:
        assert make_setup(problem) is not None
    else:
        with pytest.raises(InvalidProblemError, match="refused before planning"):
            make_setup(problem)


def test_output_folder_is_checked_before_planning(tmp_path: Path) -> None:
    if os.geteuid() == 0:
        pytest.skip("root writes into read-only folders")
    ro = tmp_path / "ro"
    ro.mkdir()
    ro.chmod(0o500)
    try:
        assert main([*PLAN, "--npz", str(ro / "x.npz")]) == 2
    finally:
        ro.chmod(0o700)
