"""Checks of the elements of an untrusted URDF: numbers, axes, origins, names, the tree, inertials.

The rules of :mod:`hybrid_pin.description.urdf_loops` (its module docstring lists them): every
number finite and at most MAX_URDF_MAGNITUDE, an axis not zero, names by the description's
rule and unique, every ``<inertial>`` through the YAML path's mass-property check. Each error
names the element and its line.
"""

from __future__ import annotations

import math
import os
import posixpath
import re
from urllib.parse import unquote, urlsplit

import numpy as np
from lxml import etree

from hybrid_pin.exceptions import InertiaError, InputLimitError, UrdfLoopError, short_repr
from hybrid_pin.spec.inertia import MASS_EXPECTED, validate_mass_properties
from hybrid_pin.spec.limits import (
    MAX_LINKS,
    MAX_LOOPS,
    MAX_MAGNITUDE,
    MAX_NAME_LENGTH,
    MAX_NUMBER_CHARS,
    WORLD,
)
from hybrid_pin.spec.types import Origin

__all__ = [
    "MAX_URDF_BYTES",
    "MAX_URDF_BODIES",
    "MAX_URDF_MAGNITUDE",
    "MIN_AXIS_NORM",
    "read_floats",
    "read_axis",
    "read_origin",
    "check_element_name",
    "check_tree",
    "check_joint_numbers",
    "check_inertial",
    "check_joint_limits",
    "check_mesh_filename",
    "read_number",
    "Problems",
]

#: largest URDF read [bytes]: the forging robot's is 20 kB; a generated URDF at every limit
#: of a description (bodies, visuals) stays far below
MAX_URDF_BYTES = 20_000_000
#: most <link> (and most <joint>) elements: the bodies of the largest valid description, the
#: split bodies of its 6d closures, two cut frames per loop, the world and the end effector
MAX_URDF_BODIES = MAX_LINKS + 3 * MAX_LOOPS + 2
#: largest magnitude of an origin, axis or limit entry: a generated URDF composes description
#: values (DH frames, cut frames, split bodies), which can exceed MAX_MAGNITUDE a few times
MAX_URDF_MAGNITUDE = 1e3 * MAX_MAGNITUDE
#: smallest norm of an axis: generated URDFs write unit axes; a zero axis has no direction
MIN_AXIS_NORM = 1e-9
#: a URI scheme (``file:``, ``http:``) at the start of a mesh file name
_SCHEME = re.compile(r"^[A-Za-z][A-Za-z0-9+.-]*:")
#: joint types whose <limit> lower/upper bound a coordinate (a continuous joint has none)
_BOUNDED_TYPES = ("revolute", "prismatic")


def read_floats(text: str | None, n: int, path: str, el: etree._Element, attr: str) -> tuple:
    """``n`` finite numbers of magnitude at most MAX_URDF_MAGNITUDE from an attribute."""
    words = (text or "").split()
    try:
        if any(len(w) > MAX_NUMBER_CHARS for w in words):
            raise ValueError
        vals = tuple(float(v) for v in words)
    except ValueError:
        vals = ()
    if len(vals) != n:
        raise UrdfLoopError(path, el.sourceline, str(el.tag),
                            f"{attr}={short_repr(text)}: expected {n} numbers")
    if not all(math.isfinite(v) and abs(v) <= MAX_URDF_MAGNITUDE for v in vals):
        raise UrdfLoopError(path, el.sourceline, str(el.tag),
                            f"{attr}={short_repr(text)}: expected {n} finite numbers of "
                            f"magnitude at most {MAX_URDF_MAGNITUDE:g}")
    return vals


def read_axis(el: etree._Element, path: str) -> tuple:
    """The ``xyz`` of an ``<axis>`` element: three bounded numbers, not the zero vector."""
    vals = read_floats(el.get("xyz"), 3, path, el, "xyz")
    if math.sqrt(sum(v * v for v in vals)) < MIN_AXIS_NORM:
        raise UrdfLoopError(path, el.sourceline, "axis",
                            f"xyz={short_repr(el.get('xyz'))}: expected a nonzero axis (norm at "
                            f"least {MIN_AXIS_NORM:g})")
    return vals


