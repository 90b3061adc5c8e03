"""The crawl on quadrupeds from URDF: mesh geometry against the terrain, the feet rule, the command line.

A tiny quadruped written here (STL mesh collision geometry, written with trimesh) stands by the
documented rules and crawls one cycle over flat blocks: its meshes are tested against the
terrain's coal boxes, which coal supports, where the height field raised coal's own error (now
the package's error naming the geometry pair). Tests on ``example-robot-data``'s Solo12 run
when it is installed (``pip install ompl-taskspace[robots]``) and skip otherwise.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
from rrd_contents import read_rrd

from ompl_taskspace.cli.main import main
from ompl_taskspace.controllers.quadruped import QuadrupedController
from ompl_taskspace.core.exceptions import ControllerError, OmplTaskspaceError, RobotModelError, UnknownNameError
from ompl_taskspace.locomotion.quadruped.block_terrain import BlockTerrain
from ompl_taskspace.locomotion.quadruped.crawl import CrawlOptions, TerrainChecker, execute_crawl
from ompl_taskspace.locomotion.quadruped.crawl_robot import crawl_terrain, run_crawl
from ompl_taskspace.locomotion.quadruped.quadrupeds import (
    detect_feet,
    erd_robots_dir,
    littledog_quadruped,
    load_quadruped,
)
from ompl_taskspace.robots.floating_base import FloatingBaseRobot

HIP_X, HIP_Y, THIGH, SHANK, FOOT_R = 0.12, 0.07, 0.1, 0.1, 0.015
LEGS = {"FL": (1, 1), "FR": (1, -1), "HL": (-1, 1), "HR": (-1, -1)}


def _inertial(mass: float, z: float = 0.0) -> str:
    i = 1e-4 * mass
    return (
        f'<inertial><origin xyz="0 0 {z}"/><mass value="{mass}"/>'
        f'<inertia ixx="{i}" iyy="{i}" izz="{i}" ixy="0" ixz="0" iyz="0"/></inertial>'
    )


def _mesh(name: str, z: float = 0.0) -> str:
    return f'<collision><origin xyz="0 0 {z}"/><geometry><mesh filename="meshes/{name}.stl"/></geometry></collision>'


def _joint(name: str, kind: str, parent: str, child: str, xyz: str, axis: str = "0 1 0") -> str:
    limit = '<limit lower="-2.5" upper="2.5" effort="10" velocity="10"/>' if kind == "revolute" else ""
    return (
        f'<joint name="{name}" type="{kind}"><parent link="{parent}"/><child link="{child}"/>'
        f'<origin xyz="{xyz}"/><axis xyz="{axis}"/>{limit}</joint>'
    )


def tiny_quadruped_urdf(extra: str = "") -> str:
    """A 12-joint quadruped with STL mesh collision geometry (hip roll, hip pitch, knee per leg)."""
    parts = [f'<link name="body">{_inertial(2.0)}{_mesh("body")}</link>']
    for leg, (sx, sy) in LEGS.items():
        parts += [
            f'<link name="{leg}_hip">{_inertial(0.05)}</link>',
            f'<link name="{leg}_thigh">{_inertial(0.1, -THIGH / 2)}{_mesh("segment", -THIGH / 2)}</link>',
            f'<link name="{leg}_shank">{_inertial(0.05, -SHANK / 2)}{_mesh("segment", -SHANK / 2)}</link>',
            f'<link name="{leg}_foot">{_mesh("foot")}</link>',
            _joint(f"{leg}_roll", "revolute", "body", f"{leg}_hip", f"{sx * HIP_X} {sy * HIP_Y} 0", "1 0 0"),
            _joint(f"{leg}_pitch", "revolute", f"{leg}_hip", f"{leg}_thigh", "0 0 0"),
            _joint(f"{leg}_knee", "revolute", f"{leg}_thigh", f"{leg}_shank", f"0 0 {-THIGH}"),
            _joint(f"{leg}_ankle", "fixed", f"{leg}_shank", f"{leg}_foot", f"0 0 {-SHANK}"),
        ]
    return '<?xml version="1.0"?>\n<robot name="tiny_dog">' + "".join(parts) + extra + "</robot>\n"


@pytest.fixture
def tiny_dog(tmp_path: Path) -> Path:
    """The tiny quadruped's URDF file, its STL meshes beside it."""
    trimesh = pytest.importorskip("trimesh")
    (tmp_path / "meshes").mkdir()
    trimesh.creation.box(extents=(0.3, 0.12, 0.05)).export(tmp_path / "meshes" / "body.stl")
    trimesh.creation.box(extents=(0.02, 0.02, 0.08)).export(tmp_path / "meshes" / "segment.stl")
    trimesh.creation.icosphere(subdivisions=2, radius=FOOT_R).export(tmp_path / "meshes" / "foot.stl")
    path = tmp_path / "tiny_dog.urdf"
    path.write_text(tiny_quadruped_urdf())
    return path


