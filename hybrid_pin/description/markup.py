"""XML and xacro text of a description: escaping, checks of user strings, element fragments.

Every string from the description is escaped twice on its way in (see
:mod:`hybrid_pin.description.xacro_gen`): for xacro (:func:`xacro_literal`) and for XML
(:func:`xs`); comments quote names with ``--`` broken up (:func:`xml_comment`). Numbers
are written with ``repr`` (:func:`num_text`), so generation is byte-for-byte deterministic.
"""

from __future__ import annotations

import posixpath
import re
from xml.sax.saxutils import escape

from hybrid_pin.exceptions import HybridPinError, SpecError, short_repr
from hybrid_pin.spec import ArmSpec, InertialSpec, LinkSpec, VisualSpec

__all__ = [
    "COLOURS", "CONTENT_PASSES", "xacro_literal", "xs", "xml_comment", "check_literal",
    "check_strings", "check_urdf_meshes", "check_mesh_filename", "num_text", "vec_text",
    "inertial_xml", "visual_xml", "content_xml",
]

#: URDF material (name, rgba) of a link by its role: main, loop or actuated member
COLOURS = {  # rgba of the materials by role
    "main": ("hp_main", "0.55 0.62 0.72 1"),
    "loop": ("hp_loop", "0.35 0.70 0.40 1"),
    "actuated": ("hp_actuated", "0.95 0.55 0.15 1"),
}


#: how many times xacro evaluates the text of a content block before it lands in the URDF,
#: per macro of ``hybrid_arm.xacro`` that receives it: once at each call that passes the block
#: on, once where ``insert_block`` puts it (main_link -> hybrid_body: 1 + 2; loop_X ->
#: _loop_members -> main_link -> hybrid_body: 1 + 4; hydraulic_cylinder -> loop_A -> ...: 1 + 5).
#: A test expands a hostile mesh name through every macro and write_urdf re-checks each URDF.
CONTENT_PASSES = {"main_link": 3, "loop": 5, "hydraulic_cylinder": 6}

#: a run of two or more ``$`` not followed by ``{`` or ``(``: xacro rejects it ("invalid
#: expression") and has no escape for it
_BARE_DOLLARS = re.compile(r"(?<!\$)\$\$+(?![{($])")
#: a URI scheme (``package:``, ``file:``, ``http:``; also a Windows drive ``C:``)
_SCHEME = re.compile(r"^[A-Za-z][A-Za-z0-9+.-]*:")


def xacro_literal(text: str, passes: int = 1) -> str:
    """``text`` such that ``passes`` evaluations by xacro give back ``text`` itself.

    xacro turns a run of n >= 2 ``$`` before ``{`` or ``(`` into n - 1 ``$`` and evaluates a
    single one; every such run therefore gets ``passes`` more ``$``.
    """
    return re.sub(r"(\$+)(?=[{(])", lambda m: m.group(1) + "$" * passes, text)


def xs(text: str, passes: int = 1) -> str:
    """Escape a user string for a xacro attribute value (xacro, then XML).

    Args:
        text: the string from the description.
        passes: how many times xacro evaluates the attribute (1 for a macro parameter, see
            :data:`CONTENT_PASSES` for block content).
    """
    return escape(xacro_literal(text, passes),
                  {'"': "&quot;", "'": "&apos;", "\t": "&#9;", "\n": "&#10;", "\r": "&#13;"})


def xml_comment(text: str) -> str:
    """``text`` made safe inside an XML comment: no ``--``, no trailing ``-``, printable."""
    text = "".join(c if c.isprintable() else "?" for c in str(text))
    text = re.sub(r"-(?=-)", "- ", text)
    return text + " " if text.endswith("-") else text


def check_literal(text: str, field: str) -> None:
    """Raise :class:`SpecError` for a string that xacro cannot carry literally."""
    if _BARE_DOLLARS.search(text):
        raise SpecError(field, text, "no run of two or more '$' that is not followed by '{' "
                        "or '(' (xacro cannot write it literally)")


def check_mesh_filename(mesh: str, field: str) -> None:
    """Raise :class:`SpecError` unless ``mesh`` names a file inside the description's folder.

    Accepted: ``package://PKG/PATH`` and relative paths (POSIX separators) that stay inside the
    folder after normalisation. Refused: absolute paths, other URI schemes (``file://``,
    ``http://``), ``..`` leaving the folder, a path naming the folder itself, backslashes and
    non-printable characters.

    Args:
        mesh: the mesh file name of a visual.
        field: its description path, e.g. ``links[l2].visual[0].mesh``.

    Raises:
        SpecError: naming ``field`` and the file name.
    """
    expected = ("a package:// URI or a relative path inside the description's folder "
                "(no absolute path, no '..' above the folder, no other URI scheme)")
    if not mesh or not mesh.isprintable() or "\\" in mesh:
        raise SpecError(field, mesh, expected)
    if mesh.startswith("package://"):
        package, _, rel = mesh[len("package://"):].partition("/")
        if not package or package in (".", ".."):
            raise SpecError(field, mesh, expected)
    elif _SCHEME.match(mesh) or mesh.startswith("/"):
        raise SpecError(field, mesh, expected)
    else:
        rel = mesh
    norm = posixpath.normpath(rel) if rel else "."
    if norm in (".", "..") or norm.startswith(("../", "/")):  # the folder itself, or above
        raise SpecError(field, mesh, expected)
    check_literal(mesh, field)


