"""Typed, frozen description of a Class III hybrid arm (main links, loops, actuation).

The loop types follow the paper's Section 2 (Figs. 3-4, Eqs. 4-8). A loop Θ_k spans a base link
l_(i-1) and a link l_i of the main arm and appends two links l_k1, l_k2. In the kinematic *tree*
that the URDF holds, the members hang as follows (parent ← child), and one joint is cut:

====  ===================================================  =================  ===========
type  tree                                                  cut joint           output link
====  ===================================================  =================  ===========
A     base ← l_i (main parent rule), base ← lk1 ← lk2       lk2 | l_i          l_i
B     base ← lk1, l_i ← lk2                                  lk1 | lk2          lk2
C     base ← lk1 ← l_i, base ← lk2                           lk2 | l_i          l_i
D     base ← lk1 ← l_i ← lk2                                 lk2 | base         lk2
====  ===================================================  =================  ===========

Types A and B share the cycle base-l_i-lk2-lk1 and differ in where the chain continues (Eq. 4:
in type B the link lk2 is inserted between l_i and l_(i+1)); types C and D have lk1 and lk2 not
connected to each other (Eqs. 5, 6, 8): l_i hangs from lk1.  The *output link* is the parent of
the next main link (unless that link names its ``parent`` explicitly) and may serve as the base
of a following loop.  The cut joint's two sides are called *predecessor* and *successor* as in
URDF+ (first and second body of the column "cut joint").
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from hybrid_pin.exceptions import SpecError
from hybrid_pin.spec.hydraulic import CylinderSpec

__all__ = [
    "Origin",
    "DHRow",
    "Limits",
    "DEFAULT_EFFORT",
    "DEFAULT_VELOCITY",
    "JointSpec",
    "InertialSpec",
    "VisualSpec",
    "LinkSpec",
    "ClosureSpec",
    "AssemblyHint",
    "LoopSpec",
    "EndEffectorSpec",
    "ArmSpec",
    "LOOP_TYPES",
    "JOINT_TYPES",
    "CLOSURE_KINDS",
    "CUT_SIDES",
    "cut_frame_names",
    "reserved_cut_frame_names",
]

#: the loop types of the paper (Figs. 3-4): A, B, C, D
LOOP_TYPES = ("A", "B", "C", "D")
#: the joint types of a description (1 dof each)
JOINT_TYPES = ("revolute", "prismatic")
#: how a loop is closed: a pin (``point``) or a weld of a split member (``6d``)
CLOSURE_KINDS = ("point", "6d")

#: (predecessor, successor) of the cut joint per loop type, as member roles.
CUT_SIDES = {
    "A": ("lk2", "link"),
    "B": ("lk1", "lk2"),
    "C": ("lk2", "link"),
    "D": ("lk2", "base"),
}

#: the parent role of each member per loop type ("main" = the main-arm parent rule).
MEMBER_PARENTS = {
    "A": {"lk1": "base", "lk2": "lk1", "link": "main"},
    "B": {"lk1": "base", "lk2": "link", "link": "main"},
    "C": {"lk1": "base", "lk2": "base", "link": "lk1"},
    "D": {"lk1": "base", "lk2": "link", "link": "lk1"},
}

#: which member the next main link hangs from, per loop type (paper Figs. 3-4).
OUTPUT_ROLE = {"A": "link", "B": "lk2", "C": "link", "D": "lk2"}


Vec3 = tuple[float, float, float]


def cut_frame_names(loop: str) -> tuple[str, str]:
    """The two cut-frame links ``hybrid-pin generate --cut-frames`` adds for the loop called
    ``loop``: ``closing_<loop>_1`` (on the predecessor) and ``closing_<loop>_2`` (on the
    successor); each hangs on a fixed joint called ``<link>_joint``."""
    return f"closing_{loop}_1", f"closing_{loop}_2"


def reserved_cut_frame_names(loops: tuple[str, ...] | list[str]) -> dict[str, str]:
    """Every name the cut frames of ``loops`` take (links and their joints) -> the loop."""
    out: dict[str, str] = {}
    for loop in loops:
        for name in cut_frame_names(loop):
            out[name] = loop
            out[f"{name}_joint"] = loop
    return out


@dataclass(frozen=True)
class Origin:
    """A placement: translation ``xyz`` [m] and roll-pitch-yaw ``rpy`` [rad] (URDF order)."""

    xyz: Vec3 = (0.0, 0.0, 0.0)
    rpy: Vec3 = (0.0, 0.0, 0.0)

    def matrix(self) -> np.ndarray:
        """4x4 homogeneous matrix of this placement (URDF: R = Rz(y) Ry(p) Rx(r))."""
        r, p, y = self.rpy
        cr, sr, cp, sp, cy, sy = (math.cos(r), math.sin(r), math.cos(p), math.sin(p),
                                  math.cos(y), math.sin(y))
        rot = np.array(
            [
                [cy * cp, cy * sp * sr - sy * cr, cy * sp * cr + sy * sr],
                [sy * cp, sy * sp * sr + cy * cr, sy * sp * cr - cy * sr],
                [-sp, cp * sr, cp * cr],
            ]
        )
        out = np.eye(4)
        out[:3, :3] = rot
        out[:3, 3] = self.xyz
        return out


@dataclass(frozen=True)
class DHRow:
    """One row of the paper's standard DH table (Table 1): θ offset, d, a, α."""

    theta: float = 0.0
    d: float = 0.0
    a: float = 0.0
    alpha: float = 0.0