def test_a_mesh_quadruped_stands_by_the_rules_and_crawls_a_cycle_over_flat_blocks(tiny_dog: Path) -> None:
    quad = load_quadruped(tiny_dog)
    assert quad.foot_frames == ("FL_foot", "FR_foot", "HL_foot", "HR_foot")
    assert quad.foot_radius == pytest.approx(FOOT_R, abs=1e-4)  # the icosphere's lowest vertex
    assert quad.leg_length == pytest.approx(THIGH + SHANK + FOOT_R, abs=1e-4)
    assert "rule" in quad.posture_source
    ctl = QuadrupedController(quad.robot, quad.foot_frames, joint_guess=quad.joint_guess)
    np.testing.assert_allclose(ctl.foot_positions(quad.standing)[:, 2], FOOT_R, atol=1e-6)  # on the ground
    kinds = {type(g.geometry).__name__ for g in quad.robot.collision_model.geometryObjects}
    assert kinds == {"BVHModelOBBRSS"}  # meshes only
    terrain = crawl_terrain(quad, "flat")
    h0 = float(ctl.com(quad.standing)[2])
    options = CrawlOptions.for_robot(quad.leg_length, h0, cycles=1, shift_time=0.4, swing_time=0.4, collision_every=4)
    options = CrawlOptions(**{**options.__dict__, "dt": 0.008})
    summary, result = run_crawl(quad, terrain, options=options)
    assert summary.success, summary.failure
    assert summary.checks > 0 and summary.collisions == 0
    assert summary.distance > 0 and summary.min_zmp_margin > 0
    assert len(result.footholds) == 8
    # the height field: coal's own error, raised as the package's naming the pair
    with pytest.raises(OmplTaskspaceError, match=r"robot geometry '\w+_foot_0' \(BVHModelOBBRSS\).*heightfield"):
        TerrainChecker(quad.robot, ctl, terrain, 0.02, "heightfield").collides(quad.standing, None)


def test_the_terrain_checker_leaves_out_only_the_feet_own_contacts(tiny_dog: Path) -> None:
    quad = load_quadruped(tiny_dog)
    ctl = QuadrupedController(quad.robot, quad.foot_frames, joint_guess=quad.joint_guess)
    terrain = crawl_terrain(quad, "flat")
    checker = TerrainChecker(quad.robot, ctl, terrain, 2 * FOOT_R)
    q = quad.standing.copy()
    q[2] -= 0.005  # every foot 5 mm into the ground
    assert not checker.collides(q, None)  # the feet's own contacts
    assert checker.collides(q, 0)  # the front-left foot in mid-swing counts
    q[2] -= 0.06  # the shanks into the ground well above the feet
    assert checker.collides(q, None)


