"""Load any URDF file as a fixed-base robot, with clear errors for every way it can be wrong.

Pinocchio's parser reports a malformed file as "does not contain a valid URDF model", so the
file is checked first with the standard library's XML parser (which gives the line) and a few
structural rules (unique link names, joints whose parent and child exist, one root link,
supported joint types, mimic joints that name an existing leader); only then is it handed to
Pinocchio. Mesh URIs are resolved by :class:`~ompl_taskspace.robots.packages.MeshResolver`
(``package_dirs``, ``ROS_PACKAGE_PATH``, ``AMENT_PREFIX_PATH``, the installed Python packages'
``share`` folders, the file's ancestors); an SRDF, locked joints and mimic joints are described in
:mod:`~ompl_taskspace.robots.robot`.
"""

from __future__ import annotations

import xml.etree.ElementTree as ET
from collections.abc import Mapping, Sequence
from pathlib import Path

from ompl_taskspace.core.exceptions import RobotModelError
from ompl_taskspace.robots.robot import DEFAULT_MAX_PINOCCHIO_DOFS, Robot
from ompl_taskspace.robots.urdf_checks import check_urdf_numbers

JOINT_TYPES = ("revolute", "continuous", "prismatic", "fixed", "planar", "floating")
PLANNABLE = ("revolute", "continuous", "prismatic", "fixed", "planar")


def validate_urdf(text: str, source: str) -> ET.Element:
    """Parse and check URDF text; raise :class:`RobotModelError` naming the problem."""
    try:
        root = ET.fromstring(text)
    except ET.ParseError as exc:
        line, col = exc.position
        raise RobotModelError(f"malformed XML at line {line}, column {col}: {exc}", source) from None
    if root.tag != "robot":
        raise RobotModelError(f"the root element is <{root.tag}>, a URDF needs <robot>", source)
    links = [link.get("name") for link in root.findall("link")]
    if not links:
        raise RobotModelError("the URDF has no <link>", source)
    if None in links or "" in links:
        raise RobotModelError("a <link> has no name attribute", source)
    dup = sorted({n for n in links if n is not None and links.count(n) > 1})
    if dup:
        raise RobotModelError(f"duplicate link names: {', '.join(str(d) for d in dup)}", source)
    link_set = set(links)
    children: set[str] = set()
    for joint in root.findall("joint"):
        name = joint.get("name")
        jtype = joint.get("type")
        if not name:
            raise RobotModelError("a <joint> has no name attribute", source)
        if jtype not in JOINT_TYPES:
            raise RobotModelError(
                f"joint '{name}' has type '{jtype}'; URDF joint types are: {', '.join(JOINT_TYPES)}", source
            )
        if jtype not in PLANNABLE:
            raise RobotModelError(
                f"joint '{name}' is '{jtype}': robots load with a fixed base, supported joint types are "
                f"{', '.join(PLANNABLE)}",
                source,
            )
        for tag in ("parent", "child"):
            el = joint.find(tag)
            ref = el.get("link") if el is not None else None
            if ref is None:
                raise RobotModelError(f"joint '{name}' has no <{tag} link=...>", source)
            if ref not in link_set:
                raise RobotModelError(
                    f"joint '{name}' names {tag} link '{ref}', which is not a link of the robot", source
                )
        child = joint.find("child").get("link")  # type: ignore[union-attr]
        if child in children:
            raise RobotModelError(f"link '{child}' is the child of more than one joint", source)
        children.add(child)  # type: ignore[arg-type]
        if jtype in ("revolute", "prismatic"):
            lim = joint.find("limit")
            if lim is None or lim.get("lower") is None or lim.get("upper") is None:
                raise RobotModelError(f"{jtype} joint '{name}' needs <limit lower=... upper=...>", source)
    joint_names = {j.get("name") for j in root.findall("joint")}
    for joint in root.findall("joint"):
        mimic = joint.find("mimic")
        if mimic is not None:
            leader = mimic.get("joint")
            if leader not in joint_names or leader == joint.get("name"):
                raise RobotModelError(
                    f"joint '{joint.get('name')}' mimics '{leader}', which is not another joint of the robot", source
                )
            for attr in ("multiplier", "offset"):
                try:
                    float(mimic.get(attr, "0"))
                except ValueError:
                    raise RobotModelError(
                        f"joint '{joint.get('name')}': <mimic {attr}=\"{mimic.get(attr)}\"> is not a number", source
                    ) from None
    roots = [n for n in links if n not in children]
    if len(roots) != 1:
        raise RobotModelError(
            f"a URDF needs exactly one root link, found {len(roots)}: {', '.join(map(str, roots))}", source
        )
    check_urdf_numbers(root, source)  # finite limits, non-negative masses, no zero axis
    return root


def load_urdf(
    path: str | Path,
    *,
    name: str | None = None,
    passive_joints: Sequence[str] = (),
    package_dirs: Sequence[str] = (),
    max_pinocchio_dofs: int = DEFAULT_MAX_PINOCCHIO_DOFS,
    srdf: str | Path | None = None,
    locked_joints: Mapping[str, float | None] | Sequence[str] = (),
    lock_reference: str | None = None,
) -> Robot:
    """Load a URDF file as a fixed-base :class:`Robot`.

    Args:
        path: The ``.urdf`` file.
        name: Robot name (default: the URDF's ``<robot name>``).
        passive_joints: Joints without actuator (also: any joint with effort limit 0).
        package_dirs: Folders searched first for ``package://`` mesh URIs (then ``ROS_PACKAGE_PATH``,
            ``AMENT_PREFIX_PATH``, the installed Python packages' ``share`` folders and the file's
            ancestors: :mod:`~ompl_taskspace.robots.packages`).
        max_pinocchio_dofs: Size limit for building Pinocchio data.
        srdf: An SRDF file: disabled collision pairs and named configurations.
        locked_joints: Joints fixed out of the model (Pinocchio's ``buildReducedModel``), as
            ``{joint: value or None}`` or a list of names (each at its default value, see
            :class:`Robot`).
        lock_reference: The SRDF named configuration the locked joints without a value take theirs from.

    Raises:
        RobotModelError: A missing or malformed file, an unsupported joint, a mesh that cannot be
            found (naming its URI and the folders searched), an SRDF that cannot be applied.
    """
    p = Path(path)
    if not p.exists():
        raise RobotModelError("no such file", p)
    if not p.is_file():
        raise RobotModelError("not a file", p)
    try:
        text = p.read_text(encoding="utf-8")
    except (OSError, UnicodeDecodeError) as exc:
        raise RobotModelError(f"cannot read the file: {exc}", p) from None
    root = validate_urdf(text, str(p))
    if srdf is not None and not Path(srdf).is_file():
        raise RobotModelError("no such SRDF file", srdf)
    locked = dict(locked_joints) if isinstance(locked_joints, Mapping) else dict.fromkeys(locked_joints)
    robot = Robot(
        name or root.get("name") or p.stem,
        text,
        source=str(p),
        package_dirs=list(package_dirs),
        passive_joints=passive_joints,
        max_pinocchio_dofs=max_pinocchio_dofs,
        base_dir=str(p.parent.resolve()),
        srdf=str(Path(srdf).resolve()) if srdf is not None else None,
        locked_joints=locked,
        lock_reference=lock_reference,
    )
    robot.mesh_resolver  # noqa: B018 (refuses package_dirs that do not exist, before any planning)
    return robot
