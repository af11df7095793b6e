"""Strict reader of the loop records of a generated URDF (URDF+ ``<loop>`` + ``hp:`` namespace).

Schema (see README, "URDF schema"):

.. code-block:: xml

   <robot xmlns:hp="https://hybrid-pin.github.io/ns/hybrid-arm/1" ...>
     <link name="l2" hp:role="main|loop|split|end_effector|closing"> ... </link>
     <joint name="q12" type="prismatic" independent="true|false"> ... </joint>
     <loop name="m1" type="revolute|fixed" hp:loop="theta1" hp:loop_type="A|B|C|D|generic"
           hp:closure="point|6d" hp:assembly_mode="1|-1" hp:planar="true|false"
           hp:base=".." hp:link=".."
           hp:lk1=".." hp:lk2=".." [hp:cut_joint=".." for 6d]>
       <predecessor link="l12"><origin xyz=".." rpy=".."/></predecessor>
       <successor link="l2"><origin xyz=".." rpy=".."/></successor>
       <axis xyz="0 -1 0"/>
     </loop>
     <hp:actuated><hp:joint name="q1"/> ...</hp:actuated>
     <hp:cylinder name="boom_cyl" loop="boom_cyl" joint="boom_stroke" bore=".." rod=".."
                  relief_pressure=".." push=".." pull=".." dead_volume_bore=".."
                  dead_volume_rod=".."/>   (one per described cylinder, see
                  :mod:`~hybrid_pin.description.cylinder_element`)
   </robot>

Plain URDF+ files are read too: a ``<loop>`` with only predecessor, successor, axis and type
is a loop whose ``hp:`` fields are found from the tree (:mod:`~hybrid_pin.description.loop_element`,
:mod:`~hybrid_pin.description.urdfplus`); without ``hp:actuated``, u is the moving joints whose
``independent`` reads true (missing reads true, the URDF+ reference parser's rule).
``<coupling>`` and ``<mimic>`` are refused; links with ``hp:role="closing"`` (cut frames) are
ignored. A joint's ``<dynamics damping friction>`` is not modelled (the dynamics, ``simulate``
and the MJCF export are frictionless, as Pinocchio's rnea and aba): a nonzero one is warned
about (logged), not silently dropped.

Every element and attribute in the ``hp`` namespace, and every child of ``<loop>``, must be
known: every missing or unknown item is collected and one
:class:`~hybrid_pin.exceptions.UrdfLoopError` lists them all, each with its line number
(``problems`` attribute). Malformed XML and bad numbers raise at once (no silent recovery). A
URDF that hybrid_pin wrote (``hp:role`` or ``hp_*`` materials) but that holds no ``<loop>``
lost its loop records to a tool that does not know URDF+, and says so.

A URDF is untrusted input, checked as strictly as a YAML description (same rules, same
limits, see :mod:`hybrid_pin.spec.limits`):

* the file is at most :data:`MAX_URDF_BYTES` and UTF-8; it holds at most
  :data:`MAX_URDF_BODIES` links and as many joints, and at most ``MAX_LOOPS`` loops
  (:class:`~hybrid_pin.exceptions.InputLimitError`);
* every link, joint and loop name follows the description's name rule (printable, no
  whitespace, at most 128 characters) and is unique across links, joints and loops;
* every origin, axis and limit is finite and at most :data:`MAX_URDF_MAGNITUDE` in magnitude,
  an axis is not zero, a revolute or prismatic joint's lower limit is not above its upper one
  (:class:`~hybrid_pin.exceptions.UrdfLoopError` naming the element and line);
* a ``<mesh>`` file name is a ``package://`` URI or a path inside the URDF's folder (an
  absolute path or a ``file://`` URI only if its real path lies inside it), as a description's
  meshes: ``view --html`` embeds mesh files into its page;
* every ``<inertial>`` passes :func:`hybrid_pin.spec.inertia.validate_mass_properties`, the
  check of the YAML path (:class:`~hybrid_pin.exceptions.InertiaError` naming
  ``links[NAME].inertial``, with the file and line as its source).
"""

from __future__ import annotations

import logging
from dataclasses import dataclass
from pathlib import Path

from lxml import etree