def test_the_boxes_and_the_height_field_agree_on_littledog() -> None:
    quad = littledog_quadruped()
    ctl = QuadrupedController(quad.robot, quad.foot_frames, joint_guess=quad.joint_guess)
    terrain = BlockTerrain.random(np.random.default_rng(3), max_height=0.075, flat_until=0.15)
    boxes = TerrainChecker(quad.robot, ctl, terrain, 0.0, "boxes")  # every contact counts
    field = TerrainChecker(quad.robot, ctl, terrain, 0.0, "heightfield")
    rng = np.random.default_rng(4)
    answers = []
    for _ in range(40):
        q = quad.standing.copy()
        q[:3] += rng.uniform([-0.1, -0.05, -0.1], [0.3, 0.05, 0.02])
        answers.append((boxes.collides(q, None), field.collides(q, None)))
    assert sum(a != b for a, b in answers) <= 2  # the height field's edges are ramps one sample wide
    assert any(a for a, _ in answers) and not all(a for a, _ in answers)


def test_feet_are_the_four_leaf_links_and_ambiguity_is_refused_with_the_candidates(tiny_dog: Path) -> None:
    model = FloatingBaseRobot.from_file(tiny_dog).model
    assert sorted(detect_feet(model)) == ["FL_foot", "FR_foot", "HL_foot", "HR_foot"]
    tail = (
        '<link name="tail">'
        + _inertial(0.01)
        + "</link>"
        + _joint("tail_joint", "revolute", "body", "tail", "-0.2 0 0")
    )
    five = FloatingBaseRobot("five", tiny_quadruped_urdf(tail)).model
    with pytest.raises(RobotModelError, match=r"5 leaf joints.*a quadruped has 4.*--feet.*FL_foot.*tail"):
        detect_feet(five)
    twin = '<link name="FL_toe"/>' + _joint("FL_toe_joint", "fixed", "FL_shank", "FL_toe", f"0 0 {-SHANK}")
    tied = FloatingBaseRobot("tied", tiny_quadruped_urdf(twin)).model
    with pytest.raises(
        RobotModelError, match=r"FL_knee.*ambiguous.*FL_foot, FL_toe|FL_knee.*ambiguous.*FL_toe, FL_foot"
    ):
        detect_feet(tied)
    # named feet settle it, in any order
    quad = load_quadruped(tiny_dog, feet=["HR_foot", "FL_foot", "HL_foot", "FR_foot"])
    assert quad.foot_frames == ("FL_foot", "FR_foot", "HL_foot", "HR_foot")
    with pytest.raises(UnknownNameError, match="unknown frame 'FL_paw'.*FL_foot"):
        load_quadruped(tiny_dog, feet=["FL_paw", "FR_foot", "HL_foot", "HR_foot"])


def test_the_srdf_standing_configuration_is_the_start_posture(tiny_dog: Path, tmp_path: Path) -> None:
    srdf = tmp_path / "tiny_dog.srdf"
    joints = "".join(
        f'<joint name="{leg}_pitch" value="{-0.5 * sx}"/><joint name="{leg}_knee" value="{1.0 * sx}"/>'
        for leg, (sx, _) in LEGS.items()
    )
    srdf.write_text(f'<robot name="tiny_dog"><group_state name="standing" group="all">{joints}</group_state></robot>')
    quad = load_quadruped(tiny_dog, srdf=srdf)
    assert "standing" in quad.posture_source
    assert quad.joint_guess["FL_foot"][2] == pytest.approx(1.0, abs=0.05)  # the SRDF's knee, feet put on the ground
    assert quad.joint_guess["HL_foot"][2] == pytest.approx(-1.0, abs=0.05)


