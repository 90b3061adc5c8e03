"""Robots: URDF files load as robots, every way a URDF can be wrong gives a clear error."""

from __future__ import annotations

import math

import numpy as np
import pinocchio as pin
import pytest

from ompl_taskspace.core.exceptions import InvalidValueError, OmplTaskspaceError, RobotModelError, UnknownNameError
from ompl_taskspace.robots import (
    ROBOTS,
    load_urdf,
    make_acrobot,
    make_car,
    make_passive_arm,
    make_pendulum,
    make_planar_arm,
)
from ompl_taskspace.robots.chain import chain_urdf, point_mass, rod
from ompl_taskspace.spaces.task_space import FramePosition

INERTIAL = (
    '<inertial><origin xyz="0.25 0 0"/><mass value="1"/>'
    '<inertia ixx="0.001" iyy="0.02" izz="0.02" ixy="0" ixz="0" iyz="0"/></inertial>'
)
COLLISION = (
    '<collision><origin xyz="0.25 0 0" rpy="0 1.5707963 0"/>'
    '<geometry><cylinder radius="0.02" length="0.5"/></geometry></collision>'
)


def two_link_urdf(joint2_parent="link1", joint1_type="revolute", extra=""):
    return f"""<?xml version="1.0"?>
<robot name="two_link">
  <link name="base"/>
  <link name="link1">{INERTIAL}{COLLISION}</link>
  <link name="link2">{INERTIAL}{COLLISION}</link>
  <link name="hand"/>
  <joint name="shoulder" type="{joint1_type}">
    <parent link="base"/><child link="link1"/><axis xyz="0 0 1"/>
    <limit lower="-2.5" upper="2.5" effort="3" velocity="1.5"/>
    <dynamics damping="0.05"/>
  </joint>
  <joint name="elbow" type="continuous">
    <parent link="{joint2_parent}"/><child link="link2"/><origin xyz="0.5 0 0"/><axis xyz="0 0 1"/>
    <limit effort="2" velocity="2.5"/>
  </joint>
  <joint name="wrist" type="fixed">
    <parent link="link2"/><child link="hand"/><origin xyz="0.5 0 0"/>
  </joint>
  {extra}
</robot>
"""


@pytest.fixture
def arm_file(tmp_path):
    path = tmp_path / "arm.urdf"
    path.write_text(two_link_urdf())
    return path


def test_urdf_file_loads_as_a_robot(arm_file):
    robot = load_urdf(arm_file)
    assert robot.name == "two_link"
    assert robot.source == str(arm_file)
    assert [d.name for d in robot.dofs] == ["shoulder", "elbow"]
    shoulder, elbow = robot.dofs
    assert (shoulder.kind, shoulder.lower, shoulder.upper) == ("revolute", -2.5, 2.5)
    assert (shoulder.velocity, shoulder.effort, shoulder.damping) == (1.5, 3.0, 0.05)
    assert elbow.kind == "angle" and elbow.wraps and elbow.effort == 2.0 and elbow.velocity == 2.5
    assert robot.actuated.all()
    assert {"base", "link1", "link2", "hand"} <= set(robot.link_names)
    # kinematics: the hand at (0.5 cos q1 + 0.5 cos(q1 + q2), ...)
    ts = FramePosition(robot, "hand", (0, 1))
    q = np.array([0.4, -1.1])
    expected = 0.5 * np.array([math.cos(0.4) + math.cos(-0.7), math.sin(0.4) + math.sin(-0.7)])
    np.testing.assert_allclose(ts.project(q), expected, atol=1e-12)
    # the collision geometry is there (coal, through Pinocchio)
    gm = robot.collision_model
    assert gm.ngeoms == 2
    shapes = robot.collision_shapes()
    assert [(s.link, s.kind, s.size) for s in shapes] == [
        ("link1", "cylinder", (0.02, 0.5)),
        ("link2", "cylinder", (0.02, 0.5)),
    ]


def test_urdf_passive_joints(arm_file):
    robot = load_urdf(arm_file, passive_joints=["shoulder"])
    assert list(robot.actuated) == [False, True]
    assert robot.dofs[0].effort == 0.0
    with pytest.raises(UnknownNameError, match="unknown joint 'hip'.*elbow.*shoulder"):
        load_urdf(arm_file, passive_joints=["hip"])


