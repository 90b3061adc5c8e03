"""The command line: every subcommand end to end, and bad input as one clear line + exit code."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest

from ompl_taskspace.cli import main

ROOT = Path(__file__).resolve().parent.parent


def run(capsys: pytest.CaptureFixture[str], *argv: str) -> tuple[int, str, str]:
    code = main(list(argv))
    out, err = capsys.readouterr()
    return code, out, err


def test_list_shows_problems_robots_planners(capsys: pytest.CaptureFixture[str]) -> None:
    code, out, _ = run(capsys, "list", "--params")
    assert code == 0
    for name in ("pendulum", "acrobot", "arm", "passive-arm", "car", "urdf", "planar_arm", "rrt", "kpiece", "est"):
        assert name in out
    assert "torque_limit" in out and "goal_bias" in out


def test_plan_json_has_every_field(capsys: pytest.CaptureFixture[str]) -> None:
    code, out, _ = run(capsys, "plan", "pendulum", "--set", "torque_limit=20", "--time", "5", "--seed", "3", "--json")
    assert code == 0
    data = json.loads(out)
    assert set(data) == {
        "planner", "problem", "seed", "solved", "exact", "time", "nodes",
        "propagations", "goal_distance", "path_duration", "path_controls",
    }  # fmt: skip
    assert data["planner"] == "rrt" and data["problem"] == "pendulum" and data["seed"] == 3
    assert data["solved"] and data["exact"]
    assert data["goal_distance"] <= 0.15
    assert data["nodes"] > 0 and data["propagations"] >= data["nodes"] - 1
    assert data["path_controls"] > 0 and data["path_duration"] > 0


def test_plan_from_cfg_file(capsys: pytest.CaptureFixture[str]) -> None:
    cfg = ROOT / "benchmarks" / "problems" / "two_link_urdf.cfg"
    code, out, _ = run(capsys, "plan", str(cfg), "--planner", "kpiece", "--time", "5", "--seed", "1", "--json")
    assert code == 0
    data = json.loads(out)
    assert data["problem"] == "urdf" and data["solved"]


@pytest.mark.parametrize(
    ("argv", "needle"),
    [
        (["plan", "pendulm"], "unknown problem 'pendulm'"),
        (["plan", "pendulum", "--set", "torque_limt=1"], "unknown parameter 'torque_limt'"),
        (["plan", "pendulum", "--set", "torque_limit=abc"], "invalid value 'abc' for 'torque_limit'"),
        (["plan", "pendulum", "--set", "torque_limit"], "key=value"),
        (["plan", "pendulum", "--planner", "foo"], "unknown planner 'foo'"),
        (["plan", "pendulum", "--param", "goal_bia=0.1"], "unknown parameter 'goal_bia'"),
        (["plan", "pendulum", "--time", "-1"], "time"),
        (["plan", "arm", "--set", "goal_position=3 0"], "unreachable by construction"),
        (["plan", "arm", "--set", "n_links=3", "--set", "start=0 0"], "3 values"),
        (["plan", "arm", "--set", "obstacles=circle(0, 0.5, 0.1)"], "start state"),
        (["plan", "pendulum", "--set", "goal=0 20"], "goal state"),
        (["plan", "/no/such/file.cfg"], "no such file"),
        (["replay", "/no/such/file.rrd"], "expected an existing .rrd file"),
        (["crawl", "--seed", "-1", "--cycles", "1"], "invalid value -1 for '--seed'"),
        (["plan", "pendulum", "--planner", "rgrrt", "--param", "seed=5", "--seed", "1"], "one seed"),
        (
            ["crawl", "--package-dir", "/no/such/meshes", "--cycles", "1"],
            "invalid value '/no/such/meshes' for '--package-dir'",
        ),
        (
            ["bench", str(ROOT / "benchmarks" / "pendulum.cfg"), "--out", "", "--dry-run"],
            "--out: expected an output folder",
        ),
    ],
)
def test_bad_input_is_one_clear_line(capsys: pytest.CaptureFixture[str], argv: list[str], needle: str) -> None:
    code, out, err = run(capsys, *argv)
    assert code == 2
    lines = err.strip().splitlines()
    assert len(lines) == 1, err
    assert lines[0].startswith("ompl-taskspace: error: ")
    assert needle in lines[0]
    assert "Traceback" not in err


PLANAR_BASE = """<?xml version="1.0"?>
<robot name="mobile">
  <link name="world"/>
  <link name="body"><inertial><mass value="1"/><inertia ixx="0.1" iyy="0.1" izz="0.1" ixy="0" ixz="0" iyz="0"/>
    </inertial><collision><geometry><box size="0.2 0.2 0.1"/></geometry></collision></link>
  <joint name="base_joint" type="planar"><parent link="world"/><child link="body"/><axis xyz="0 0 1"/>
    <limit lower="-1" upper="1" effort="1" velocity="1"/></joint>