#: effort limit written to the URDF when a joint's ``limits.effort`` is not given [N m or N]
DEFAULT_EFFORT = 1.0e4
#: velocity limit written to the URDF when ``limits.velocity`` is not given [rad/s or m/s]
DEFAULT_VELOCITY = 10.0


@dataclass(frozen=True)
class Limits:
    """Joint limits: position [rad or m], effort [N m or N], velocity [rad/s or m/s].

    ``effort`` and ``velocity`` go into the URDF's ``<limit>`` as given; hybrid_pin's dynamics
    do not enforce them.
    """

    lower: float
    upper: float
    effort: float = DEFAULT_EFFORT
    velocity: float = DEFAULT_VELOCITY


@dataclass(frozen=True)
class JointSpec:
    """The joint that attaches a link to its parent.

    ``origin`` is the joint frame in the parent's frame; ``axis`` is a unit vector in the joint
    frame. For a main link given by a DH row (``dh`` set) the origin and axis are derived (see
    :mod:`hybrid_pin.dh`).
    """

    name: str
    type: str
    origin: Origin
    axis: Vec3
    limits: Limits
    dh: DHRow | None = None


@dataclass(frozen=True)
class InertialSpec:
    """Mass [kg], centre of mass [m] and inertia about it [kg m²], in the link frame.

    ``formula`` states where the tensor came from (``"given"`` or the shape formula).
    """

    mass: float
    com: Vec3
    inertia: tuple[Vec3, Vec3, Vec3]
    formula: str = "given"

    def tensor(self) -> np.ndarray:
        """The inertia tensor as a (3, 3) float64 array."""
        return np.array(self.inertia, dtype=float)


@dataclass(frozen=True)
class VisualSpec:
    """A visual shape in the link frame: ``box`` (size), ``cylinder`` (radius, length) or
    ``sphere`` (radius); cylinders run along the z axis of ``origin`` as in URDF."""

    shape: str
    dims: tuple[float, ...]
    origin: Origin = field(default_factory=Origin)
    mesh: str | None = None


@dataclass(frozen=True)
class LinkSpec:
    """A rigid body with the joint that attaches it to its parent."""

    name: str
    joint: JointSpec
    inertial: InertialSpec
    visuals: tuple[VisualSpec, ...] = ()
    parent: str | None = None
    role: str = "main"


@dataclass(frozen=True)
class ClosureSpec:
    """The cut joint of a loop.

    The cut joint frame C sits at ``in_predecessor`` in the predecessor member's frame and at
    ``in_successor`` in the successor's; at closure the two copies of C coincide up to a rotation
    about ``axis`` (expressed in C). ``kind`` is ``point`` (3D point constraint at the pin, the
    paper's formulation) or ``6d`` (the pin is kept as a real revolute joint and the predecessor
    member is split in two bodies that a 6D weld joins).
    """

    joint: str
    kind: str
    in_predecessor: Origin
    in_successor: Origin
    axis: Vec3 = (0.0, 0.0, 1.0)
    type: str = "revolute"


@dataclass(frozen=True)
class AssemblyHint:
    """A loop's branch given as a drawn pose instead of a sign (the way a CAD assembly is drawn).

    ``joint`` is a dependent joint of the loop and ``value`` its approximate value [rad or m] in
    the drawn pose; ``u`` gives the drawn values [rad or m] of some actuated joints, by name
    (the others at mid-range of their limits). :func:`hybrid_pin.branch_hint.derive_assembly_modes`
    derives the sign from it and fills ``assembled`` (the hint joint's value in the chosen
    branch at the drawn u).
    """

    joint: str
    value: float
    u: tuple[tuple[str, float], ...] = ()
    assembled: float | None = None


