"""Arm description → readable xacro instance → URDF (a kinematic tree, cuts recorded).

The instance calls the macros of ``xacro/hybrid_arm.xacro`` (shipped as package data, found
with :mod:`importlib.resources`); it includes them through the xacro argument
``hybrid_arm_macros`` (default: a file ``hybrid_arm.xacro`` beside the instance), so a ROS user
can expand it with ``xacro forging.urdf.xacro hybrid_arm_macros:=/path/hybrid_arm.xacro``.

Every string from the description is escaped twice on its way in: for xacro (a run of ``$``
before ``{`` or ``(`` gets one more ``$`` per time xacro evaluates the text, so xacro's eval
never sees user text) and for XML (quotes, ``<``, ``&``, and tab/newline/CR as character
references so that attribute normalisation cannot rewrite them). Xacro evaluates a macro
attribute once, but the text of a block (``**content``: the visuals with their mesh file
names) once at every macro call that passes it on and once where it is inserted
(:data:`CONTENT_PASSES`); the written URDF is checked to hold every mesh file name literally.
Mesh file names must be a ``package://`` URI or a relative path that stays inside the
description's folder; they are never resolved by evaluation. Comments quote names with ``--``
broken up, and the text is built element by element, never rewritten by string replacement.
Numbers are written with ``repr`` (shortest exact round trip), so generation is
byte-for-byte deterministic. A description's ``cylinders:`` are written as ``<hp:cylinder>``
records (:mod:`hybrid_pin.description.cylinder_element`) beside ``hp:actuated``.
"""

from __future__ import annotations

import importlib.resources
import logging
import tempfile
from collections.abc import Mapping, Sequence
from pathlib import Path

import numpy as np

from hybrid_pin._files import write_files
from hybrid_pin.description.markup import (
    CONTENT_PASSES,
    check_strings,
    check_urdf_meshes,
    content_xml,
    inertial_xml,
    num_text,
    vec_text,
    xml_comment,
    xs,
)
from hybrid_pin.description.planarity import loop_is_planar
from hybrid_pin.exceptions import HybridPinError, OutputFileError, SpecError
from hybrid_pin.spec import WORLD, ArmSpec, InertialSpec, LinkSpec, LoopSpec, Origin
from hybrid_pin.spec.types import cut_frame_names as spec_cut_frame_names

__all__ = [
    "HP_NAMESPACE",
    "cut_frame_names",
    "dependent_order",
    "macros_path",
    "build_xacro_instance",
    "expand_xacro",
    "write_urdf",
    "split_inertia_for_weld",
]

log = logging.getLogger(__name__)

#: XML namespace of the ``hp:`` attributes and elements hybrid_pin adds to URDF+
HP_NAMESPACE = "https://hybrid-pin.github.io/ns/hybrid-arm/1"
XACRO_NAMESPACE = "http://www.ros.org/wiki/xacro"

def macros_path() -> Path:
    """Path of the shipped ``hybrid_arm.xacro`` macro file."""
    ref = importlib.resources.files("hybrid_pin.description.data").joinpath("hybrid_arm.xacro")
    return Path(str(ref))


def split_inertia_for_weld(
    inertial: InertialSpec, cut_in_pred: Origin
) -> tuple[InertialSpec, InertialSpec]:
    """Split a member for a ``6d`` closure: half stays, half moves to the cut body.

    Both halves have the member's centre of mass and half its mass and rotational inertia; the
    second half is expressed in the cut frame C (pose ``cut_in_pred`` in the member's frame),
    so that, welded at C, the two halves are exactly the original body.
    """
    import pinocchio as pin

    half_mass = inertial.mass / 2.0
    half_i = inertial.tensor() / 2.0
    stay = InertialSpec(half_mass, inertial.com, tuple(map(tuple, half_i)), inertial.formula)  # type: ignore[arg-type]
    mat = cut_in_pred.matrix()
    pose = pin.SE3(mat[:3, :3], mat[:3, 3])
    moved = pose.actInv(pin.Inertia(half_mass, np.array(inertial.com), half_i))
    com = tuple(float(c) for c in moved.lever)
    rows = tuple(tuple(float(x) for x in r) for r in moved.inertia)
    return stay, InertialSpec(half_mass, com, rows, inertial.formula + " (split half)")  # type: ignore[arg-type]


