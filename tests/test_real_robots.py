"""Robots as users bring them: package:// meshes, SRDF, locked and mimic joints, replays, PlannerData.

The robot is a tiny URDF written here: a base box, a mesh link (an STL written with trimesh and
named by a ``package://`` URI), a cylinder link on an elbow, and two fingers, the second a
``<mimic>`` of the first. Its SRDF disables the base/forearm pair and names a folded
configuration where exactly that pair overlaps. Tests on ``example-robot-data``'s Panda run when
that package is installed (``pip install ompl-taskspace[robots]``) and skip otherwise.
"""

from __future__ import annotations

import json
import math
import shutil
from pathlib import Path

import numpy as np
import pytest
from conftest import check_budget
from ompl import base as ob
from rrd_contents import read_rrd

from ompl_taskspace.cli import main
from ompl_taskspace.core.exceptions import InvalidValueError, RobotModelError, UnknownNameError
from ompl_taskspace.planner_registry import make_planner
from ompl_taskspace.planners.planner_data import fill_planner_data, tree_from_planner_data
from ompl_taskspace.problems import make_problem
from ompl_taskspace.replay import write_problem_replay
from ompl_taskspace.replay.meshes import resolve_mesh
from ompl_taskspace.robots import load_urdf
from ompl_taskspace.robots.packages import MeshResolver, python_share_dirs
from ompl_taskspace.setup import make_setup

PACKAGE = "tiny_description"
MESH_URI = f"package://{PACKAGE}/meshes/upper.stl"
INERTIA = '<inertial><mass value="1"/><inertia ixx="0.01" iyy="0.01" izz="0.01" ixy="0" ixz="0" iyz="0"/></inertial>'
URDF = f"""<robot name="tiny">
  <material name="orange"><color rgba="1 0.5 0 1"/></material>
  <link name="base">{INERTIA}
    <collision><geometry><box size="0.3 0.3 0.1"/></geometry></collision></link>
  <link name="upper">{INERTIA}
    <visual><origin xyz="0 0 0.25"/><geometry><mesh filename="{MESH_URI}"/></geometry>
      <material name="orange"/></visual>
    <collision><origin xyz="0 0 0.25"/><geometry><mesh filename="{MESH_URI}"/></geometry></collision></link>
  <link name="fore">{INERTIA}
    <collision><origin xyz="0 0 0.35"/><geometry><cylinder radius="0.03" length="0.7"/></geometry></collision></link>
  <link name="finger_a">{INERTIA}
    <collision><geometry><box size="0.01 0.02 0.04"/></geometry></collision></link>
  <link name="finger_b">{INERTIA}
    <collision><geometry><box size="0.01 0.02 0.04"/></geometry></collision></link>
  <joint name="shoulder" type="revolute"><parent link="base"/><child link="upper"/>
    <origin xyz="0 0 0.05"/><axis xyz="0 0 1"/><limit lower="-3" upper="3" effort="5" velocity="1"/></joint>
  <joint name="elbow" type="revolute"><parent link="upper"/><child link="fore"/>
    <origin xyz="0.1 0 0.5"/><axis xyz="0 1 0"/><limit lower="-3.1" upper="3.1" effort="5" velocity="1"/></joint>
  <joint name="grip" type="prismatic"><parent link="fore"/><child link="finger_a"/>
    <origin xyz="0.03 0 0.72"/><axis xyz="1 0 0"/><limit lower="0" upper="0.04" effort="5" velocity="1"/></joint>
  <joint name="grip_mirror" type="prismatic"><parent link="fore"/><child link="finger_b"/>
    <origin xyz="-0.03 0 0.72"/><axis xyz="1 0 0"/><limit lower="-0.04" upper="0" effort="5" velocity="1"/>
    <mimic joint="grip" multiplier="-1" offset="-0.001"/></joint>
</robot>
"""
SRDF = """<robot name="tiny">
  <group_state name="folded" group="all">
    <joint name="shoulder" value="0.3"/><joint name="elbow" value="3.0"/><joint name="grip" value="0.01"/>
  </group_state>
  <group_state name="up" group="all">
    <joint name="shoulder" value="0"/><joint name="elbow" value="0.2"/><joint name="grip" value="0.02"/>
  </group_state>
  <disable_collisions link1="base" link2="fore" reason="Never"/>
</robot>
"""
FOLDED = np.array([0.3, 3.0, 0.01])


