"""``hybrid-pin check URDF|SPEC``: links, joints, u, z, loops and the mobility of a robot.

At the assembled reference pose it also prints what a designer needs to trust the description:
every joint value (rad and deg, or m) and the tool point in the world [m], each loop's branch
(its declared and its measured assembly mode, and whether the sign was given or derived from
an ``assembly_hint``: the hint's joint, drawn value and assembled value), each cylinder
loop's closable stroke range beside its declared limits, and the margin to the nearest dead
centre (σ_min of J_z, and of each loop's own block of J_z).

Exit status 1 (:data:`~hybrid_pin.cli.status.EXIT_PROBLEM`) when the mobility nq - rank(J)
differs from the number of actuated coordinates, when no reference configuration in the
joint limits closes every loop, when a stroke limit lies outside the range over which its
loop can close, when a loop passes a dead centre between the sampled poses of an actuated
range (:mod:`hybrid_pin.assembly.dead_centres`), or when a body's mass is above 1e6 kg
(grams? :mod:`hybrid_pin.spec.units`).
"""

from __future__ import annotations

import argparse
import itertools
import math
import sys

import numpy as np
import pinocchio as pin

from hybrid_pin import robot as robot_api
from hybrid_pin.assembly import pose_free_stroke_range
from hybrid_pin.assembly.dead_centres import find_dead_centres
from hybrid_pin.branch_hint import branch_source, describe_branches
from hybrid_pin.cli.status import EXIT_OK, EXIT_PROBLEM
from hybrid_pin.exceptions import (
    AssemblyModeError,
    LoopClosureError,
    SingularConfigurationError,
    SolverBudgetError,
)
from hybrid_pin.spec.units import mass_warning

__all__ = ["load_robot", "HELP", "RANK_TOL", "REFERENCE_FRACTIONS", "STROKE_LIMIT_TOL", "add_arguments",
           "add_assembly_mode_argument", "assembly_modes_of", "branch_source",
           "loop_sigma_min", "print_reference", "reference_configuration", "run",
           "stroke_range_warnings", "unit_warnings", "cylinder_effort_warnings",
           "dependent_limit_warnings", "dead_centre_warnings", "sweep_poses", "DEAD_CENTRE_BASES"]

#: one-line help of the command in ``hybrid-pin --help``
HELP = "print links, joints, u, z, loops and the mobility"
#: where in [lower, upper] of each actuated joint a reference configuration is tried, in order
REFERENCE_FRACTIONS = (0.5, 0.3, 0.7, 0.1, 0.9)
#: singular values of J below this fraction of the largest (or of 1) count as zero
RANK_TOL = 1e-9
#: a stroke limit this far [m] outside the closable range counts (round-off of the range's
#: norms of O(1 m) positions is ~1e-15; a designer's limit is given to ~0.1 mm at best)
STROKE_LIMIT_TOL = 1e-9
#: poses of the dependent-limit sweep: 3 levels per actuated joint (lower, middle, upper) up
#: to this many poses, else the 2^n corners and the middle (a cold assembly each, ~ms)
MAX_SWEEP_POSES = 81
#: base poses of the dead-centre sweep: the reference and the first sweep poses (each one
#: cold assembly and 2n warm walks of DEAD_CENTRE_SAMPLES steps, ~0.1 s)
DEAD_CENTRE_BASES = 9
#: a revolute limit at least this large [rad] is the unbounded default (no end stop declared)
UNBOUNDED_ANGLE = 2 * np.pi - 1e-6


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """The options of ``check``."""
    parser.add_argument("robot", help="arm description (.yaml) or generated URDF")
    add_assembly_mode_argument(parser)


def add_assembly_mode_argument(parser: argparse.ArgumentParser) -> None:
    """``--assembly-mode LOOP=±1`` (repeatable), shared by the commands that load a robot."""
    parser.add_argument("--assembly-mode", action="append", metavar="LOOP=±1", default=None,
                        dest="assembly_mode",
                        help="the branch (+1 or -1) of a loop, over the file's own; needed for "
                             "a URDF+ loop at a dead centre at the file's zero configuration "
                             "(repeatable)")