def _joint_attrs(link: LinkSpec, actuated: set[str], prefix: str = "", name_key: str = "joint",
                 with_type: bool = True) -> str:
    """The joint's macro attributes ``NAME_KEY="..." PREFIXtype="..." PREFIXxyz="..." ...``.

    Args:
        link: the link whose joint is written.
        actuated: names of the actuated joints.
        prefix: prefix of every attribute name but the joint's name (``q1_`` for lk1).
        name_key: attribute that carries the joint's name (``joint``, ``q1``, ``q2``).
        with_type: write ``PREFIXtype`` (the cylinder macro fixes the types itself).
    """
    j = link.joint
    attrs = [(name_key, xs(j.name))]
    if with_type:
        attrs.append((f"{prefix}type", j.type))
    attrs += [
        (f"{prefix}xyz", vec_text(j.origin.xyz)),
        (f"{prefix}rpy", vec_text(j.origin.rpy)),
        (f"{prefix}axis", vec_text(j.axis)),
        (f"{prefix}lower", num_text(j.limits.lower)),
        (f"{prefix}upper", num_text(j.limits.upper)),
        (f"{prefix}effort", num_text(j.limits.effort)),
        (f"{prefix}velocity", num_text(j.limits.velocity)),
        (f"{prefix}independent", "true" if j.name in actuated else "false"),
    ]
    return " ".join(f'{key}="{value}"' for key, value in attrs)


def _colour(link: LinkSpec, actuated: set[str]) -> str:
    if link.role == "main":
        return "main"
    return "actuated" if link.joint.name in actuated else "loop"


def dependent_order(spec: ArmSpec) -> list[str]:
    """The dependent coordinates z in their stated order: main-link joints (main order), then
    each loop's members (lk1, lk2) in loop order, then the pins of 6d closures in loop order."""
    act = set(spec.actuated)
    order = [lk.joint.name for lk in spec.main_links]
    for lp in spec.loops:
        order += [lp.lk1.joint.name, lp.lk2.joint.name]
    order += [lp.closure.joint for lp in spec.loops if lp.closure.kind == "6d"]
    return [j for j in order if j not in act]