</robot>
"""


def test_a_planar_base_without_bounds_and_two_goals_are_refused(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    """A URDF planar joint's x and y have no limits: the urdf problem says so, and how to model it, instead of a
    bare "invalid bounds"; a state goal and a task goal given together are refused, not one silently dropped."""
    (tmp_path / "mobile.urdf").write_text(PLANAR_BASE)
    cfg = tmp_path / "mobile.cfg"
    cfg.write_text("[problem]\nrobot = mobile.urdf\nvelocity_limit = 0.5\ngoal = 0.5 0.5 0\n")
    code, _, err = run(capsys, "plan", str(cfg))
    assert code == 2 and len(err.strip().splitlines()) == 1
    assert "base_joint/x, base_joint/y have none" in err and "two prismatic joints" in err
    two_goals = ["--set", "goal=0.1 0.2"]
    code, _, err = run(capsys, "plan", str(ROOT / "benchmarks" / "problems" / "two_link_urdf.cfg"), *two_goals)
    assert code == 2 and "either goal (a state) or goal_position (a task point), not both" in err


def test_npz_without_a_path_says_it_was_not_written(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], monkeypatch: pytest.MonkeyPatch
) -> None:
    import ompl_taskspace.plan as plan_module

    class NoPath:
        trajectory = None
        solved = False

        def summary(self) -> str:
            return "no solution"

    monkeypatch.setattr(plan_module, "plan", lambda *a, **k: NoPath())
    stale = tmp_path / "old.npz"
    stale.write_text("an earlier run's")
    code, out, err = run(capsys, "plan", "pendulum", "--npz", str(stale))
    assert code == 0 and "wrote" not in out
    assert f"so {stale} was not written" in err


def test_require_solution_fails_on_an_approximate_path(capsys: pytest.CaptureFixture[str]) -> None:
    # the 0.5 N m pendulum is not swung up in half a second: RRT returns an approximate path
    argv = ["plan", "pendulum", "--set", "torque_limit=0.5", "--time", "0.5", "--seed", "1", "--json"]
    code, out, _ = run(capsys, *argv, "--require-solution")
    got = json.loads(out.strip().splitlines()[-1])
    assert got["solved"] and not got["exact"]
    assert code == 1
    code, _, _ = run(capsys, *argv)
    assert code == 0


def test_malformed_cfg_names_file_line_key(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    cfg = tmp_path / "bad.cfg"
    cfg.write_text("[problem]\nname = arm\nn_links = -3\n")
    code, _, err = run(capsys, "plan", str(cfg))
    assert code == 2
    assert f"{cfg}:3" in err and "n_links" in err


def test_malformed_urdf_is_reported(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    urdf = tmp_path / "bad.urdf"
    urdf.write_text('<robot name="x">\n<link name="a">\n</robot>\n')
    cfg = tmp_path / "p.cfg"
    cfg.write_text("[problem]\nrobot = bad.urdf\ngoal = 0\n")
    code, _, err = run(capsys, "plan", str(cfg))
    assert code == 2
    assert "bad.urdf" in err and "line" in err


def test_debug_shows_the_traceback(capsys: pytest.CaptureFixture[str]) -> None:
    code, _, err = run(capsys, "--debug", "plan", "pendulm")
    assert code == 2
    assert "Traceback" in err


def test_console_script_exit_code_and_no_traceback() -> None:
    proc = subprocess.run(
        [sys.executable, "-m", "ompl_taskspace", "plan", "pendulum", "--planner", "nope"],
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert proc.returncode == 2
    assert proc.stderr.strip().splitlines() == [proc.stderr.strip()]  # one line, no leak noise
    assert "unknown planner 'nope'" in proc.stderr


def test_help_everywhere(capsys: pytest.CaptureFixture[str]) -> None:
    for argv in (["--help"], ["plan", "--help"], ["list", "--help"], ["demo", "--help"], ["replay", "--help"]):
        with pytest.raises(SystemExit) as exc:
            main(argv)
        assert exc.value.code == 0
        assert "usage:" in capsys.readouterr().out


def test_a_bad_set_on_a_cfg_problem_blames_the_command_line(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    cfg = tmp_path / "swing.cfg"
    cfg.write_text("[problem]\nname = pendulum\ntorque_limit = 5\n")
    code, _, err = run(capsys, "plan", str(cfg), "--set", "torque_limit=abc")
    assert code == 2
    assert "error: --set: invalid value 'abc' for 'torque_limit'" in err and ":3:" not in err, err
    code, _, err = run(capsys, "demo", "--n-links", "0", "--out", str(tmp_path))
    assert code == 2 and "error: --n-links: invalid value '0' for 'n_links'" in err, err


def test_npz_is_written_under_the_name_given(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    import numpy as np

    target = tmp_path / "swing_traj"  # no suffix: numpy's savez would have written swing_traj.npz
    code, out, _ = run(capsys, "plan", "pendulum", "--set", "torque_limit=20", "--seed", "3", "--npz", str(target))
    assert code == 0 and f"wrote {target}" in out
    assert target.is_file() and not (tmp_path / "swing_traj.npz").exists()
    with np.load(target) as data:
        assert data["states"].shape[0] == data["times"].shape[0]