def read_origin(el: etree._Element, path: str) -> Origin:
    """The ``<origin>`` child of ``el`` (xyz [m], rpy [rad]); identity if absent.

    Raises UrdfLoopError on an unknown attribute or a bad number.
    """
    orig = el.find("origin")
    if orig is None:
        return Origin()
    for key in orig.attrib:
        if key not in ("xyz", "rpy"):
            raise UrdfLoopError(path, orig.sourceline, "origin", f"unknown attribute {key!r}")
    return Origin(read_floats(orig.get("xyz", "0 0 0"), 3, path, orig, "xyz"),
                  read_floats(orig.get("rpy", "0 0 0"), 3, path, orig, "rpy"))


def check_element_name(name: str | None, el: etree._Element, path: str, kind: str) -> str:
    """The description's name rule for a ``name`` attribute, as a UrdfLoopError."""
    tag = str(el.tag)
    if not name:
        raise UrdfLoopError(path, el.sourceline, tag, f"{kind} without a name")
    if len(name) > MAX_NAME_LENGTH:
        raise UrdfLoopError(path, el.sourceline, tag,
                            f"{kind} name {short_repr(name)} has {len(name)} characters; "
                            f"expected at most {MAX_NAME_LENGTH}")
    for i, ch in enumerate(name):
        if ch.isspace() or not ch.isprintable():
            raise UrdfLoopError(path, el.sourceline, tag,
                                f"{kind} name {short_repr(name)}: expected printable characters "
                                f"and no whitespace (character {ch!r} at index {i}; XML turns "
                                "tabs and newlines in attributes into spaces)")
    if name == WORLD and kind != "link":
        raise UrdfLoopError(path, el.sourceline, tag,
                            f"{kind} name {name!r} is reserved for the world link")
    return name


def check_tree(root: etree._Element, path: str) -> None:
    """Apply the description's limits and rules to the tree of a URDF (see module docstring).

    Raises:
        InputLimitError: more links, joints or loops than the limits.
        UrdfLoopError: a bad name, a duplicate name, a non-finite or zero axis, a non-finite
            origin or limit (naming the element and line).
        InertiaError: an inertial that the YAML path would refuse.
    """
    links = root.findall("link")
    joints = root.findall("joint")
    loops = root.findall("loop")
    for els, what, limit in ((links, "links", MAX_URDF_BODIES), (joints, "joints",
                             MAX_URDF_BODIES), (loops, "loops", MAX_LOOPS)):
        if len(els) > limit:
            raise InputLimitError(what, f"{len(els)} <{what[:-1]}> elements", limit, what, path)
    owner: dict[str, tuple[str, int | None]] = {}
    for els, kind in ((links, "link"), (joints, "joint"), (loops, "loop")):
        for el in els:
            name = check_element_name(el.get("name"), el, path, kind)
            if name in owner:
                other, line = owner[name]
                raise UrdfLoopError(path, el.sourceline, kind,
                                    f"name {short_repr(name)} is also the name of the {other} "
                                    f"at line {line}; names must be unique across links, "
                                    "joints and loops")
            owner[name] = (kind, el.sourceline)
    for el in joints:
        for tag in ("parent", "child"):  # else the loops' "share no ancestor" would be the news
            end = el.find(tag)
            if end is None or not end.get("link"):
                raise UrdfLoopError(path, el.sourceline, "joint",
                                    f"joint {short_repr(el.get('name'))} has no <{tag} "
                                    f'link="..."/>; expected the name of its {tag} link')
        check_joint_numbers(el, path)
        check_joint_limits(el, path)
    folder = os.path.dirname(os.path.abspath(path))
    for el in links:
        inertial = el.find("inertial")
        if inertial is not None:
            check_inertial(el.get("name", ""), inertial, path)
        for child in el:
            if child.tag in ("visual", "collision"):
                read_origin(child, path)
                for mesh in child.iter("mesh"):
                    check_mesh_filename(mesh, el.get("name", ""), folder, path)