def assembly_modes_of(args: argparse.Namespace) -> dict[str, int] | None:
    """The ``--assembly-mode`` options of ``args`` as ``{loop: ±1}`` (None if none given).

    Raises:
        SpecError: a malformed item (naming ``--assembly-mode``).
    """
    return robot_api.parse_assembly_mode_options(getattr(args, "assembly_mode", None))


def load_robot(args: argparse.Namespace, path=None):
    """``hybrid_pin.load`` of ``args.robot`` (or ``path``) with its ``--assembly-mode``
    options (looked up at call time: tests patch ``hybrid_pin.robot.load``)."""
    modes = assembly_modes_of(args)
    target = args.robot if path is None else path
    return robot_api.load(target) if modes is None else robot_api.load(target, modes)


def reference_configuration(robot) -> tuple[np.ndarray, bool]:
    """An assembled configuration at mid-range u, or (neutral, False) if it cannot close."""
    lo = robot.model.lowerPositionLimit[robot.u_idx]
    hi = robot.model.upperPositionLimit[robot.u_idx]
    unbounded = ~(np.isfinite(lo) & np.isfinite(hi))  # continuous joints: around s = 0
    lo, hi = np.where(unbounded, -np.pi, lo), np.where(unbounded, np.pi, hi)
    for frac in REFERENCE_FRACTIONS:
        u = lo + frac * (hi - lo)
        try:
            return robot.assemble(u), True
        except (LoopClosureError, AssemblyModeError, SingularConfigurationError):
            continue
    return pin.neutral(robot.model), False


def loop_sigma_min(robot, jz: np.ndarray) -> dict[str, float]:
    """σ_min of each loop's own square block of J_z (its rows, its own z columns); loops whose
    block is not square (coupled loops) are left out."""
    col = {int(q): k for k, q in enumerate(robot.z_idx)}
    out: dict[str, float] = {}
    for lp in robot.loops:
        cols = [col[int(q)] for q in lp.own_z if int(q) in col]
        block = jz[lp.row_slice][:, cols]
        if block.size and block.shape[0] == block.shape[1]:
            out[lp.name] = float(np.linalg.svd(block, compute_uv=False)[-1])
    return out


def print_reference(robot, s: np.ndarray) -> None:
    """The assembled reference pose: every joint, the tool point, each loop's branch and the
    margin to the nearest dead centre."""
    model = robot.model
    print("reference pose (assembled):")
    for j in range(1, model.njoints):
        name = model.names[j]
        v = float(s[model.joints[j].idx_q])
        role = "u" if name in robot.u_names else "z"
        if robot.joint_types[name] == "prismatic":
            print(f"  {name} [{role}] = {v:.6g} m")
        else:
            print(f"  {name} [{role}] = {v:.6g} rad ({np.degrees(v):.4g} deg)")
    tool = robot.frame_position(s)
    print(f"tool point {robot.ee_name!r} in world [m]: "
          f"[{tool[0]:.6g}, {tool[1]:.6g}, {tool[2]:.6g}]")
    if not robot.loops:
        return
    for name, branch in describe_branches(robot, s).items():
        print(f"loop {name}: {branch} (the mirror branch may close too: check the pose above "
              "is the drawn one)")
    _, jz = robot.split_jacobian(s)
    if jz.size:
        sig = float(np.linalg.svd(jz, compute_uv=False)[-1])
        per = loop_sigma_min(robot, jz)
        parts = ", ".join(f"{n} {v:.4g}" for n, v in per.items())
        print(f"dead-centre margin sigma_min(J_z) = {sig:.4g}" + (f" (per loop: {parts})"
                                                                   if parts else ""))