@pytest.fixture
def tiny(tmp_path: Path) -> dict[str, Path]:
    """The tiny robot's package under ``<tmp>/ws/share/tiny_description``: URDF, SRDF, STL mesh."""
    trimesh = pytest.importorskip("trimesh")
    pkg = tmp_path / "ws" / "share" / PACKAGE
    (pkg / "meshes").mkdir(parents=True)
    (pkg / "urdf").mkdir()
    (pkg / "srdf").mkdir()
    trimesh.creation.box(extents=(0.1, 0.1, 0.5)).export(pkg / "meshes" / "upper.stl")
    (pkg / "urdf" / "tiny.urdf").write_text(URDF)
    (pkg / "srdf" / "tiny.srdf").write_text(SRDF)
    return {
        "urdf": pkg / "urdf" / "tiny.urdf",
        "srdf": pkg / "srdf" / "tiny.srdf",
        "mesh": pkg / "meshes" / "upper.stl",
        "share": tmp_path / "ws" / "share",
        "prefix": tmp_path / "ws",
    }


def _mesh_paths(robot: object) -> list[str]:
    return [g.meshPath for g in robot.collision_model.geometryObjects if g.meshPath.endswith(".stl")]  # type: ignore[attr-defined]


def _info(contents: object) -> str:
    text = contents.static["info"]["TextDocument:text"]  # type: ignore[attr-defined]
    return "".join(text) if isinstance(text, list) else str(text)