def check_joint_numbers(el: etree._Element, path: str) -> None:
    """Origin, axis and limits of a tree joint: finite, bounded, a nonzero axis."""
    read_origin(el, path)
    axis = el.find("axis")
    if axis is not None:
        read_axis(axis, path)
    limit = el.find("limit")
    if limit is not None:
        for key in ("lower", "upper", "effort", "velocity"):
            if key in limit.attrib:
                read_floats(limit.get(key), 1, path, limit, key)


def check_joint_limits(el: etree._Element, path: str) -> None:
    """``lower <= upper`` in the ``<limit>`` of a revolute or prismatic joint, as the YAML path
    requires (a missing bound reads 0, URDF's default; equal bounds, a locked joint, pass).

    Raises:
        UrdfLoopError: naming the joint, both values and the line of ``<limit>``; or a
            revolute or prismatic joint without ``<limit>`` (URDF requires one; urdfdom, and so
            Pinocchio, refuses the file with a message that names no joint).
    """
    limit = el.find("limit")
    missing = [k for k in ("effort", "velocity") if limit is not None and k not in limit.attrib]
    if missing:  # urdfdom's rule for every <limit>; its refusal names no line
        raise UrdfLoopError(path, limit.sourceline, "limit",
                            f"joint {short_repr(el.get('name'))}: <limit> has no "
                            f"{' and no '.join(missing)}; expected effort [N m or N] and "
                            "velocity [rad/s or m/s] (URDF requires both)")
    if limit is None and el.get("type") in _BOUNDED_TYPES:
        raise UrdfLoopError(path, el.sourceline, "joint",
                            f"joint {short_repr(el.get('name'))}: type={el.get('type')!r} has no "
                            '<limit>; expected <limit lower="..." upper="..." effort="..." '
                            'velocity="..."/> (URDF requires it; an unbounded revolute is '
                            'type="continuous")')
    if limit is None or el.get("type") not in _BOUNDED_TYPES:
        return
    lower = read_floats(limit.get("lower", "0"), 1, path, limit, "lower")[0]
    upper = read_floats(limit.get("upper", "0"), 1, path, limit, "upper")[0]
    if lower > upper:
        raise UrdfLoopError(path, limit.sourceline, "limit",
                            f"joint {short_repr(el.get('name'))}: lower={lower:g} > "
                            f"upper={upper:g}; expected lower <= upper (as a description's "
                            "limits.lower < limits.upper)")


def mesh_outside_reason(filename: str, folder: str) -> str | None:
    """Why a mesh file name of a URDF in ``folder`` is refused, or None if it is accepted.

    Accepted, as a description's meshes (README, "Security and input limits"): a
    ``package://PKG/PATH`` URI and a relative path (POSIX separators) inside the folder, and
    also an absolute path or a ``file://`` URI whose real path (symlinks resolved) lies inside
    the URDF's folder. Refused: any other scheme, ``..`` above the folder, a path outside it,
    backslashes and non-printable characters: ``view --html`` embeds every mesh it draws into
    a page that may be shared, so no other file of the machine may reach it.
    """
    if not filename or not filename.isprintable() or "\\" in filename:
        return "expected printable characters and no backslash"
    if filename.startswith("package://"):
        package, _, rel = filename[len("package://"):].partition("/")
        if not package or package in (".", ".."):
            return "a package:// URI names a package"
        norm = posixpath.normpath(rel) if rel else "."
        if norm in (".", "..") or norm.startswith(("../", "/")):
            return "a package:// path stays inside its package"
        return None
    if filename.lower().startswith("file:"):
        parts = urlsplit(filename)
        if parts.netloc not in ("", "localhost") or not parts.path.startswith("/"):
            return "a file:// URI names an absolute local path"
        target = unquote(parts.path)
    elif _SCHEME.match(filename):
        return "no URI scheme but package:// and file://"
    elif filename.startswith("/"):
        target = filename
    else:
        norm = posixpath.normpath(filename)
        if norm in (".", "..") or norm.startswith("../"):
            return "a relative path stays inside the URDF's folder"
        target = os.path.join(folder, norm)
    real_folder = os.path.realpath(folder)
    real = os.path.realpath(target)
    if os.path.commonpath([real_folder, real]) != real_folder or real == real_folder:
        return f"a file inside the URDF's folder {real_folder!r} (symlinks resolved)"
    return None


