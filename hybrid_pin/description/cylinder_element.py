"""The ``<hp:cylinder>`` records of a URDF: a hydraulic cylinder's data beside its loop.

Written by :mod:`hybrid_pin.description.xacro_gen` for every ``cylinders:`` entry of a
description and read back here, so that ``hybrid_pin.load("x.urdf")`` knows the push and pull
limits and the areas without the YAML::

    <hp:cylinder name="boom_cyl" loop="boom_cyl" joint="boom_stroke" bore="0.07" rod="0.04"
                 relief_pressure="25000000.0" push="96211.275" pull="64795.449"
                 dead_volume_bore="0.0" dead_volume_rod="0.0"/>

Units: diameters [m], pressure [Pa], forces [N], volumes [m³]. ``push`` and ``pull`` must equal
relief × A_bore and relief × A_annulus (:func:`hybrid_pin.spec.hydraulic.cylinder_areas`) to
:data:`FORCE_RTOL`: the file states them for other tools, hybrid_pin refuses a file whose
numbers disagree; a file of another tool may leave them out (they are derived) and the dead
volumes (0, as in a description). ``joint`` is a prismatic joint of the loop ``loop``'s cycle, each cylinder
names a loop once. Every problem is recorded in the reader's
:class:`~hybrid_pin.description.urdf_checks.Problems`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from lxml import etree

from hybrid_pin.description.loop_element import HP, LoopRecord
from hybrid_pin.description.urdf_checks import MAX_URDF_MAGNITUDE, Problems, check_element_name
from hybrid_pin.exceptions import short_repr
from hybrid_pin.spec.hydraulic import cylinder_areas
from hybrid_pin.spec.limits import MAX_NUMBER_CHARS

__all__ = ["CylinderRecord", "read_cylinders", "CYLINDER_ATTRS", "FORCE_RTOL", "OPTIONAL_NUMBERS"]

#: relative agreement of the written push/pull with relief × area: repr round-trips exactly,
#: so only the product's rounding (a few ulp) is allowed
FORCE_RTOL = 1e-12
_NUMBERS = ("bore", "rod", "relief_pressure", "push", "pull", "dead_volume_bore",
            "dead_volume_rod")
#: the numbers a file may leave out: forces derived from relief × area, dead volumes 0 [m³]
OPTIONAL_NUMBERS = ("push", "pull", "dead_volume_bore", "dead_volume_rod")
#: the attributes of ``<hp:cylinder>``
CYLINDER_ATTRS = ("name", "loop", "joint", *_NUMBERS)


@dataclass(frozen=True)
class CylinderRecord:
    """One hydraulic cylinder as recorded in the URDF (SI units: m, Pa, N, m³)."""

    name: str
    loop: str
    joint: str
    bore: float
    rod: float
    relief_pressure: float
    push: float
    pull: float
    dead_volume_bore: float
    dead_volume_rod: float
    line: int = 0


def read_cylinders(root: etree._Element, problems: Problems,
                   tree: dict[str, tuple[str, str, str]],
                   loops: list[LoopRecord]) -> tuple[CylinderRecord, ...]:
    """The ``<hp:cylinder>`` children of ``root``, checked; the problems recorded."""
    out: list[CylinderRecord] = []
    by_loop = {rec.loop: rec for rec in loops}
    joints = {j: (child, jtype) for child, (_, j, jtype) in tree.items()}
    for el in root.findall(f"{{{HP}}}cylinder"):
        rec = _read_one(el, problems, joints, by_loop, out)
        if rec is not None:
            out.append(rec)
    return tuple(out)


def _read_one(el: etree._Element, problems: Problems,
              joints: dict[str, tuple[str, str]], by_loop: dict[str, LoopRecord],
              seen: list[CylinderRecord]) -> CylinderRecord | None:
    line = el.sourceline
    n_before = len(problems.items)

    def bad(message: str) -> None:
        problems.add(line, "hp:cylinder", message)

    for key in el.attrib:
        if key not in CYLINDER_ATTRS:
            bad(f"unknown attribute {short_repr(key)}; known: {list(CYLINDER_ATTRS)}")
    name = check_element_name(el.get("name"), el, problems.path, "cylinder")
    if any(c.name == name for c in seen):
        bad(f"cylinder {short_repr(name)} is recorded twice")
    loop = el.get("loop", "")
    joint = el.get("joint", "")
    if loop not in by_loop:
        bad(f"cylinder {short_repr(name)}: loop={short_repr(loop)} is no loop of this URDF; "
            f"known: {sorted(by_loop)}")
    elif any(c.loop == loop for c in seen):
        bad(f"cylinder {short_repr(name)}: loop {short_repr(loop)} has a cylinder already")
    if joint not in joints or joints[joint][1] != "prismatic":
        bad(f"cylinder {short_repr(name)}: joint={short_repr(joint)} is no prismatic joint of "
            "this URDF (the rod's stroke)")
    elif loop in by_loop and joints[joint][0] not in by_loop[loop].members:
        bad(f"cylinder {short_repr(name)}: joint {short_repr(joint)} moves no member of loop "
            f"{short_repr(loop)} ({list(by_loop[loop].members)})")
    vals: dict[str, float] = {}
    for key in _NUMBERS:
        text = el.get(key)
        if text is None and key in OPTIONAL_NUMBERS:
            continue
        if text is None:
            bad(f"cylinder {short_repr(name)}: no {key} attribute; expected a number "
                f"[{'Pa' if key == 'relief_pressure' else 'm'}]")
            continue
        try:
            if len(text) > MAX_NUMBER_CHARS:
                raise ValueError
            v = float(text)
        except ValueError:
            bad(f"cylinder {short_repr(name)}: {key}={short_repr(text)}; expected a number")
            continue
        low_ok = v >= 0.0 if key.startswith("dead_volume") else v > 0.0
        if not math.isfinite(v) or not low_ok or v > MAX_URDF_MAGNITUDE:
            bad(f"cylinder {short_repr(name)}: {key}={short_repr(text)}; expected a finite "
                f"number {'>= 0' if key.startswith('dead_volume') else '> 0'} of at most "
                f"{MAX_URDF_MAGNITUDE:g}")
        vals[key] = v
    if len(problems.items) > n_before:
        return None
    if vals["rod"] >= vals["bore"]:
        bad(f"cylinder {short_repr(name)}: rod={vals['rod']!r} m is not less than "
            f"bore={vals['bore']!r} m")
        return None
    a_bore, a_ring = cylinder_areas(vals["bore"], vals["rod"])
    for key, area in (("push", a_bore), ("pull", a_ring)):
        want = vals["relief_pressure"] * area
        if abs(vals.setdefault(key, want) - want) > FORCE_RTOL * want:
            bad(f"cylinder {short_repr(name)}: {key}={vals[key]!r} N disagrees with "
                f"relief_pressure × area = {want!r} N")
    if len(problems.items) > n_before:
        return None
    return CylinderRecord(name, loop, joint, vals["bore"], vals["rod"], vals["relief_pressure"],
                          vals["push"], vals["pull"], vals.get("dead_volume_bore", 0.0),
                          vals.get("dead_volume_rod", 0.0), line or 0)
