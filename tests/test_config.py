"""OMPL.app-style ``.cfg`` files: parsing with line numbers, and problems built from them.

Every :class:`~ompl_taskspace.core.exceptions.ConfigError` names the file and the line (and the key
when there is one), so a user can go straight to the mistake.
"""

from __future__ import annotations

import math
import textwrap

import numpy as np
import pytest

from ompl_taskspace.config import parse_config, problem_from_config, problem_overrides, read_config
from ompl_taskspace.core.exceptions import ConfigError
from ompl_taskspace.core.problem import TaskGoal
from ompl_taskspace.setup import make_setup
from ompl_taskspace.spaces.task_space import FramePosition


def write(tmp_path, text, name="problem.cfg"):
    path = tmp_path / name
    path.write_text(textwrap.dedent(text).lstrip("\n"))
    return path


def config_error(path, extra=None):
    with pytest.raises(ConfigError) as info:
        problem_from_config(read_config(path), extra)
    return info.value


# ---------------------------------------------------------------------------- parsing
def test_entries_keep_sections_and_line_numbers(tmp_path):
    path = write(
        tmp_path,
        """
        # OMPL.app style
        [problem]
        name = pendulum
        ; another comment
        torque_limit: 3.5
        obstacles = circle(0, -0.5, 0.1);
            circle(0.5, 0, 0.1)

        [planner]
        rrt =
        rrt =
        [benchmark]
        time = 5
        """,
    )
    cfg = read_config(path)
    assert [(e.section, e.key, e.line) for e in cfg] == [
        ("problem", "name", 3),
        ("problem", "torque_limit", 5),
        ("problem", "obstacles", 6),
        ("planner", "rrt", 10),
        ("planner", "rrt", 11),
        ("benchmark", "time", 13),
    ]
    assert cfg.section("problem")[1].value == "3.5"
    assert cfg.section("problem")[2].value == "circle(0, -0.5, 0.1); circle(0.5, 0, 0.1)"  # continuation
    assert cfg.has_section("benchmark") and not cfg.has_section("other")


def test_unknown_section_names_file_and_line(tmp_path):
    path = write(tmp_path, "[problem]\nname = pendulum\n[planer]\nrrt =\n")
    with pytest.raises(ConfigError) as info:
        read_config(path)
    err = info.value
    assert (err.path, err.line) == (str(path), 3)
    msg = str(err)
    assert msg.startswith(f"{path}:3: ")
    assert "unknown section [planer]" in msg and "problem, benchmark, planner" in msg


def test_unknown_key_names_file_line_and_key(tmp_path):
    path = write(tmp_path, "[problem]\nname = pendulum\n\ntorque = 3\n")
    err = config_error(path)
    assert (err.path, err.line, err.key) == (str(path), 4, "torque")
    msg = str(err)
    assert msg.startswith(f"{path}:4: key 'torque': ")
    assert "unknown parameter" in msg and "'pendulum'" in msg and "'torque'" in msg
    assert "torque_limit" in msg and "damping" in msg  # lists the valid keys


@pytest.mark.parametrize(
    ("line", "key", "words"),
    [
        ("torque_limit = abc", "torque_limit", "expected a number"),
        ("torque_limit = -1", "torque_limit", "in [1e-09, 1000000000.0]"),
        ("model = spring", "model", "one of point, rod"),
        ("self_collision = maybe", "self_collision", "true or false"),
        ("goal = 1 2 3", "goal", "2 numbers"),
        ("obstacles = circle(0, 0)", "obstacles", "'r' is missing"),
        ("obstacles = circle(0, 0, 0.1); cone(1, 2)", "obstacles", "unknown obstacle kind 'cone'"),
        ("obstacles = circle(0, 0, x)", "obstacles", "'x' for 'circle.r': expected a number"),
        ("start = 0 0 0", "start", "2 values (joint0, joint0/velocity)"),
    ],
)
def test_bad_value_names_file_line_and_key(tmp_path, line, key, words):
    path = write(tmp_path, f"[problem]\nname = pendulum\ndamping = 0.2\n{line}\n")
    err = config_error(path)
    assert (err.path, err.line, err.key) == (str(path), 4, key)
    msg = str(err)
    assert msg.startswith(f"{path}:4: key '{key}': ")
    assert words in msg, msg