def stroke_range_warnings(robot, s: np.ndarray) -> list[str]:
    """Print each cylinder loop's closable stroke range beside its declared limits; return a
    warning for every limit outside the range (the loop cannot close there)."""
    model = robot.model
    warnings: list[str] = []
    for lp in robot.loops:
        rng = pose_free_stroke_range(robot, lp, s)
        if rng is None:
            print(f"loop {lp.name}: closable range not computed (not a cylinder between two "
                  "pivots on one body)")
            continue
        joint, lo_c, hi_c = rng
        iq = model.joints[model.getJointId(joint)].idx_q
        lo, hi = float(model.lowerPositionLimit[iq]), float(model.upperPositionLimit[iq])
        dependent = joint not in robot.u_names  # (a passive strut's: not an input anyone drives)
        print(f"loop {lp.name}: {joint} closes for strokes [{lo_c:.6g}, {hi_c:.6g}] m; "
              f"declared limits [{lo:.6g}, {hi:.6g}] m"
              + (" (a dependent stroke: the loops set it)" if dependent else ""))
        if dependent:
            continue
        if lo < lo_c - STROKE_LIMIT_TOL:
            warnings.append(f"loop {lp.name}: lower limit of {joint} {lo:.6g} m is below the "
                            f"closable range [{lo_c:.6g}, {hi_c:.6g}] m")
        if hi > hi_c + STROKE_LIMIT_TOL:
            warnings.append(f"loop {lp.name}: upper limit of {joint} {hi:.6g} m exceeds the "
                            f"closable range [{lo_c:.6g}, {hi_c:.6g}] m")
    return warnings


def sweep_poses(robot) -> tuple[np.ndarray, np.ndarray, list[tuple[float, ...]]]:
    """(lower, upper, poses) of the actuated sweep: the ranges (an unbounded revolute: one
    turn) and at most :data:`MAX_SWEEP_POSES` poses of the levels lower, middle, upper, else
    the corners and the middle (no poses when a range is not finite)."""
    model = robot.model
    rev = np.array([robot.joint_types[n] == "revolute" for n in robot.u_names], dtype=bool)
    lo = np.where(rev, np.maximum(model.lowerPositionLimit[robot.u_idx], -np.pi),
                  model.lowerPositionLimit[robot.u_idx])  # (an unbounded revolute: one turn)
    hi = np.where(rev, np.minimum(model.upperPositionLimit[robot.u_idx], np.pi),
                  model.upperPositionLimit[robot.u_idx])
    if not (np.isfinite(lo).all() and np.isfinite(hi).all()):
        return lo, hi, []
    levels = [(a, 0.5 * (a + b), b) for a, b in zip(lo, hi)]
    poses = list(itertools.product(*levels)) if 3 ** len(levels) <= MAX_SWEEP_POSES else \
        [*itertools.product(*[(a, b) for a, _, b in levels]), tuple(m for _, m, _ in levels)]
    return lo, hi, poses


def dead_centre_warnings(robot, s: np.ndarray) -> list[str]:
    """A warning for every loop whose branch ends inside an actuated range (a dead centre, or
    a regular pose where its declared assembly mode flips): each actuated joint with a declared
    range (not an unbounded revolute) swept from the reference pose ``s`` and from the first
    :data:`DEAD_CENTRE_BASES` - 1 sweep poses (:func:`sweep_poses`), the branch followed with
    warm steps and the end located to 1e-4
    (:func:`hybrid_pin.assembly.dead_centres.find_dead_centres`, its budget there)."""
    lo, hi, poses = sweep_poses(robot)
    if not robot.loops or not poses:
        return []
    bases = [np.asarray(s[robot.u_idx], dtype=float)] + \
        [np.array(u) for u in poses[:DEAD_CENTRE_BASES - 1]]
    model = robot.model
    declared = np.array([robot.joint_types[n] != "revolute"
                         or min(-model.lowerPositionLimit[iq], model.upperPositionLimit[iq])
                         < UNBOUNDED_ANGLE for n, iq in zip(robot.u_names, robot.u_idx)])
    swept = np.where(declared, lo, np.nan)  # a joint without a declared range is not swept
    out = []
    for dc in find_dead_centres(robot, bases, swept, hi):
        unit = "m" if robot.joint_types[dc.joint] == "prismatic" else "rad"
        what = ("motions through it change branch" if dc.closes_beyond else
                "the loop cannot close past it in its branch")
        where = (f"at {dc.joint} ≈ {dc.value:.4g} {unit} inside the actuated range "
                 f"[{dc.lower:.6g}, {dc.upper:.6g}]")
        at = f"at u = {np.round(dc.u, 4).tolist()}"
        if dc.singular:
            out.append(f"loop {dc.loop} reaches a dead centre {where} (sigma_min -> 0, "
                       f"{dc.sigma_min:.3g} within 1e-4 of it, {at}): {what}")
        else:
            out.append(f"loop {dc.loop} leaves its declared assembly mode {where} ({at}; "
                       f"sigma_min {dc.sigma_min:.3g} there, {dc.sigma_start:.3g} at the "
                       f"start: a regular pose whose branch label changes): {what}")
    return out