def test_missing_file(tmp_path):
    with pytest.raises(RobotModelError) as info:
        load_urdf(tmp_path / "nope.urdf")
    assert "no such file" in str(info.value) and "nope.urdf" in str(info.value)
    with pytest.raises(RobotModelError, match="not a file"):
        load_urdf(tmp_path)


def test_malformed_xml_names_the_line(tmp_path):
    path = tmp_path / "bad.urdf"
    text = two_link_urdf().replace('<link name="hand"/>', '<link name="hand">')  # unclosed, line 5
    path.write_text(text)
    with pytest.raises(RobotModelError) as info:
        load_urdf(path)
    msg = str(info.value)
    assert str(path) in msg
    assert "malformed XML at line" in msg
    line = int(msg.split("at line ")[1].split(",")[0])
    assert line > 5  # the parser notices at the mismatched closing tag further down


def test_joint_with_missing_parent_link(tmp_path):
    path = tmp_path / "orphan.urdf"
    path.write_text(two_link_urdf(joint2_parent="forearm"))
    with pytest.raises(RobotModelError, match="joint 'elbow' names parent link 'forearm', which is not a link"):
        load_urdf(path)


def test_floating_joint_is_refused(tmp_path):
    path = tmp_path / "floating.urdf"
    path.write_text(two_link_urdf(joint1_type="floating"))
    with pytest.raises(RobotModelError) as info:
        load_urdf(path)
    msg = str(info.value)
    assert "'shoulder' is 'floating'" in msg and "fixed base" in msg and "revolute" in msg


@pytest.mark.parametrize(
    ("text", "words"),
    [
        ('<?xml version="1.0"?><model name="x"><link name="a"/></model>', "root element is <model>"),
        ('<robot name="x"></robot>', "has no <link>"),
        ('<robot name="x"><link name="a"/><link name="a"/></robot>', "duplicate link names: a"),
        ('<robot name="x"><link name="a"/><link name="b"/></robot>', "exactly one root link, found 2"),
        (
            '<robot name="x"><link name="a"/><link name="b"/><joint name="j" type="ball">'
            '<parent link="a"/><child link="b"/></joint></robot>',
            "type 'ball'",
        ),
        (
            '<robot name="x"><link name="a"/><link name="b"/><joint name="j" type="revolute">'
            '<parent link="a"/><child link="b"/><axis xyz="0 0 1"/></joint></robot>',
            "needs <limit lower=... upper=...>",
        ),
        (
            '<robot name="x"><link name="a"/><link name="b"/><joint name="j" type="fixed">'
            '<parent link="a"/></joint></robot>',
            "has no <child link=...>",
        ),
        ('<robot name="x"><link name="a"/></robot>', "no movable joint"),
    ],
)
def test_structural_urdf_errors(tmp_path, text, words):
    path = tmp_path / "r.urdf"
    path.write_text(text)
    with pytest.raises(RobotModelError, match=words.replace("(", r"\(").replace(")", r"\)").replace(".", r"\.")):
        load_urdf(path)


def test_unknown_frame_lists_the_valid_frames(arm_file):
    robot = load_urdf(arm_file)
    with pytest.raises(UnknownNameError) as info:
        FramePosition(robot, "gripper")
    err = info.value
    assert err.name == "gripper" and err.kind == "frame"
    assert {"hand", "link1", "link2", "elbow"} <= set(err.valid)
    msg = str(err)
    assert "unknown frame 'gripper'" in msg and "hand" in msg and "two_link" in msg
    assert isinstance(err, OmplTaskspaceError) and isinstance(err, KeyError)
    with pytest.raises(InvalidValueError, match="axes"):
        FramePosition(robot, "hand", axes=(0, 3))


def test_unknown_joint_name_lists_the_joints(arm_file):
    robot = load_urdf(arm_file)
    assert robot.dof_index("elbow") == 1
    with pytest.raises(UnknownNameError, match="unknown joint 'knee'"):
        robot.dof_index("knee")


def test_pinocchio_size_limit_is_refused_before_allocating():
    arm = make_planar_arm(300)
    assert arm.n_dofs == 300 and arm.chain.n_links == 300  # closed form works at any N
    with pytest.raises(RobotModelError, match="exceed the Pinocchio limit of 200"):
        arm.new_data()
    assert make_planar_arm(300, max_pinocchio_dofs=400).max_pinocchio_dofs == 400