from hybrid_pin._reading import read_bounded, strip_bom
from hybrid_pin.description.cylinder_element import CylinderRecord, read_cylinders
from hybrid_pin.description.loop_element import HP, URDF_LOOP_TYPES, LoopRecord, read_loop
from hybrid_pin.description.urdf_checks import (
    MAX_URDF_BODIES,
    MAX_URDF_BYTES,
    MAX_URDF_MAGNITUDE,
    Problems,
    check_element_name,
    check_tree,
)
from hybrid_pin.description.urdfplus import MOVING_TYPES, link_tree, read_independent
from hybrid_pin.exceptions import InputLimitError, UrdfLoopError, short_repr

__all__ = ["LoopRecord", "CylinderRecord", "UrdfRecords", "read_loop_records", "read_urdf_text", "HP",
           "HP_MATERIALS", "URDF_LOOP_TYPES", "MAX_URDF_BYTES", "MAX_URDF_BODIES",
           "MAX_URDF_MAGNITUDE"]

log = logging.getLogger(__name__)

_HP_LOOP_ATTRS = {"loop", "loop_type", "closure", "assembly_mode", "base", "link", "lk1", "lk2",
                  "cut_joint", "planar"}
_HP_ELEMENTS = {"actuated", "dependent", "joint", "cylinder"}
_HP_ATTRS_ON = {"link": {"role"}}
_ROLES = {"main", "loop", "split", "end_effector", "closing"}
#: the material names hybrid_pin writes (markup.COLOURS); a tool that drops the hp: markup
#: keeps them
HP_MATERIALS = ("hp_main", "hp_loop", "hp_actuated")
#: the UTF-8 byte-order mark some editors write first (dropped)


@dataclass(frozen=True)
class UrdfRecords:
    """What a hybrid_pin URDF holds beyond the plain tree."""

    loops: tuple[LoopRecord, ...]
    actuated: tuple[str, ...]
    end_effector: str | None
    roles: dict[str, str]
    name: str
    dependent: tuple[str, ...] = ()
    continuous: tuple[str, ...] = ()  # joints of type continuous (unbounded revolute)
    cylinders: tuple[CylinderRecord, ...] = ()  # <hp:cylinder> records (hydraulic data)


def read_urdf_text(source: str | Path, field: str = "URDF") -> str:
    """Read a URDF file as text, bounded in size and strictly UTF-8.

    The bytes come from the package's one bounded reader (:func:`hybrid_pin._reading.read_bounded`):
    only a regular file is read (a FIFO, a socket, a device such as ``/dev/zero`` or a
    directory is refused without blocking, also behind a symlink) and at most
    :data:`MAX_URDF_BYTES` + 1 bytes are ever read. A leading UTF-8 byte-order mark is dropped.

    Args:
        source: the URDF path.
        field: what the file is to the caller (named in the errors of the reader).

    Raises:
        InputLimitError: the file is larger than :data:`MAX_URDF_BYTES` (or grows past it).
        SpecError: it does not exist, cannot be read or is not a regular file.
        UrdfLoopError: it is not UTF-8 text (naming the line and byte offset).
    """
    path = str(source)
    data = read_bounded(path, limit=MAX_URDF_BYTES, field=field, what="URDF")
    data = strip_bom(data)
    try:
        return data.decode("utf-8")
    except UnicodeDecodeError as exc:
        line = data.count(b"\n", 0, exc.start) + 1
        raise UrdfLoopError(path, line, "robot",
                            f"not UTF-8 text: byte {data[exc.start]:#04x} at offset "
                            f"{exc.start}") from None


def _nonzero(text: str) -> bool:
    """Whether an attribute's number is not 0 (text that is no number counts as given)."""
    try:
        return float(text) != 0.0
    except ValueError:
        return True