def dependent_limit_warnings(robot) -> list[str]:
    """A warning for every dependent joint that leaves its declared range at a pose inside the
    actuated joints' ranges (a sweep of at most :data:`MAX_SWEEP_POSES` poses of the levels
    lower, middle, upper, else the corners and the middle; poses that do not close are
    skipped). The minimal form does not stop such a
    joint at its end stop (a simulator with end stops, MuJoCo, does): the actuated ranges
    are then not all usable. Joints without a declared range are not checked."""
    model = robot.model
    _, _, poses = sweep_poses(robot)
    if not robot.loops or not poses:
        return []
    worst: dict[str, tuple[float, float, np.ndarray]] = {}
    for u in poses:
        try:
            s = robot.assemble(np.array(u))
        except (LoopClosureError, AssemblyModeError, SingularConfigurationError,
                SolverBudgetError):
            continue
        for name, iq in zip(robot.z_names, robot.z_idx):
            a, b = float(model.lowerPositionLimit[iq]), float(model.upperPositionLimit[iq])
            if robot.joint_types[name] == "revolute" and min(-a, b) >= UNBOUNDED_ANGLE:
                continue
            over = max(a - s[iq], s[iq] - b)
            if over > STROKE_LIMIT_TOL and over > worst.get(name, (0.0,))[0]:
                worst[name] = (over, float(s[iq]), np.array(u))
    out = []
    for name, (_, value, at) in worst.items():
        iq = robot.z_idx[robot.z_names.index(name)]
        unit = "m" if robot.joint_types[name] == "prismatic" else "rad"
        out.append(f"dependent joint {name} reaches {value:.6g} {unit}, outside its limits "
                   f"[{model.lowerPositionLimit[iq]:.6g}, {model.upperPositionLimit[iq]:.6g}] "
                   f"{unit}, at u = {np.round(at, 6).tolist()} inside the actuated ranges (an "
                   "end stop the minimal form does not model)")
    return out


def unit_warnings(robot) -> list[str]:
    """A warning for every body mass above :data:`~hybrid_pin.spec.units.MAX_MASS` (grams?),
    named by its description field (a URDF: by its joint); the parser logged them already."""
    if robot.spec is not None:
        masses = [(f"main_links[{lk.name}].inertial.mass", lk.inertial.mass)
                  for lk in robot.spec.main_links]
        for lp in robot.spec.loops:
            masses += [(f"loops[{lp.name}].{role}.inertial.mass", lk.inertial.mass)
                       for role, lk in (("lk1", lp.lk1), ("lk2", lp.lk2))]
    else:
        model = robot.model
        masses = [(f"the body of joint {model.names[j]!r}", float(model.inertias[j].mass))
                  for j in range(1, model.njoints)]
    return [w for w in (mass_warning(m, f) for f, m in masses) if w is not None]


def cylinder_effort_warnings(robot) -> list[str]:
    """A warning for every ``<hp:cylinder>`` whose push differs from its stroke joint's
    ``<limit effort>`` (by more than 1e-6 of it): the cylinder's push and pull are the force
    bounds (:func:`hybrid_pin.actuators.effort_bounds`), so the limit says something else than
    what the commands use (a file edited by hand or written by another tool)."""
    model, out = robot.model, []
    for cyl in robot.records.cylinders:
        effort = float(model.effortLimit[model.joints[model.getJointId(cyl.joint)].idx_v])
        if effort and not math.isclose(effort, cyl.push, rel_tol=1e-6):
            out.append(f"cylinder {cyl.name}: push {cyl.push:.6g} N, but its stroke joint "
                       f"{cyl.joint!r} has <limit effort=\"{effort:.6g}\">; the cylinder's push "
                       f"and pull ({cyl.pull:.6g} N) are the force bounds used")
    return out