def test_a_crawl_that_loses_track_is_reported_not_raised() -> None:
    quad = littledog_quadruped()
    terrain = BlockTerrain.flat()
    options = CrawlOptions(cycles=1, shift_time=0.02, swing_time=0.02, dt=0.008, stride=0.2)
    result = execute_crawl(
        quad.robot,
        quad.foot_frames,
        terrain,
        quad.standing,
        options,
        foot_radius=quad.foot_radius,
        joint_guess=quad.joint_guess,
        stop_on_loss=True,
    )
    assert "lost track" in result.failure
    with pytest.raises(ControllerError, match="lost track"):
        execute_crawl(
            quad.robot,
            quad.foot_frames,
            terrain,
            quad.standing,
            options,
            foot_radius=quad.foot_radius,
            joint_guess=quad.joint_guess,
        )


def test_gait_options_scale_with_the_leg_length() -> None:
    base = CrawlOptions()
    twice = CrawlOptions.for_robot(2 * 0.18743, 0.25)
    assert twice.stride == pytest.approx(2 * base.stride, rel=1e-3)
    assert twice.swing_time == pytest.approx(np.sqrt(2) * base.swing_time, rel=1e-3)
    assert twice.min_com_height < 0.25 < twice.max_com_height


@pytest.mark.parametrize(
    ("argv", "message"),
    [
        (["--robot", "nosuch"], "unknown robot 'nosuch' (valid: a URDF file path, "),
        (["--robot", "missing.urdf"], "missing.urdf: no such URDF file"),
        (["--robot", "TINY", "--feet", "a,b,c"], "--feet"),
        (["--robot", "TINY", "--feet", "a,b,c,d"], "unknown frame 'a'"),
        (["--robot", "ARM"], "not a quadruped by the foot rule: 1 leaf joints"),
        (["--robot", "TINY", "--cycles", "0"], "--cycles"),
    ],
)
def test_crawl_command_bad_input_exits_2_with_one_line(
    argv: list[str], message: str, tiny_dog: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    arm = tmp_path / "arm.urdf"
    arm.write_text(
        '<robot name="arm"><link name="base">'
        + _inertial(1.0)
        + '</link><link name="tip">'
        + _inertial(0.1)
        + "</link>"
        + _joint("j", "revolute", "base", "tip", "0 0 0.1")
        + "</robot>"
    )
    argv = [{"TINY": str(tiny_dog), "ARM": str(arm)}.get(a, a) for a in argv]
    assert main(["crawl", *argv]) == 2
    err = capsys.readouterr().err
    assert message in err and err.count("\n") == 1 and "Traceback" not in err


def test_crawl_command_unknown_terrain_is_a_usage_error(capsys: pytest.CaptureFixture[str]) -> None:
    with pytest.raises(SystemExit) as exc:
        main(["crawl", "--terrain", "hilly"])
    err = capsys.readouterr().err
    assert exc.value.code == 2 and "invalid choice: 'hilly'" in err and err.count("\n") == 1


# ---------------------------------------------------------------------------- example-robot-data
ERD = erd_robots_dir()
needs_erd = pytest.mark.skipif(
    ERD is None, reason="example-robot-data is not installed (pip install ompl-taskspace[robots])"
)


@needs_erd
def test_solo12_crawls_over_rough_blocks_from_the_command_line(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    rrd = tmp_path / "solo.rrd"
    code = main(["crawl", "--robot", "solo12", "--terrain", "rough", "--cycles", "1", "--rrd", str(rrd), "--json"])
    out = json.loads(capsys.readouterr().out)
    assert code == 0 and out["success"], out
    assert out["foot_frames"] == ["FL_FOOT", "FR_FOOT", "HL_FOOT", "HR_FOOT"]
    assert "solo.srdf 'standing'" in out["posture"] and out["max_block"] > 0.1
    assert out["collisions"] == 0 and out["distance"] > 0.05
    contents = read_rrd(rrd)
    meshes = [
        e for e, comps in contents.static.items() if e.startswith("world/robot/") and any("Mesh3D" in c for c in comps)
    ]
    assert len(meshes) >= 13  # the body and every leg link's visual mesh
    assert "world/robot/FL_LOWER_LEG" in contents.times and "world/terrain" in contents.static