def read_loop_records(source: str | Path, text: str | None = None) -> UrdfRecords:
    """Parse the loop records, actuated joints and link roles of a URDF.

    Reads hybrid_pin's own files (``hp:`` attributes) and plain URDF+ files alike: what a
    ``<loop>`` does not state is found from the tree (:mod:`hybrid_pin.description.urdfplus`).

    Args:
        source: the URDF path (used for reading unless ``text`` is given, and in messages).
        text: the URDF text, if already in memory.

    Raises:
        UrdfLoopError: naming the file, line and element of every missing or unknown item,
            all in one error (malformed XML and bad numbers stop the reading at once).
    """
    path = str(source)
    if text is None:
        text = read_urdf_text(path)
    elif len(text) > MAX_URDF_BYTES:
        raise InputLimitError("file", f"{len(text)} characters", MAX_URDF_BYTES, "bytes", path)
    root = _parse(path, text)
    check_tree(root, path)
    problems = Problems(path)
    roles, ee = _roles_and_markup(root, problems)
    tree = link_tree(root)
    loops = [rec for el in root.findall("loop")
             if (rec := read_loop(el, problems, tree, roles)) is not None]
    for el in root.iter("mimic"):
        owner = el.getparent()
        joint = owner.get("name") if owner is not None else None
        problems.add(el.sourceline, "mimic",
                     f"joint {short_repr(joint)}: <mimic joint={short_repr(el.get('joint'))}> "
                     "(a joint that follows another, q = multiplier q_other + offset) is not "
                     "supported by hybrid_pin, which would otherwise treat the joint as a free "
                     "dependent one; remove the element and model the coupling as a loop, or "
                     "merge the two joints into one")
    for el in root.iter("coupling"):
        problems.add(el.sourceline, "coupling",
                     "URDF+ <coupling> constraints (gears, belts: a linear relation between "
                     "joint velocities) are not supported by hybrid_pin; remove the element "
                     "and model the coupled joints as one, or as a loop")
    for el in root.iter("dynamics"):
        given = {k: v for k in ("damping", "friction") if (v := el.get(k)) is not None
                 and _nonzero(v)}
        if given and el.getparent() is not None and el.getparent().tag == "joint":
            log.warning("%s:%s: joint %s: <dynamics %s> is not modelled: the dynamics, "
                        "simulate and the MJCF export are frictionless (as Pinocchio's rnea "
                        "and aba)", path, el.sourceline, short_repr(el.getparent().get("name")),
                        " ".join(f"{k}={v!r}" for k, v in given.items()))
    if not root.findall("loop") and root.find(f"{{{HP}}}actuated") is None \
            and (roles or _hp_materials(root)):
        problems.add(root.sourceline, "robot",
                     "this URDF lost its loop records: hybrid_pin wrote it (hp: roles or "
                     "hp_* materials) but it holds no <loop> and no hp:actuated list; a tool "
                     "that does not know URDF+ (yourdfpy, urdf_parser_py) rewrote it. Use the "
                     "file hybrid-pin generate wrote, or generate it again")
    cylinders = read_cylinders(root, problems, tree, loops)
    independent = _independent_joints(root, problems)
    actuated = _joint_list(root, "actuated", problems)
    dependent = _joint_list(root, "dependent", problems)
    for j in dependent:
        if j in actuated:
            el = root.find(f"{{{HP}}}dependent")
            problems.add(None if el is None else el.sourceline, "hp:dependent",
                         f"joint {short_repr(j)} is listed in hp:actuated too; a coordinate "
                         "is either independent (u) or dependent (z)")
    if root.find(f"{{{HP}}}actuated") is None:
        actuated = independent
    else:
        for j in root.findall("joint"):
            said = read_independent(j)
            if "independent" in j.attrib and said is not None \
                    and said != (j.get("name") in actuated):
                problems.add(j.sourceline, "joint",
                             f"joint {short_repr(j.get('name'))}: independent="
                             f"{short_repr(j.get('independent'))} disagrees with hp:actuated")
    problems.raise_if_any()
    if ee is None:
        leaves = [el.get("name", "") for el in root.findall("link")
                  if el.get("name") not in {p for p, _, _ in tree.values()}
                  and roles.get(el.get("name", "")) != "closing"]
        ee = leaves[-1] if leaves and not roles else None
    continuous = tuple(j.get("name", "") for j in root.findall("joint")
                       if j.get("type") == "continuous")
    return UrdfRecords(tuple(loops), tuple(actuated), ee, roles, root.get("name", ""),
                       tuple(dependent), continuous, cylinders)