def _mode(lp) -> str:
    """A loop's declared branch, or why it is not known yet."""
    if lp.assembly_mode:
        return f"{lp.assembly_mode:+d}"
    return ("unknown (a dead centre at the URDF's zero configuration: give "
            f"--assembly-mode {lp.name}=1 or -1)")


def run(args: argparse.Namespace) -> int:
    """Print the robot's structure and mobility; 0, or 1 on a warning."""
    robot = load_robot(args)  # looked up at call time (tests patch it)
    model = robot.model
    print(f"robot {robot.name!r} from {args.robot}")
    roles = robot.records.roles
    links = [f.name for f in model.frames if f.type.name == "BODY"
             and roles.get(f.name) != "closing"]  # cut frames are no bodies of the arm
    # the URDF's root link (the fixed world) carries no role of ours
    role = {n: roles.get(n, "root" if i == 0 else "unknown") for i, n in enumerate(links)}
    print(f"links ({len(links)}): " + ", ".join(f"{n} [{role[n]}]" for n in links))
    joints = list(model.names[1:])
    print(f"joints ({len(joints)}): " + ", ".join(f"{n} [{robot.joint_types[n]}]" for n in joints))
    closing = [n for n, r in roles.items() if r == "closing"]
    if closing:
        print(f"cut frames ({len(closing)}, ignored): " + ", ".join(closing))
    if robot.records.continuous:
        print(f"continuous joints (unbounded revolute): {list(robot.records.continuous)}")
    print(f"nq = {model.nq}")
    print(f"u ({robot.n_u}): {list(robot.u_names)}")
    print(f"z ({len(robot.z_names)}): {list(robot.z_names)}")
    for lp in robot.loops:
        rec = lp.record
        print(f"loop {lp.name}: type {lp.loop_type}, closure {lp.kind}, cut {lp.cut} "
              f"({rec.predecessor} | {rec.successor}), rows {lp.rank}, mode {_mode(lp)}, "
              f"{'planar' if lp.planar else 'spatial'}")
        if lp.pin_offset:
            print(f"loop {lp.name}: the cut points lie {lp.pin_offset:.6g} m apart along the "
                  "pin; the successor's is taken on the predecessor's plane (the same pin)")
    s, assembled = reference_configuration(robot)
    if robot.loops:
        jac = robot.constraint_jacobian(s)
        sv = np.linalg.svd(jac, compute_uv=False)
        rank = int(np.sum(sv > RANK_TOL * max(sv[0], 1.0)))
    else:
        rank = 0
    mobility = model.nq - rank
    where = "an assembled" if assembled else "the neutral (NOT assembled)"
    print(f"mobility = nq - rank(J) = {model.nq} - {rank} = {mobility} at {where} configuration;"
          f" the description implies {robot.n_u} (loops do not change the arm's dof)")
    status = EXIT_OK
    for w in unit_warnings(robot) + cylinder_effort_warnings(robot):
        print(f"WARNING: {w}", file=sys.stderr)
        status = EXIT_PROBLEM
    if assembled:
        print_reference(robot, s)
        for w in stroke_range_warnings(robot, s) + dependent_limit_warnings(robot) + \
                dead_centre_warnings(robot, s):
            print(f"WARNING: {w}", file=sys.stderr)
            status = EXIT_PROBLEM
    if mobility != robot.n_u:
        print(f"WARNING: mobility {mobility} differs from the {robot.n_u} actuated coordinates",
              file=sys.stderr)
        status = EXIT_PROBLEM
    if not assembled:
        print("WARNING: no reference u in the joint limits closed every loop (a loop at a dead "
              "centre, in the mirror branch or unable to close); the mobility above is not "
              "meaningful", file=sys.stderr)
        status = EXIT_PROBLEM
    return status