@dataclass(frozen=True)
class LoopSpec:
    """A local closed loop Θ_k of type A-D (paper Section 2).

    ``assembly_mode`` (+1 or -1) selects one of the four-bar's two mirror branches by the sign
    of n · ((A - M) × (B - M)), where M is the cut point, A and B the nearest loop pivots on the
    predecessor and successor side, and n the cut axis (see :mod:`hybrid_pin.assembly`).
    A loop described by an ``assembly_hint`` instead has ``assembly_mode`` 0 until the sign is
    derived (:func:`hybrid_pin.branch_hint.derive_assembly_modes`, run by
    :func:`hybrid_pin.build_robot`); the hint is kept, with its assembled value.
    """

    name: str
    type: str
    base: str
    link: str
    lk1: LinkSpec
    lk2: LinkSpec
    closure: ClosureSpec
    assembly_mode: int = 1
    assembly_hint: AssemblyHint | None = None

    def member(self, role: str) -> str:
        """Link name of a member role: ``base``, ``link``, ``lk1`` or ``lk2``."""
        return {"base": self.base, "link": self.link, "lk1": self.lk1.name, "lk2": self.lk2.name}[
            role
        ]

    @property
    def predecessor(self) -> str:
        """Link on the predecessor side of the cut joint."""
        return self.member(CUT_SIDES[self.type][0])

    @property
    def successor(self) -> str:
        """Link on the successor side of the cut joint."""
        return self.member(CUT_SIDES[self.type][1])

    @property
    def output_link(self) -> str:
        """The link that the next main link hangs from (paper Figs. 3-4)."""
        return self.member(OUTPUT_ROLE[self.type])


@dataclass(frozen=True)
class EndEffectorSpec:
    """The end-effector frame: a placement in a link's frame."""

    name: str
    link: str
    origin: Origin = field(default_factory=Origin)


@dataclass(frozen=True)
class ArmSpec:
    """A whole Class III hybrid arm: main links, loops, actuated joints u and end effector.

    ``links`` is the tree order (every parent before its children) of all bodies, main and loop
    members, each with its resolved ``parent``; ``actuated`` lists the joints of u in order.
    """

    name: str
    main_links: tuple[LinkSpec, ...]
    loops: tuple[LoopSpec, ...]
    actuated: tuple[str, ...]
    end_effector: EndEffectorSpec
    links: tuple[LinkSpec, ...]
    gravity: Vec3 = (0.0, 0.0, -9.81)
    source: str | None = None
    cylinders: tuple[CylinderSpec, ...] = ()  # hydraulic data of the ``cylinders:`` loops

    def __post_init__(self) -> None:
        """Refuse a name the derived cut frames take (:func:`reserved_cut_frame_names`): with
        ``--cut-frames`` the URDF would hold it twice, and its own reader refuses that."""
        reserved = reserved_cut_frame_names([lp.name for lp in self.loops])
        if not reserved:
            return
        names: list[tuple[str, str]] = []
        for lk in self.main_links:
            names += [(f"main_links[{lk.name}].name", lk.name),
                      (f"main_links[{lk.name}].joint.name", lk.joint.name)]
        for lp in self.loops:
            for role, lk in (("lk1", lp.lk1), ("lk2", lp.lk2)):
                names += [(f"loops[{lp.name}].{role}.name", lk.name),
                          (f"loops[{lp.name}].{role}.joint.name", lk.joint.name)]
            names.append((f"loops[{lp.name}].closure.joint", lp.closure.joint))
        ee = self.end_effector.name
        names += [("end_effector.name", ee), ("end_effector.name", f"{ee}_joint")]
        for field_path, name in names:
            if name in reserved:
                loop = reserved[name]
                taken = ", ".join(sorted(k for k, v in reserved.items() if v == loop))
                raise SpecError(field_path, name,
                                f"a name other than those of the cut frames of loop {loop!r} "
                                f"({taken}: reserved for hybrid-pin generate --cut-frames)",
                                self.source)

    def link(self, name: str) -> LinkSpec:
        """The link called ``name``."""
        for lk in self.links:
            if lk.name == name:
                return lk
        raise KeyError(name)

    @property
    def joint_names(self) -> tuple[str, ...]:
        """Names of all tree joints in tree order."""
        return tuple(lk.joint.name for lk in self.links)

    @property
    def dependent(self) -> tuple[str, ...]:
        """Names of the dependent joints z (tree order), before any 6d cut joints."""
        act = set(self.actuated)
        return tuple(n for n in self.joint_names if n not in act)