def build_xacro_instance(spec: ArmSpec, source_name: str | None = None,
                         cut_frames: bool = False,
                         successor_points: Mapping[str, Sequence[float]] | None = None) -> str:
    """Return the text of a ``.urdf.xacro`` instance that calls the hybrid_arm macros.

    Args:
        spec: a validated arm description.
        source_name: file name of the description, quoted in the header comment.
        cut_frames: add the fixed links ``closing_<loop>_1/_2`` at the two closure points of
            every loop (:func:`cut_frame_names`).
        successor_points: loop -> (3,) where ``closing_<loop>_2`` sits in the successor
            link [m], for loops the model closes elsewhere than the description's successor
            point (a planar loop's point moved along the pin:
            :func:`hybrid_pin.robot.successor_cut_points`); the others sit at the
            description's points.
    """
    check_strings(spec)
    act = set(spec.actuated)
    links = {lk.name: lk for lk in spec.links}
    src = xml_comment(source_name or spec.name)
    out = [
        '<?xml version="1.0"?>\n',
        f"<!-- Generated by hybrid_pin from {src}. Edit the description, not this file. -->\n",
        f'<robot xmlns:xacro="{XACRO_NAMESPACE}" xmlns:hp="{HP_NAMESPACE}" name="{xs(spec.name)}">\n',
        '  <xacro:arg name="hybrid_arm_macros" default="hybrid_arm.xacro"/>\n',
        '  <xacro:include filename="$(arg hybrid_arm_macros)"/>\n\n',
        f'  <link name="{WORLD}"/>\n\n',
    ]
    for lk in spec.main_links:
        full = links[lk.name]
        out.append(f"  <!-- main link {xml_comment(lk.name)} -->\n")
        out.append(
            f'  <xacro:main_link name="{xs(lk.name)}" parent="{xs(full.parent or WORLD)}" '
            f"{_joint_attrs(full, act)}>\n"
        )
        out.append(content_xml(full, full.inertial, "main", "content", "    ",
                            CONTENT_PASSES["main_link"]))
        out.append("  </xacro:main_link>\n\n")
    for lp in spec.loops:
        out.append(_loop_xml(spec, lp, links, act))
    out.append("  <!-- the independent coordinates u, in order -->\n  <hp:actuated>\n")
    for j in spec.actuated:
        out.append(f'    <hp:joint name="{xs(j)}"/>\n')
    out.append("  </hp:actuated>\n")
    out.append("  <!-- the dependent coordinates z, in order -->\n  <hp:dependent>\n")
    for j in dependent_order(spec):
        out.append(f'    <hp:joint name="{xs(j)}"/>\n')
    out.append("  </hp:dependent>\n\n")
    out.append(_cylinders_xml(spec))
    ee = spec.end_effector
    out.append(f"  <!-- end effector -->\n  <link name=\"{xs(ee.name)}\" hp:role=\"end_effector\"/>\n")
    out.append(
        f'  <joint name="{xs(ee.name)}_joint" type="fixed" independent="false">\n'
        f'    <parent link="{xs(ee.link)}"/>\n    <child link="{xs(ee.name)}"/>\n'
        f'    <origin xyz="{vec_text(ee.origin.xyz)}" rpy="{vec_text(ee.origin.rpy)}"/>\n  </joint>\n'
    )
    if cut_frames:
        out.append(_cut_frames_xml(spec, successor_points or {}))
    out.append("</robot>\n")
    return "".join(out)


def _cylinders_xml(spec: ArmSpec) -> str:
    """One ``<hp:cylinder>`` per described cylinder (:mod:`hybrid_pin.description.cylinder_element`):
    diameters [m], relief pressure [Pa], push and pull limits [N], dead volumes [m³]."""
    if not spec.cylinders:
        return ""
    out = ["  <!-- hydraulic cylinders: diameters [m], relief pressure [Pa], force limits [N] "
           "(the stroke joint's effort is the push), dead volumes [m^3] -->\n"]
    for c in spec.cylinders:
        nums = (("bore", c.bore), ("rod", c.rod), ("relief_pressure", c.relief_pressure),
                ("push", c.push), ("pull", c.pull), ("dead_volume_bore", c.dead_volume_bore),
                ("dead_volume_rod", c.dead_volume_rod))
        attrs = " ".join(f'{k}="{num_text(v)}"' for k, v in nums)
        out.append(f'  <hp:cylinder name="{xs(c.name)}" loop="{xs(c.name)}" '
                   f'joint="{xs(c.stroke_joint)}"\n      {attrs}/>\n')
    out.append("\n")
    return "".join(out)


def cut_frame_names(lp: LoopSpec) -> tuple[str, str]:
    """The two cut-frame links of a loop: ``closing_<loop>_1`` (on the predecessor) and
    ``closing_<loop>_2`` (on the successor); the names are owned (and reserved in every
    description) by :func:`hybrid_pin.spec.types.cut_frame_names`."""
    return spec_cut_frame_names(lp.name)