def check_strings(spec: ArmSpec) -> None:
    """Check every string the instance will carry (names, mesh file names) up front.

    Raises:
        SpecError: naming the field of the first string xacro cannot carry literally or the
            first mesh file name outside the description's folder.
    """
    check_literal(spec.name, "name")
    for lk in spec.links:
        check_literal(lk.name, f"links[{lk.name}].name")
        check_literal(lk.joint.name, f"links[{lk.name}].joint.name")
        for i, vis in enumerate(lk.visuals):
            if vis.shape == "mesh" or vis.mesh is not None:
                check_mesh_filename(vis.mesh or "", f"links[{lk.name}].visual[{i}].mesh")
    for lp in spec.loops:
        check_literal(lp.name, f"loops[{lp.name}].name")
        check_literal(lp.closure.joint, f"loops[{lp.name}].closure.joint")
    check_literal(spec.end_effector.name, "end_effector.name")


def check_urdf_meshes(spec: ArmSpec, urdf: str) -> None:
    """Check that the expanded URDF holds every mesh file name of ``spec`` literally.

    Raises:
        HybridPinError: if xacro evaluated a mesh file name (a bug: :data:`CONTENT_PASSES`
            disagrees with the macros or with the installed xacro).
    """
    from lxml import etree

    wanted = {lk.name: [v.mesh for v in lk.visuals if v.shape == "mesh"] for lk in spec.links}
    if not any(wanted.values()):
        return
    parser = etree.XMLParser(resolve_entities=False, no_network=True, huge_tree=False)
    root = etree.fromstring(urdf.encode("utf-8"), parser)
    for link in root.iter("link"):
        name = link.get("name", "")
        if name not in wanted:
            continue
        got = [m.get("filename") for m in link.iterfind("visual/geometry/mesh")]
        if got != wanted[name]:
            raise HybridPinError(
                f"link {short_repr(name)}: the URDF's mesh file names {short_repr(got)} differ "
                f"from the description's {short_repr(wanted[name])}; this is a bug in "
                "hybrid_pin.description (xacro evaluated the text), please report it")


def num_text(x: float) -> str:
    """A float as URDF text: ``repr`` (round-trip exact), ``0.0`` for both zeros."""
    x = float(x)
    if x == 0.0:
        return "0.0"
    return repr(x)


def vec_text(v) -> str:
    """A vector as URDF text: its :func:`num_text` values, space-separated."""
    return " ".join(num_text(c) for c in v)


def inertial_xml(inertial: InertialSpec, indent: str) -> str:
    """The ``<inertial>`` element of a link (mass [kg], centre of mass [m], tensor [kg m²])."""
    i = inertial.tensor()
    return (
        f'{indent}<inertial>\n'
        f'{indent}  <origin xyz="{vec_text(inertial.com)}" rpy="0.0 0.0 0.0"/>\n'
        f'{indent}  <mass value="{num_text(inertial.mass)}"/>\n'
        f'{indent}  <inertia ixx="{num_text(i[0, 0])}" ixy="{num_text(i[0, 1])}" ixz="{num_text(i[0, 2])}" '
        f'iyy="{num_text(i[1, 1])}" iyz="{num_text(i[1, 2])}" izz="{num_text(i[2, 2])}"/>\n'
        f'{indent}</inertial>\n'
    )


def visual_xml(vis: VisualSpec, colour: str, indent: str, passes: int) -> str:
    """The ``<visual>`` element of one visual of a link, in the material ``colour``."""
    if vis.shape == "box":
        geom = f'<box size="{vec_text(vis.dims)}"/>'
    elif vis.shape == "cylinder":
        geom = f'<cylinder radius="{num_text(vis.dims[0])}" length="{num_text(vis.dims[1])}"/>'
    elif vis.shape == "sphere":
        geom = f'<sphere radius="{num_text(vis.dims[0])}"/>'
    else:
        geom = f'<mesh filename="{xs(vis.mesh or "", passes)}"/>'
    mat, rgba = COLOURS[colour]
    return (
        f'{indent}<visual>\n'
        f'{indent}  <origin xyz="{vec_text(vis.origin.xyz)}" rpy="{vec_text(vis.origin.rpy)}"/>\n'
        f'{indent}  <geometry>{geom}</geometry>\n'
        f'{indent}  <material name="{mat}"><color rgba="{rgba}"/></material>\n'
        f'{indent}</visual>\n'
    )


def content_xml(link: LinkSpec, inertial: InertialSpec, colour: str, tag: str, indent: str,
             passes: int) -> str:
    """The ``**content`` block of a link: inertial and visuals; ``passes``: how many times
    xacro evaluates it (:data:`CONTENT_PASSES` of the macro it is given to)."""
    body = inertial_xml(inertial, indent + "  ")
    for vis in link.visuals:
        body += visual_xml(vis, colour, indent + "  ", passes)
    return f"{indent}<{tag}>\n{body}{indent}</{tag}>\n"