def test_duplicate_key_names_both_lines(tmp_path):
    path = write(tmp_path, "[problem]\nname = pendulum\ntorque_limit = 1\ndamping = 0\ntorque_limit = 2\n")
    err = config_error(path)
    assert (err.line, err.key) == (5, "torque_limit")
    assert str(err) == f"{path}:5: key 'torque_limit': given twice in [problem] (first at line 3)"


@pytest.mark.parametrize(
    ("text", "line", "words"),
    [
        ("name = pendulum\n", 1, "comes before any [section] header"),
        ("[problem]\nname pendulum\n", 2, "expected 'key = value'"),
        ("[problem]\nname = pendulumm\n", 2, "unknown problem 'pendulumm'"),
        ("[problem]\nname = pendulum\nrobot = arm.urdf\n", 3, "cannot be combined with name = pendulum"),
    ],
)
def test_malformed_files(tmp_path, text, line, words):
    path = write(tmp_path, text)
    with pytest.raises(ConfigError) as info:
        problem_from_config(read_config(path))
    assert info.value.line == line
    assert str(info.value).startswith(f"{path}:{line}: ")
    assert words in str(info.value)


def test_missing_problem_and_missing_file(tmp_path):
    with pytest.raises(ConfigError, match=r"there is no \[problem\] section"):
        problem_from_config(read_config(write(tmp_path, "[planner]\nrrt =\n")))
    with pytest.raises(ConfigError, match=r"\[problem\] needs 'name = <problem>'"):
        problem_from_config(read_config(write(tmp_path, "[problem]\ntorque_limit = 2\n")))
    with pytest.raises(ConfigError, match="no such file"):
        read_config(tmp_path / "absent.cfg")


def test_parse_config_without_a_file():
    cfg = parse_config("[problem]\nname = car\n", "inline.cfg")
    assert problem_overrides(cfg) == ("car", {}, {})


# ---------------------------------------------------------------------------- problems
def test_named_problem_with_overrides(tmp_path):
    path = write(
        tmp_path,
        """
        [problem]
        name = pendulum
        torque_limit = 0.5
        model = rod
        start = pi/4 0
        goal_radius = 0.2
        integrator = rk4
        """,
    )
    problem = problem_from_config(read_config(path))
    assert problem.name == "pendulum"
    np.testing.assert_allclose(problem.dynamics.control_high, [0.5])
    np.testing.assert_allclose(problem.start, [math.pi / 4, 0.0])
    assert problem.goal.radius == 0.2
    assert problem.params["model"] == "rod" and problem.params["integrator"] == "rk4"
    assert problem.params["damping"] == 0.1  # defaults stay
    assert "rk4" in problem.dynamics.describe()


def test_extra_overrides_win_over_the_file(tmp_path):
    path = write(tmp_path, "[problem]\nname = arm\nn_links = 4\nobstacles = none\n")
    problem = problem_from_config(read_config(path), {"n_links": "7"})
    assert problem.robot.n_dofs == 7 and problem.world.obstacles == []