def _cut_frames_xml(spec: ArmSpec, successor_points: Mapping[str, Sequence[float]]) -> str:
    """Fixed links at the two closure points of every loop (``hp:role="closing"``): the
    frames placo and other loop-aware tools close; hybrid_pin's reader ignores them.
    ``closing_<loop>_2`` sits at ``successor_points[loop]`` where given."""
    out = ["  <!-- cut frames: the two closure points of each loop (fixed, massless) -->\n"]
    for lp in spec.loops:
        c = lp.closure
        moved = successor_points.get(lp.name)
        succ_xyz = c.in_successor.xyz if moved is None else tuple(float(v) for v in moved)
        if moved is not None:
            out.append(f"  <!-- loop {xml_comment(lp.name)}: closing_2 where the model closes "
                       "the loop, moved along the pin onto closing_1's plane -->\n")
        for name, link, xyz, rpy in zip(cut_frame_names(lp), (lp.predecessor, lp.successor),
                                        (c.in_predecessor.xyz, succ_xyz),
                                        (c.in_predecessor.rpy, c.in_successor.rpy), strict=True):
            out.append(
                f'  <link name="{xs(name)}" hp:role="closing"/>\n'
                f'  <joint name="{xs(name)}_joint" type="fixed" independent="false">\n'
                f'    <parent link="{xs(link)}"/>\n    <child link="{xs(name)}"/>\n'
                f'    <origin xyz="{vec_text(xyz)}" rpy="{vec_text(rpy)}"/>\n'
                "  </joint>\n")
    return "".join(out)


def _loop_xml(spec: ArmSpec, lp: LoopSpec, links: dict[str, LinkSpec], act: set[str]) -> str:
    lk1, lk2 = links[lp.lk1.name], links[lp.lk2.name]
    c = lp.closure
    inertial = {lk1.name: lk1.inertial, lk2.name: lk2.inertial}
    cut_content = "    <cut_content/>\n"
    if c.kind == "6d":
        pred = links[lp.predecessor]
        stay, moved = split_inertia_for_weld(pred.inertial, c.in_predecessor)
        inertial[pred.name] = stay
        body = inertial_xml(moved, "        ")
        cut_content = f"    <cut_content>\n{body}      </cut_content>\n"
    is_cyl = lk1.joint.type == "revolute" and lk2.joint.type == "prismatic" and lp.type == "A"
    macro = "hydraulic_cylinder" if is_cyl else f"loop_{lp.type}"
    if lp.assembly_mode not in (1, -1):  # an assembly_hint not yet derived
        raise SpecError(f"loops[{lp.name}].assembly_mode", lp.assembly_mode,
                        "+1 or -1: a loop given by assembly_hint gets its sign from "
                        "hybrid_pin.build_robot (which derives it); write "
                        "build_robot(spec).spec")
    mode = "1" if lp.assembly_mode > 0 else "-1"
    planar = "true" if loop_is_planar(spec, lp) else "false"
    head = (f'name="{xs(lp.name)}" closure="{c.kind}" mode="{mode}" planar="{planar}" '
            f'base="{xs(lp.base)}" link="{xs(lp.link)}"')
    if is_cyl:
        members = f'barrel="{xs(lk1.name)}" rod="{xs(lk2.name)}"'
        passes = CONTENT_PASSES["hydraulic_cylinder"]
    else:
        members = f'lk1="{xs(lk1.name)}" lk2="{xs(lk2.name)}"'
        passes = CONTENT_PASSES["loop"]
    j1 = _joint_attrs(lk1, act, "q1_", name_key="q1", with_type=not is_cyl)
    j2 = _joint_attrs(lk2, act, "q2_", name_key="q2", with_type=not is_cyl)
    cut = (
        f'cut="{xs(c.joint)}" pred_xyz="{vec_text(c.in_predecessor.xyz)}" '
        f'pred_rpy="{vec_text(c.in_predecessor.rpy)}" succ_xyz="{vec_text(c.in_successor.xyz)}" '
        f'succ_rpy="{vec_text(c.in_successor.rpy)}" axis="{vec_text(c.axis)}"'
    )
    return (
        f"  <!-- loop {xml_comment(lp.name)}: type {lp.type}, cut {xml_comment(lp.predecessor)} | "
        f"{xml_comment(lp.successor)}, output link {xml_comment(lp.output_link)} -->\n"
        f"  <xacro:{macro} {head}\n      {members}\n      {j1}\n      {j2}\n      {cut}>\n"
        + content_xml(lk1, inertial[lk1.name], _colour(lk1, act), "lk1_content", "    ", passes)
        + content_xml(lk2, inertial[lk2.name], _colour(lk2, act), "lk2_content", "    ", passes)
        + cut_content
        + f"  </xacro:{macro}>\n\n"
    )