def _no_ros(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.delenv("ROS_PACKAGE_PATH", raising=False)
    monkeypatch.delenv("AMENT_PREFIX_PATH", raising=False)


# ---------------------------------------------------------------------------- meshes
def test_package_meshes_resolve_from_the_urdf_ancestors_and_the_replay_uses_the_same_file(
    tiny: dict[str, Path], monkeypatch: pytest.MonkeyPatch
) -> None:
    _no_ros(monkeypatch)
    robot = load_urdf(tiny["urdf"])
    assert _mesh_paths(robot) == [str(tiny["mesh"].resolve())]
    assert resolve_mesh(robot, MESH_URI) == str(tiny["mesh"].resolve())


@pytest.mark.parametrize("how", ["package_dirs", "ROS_PACKAGE_PATH", "AMENT_PREFIX_PATH"])
def test_package_meshes_resolve_from_every_documented_place(
    tiny: dict[str, Path], tmp_path: Path, monkeypatch: pytest.MonkeyPatch, how: str
) -> None:
    _no_ros(monkeypatch)
    elsewhere = tmp_path / "elsewhere"
    elsewhere.mkdir()
    urdf = Path(shutil.copy(tiny["urdf"], elsewhere / "tiny.urdf"))
    dirs: list[str] = []
    if how == "package_dirs":
        dirs = [str(tiny["share"])]
    elif how == "ROS_PACKAGE_PATH":
        monkeypatch.setenv("ROS_PACKAGE_PATH", str(tiny["share"]))
    else:
        monkeypatch.setenv("AMENT_PREFIX_PATH", str(tiny["prefix"]))
    robot = load_urdf(urdf, package_dirs=dirs)
    assert _mesh_paths(robot) == [str(tiny["mesh"].resolve())]


def test_an_unresolved_mesh_names_the_uri_and_every_folder_searched(
    tiny: dict[str, Path], tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    _no_ros(monkeypatch)
    elsewhere = tmp_path / "elsewhere"
    elsewhere.mkdir()
    urdf = Path(shutil.copy(tiny["urdf"], elsewhere / "tiny.urdf"))
    with pytest.raises(RobotModelError) as err:
        load_urdf(urdf).collision_model  # noqa: B018
    message = str(err.value)
    assert MESH_URI in message and "folders searched" in message and str(urdf) in message
    for folder in MeshResolver((), str(elsewhere)).search_dirs:
        assert str(folder) in message
    assert str(elsewhere.resolve()) in message
    with pytest.raises(RobotModelError, match="no such folder"):
        load_urdf(urdf, package_dirs=[str(tmp_path / "missing")])


def test_python_share_folders_are_found_from_the_running_interpreter() -> None:
    import sys

    shares = python_share_dirs()
    assert all(p.is_dir() for p in shares)
    assert all(p.name == "share" for p in shares)
    assert any(str(p).startswith(str(Path(sys.prefix).resolve())) for p in shares) or not shares


# ---------------------------------------------------------------------------- SRDF
def test_srdf_disables_its_pair_and_names_the_start(tiny: dict[str, Path]) -> None:
    urdf = str(tiny["urdf"])
    plain = make_problem("urdf", {"robot": urdf, "self_collision": True, "start": FOLDED, "goal": FOLDED})
    with_srdf = make_problem(
        "urdf", {"robot": urdf, "srdf": str(tiny["srdf"]), "self_collision": True, "start": "folded", "goal": FOLDED}
    )
    np.testing.assert_allclose(with_srdf.start, FOLDED)
    pairs = plain.checker.colliding_pairs(FOLDED)
    assert pairs and all({a.rsplit("_", 1)[0], b.rsplit("_", 1)[0]} == {"base", "fore"} for a, b in pairs)
    assert not plain.checker.is_free(FOLDED)
    assert with_srdf.checker.is_free(FOLDED)
    assert plain.checker.self_pairs - with_srdf.checker.self_pairs == 1
    refs = with_srdf.robot.reference_configurations()
    assert sorted(refs) == ["folded", "up"]
    np.testing.assert_allclose(refs["up"], [0.0, 0.2, 0.02])


def test_an_unknown_named_start_lists_the_names(tiny: dict[str, Path]) -> None:
    base = {"robot": str(tiny["urdf"]), "goal": FOLDED}
    with pytest.raises(UnknownNameError, match=r"'standing'.*folded, up"):
        make_problem("urdf", {**base, "srdf": str(tiny["srdf"]), "start": "standing"})
    with pytest.raises(UnknownNameError, match="no SRDF"):
        make_problem("urdf", {**base, "start": "folded"})
    with pytest.raises(UnknownNameError, match="no SRDF"):
        make_problem("urdf", {**base, "start": "folded", "locked_joints": "grip"})
    with pytest.raises(InvalidValueError, match="srdf"):
        make_problem("urdf", {**base, "srdf": str(tiny["urdf"].parent / "nope.srdf")})


def test_malformed_srdf_names_the_file_and_line(tiny: dict[str, Path]) -> None:
    bad = tiny["srdf"].parent / "bad.srdf"
    bad.write_text("<robot>\n<group_state name='x'>\n</robot>\n")
    with pytest.raises(RobotModelError, match=r"bad\.srdf.*line 3"):
        make_problem("urdf", {"robot": str(tiny["urdf"]), "srdf": str(bad), "self_collision": True, "goal": FOLDED})


@pytest.mark.parametrize(
    ("body", "needle"),
    [
        (
            "<group_state name='up' group='arm'><joint name='elbow' value='abc'/></group_state>",
            "'elbow' has value 'abc'",
        ),
        ("<group_state name='up' group='arm'><joint name='nosuch' value='0'/></group_state>", "joint 'nosuch'"),
        ("<disable_collisions link1='base' link2='ghost' reason='x'/>", "link 'ghost' \\(link2\\)"),
    ],
)
def test_an_srdf_naming_what_the_robot_lacks_is_refused(tiny: dict[str, Path], body: str, needle: str) -> None:
    # Pinocchio prints a line and goes on without the value: a start from the wrong posture, a pair kept
    bad = tiny["srdf"].parent / "names.srdf"
    bad.write_text(f"<robot name='tiny'>{body}</robot>")
    base = {"robot": str(tiny["urdf"]), "srdf": str(bad), "self_collision": True, "goal": FOLDED}
    with pytest.raises(RobotModelError, match=needle):
        make_problem("urdf", {**base, "start": "up"} if "group_state" in body else base)


# ---------------------------------------------------------------------------- locked and mimic joints
def _frame(robot: object, model: object, q: np.ndarray, frame: str) -> np.ndarray:
    import pinocchio as pin

    data = model.createData()  # type: ignore[attr-defined]
    pin.framesForwardKinematics(model, data, q)
    return np.array(data.oMf[model.getFrameId(frame)].translation)  # type: ignore[attr-defined]


def test_locked_joints_leave_the_model_and_keep_its_kinematics_and_collisions(tiny: dict[str, Path]) -> None:
    full = load_urdf(tiny["urdf"])
    locked = load_urdf(tiny["urdf"], locked_joints={"elbow": 3.0})
    assert [d.name for d in full.dofs] == ["shoulder", "elbow", "grip"]
    assert [d.name for d in locked.dofs] == ["shoulder", "grip"]
    rng = np.random.default_rng(0)
    for _ in range(5):
        s, g = rng.uniform(-3, 3), rng.uniform(0, 0.04)
        for frame in ("fore", "finger_a", "finger_b"):
            np.testing.assert_allclose(
                _frame(locked, locked.model, locked.q_from_x(np.array([s, g])), frame),
                _frame(full, full.model, full.q_from_x(np.array([s, 3.0, g])), frame),
                atol=1e-12,
            )
    assert locked.collision_model.ngeoms == full.collision_model.ngeoms
    problem = make_problem(
        "urdf",
        {"robot": str(tiny["urdf"]), "locked_joints": "elbow=3", "self_collision": True, "goal": "0 0"},
    )
    assert problem.layout.dim == 2 and not problem.checker.is_free(np.array([0.3, 0.01]))


def test_a_locked_joint_takes_the_named_start_value_and_a_locked_leader_locks_its_mimic(
    tiny: dict[str, Path],
) -> None:
    problem = make_problem(
        "urdf",
        {"robot": str(tiny["urdf"]), "srdf": str(tiny["srdf"]), "start": "up", "locked_joints": "grip", "goal": "0 0"},
    )
    robot = problem.robot
    assert [d.name for d in robot.dofs] == ["shoulder", "elbow"]
    assert "grip_mirror" not in list(robot.model.names)
    np.testing.assert_allclose(problem.start, [0.0, 0.2])
    full = load_urdf(tiny["urdf"])
    np.testing.assert_allclose(
        _frame(robot, robot.model, robot.q_from_x(np.array([0.1, 0.2])), "finger_b"),
        _frame(full, full.model, full.q_from_x(np.array([0.1, 0.2, 0.02])), "finger_b"),
        atol=1e-12,
    )
    with pytest.raises(UnknownNameError, match=r"'wrist'.*elbow"):
        load_urdf(tiny["urdf"], locked_joints=["wrist"]).model  # noqa: B018
    with pytest.raises(InvalidValueError, match="locked_joints"):
        make_problem("urdf", {"robot": str(tiny["urdf"]), "locked_joints": "elbow=abc", "goal": "0 0"})


def test_a_mimic_joint_follows_its_leader_in_frames_and_jacobians(tiny: dict[str, Path]) -> None:
    from ompl_taskspace.spaces.task_space import FramePosition

    robot = load_urdf(tiny["urdf"])
    assert robot.mimic_joints == {"grip_mirror": ("grip", -1.0, -0.001)}
    assert robot.n_dofs == 3  # the mimic joint is no coordinate
    for g in (0.0, 0.013, 0.04):
        x = np.array([0.4, -0.7, g])
        a = _frame(robot, robot.model, robot.q_from_x(x), "finger_a")
        b = _frame(robot, robot.model, robot.q_from_x(x), "finger_b")
        fore = _frame(robot, robot.model, robot.q_from_x(x), "fore")
        # both fingers on the fore link's x axis: a at +0.03 + g, b at -0.03 + (-g - 0.001)
        assert math.isclose(np.linalg.norm(a - b), 0.06 + 2 * g + 0.001, abs_tol=1e-12)
        assert math.isclose(np.linalg.norm((a + b) / 2 - fore), math.hypot(0.72, 0.0005), abs_tol=1e-9)
    ts = FramePosition(robot, "finger_b", [0, 1, 2])
    x = np.array([0.4, -0.7, 0.02])
    J = ts.jacobian(x)
    h = 1e-6
    fd = np.stack([(ts.project(x + h * e) - ts.project(x - h * e)) / (2 * h) for e in np.eye(3)], axis=1)
    np.testing.assert_allclose(J, fd, atol=1e-7)
    assert np.linalg.norm(J[:, 2]) == pytest.approx(1.0)  # the mirror finger moves with the grip


def test_dynamic_mode_refuses_mimic_joints_unless_they_are_locked(tiny: dict[str, Path]) -> None:
    base = {"robot": str(tiny["urdf"]), "mode": "dynamic"}
    with pytest.raises(InvalidValueError, match=r"mimic joints grip_mirror"):
        make_problem("urdf", {**base, "goal": np.zeros(6)})
    problem = make_problem("urdf", {**base, "locked_joints": "grip=0.01", "goal": np.zeros(4)})
    x = problem.dynamics.propagate(problem.start, np.array([0.5, -0.5]), 0.05)
    assert np.all(np.isfinite(x)) and x.shape == (4,)
    # from Python too: the dynamics refuse the robot when built, not at its first propagation
    from ompl_taskspace.core.dynamics import ArticulatedDynamics

    with pytest.raises(InvalidValueError, match="grip_mirror mimic other joints"):
        ArticulatedDynamics(load_urdf(tiny["urdf"]), effort_limit=1.0)


# ---------------------------------------------------------------------------- replays
def _cfg(tiny: dict[str, Path], tmp_path: Path, goal: str) -> Path:
    cfg = tmp_path / "tiny.cfg"
    cfg.write_text(
        "[problem]\n"
        f"robot = {tiny['urdf']}\nsrdf = {tiny['srdf']}\nstart = up\nlocked_joints = grip\n"
        f"self_collision = true\nframe = finger_a\ngoal_position = {goal}\ngoal_radius = 0.05\n"
    )
    return cfg


def test_plan_rrd_writes_the_tree_and_the_visual_meshes(
    tiny: dict[str, Path], tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    rrd = tmp_path / "out.rrd"
    cfg = _cfg(tiny, tmp_path, "0.51 0.53 0.9")  # finger_a at shoulder 0.8, elbow 1.0
    code = main(["plan", str(cfg), "--planner", "tsrrt", "--time", "5", "--seed", "2", "--rrd", str(rrd), "--json"])
    assert code == 0
    result = json.loads(capsys.readouterr().out)
    contents = read_rrd(rrd)
    nodes = contents.static["world/task/tree/nodes"]
    assert len(next(v for k, v in nodes.items() if k.endswith("positions"))) == result["nodes"]
    robot_entities = [e for e in contents.static if e.startswith("world/robot/")]
    assert "world/robot/upper/mesh0" in robot_entities  # the visual mesh, not the collision one
    info = _info(contents)
    assert ("exact" if result["exact"] else "APPROXIMATE") in info
    code = main(["plan", str(cfg), "--planner", "tsrrt", "--time", "5", "--seed", "2", "--rrd", str(rrd), "--no-tree"])
    assert code == 0 and not any("tree" in e for e in read_rrd(rrd).static)


def test_an_unsolved_plan_still_writes_its_best_approximate_motion_marked_so(
    tiny: dict[str, Path], tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    rrd = tmp_path / "far.rrd"
    # out of reach (at the shoulder's height the finger reaches 0.62 m), though within the 1.23 m the finger never
    # leaves the shoulder's origin by, so it is planned (1.6 m is refused before planning)
    cfg = _cfg(tiny, tmp_path, "1.15 0 0.05")
    code = main(["plan", str(cfg), "--planner", "rrt", "--time", "0.3", "--seed", "1", "--rrd", str(rrd), "--json"])
    result = json.loads(capsys.readouterr().out)
    assert code == 0 and not result["exact"]
    contents = read_rrd(rrd)
    assert "APPROXIMATE, not solved" in _info(contents)
    assert "world/task/tree" in contents.static  # OMPL's own RRT's tree, read from its PlannerData
    assert len(contents.times["world/robot/upper"]) > 1


def test_a_replay_without_motion_draws_the_start(tiny: dict[str, Path], tmp_path: Path) -> None:
    problem = make_problem("urdf", {"robot": str(tiny["urdf"]), "goal": FOLDED})
    file = write_problem_replay(tmp_path / "none.rrd", problem, None, extra={"solution": "NONE"})
    contents = read_rrd(file)
    assert len(contents.times["world/robot/upper"]) == 1 and "NONE" in _info(contents)


# ---------------------------------------------------------------------------- PlannerData
def test_planner_data_export_round_trips_through_ompl_storage_and_graph_printers(
    tiny: dict[str, Path], tmp_path: Path
) -> None:
    problem = make_problem(
        "urdf", {"robot": str(tiny["urdf"]), "frame": "finger_a", "goal_position": "0.3 0.2 0.5", "goal_radius": 0.1}
    )
    setup = make_setup(problem)
    planner = make_planner("tsrrt", setup, {})
    planner.set_seed(3)
    setup.setPlanner(planner)
    setup.setup()
    setup.solve(check_budget(300))
    states, parents, steps = planner.tree_states(), planner.tree_parents(), planner.steps.view.copy()
    data = fill_planner_data(planner)
    m = len(states)
    assert m > 10
    assert data.numVertices() == m and data.numEdges() == int((parents >= 0).sum())
    assert data.numStartVertices() == int((parents < 0).sum())
    goal = setup.getProblemDefinition().getGoal()
    assert data.numGoalVertices() == sum(
        goal.isSatisfied(data.getVertex(i).getState()) for i in range(m) if parents[i] >= 0
    )
    path = tmp_path / "tree.graph"
    assert ob.PlannerDataStorage().store(data, str(path))
    loaded = ob.PlannerData(setup.getSpaceInformation())
    assert ob.PlannerDataStorage().load(str(path), loaded)
    back_states, back_parents = tree_from_planner_data(loaded)
    np.testing.assert_array_equal(back_states, states)
    np.testing.assert_array_equal(back_parents, parents)
    dot = loaded.printGraphviz()
    edges = {(int(a), int(b)) for a, b in (line.strip(" ;").split("->") for line in dot.splitlines() if "->" in line)}
    assert edges == {(int(parents[c]), int(c)) for c in np.flatnonzero(parents >= 0)}
    graphml = loaded.printGraphML()
    step = setup.getSpaceInformation().getPropagationStepSize()
    weights = sorted(float(w.split("<")[0]) for w in graphml.split('<data key="key1">')[1:])
    np.testing.assert_allclose(weights, sorted(steps[parents >= 0] * step))


def test_planner_data_of_a_planner_without_a_tree_is_refused(tiny: dict[str, Path]) -> None:
    from ompl_taskspace.core.exceptions import PlannerError

    problem = make_problem("urdf", {"robot": str(tiny["urdf"]), "goal": FOLDED})
    setup = make_setup(problem)
    with pytest.raises(PlannerError, match="no tree"):
        fill_planner_data(make_planner("rrt", setup, {}))


# ---------------------------------------------------------------------------- example-robot-data
def _erd_panda() -> Path | None:
    for share in python_share_dirs():
        d = share / "example-robot-data" / "robots" / "panda_description"
        if (d / "urdf" / "panda.urdf").is_file():
            return d
    return None


PANDA = _erd_panda()


@pytest.mark.skipif(PANDA is None, reason="example-robot-data is not installed (pip install ompl-taskspace[robots])")
def test_the_mesh_panda_plans_with_its_srdf_and_locked_fingers_in_one_cfg(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    assert PANDA is not None
    _no_ros(monkeypatch)
    cfg = tmp_path / "panda.cfg"
    cfg.write_text(
        "[problem]\n"
        f"robot = {PANDA / 'urdf' / 'panda.urdf'}\nsrdf = {PANDA / 'srdf' / 'panda.srdf'}\nstart = default\n"
        "locked_joints = panda_finger_joint1\nself_collision = true\nframe = panda_hand_tcp\n"
        "goal_position = 0.4 0.3 0.4\ngoal_radius = 0.05\nobstacles = box(0.5, 0, 0.6, 0.1, 0.6, 0.05)\n"
    )
    rrd = tmp_path / "panda.rrd"
    code = main(["plan", str(cfg), "--planner", "tsrrt", "--time", "10", "--seed", "1", "--rrd", str(rrd), "--json"])
    result = json.loads(capsys.readouterr().out)
    assert code == 0 and result["exact"]
    contents = read_rrd(rrd)
    assert "world/task/tree" in contents.static
    assert sum(e.startswith("world/robot/panda_link") for e in contents.static) == 8  # links 0-7 drawn


def test_make_problem_refuses_a_cfg_path_and_says_which_call_reads_it(tiny: dict[str, Path], tmp_path: Path) -> None:
    from ompl_taskspace.plan import load_problem

    cfg = _cfg(tiny, tmp_path, "0.3 0.2 0.5")
    with pytest.raises(InvalidValueError, match=r"load_problem"):
        make_problem(str(cfg))
    problem = load_problem(str(cfg))
    assert problem.name == "urdf" and problem.robot.srdf == str(tiny["srdf"].resolve())


def test_a_malformed_srdf_is_refused_even_where_it_would_not_be_read(tmp_path: Path) -> None:
    """Without self collision or a named start the SRDF is never applied; a file that is not one is
    refused all the same, naming the file, instead of being accepted silently."""
    bad = tmp_path / "notes.srdf"
    bad.write_text("not xml at all\n")
    urdf = Path(__file__).resolve().parents[1] / "benchmarks" / "problems" / "two_link.urdf"
    keys = {"robot": str(urdf), "frame": "hand", "task_axes": "xy", "goal_position": "-0.2 0.7"}
    with pytest.raises(RobotModelError, match="notes.srdf.*malformed XML|malformed XML.*notes.srdf"):
        make_problem("urdf", {**keys, "srdf": str(bad)})
    assert make_problem("urdf", keys).robot.srdf is None