URDF = """<?xml version="1.0"?>
<robot name="cfg_arm">
  <link name="base"/>
  <link name="upper"><inertial><mass value="1"/><inertia ixx="0.01" iyy="0.01" izz="0.01" ixy="0" ixz="0" iyz="0"/></inertial>
    <collision><origin xyz="0.2 0 0" rpy="0 1.5707963 0"/><geometry><cylinder radius="0.02" length="0.4"/></geometry></collision>
  </link>
  <link name="lower"><inertial><mass value="1"/><inertia ixx="0.01" iyy="0.01" izz="0.01" ixy="0" ixz="0" iyz="0"/></inertial>
    <collision><origin xyz="0.2 0 0" rpy="0 1.5707963 0"/><geometry><cylinder radius="0.02" length="0.4"/></geometry></collision>
  </link>
  <link name="tip"/>
  <joint name="j1" type="revolute"><parent link="base"/><child link="upper"/><axis xyz="0 0 1"/>
    <limit lower="-3" upper="3" effort="2" velocity="1"/></joint>
  <joint name="j2" type="revolute"><parent link="upper"/><child link="lower"/><origin xyz="0.4 0 0"/><axis xyz="0 0 1"/>
    <limit lower="-3" upper="3" effort="2" velocity="1"/></joint>
  <joint name="tip_joint" type="fixed"><parent link="lower"/><child link="tip"/><origin xyz="0.4 0 0"/></joint>
</robot>
"""


def test_problem_from_parts_with_a_urdf_next_to_the_cfg(tmp_path, monkeypatch):
    folder = tmp_path / "problems"
    folder.mkdir()
    (folder / "arm.urdf").write_text(URDF)
    path = write(
        folder,
        """
        [problem]
        robot = arm.urdf
        frame = tip
        task_axes = xy
        goal_position = 0.0 0.6
        goal_radius = 0.1
        start = 0.3 0.2
        obstacles = circle(-0.5, -0.5, 0.1)
        """,
    )
    monkeypatch.chdir(tmp_path)  # the URDF path is relative to the .cfg's folder, not the cwd
    problem = problem_from_config(read_config(path))
    assert problem.name == "urdf"
    assert problem.robot.name == "cfg_arm"
    assert problem.robot.source == str(folder.resolve() / "arm.urdf")
    assert [d.name for d in problem.robot.dofs] == ["j1", "j2"]
    assert isinstance(problem.task_space, FramePosition) and problem.task_space.dimension == 2
    assert isinstance(problem.goal, TaskGoal)
    np.testing.assert_allclose(problem.goal.center, [0.0, 0.6])
    x = np.array([0.3, 0.2])
    expected = 0.4 * np.array([math.cos(0.3) + math.cos(0.5), math.sin(0.3) + math.sin(0.5)])
    np.testing.assert_allclose(problem.task_space.project(x), expected, atol=1e-12)
    np.testing.assert_allclose(problem.dynamics.control_high, [1.0, 1.0])  # the URDF's velocity limits
    assert len(problem.world.obstacles) == 1
    make_setup(problem)  # a valid start: the setup builds


def test_problem_from_parts_errors_name_the_line(tmp_path):
    (tmp_path / "arm.urdf").write_text(URDF)
    err = config_error(write(tmp_path, "[problem]\nrobot = arm.urdf\nframe = hand\ngoal_position = 0 0.6\n"))
    assert "unknown frame 'hand'" in str(err) and "tip" in str(err)
    assert str(err).startswith(str(tmp_path / "problem.cfg"))
    err = config_error(write(tmp_path, "[problem]\nrobot = missing.urdf\ngoal = 0 0\n"))
    assert "no such file" in str(err) and "missing.urdf" in str(err)
    err = config_error(write(tmp_path, "[problem]\nrobot = arm.urdf\ngoal_position = 0 0.6\n"))
    assert err.line == 3 and err.key == "goal_position" and "frame" in str(err)


def test_a_section_given_twice_is_refused(tmp_path):
    # its keys were merged into the first silently (a pasted [planner] block ran with the other's options)
    from ompl_taskspace.config import read_config
    from ompl_taskspace.core.exceptions import ConfigError

    path = tmp_path / "twice.cfg"
    path.write_text("[problem]\nname = pendulum\n[planner]\nrrt =\n[problem]\ntorque_limit = 3\n")
    with pytest.raises(ConfigError, match=r"twice\.cfg:5: .*section \[problem\] appears twice \(first at line 1\)"):
        read_config(path)