def expand_xacro(instance_path: Path, macros: Path | None = None) -> str:
    """Expand a ``.urdf.xacro`` instance with the xacro package (no ROS) and return the URDF.

    Raises:
        HybridPinError: wrapping xacro's error, naming the file.
    """
    import xml.dom.minidom

    import xacro

    macros = macros or macros_path()
    try:
        doc = xacro.process_file(  # type: ignore[attr-defined]
            str(instance_path), mappings={"hybrid_arm_macros": str(macros)})
    except Exception as exc:  # xacro raises XacroException and plain errors alike
        raise HybridPinError(f"xacro failed on {instance_path}: {exc}") from exc
    # drop xacro's banner (it quotes the absolute input path; we want reproducible output)
    for node in list(doc.childNodes):
        if node.nodeType == xml.dom.minidom.Node.COMMENT_NODE:
            doc.removeChild(node)
    text = doc.toprettyxml(indent="  ")
    lines = [ln for ln in text.splitlines() if ln.strip()]
    header = (
        f"<!-- Generated by hybrid_pin by expanding {xml_comment(instance_path.name)}; "
        "a kinematic tree, loop cuts in <loop> (URDF+). -->"
    )
    return "\n".join([lines[0], header, *lines[1:]]) + "\n"


def write_urdf(spec: ArmSpec, out: str | Path, source_name: str | None = None, *,
               inputs: Sequence[str | Path] = (), force: bool = False,
               cut_frames: bool = False,
               successor_points: Mapping[str, Sequence[float]] | None = None
               ) -> tuple[Path, Path]:
    """Write ``OUT.urdf.xacro`` (the instance) and ``OUT.urdf`` (its expansion), safely.

    The instance is expanded in a temporary folder; then both files are written atomically
    (temporary file and rename, see :mod:`hybrid_pin._files`): a failure leaves the previous
    files intact. The description file (``spec.source``) and ``inputs`` are never overwritten,
    nor is a symlink, nor (unless ``force``) an existing file that hybrid_pin did not write.

    Args:
        spec: validated description.
        out: the URDF path; the instance is written beside it with the suffix ``.urdf.xacro``.
        source_name: name of the description file, quoted in the headers.
        inputs: further files the caller read (never overwritten).
        force: overwrite existing files that carry no "Generated by hybrid_pin" marker.
        cut_frames: add the cut-frame links ``closing_<loop>_1/_2`` (see
            :func:`build_xacro_instance`).
        successor_points: where ``closing_<loop>_2`` sits when the model closes the loop
            elsewhere (:func:`build_xacro_instance`).

    Returns:
        (urdf path, xacro instance path).

    Raises:
        OutputFileError: a target is refused or cannot be written (nothing was changed).
    """
    out = Path(out)
    if out.suffix != ".urdf":
        out = out.with_suffix(".urdf")
    inst = out.with_name(out.stem + ".urdf.xacro")
    read = [*inputs, *([spec.source] if spec.source else [])]
    text = build_xacro_instance(spec, source_name, cut_frames, successor_points)
    with tempfile.TemporaryDirectory(prefix="hybrid_pin_xacro_") as tmp:
        staged = Path(tmp) / inst.name
        try:
            staged.write_text(text, encoding="utf-8")
        except OSError as exc:  # e.g. a file name too long for the file system
            raise OutputFileError(inst, f"cannot stage it: {exc.strerror or exc}; nothing was "
                                  "written, existing files are unchanged") from exc
        urdf = expand_xacro(staged)
    check_urdf_meshes(spec, urdf)
    write_files({inst: text, out: urdf}, inputs=read, force=force)
    log.info("wrote %s and %s", inst, out)
    return out, inst