def _parse(path: str, text: str) -> etree._Element:
    """The root ``<robot>`` of the text, or UrdfLoopError (malformed XML, not UTF-8)."""
    parser = etree.XMLParser(recover=False, remove_comments=True, resolve_entities=False,
                             no_network=True, load_dtd=False, huge_tree=False)
    try:
        data = text.encode("utf-8")
    except UnicodeEncodeError as exc:  # a lone surrogate in text handed over in memory
        raise UrdfLoopError(path, text.count("\n", 0, exc.start) + 1, "robot",
                            f"not UTF-8 text: character {short_repr(text[exc.start])} at "
                            f"offset {exc.start}") from None
    try:
        root = etree.fromstring(data, parser)
    except (etree.XMLSyntaxError, ValueError) as exc:
        line = getattr(exc, "lineno", None)
        raise UrdfLoopError(path, line, "robot", f"malformed XML: {exc}") from exc
    if root.tag != "robot":
        raise UrdfLoopError(path, root.sourceline, str(root.tag), "the root element must be <robot>")
    return root


def _roles_and_markup(root: etree._Element, problems: Problems
                      ) -> tuple[dict[str, str], str | None]:
    """Link roles and the end effector; unknown hp: elements/attributes/roles reported."""
    roles: dict[str, str] = {}
    ee = None
    for el in root.iter():
        if not isinstance(el.tag, str):
            continue
        tag = etree.QName(el).localname
        ns = etree.QName(el).namespace
        if ns == HP and tag not in _HP_ELEMENTS:
            problems.add(el.sourceline, f"hp:{tag}",
                         f"unknown element; known: {sorted(_HP_ELEMENTS)}")
        for key in el.attrib:
            q = etree.QName(key)
            if q.namespace != HP:
                continue
            allowed = _HP_LOOP_ATTRS if tag == "loop" and ns is None else \
                _HP_ATTRS_ON.get(tag, set())
            if q.localname not in allowed:
                problems.add(el.sourceline, tag,
                             f"unknown attribute hp:{q.localname}; known: {sorted(allowed)}")
        if tag == "link" and ns is None:
            role = el.get(f"{{{HP}}}role")
            if role is not None:
                if role not in _ROLES:
                    problems.add(el.sourceline, "link",
                                 f"hp:role={role!r}; expected one of {sorted(_ROLES)}")
                roles[el.get("name", "")] = role
                if role == "end_effector":
                    ee = el.get("name")
    return roles, ee


def _hp_materials(root: etree._Element) -> bool:
    """Whether the URDF uses hybrid_pin's material names (they survive a yourdfpy rewrite)."""
    return any(m.get("name") in HP_MATERIALS for m in root.iter("material"))


def _independent_joints(root: etree._Element, problems: Problems) -> list[str]:
    """Moving joints whose ``independent`` reads true (:func:`read_independent`), in file
    order; bad values and joint types without one coordinate reported."""
    out = []
    for j in root.findall("joint"):
        jtype = j.get("type", "")
        if jtype not in (*MOVING_TYPES, "fixed"):
            problems.add(j.sourceline, "joint",
                         f"joint {short_repr(j.get('name'))}: type={short_repr(jtype)}; "
                         f"expected one of {[*MOVING_TYPES, 'fixed']} (one coordinate or none)")
            continue
        said = read_independent(j)
        if said is None:
            problems.add(j.sourceline, "joint",
                         f"joint {short_repr(j.get('name'))}: independent="
                         f"{short_repr(j.get('independent'))}; expected true or false "
                         f"(any case; also 1 or 0; missing reads as true, the URDF+ rule)")
        elif said and jtype != "fixed":
            out.append(j.get("name", ""))
    return out


def _joint_list(root: etree._Element, tag: str, problems: Problems) -> list[str]:
    """Names listed in ``<hp:TAG><hp:joint name=".."/>...</hp:TAG>`` (empty if absent)."""
    out: list[str] = []
    act_el = root.findall(f"{{{HP}}}{tag}")
    if len(act_el) > 1:
        problems.add(act_el[1].sourceline, f"hp:{tag}", "appears more than once")
    if act_el:
        for child in act_el[0]:
            if not isinstance(child.tag, str):
                continue
            if child.tag != f"{{{HP}}}joint" or "name" not in child.attrib:
                problems.add(child.sourceline, str(child.tag),
                             f"hp:{tag} holds only <hp:joint name=\"..\"/>")
                continue
            name = check_element_name(child.get("name"), child, problems.path, "joint")
            if name in out:
                problems.add(child.sourceline, "hp:joint",
                             f"joint {short_repr(name)} is listed twice in hp:{tag}")
            out.append(name)
    return out


# ------------------------------------------------------------------ the description's rules