def check_mesh_filename(mesh: etree._Element, link: str, folder: str, path: str) -> None:
    """The ``filename`` of a ``<mesh>`` of ``link`` by :func:`mesh_outside_reason`.

    Raises:
        UrdfLoopError: naming the link, the file name and the line of ``<mesh>``.
    """
    filename = mesh.get("filename") or ""
    why = mesh_outside_reason(filename, folder)
    if why is not None:
        raise UrdfLoopError(path, mesh.sourceline, "mesh",
                            f"link {short_repr(link)}: mesh filename={short_repr(filename)} is "
                            f"refused ({why}): a mesh must be a package:// URI or a path "
                            "inside the URDF's folder (view --html embeds the mesh files it "
                            "draws)")


def check_inertial(link: str, inertial: etree._Element, path: str) -> None:
    """The mass properties of ``link`` as the YAML path checks them.

    Raises:
        InertiaError: naming ``links[LINK].inertial`` (``.mass``/``.inertia``), with the file
            and the line of ``<inertial>`` as its source.
    """
    field = f"links[{link}].inertial"
    where = f"{path}:{inertial.sourceline}"
    read_origin(inertial, path)
    mass_el = inertial.find("mass")
    if mass_el is None or mass_el.get("value") is None:
        raise InertiaError(f"{field}.mass", None, MASS_EXPECTED, where)
    mass = read_number(mass_el.get("value"), f"{field}.mass", MASS_EXPECTED, where)
    ten = inertial.find("inertia")
    keys = ("ixx", "ixy", "ixz", "iyy", "iyz", "izz")
    if ten is None or any(ten.get(k) is None for k in keys):
        raise InertiaError(f"{field}.inertia", None if ten is None else dict(ten.attrib),
                           "an <inertia> with ixx, ixy, ixz, iyy, iyz and izz [kg m^2]", where)
    v = {k: read_number(ten.get(k), f"{field}.inertia.{k}", "a finite number [kg m^2]", where)
         for k in keys}
    for k in keys:  # named entry by entry, as the YAML path does
        if not math.isfinite(v[k]):
            raise InertiaError(f"{field}.inertia.{k}", ten.get(k), "a finite number [kg m^2]",
                               where)
    tensor = np.array([[v["ixx"], v["ixy"], v["ixz"]],
                       [v["ixy"], v["iyy"], v["iyz"]],
                       [v["ixz"], v["iyz"], v["izz"]]])
    try:
        validate_mass_properties(mass, tensor, field)
    except InertiaError as exc:
        raise InertiaError(exc.field, exc.value, exc.expected, where) from None


def read_number(text: str | None, field: str, expected: str, where: str) -> float:
    """A float from an inertial attribute (non-finite values are left to the validator)."""
    if text is None or len(text) > MAX_NUMBER_CHARS:
        raise InertiaError(field, text, expected, where)
    try:
        return float(text)
    except ValueError:
        raise InertiaError(field, text, expected, where) from None


class Problems:
    """The problems found in one URDF, collected so that one :class:`UrdfLoopError` lists them
    all (a file with several missing or unknown items needs one run to fix, not one each).

    Args:
        path: the URDF file (for the messages).
    """

    def __init__(self, path: str) -> None:
        self.path = path
        self.items: list[tuple[int | None, str, str]] = []

    def add(self, line: int | None, element: str, message: str) -> None:
        """Record a problem at ``line`` of the element ``element``."""
        self.items.append((line, element, message))

    def error(self) -> UrdfLoopError:
        """The one error listing every problem: the first in its head, then each with its line
        (``problems`` attribute: the list of (line, element, message))."""
        line, element, message = self.items[0]
        if len(self.items) > 1:
            rest = "".join(f"\n  {self.path}:{ln if ln is not None else '?'}: <{el}>: {msg}"
                           for ln, el, msg in self.items[1:])
            message = (f"{message}\n({len(self.items)} problems in this URDF; the others:){rest}")
        err = UrdfLoopError(self.path, line, element, message)
        err.problems = list(self.items)  # type: ignore[attr-defined]
        return err

    def raise_if_any(self) -> None:
        """Raise :meth:`error` if any problem was recorded."""
        if self.items:
            raise self.error()