def test_generated_urdf_is_lazy_and_round_trips_through_load_urdf(tmp_path):
    arm = make_planar_arm(1500)
    assert callable(arm._urdf)  # nothing generated yet for the long chain
    small = make_planar_arm(4)
    assert isinstance(small.urdf, str) and isinstance(make_car().urdf, str)
    path = tmp_path / "arm4.urdf"
    path.write_text(small.urdf)
    loaded = load_urdf(path)
    assert [(d.name, d.kind, d.lower, d.upper) for d in loaded.dofs] == [
        (d.name, d.kind, d.lower, d.upper) for d in small.dofs
    ]
    rng = np.random.default_rng(3)
    q = rng.uniform(-1, 1, 4)
    data_a, data_b = small.new_data(), loaded.new_data()
    tip = small.model.getFrameId("tip")
    pin.framesForwardKinematics(small.model, data_a, small.q_from_x(q))
    pin.framesForwardKinematics(loaded.model, data_b, loaded.q_from_x(q))
    np.testing.assert_allclose(data_a.oMf[tip].translation, data_b.oMf[tip].translation, atol=1e-14)


def test_chain_links_are_capsules():
    """Each generated link: a cylinder of the link's length plus a sphere at each end, same radius."""
    robot = make_planar_arm(3, link_radius=0.015)
    shapes = robot.collision_shapes()
    assert len(shapes) == 9
    for k in range(3):
        mine = [s for s in shapes if s.link == f"link{k}"]
        kinds = sorted(s.kind for s in mine)
        assert kinds == ["cylinder", "sphere", "sphere"]
        cyl = next(s for s in mine if s.kind == "cylinder")
        assert cyl.size == pytest.approx((0.015, 1 / 3))
        ends = sorted(s.placement[0, 3] for s in mine if s.kind == "sphere")
        assert ends == pytest.approx([0.0, 1 / 3])
        assert all(s.size == pytest.approx((0.015,)) for s in mine if s.kind == "sphere")


def test_chain_inertias():
    r = rod(2.0, 3.0)
    assert (r.com, r.inertia) == (1.0, pytest.approx(1.0))
    p = point_mass(2.0, 3.0)
    assert (p.com, p.inertia) == (2.0, 0.0)
    pend = make_pendulum(mass=2.0, length=0.5, model="rod")
    inertia = pend.model.inertias[1]
    assert inertia.mass == pytest.approx(2.0)
    np.testing.assert_allclose(inertia.lever, [0.0, 0.0, -0.25], atol=1e-15)  # hanging down
    assert inertia.inertia[1, 1] == pytest.approx(2.0 * 0.25 / 12)
    with pytest.raises(InvalidValueError):
        chain_urdf("x", [rod(1.0, 1.0)], plane="yz")
    with pytest.raises(InvalidValueError):
        chain_urdf("x", [])


@pytest.mark.parametrize(
    ("build", "kwargs", "key"),
    [
        (make_pendulum, {"model": "spring"}, "model"),
        (make_pendulum, {"mass": 0.0}, "mass"),
        (make_pendulum, {"damping": -1.0}, "damping"),
        (make_acrobot, {"torque_limit": 0.0}, "torque_limit"),
        (make_acrobot, {"m3": 1.0}, "m3"),
        (make_planar_arm, {"n_links": 0}, "n_links"),
        (make_planar_arm, {"n_links": 2.5}, "n_links"),
        (make_planar_arm, {"total_length": math.inf}, "total_length"),
        (make_planar_arm, {"link_radius": 0.0}, "link_radius"),
        (make_passive_arm, {"n_links": 1}, "n_links"),
        (make_car, {"bounds": (0.0, 0.0, 0.0, 1.0)}, "bounds"),
    ],
)
def test_robot_builders_validate_their_parameters(build, kwargs, key):
    with pytest.raises(InvalidValueError) as info:
        build(**kwargs)
    assert info.value.key == key


def test_builtin_robot_registry_and_parameters():
    assert set(ROBOTS) == {"pendulum", "acrobot", "planar_arm", "passive_arm", "car"}
    acro = make_acrobot()
    assert acro.metadata["params"]["l2"] == 2.0 and acro.chain.total_length == pytest.approx(3.0)
    assert make_acrobot(damping=0.0).dofs[0].damping == 0.0
    car = make_car()
    assert [d.name for d in car.dofs] == ["base/x", "base/y", "base/theta"]
    assert car.plane == "xy" and make_pendulum().plane == "xz"
    assert make_planar_arm(20).link_radius == pytest.approx(min(0.01, 0.25 / 20))
