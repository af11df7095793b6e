"""One ``<loop>`` element of a URDF read into a :class:`LoopRecord` (URDF+ and ``hp:``).

What the element does not state in the ``hp`` namespace is found from the tree
(:mod:`hybrid_pin.description.urdfplus`): the loop's name (the element's), its closure (a
``revolute`` or ``continuous`` loop joint is a pin, a point closure; ``fixed`` a weld, a 6d
closure), its members and type, and its assembly mode (0 here: taken from the URDF's zero
configuration when the robot is built, :func:`hybrid_pin.robot.load`). Every problem of the
element is recorded in the reader's :class:`~hybrid_pin.description.urdf_checks.Problems`.
"""

from __future__ import annotations

from dataclasses import dataclass

from lxml import etree

from hybrid_pin.description.urdf_checks import Problems, read_axis, read_origin
from hybrid_pin.description.urdfplus import GENERIC, infer_loop_type, loop_members
from hybrid_pin.exceptions import short_repr
from hybrid_pin.spec.types import CLOSURE_KINDS, LOOP_TYPES, Origin

__all__ = ["HP", "URDF_LOOP_TYPES", "LoopRecord", "read_loop"]

#: the hybrid_pin namespace of the URDF's extra attributes and elements
HP = "https://hybrid-pin.github.io/ns/hybrid-arm/1"
#: loop types a record may carry: the paper's A-D, or generic (a loop of no four-bar tree)
URDF_LOOP_TYPES = (*LOOP_TYPES, GENERIC)


@dataclass(frozen=True)
class LoopRecord:
    """One cut joint as recorded in the URDF."""

    cut: str  # name of the <loop> element (the cut joint, or '<cut>__weld' for 6d)
    loop: str
    loop_type: str
    closure: str
    assembly_mode: int
    predecessor: str
    pred_origin: Origin
    successor: str
    succ_origin: Origin
    axis: tuple[float, float, float]
    base: str
    link: str
    lk1: str
    lk2: str
    cut_joint: str  # the pin joint (same as ``cut`` for point closures)
    line: int
    members: tuple[str, ...] = ()  # links of the cycle, predecessor side then successor side
    planar: bool | None = None  # hp:planar as written (None: not stated)
    has_axis: bool = True  # False: a fixed loop without <axis> (welded in all six directions)
    mode_source: str = "file"  # assembly_mode: "file" as written, "zero" at s = 0, "option"



def read_loop(el: etree._Element, problems: Problems, tree: dict[str, tuple[str, str, str]],
               roles: dict[str, str]) -> LoopRecord | None:
    """The record of one ``<loop>``; what it does not state (``hp:`` attributes) is found from
    the tree. None (and its problems recorded) if it cannot be read."""
    n_before = len(problems.items)
    line = el.sourceline

    def bad(message: str, at: int | None = line, element: str = "loop") -> None:
        problems.add(at, element, message)

    def hp(key: str) -> str | None:
        return el.get(f"{{{HP}}}{key}")

    name = el.get("name") or ""
    if not name:
        bad("missing attribute name")
    for key in el.attrib:
        if etree.QName(key).namespace is None and key not in ("name", "type"):
            bad(f"unknown attribute {key!r}")
    kids: dict[str, etree._Element] = {}
    for child in el:
        if not isinstance(child.tag, str):
            continue
        if child.tag not in ("predecessor", "successor", "axis"):
            bad("unknown child of <loop>; known: axis, predecessor, successor",
                child.sourceline, str(child.tag))
        elif child.tag in kids:
            bad("appears twice in <loop>", child.sourceline, child.tag)
        else:
            kids[child.tag] = child
    jtype = el.get("type")
    closure = hp("closure") or ("6d" if jtype == "fixed" else "point")
    expected_type = {"point": ("revolute", "continuous"), "6d": ("fixed",)}.get(closure, ())
    if closure not in CLOSURE_KINDS:
        bad(f"hp:closure={closure!r}; expected one of {list(CLOSURE_KINDS)}")
    elif jtype not in expected_type:
        bad(f"loop {short_repr(name)}: type={jtype!r}; expected 'revolute' (a pin: a point "
            "closure; 'continuous' reads the same) or 'fixed' (a weld: a 6d closure)"
            + (f"; a {closure} closure is recorded as {expected_type[0]!r}" if hp("closure")
               else ""))
    for req in ("predecessor", "successor") + (("axis",) if jtype != "fixed" else ()):
        if req not in kids:
            bad(f"{name!r} has no <{req}>; expected " + (
                '<axis xyz="X Y Z"/>, the pin axis in the predecessor\'s cut frame'
                if req == "axis" else f'<{req} link="LINK"><origin xyz="X Y Z"/></{req}>, '
                "the cut point in that link's frame [m]"))
    sides = {}
    for tag in ("predecessor", "successor"):
        side = kids.get(tag)
        if side is None:
            continue
        if not side.get("link"):
            bad("missing attribute link", side.sourceline, side.tag)
        elif side.get("link") not in tree and side.get("link") not in \
                {p for p, _, _ in tree.values()}:
            bad(f"loop {short_repr(name)}: link {short_repr(side.get('link'))} is no link of "
                "the tree", side.sourceline, side.tag)
        else:
            sides[tag] = side.get("link", "")
    if len(sides) == 2 and sides["predecessor"] == sides["successor"]:
        bad(f"loop {short_repr(name)}: predecessor and successor are the same link "
            f"{short_repr(sides['predecessor'])}; a cut joins two bodies",
            kids["successor"].sourceline, "successor")
    ltype = hp("loop_type")
    if ltype is not None and ltype not in URDF_LOOP_TYPES:
        bad(f"hp:loop_type={ltype!r}; expected one of {list(URDF_LOOP_TYPES)}")
    mode_txt = hp("assembly_mode")
    if mode_txt is not None and mode_txt not in ("1", "-1", "+1"):
        bad(f"hp:assembly_mode={mode_txt!r}; expected 1 or -1")
    planar_txt = hp("planar")
    if planar_txt is not None and planar_txt not in ("true", "false"):
        bad(f"hp:planar={planar_txt!r}; expected true or false")
    if closure == "6d" and hp("loop") is not None and hp("cut_joint") is None:
        bad("missing attribute hp:cut_joint")
    members = None
    if len(sides) == 2 and sides["predecessor"] != sides["successor"]:
        members = loop_members(tree, sides["predecessor"], sides["successor"])
        if members is None:
            bad(f"loop {short_repr(name)}: predecessor and successor share no ancestor")
    if len(problems.items) > n_before or members is None:
        return None
    anc, side_p, side_s = members
    inferred = infer_loop_type(anc, side_p, side_s, roles)
    return LoopRecord(
        cut=name,
        loop=hp("loop") or name,
        loop_type=ltype or inferred[0],
        closure=closure,
        assembly_mode=int(mode_txt) if mode_txt is not None else 0,
        predecessor=sides["predecessor"],
        pred_origin=read_origin(kids["predecessor"], problems.path),
        successor=sides["successor"],
        succ_origin=read_origin(kids["successor"], problems.path),
        axis=read_axis(kids["axis"], problems.path) if "axis" in kids else (0.0, 0.0, 1.0),
        base=hp("base") or inferred[1],
        link=hp("link") or inferred[2],
        lk1=hp("lk1") or inferred[3],
        lk2=hp("lk2") or inferred[4],
        cut_joint=hp("cut_joint") or name,
        line=line or 0,
        members=tuple(side_p + side_s),
        planar=None if planar_txt is None else planar_txt == "true",
        has_axis="axis" in kids,
    )
