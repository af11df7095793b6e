"""Poses converted to u: any tree joints held (:func:`pose_to_u`), or a tool-point target.

The one owner of turning what a designer writes into the actuated coordinates u and the
assembled state s (every command and the Python API call these):

* :func:`pose_to_u`: any tree joints (a dependent boom angle z or an actuated stroke u), as
  many as fix the pose, solved for u by closing the loops with the given joints held;
* :func:`tool_to_u`: an end-effector target [m, world] by the package's inverse kinematics,
  some actuated joints held (``fix``) for a redundant arm.

Symbols: s (nq,) the configuration, u = s[u_idx], z = s[z_idx]; f(s) = 0 the stacked closure
residual (:mod:`hybrid_pin.closures`), J = ∂f/∂s (paper Eq. 25). Giving k dependent joints G
replaces their columns of the square J_z by the columns of k actuated joints F (chosen so that
J[:, (z \\ G) ∪ F] has full rank) and the damped Newton solves f = 0 over (z \\ G) ∪ F.
A state is returned only as the package's own assembly of its u (``robot.assemble``), on the
description's branch of every loop.
"""

from __future__ import annotations

import itertools
import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass

import numpy as np

from hybrid_pin.closures import compute_assembly_modes
from hybrid_pin.exceptions import (
    AssemblyModeError,
    HybridPinError,
    JointLimitError,
    LoopClosureError,
    MissingReferenceError,
    SpecError,
    UnreachableTargetError,
    short_repr,
)
from hybrid_pin.kinematics import solve_inverse_kinematics
from hybrid_pin.poses.values import default_u, joint_indices, joint_values
from hybrid_pin.robot import HybridRobot
from hybrid_pin.tolerances import ASSEMBLY_TOL, MAX_ITER, MAX_STEP

__all__ = ["MAX_SEEDS", "PoseResult", "pose_to_u", "tool_to_u"]

#: a Newton solution and the package's assembly of its u differ by at most this [m, rad]:
#: both close the loops below ASSEMBLY_TOL, so they agree to ~1e-12 unless they are two states
RESTATE_TOL = 1e-9
#: column rank test of the closure Jacobian with the given joints held [-]: the smallest
#: singular value of its unit-normed columns (a dead centre of 1e-5 rad is ~1e-5)
RANK_TOL = 1e-8
#: nearby states at which the rank of a choice of solved joints is also tested, and their
#: offsets as fractions of each actuated joint's range (irrational-looking: not a symmetry)
RANK_STATES = 2
RANK_OFFSETS = (0.0731, -0.1173)
#: freed actuated values tried per coordinate when the start does not lead to the wanted
#: branch within limits, and the most starts in all [starts]
SEED_VALUES = 5
#: the most starts a pose's solve tries in all [starts]
MAX_SEEDS = 25
#: the tool point is polished to this distance after the inverse kinematics' own 1e-12 m
#: (round-off at the 1 m scale of these arms is ~1e-16 m) [m]
TOOL_POLISH_TOL = 1e-14


@dataclass(frozen=True)
class PoseResult:
    """A pose converted to u, with the assembled state and diagnostics.

    Attributes:
        u: (n_u,) actuated coordinates [rad or m] in ``robot.u_names`` order.
        s: (nq,) the state ``robot.assemble(u)`` returns (Pinocchio's q order).
        residual: max closure residual [m, rad] (:func:`pose_to_u`) or the tool point's
            distance from its target [m] (:func:`tool_to_u`).
        iterations: Newton (or IK) iterations of the accepted start.
        solved: the actuated joints whose values were solved for (not given).
    """

    u: np.ndarray
    s: np.ndarray
    residual: float
    iterations: int
    solved: tuple[str, ...] = ()


def _start(robot: HybridRobot, given: Mapping[str, float], guess) -> np.ndarray:
    """The state to start from: ``guess``, else the default u with the given u assembled."""
    if guess is not None:
        s = np.array(guess, dtype=float)
        if s.shape != (robot.nq,) or not np.isfinite(s).all():
            raise ValueError(f"guess has shape {s.shape} or non-finite entries; expected a "
                             f"({robot.nq},) configuration in Pinocchio's q order")
        return s
    u = default_u(robot)
    for k, name in enumerate(robot.u_names):
        u[k] = given.get(name, u[k])
    try:
        return robot.assemble(u)
    except HybridPinError:
        return robot.assemble(default_u(robot))


def _choose_solved(robot: HybridRobot, s0: np.ndarray, q_of: Mapping[str, int],
                   given: Mapping[str, float]) -> list[str]:
    """Actuated joints to solve for, one per given dependent joint, so that the closure
    Jacobian over (z not given) ∪ those has full column rank (greedy: a linear matroid).

    The rank is the generic one: the largest over the start and :data:`RANK_STATES` nearby
    assembled states (a start at a turning point of the given joint, a crank at 0 where the
    output angle is extremal, is singular for this choice alone)."""
    jacs = [robot.constraint_jacobian(s) for s in _rank_states(robot, s0)]
    for k, jac in enumerate(jacs):
        norms = np.linalg.norm(jac, axis=0)
        jacs[k] = jac / np.where(norms > RANK_TOL, norms, 1.0)  # (a joint moving no loop: 0)
    cols = [q_of[z] for z in robot.z_names if z not in given]
    solved: list[str] = []

    def sigma_min(c: list[int]) -> float:
        return max(float(np.linalg.svd(jac[:, c], compute_uv=False)[-1]) for jac in jacs)

    for z in (z for z in robot.z_names if z in given):
        loops = [lp for lp in robot.loops if q_of[z] in lp.cycle_q]
        free = [u for u in robot.u_names if u not in given and u not in solved]
        near = [u for u in free if any(q_of[u] in lp.cycle_q for lp in loops)]
        base = cols + [q_of[q] for q in solved]
        ranked = sorted(near + [u for u in free if u not in near],
                        key=lambda u: (u not in near, -sigma_min(base + [q_of[u]])))
        ok = [u for u in ranked if sigma_min(base + [q_of[u]]) > RANK_TOL]
        if ok:
            solved.append(ok[0])
        else:
            loop = next((lp.name for lp in robot.loops if q_of[z] in lp.own_z), None)
            loop = loop or (loops[0].name if loops else "?")
            raise SpecError(f"values[{z}]", given[z], f"a pose that does not over-determine "
                            f"loop {loop!r}: with the joints given "
                            f"{sorted(given)}, {z!r} is fixed by the others; leave it out or "
                            f"give fewer of that loop's joints")
    return solved


def _rank_states(robot: HybridRobot, s0: np.ndarray) -> list[np.ndarray]:
    """The start and up to :data:`RANK_STATES` assembled states at fixed generic offsets of its
    u (:data:`RANK_OFFSETS` of each actuated joint's range, of at most 1 rad or m, clipped to
    the limits); an offset state that does not close is left out."""
    lo = robot.model.lowerPositionLimit[robot.u_idx]
    hi = robot.model.upperPositionLimit[robot.u_idx]
    span = np.minimum(np.where(np.isfinite(hi - lo), hi - lo, 1.0), 1.0)
    u0 = s0[robot.u_idx]
    states = [s0]
    for frac in RANK_OFFSETS[:RANK_STATES]:
        offsets = frac * span * np.resize([1.0, -0.7, 0.45], robot.n_u)
        u = np.clip(u0 + offsets, lo, hi)
        try:
            states.append(robot.assemble(u, s0))
        except HybridPinError:
            continue
    return states


def _newton(robot: HybridRobot, s: np.ndarray, cols: np.ndarray) -> tuple[np.ndarray, float, int]:
    """Damped Newton on f(s) = 0 over the configuration indices ``cols``; (s, max|f|, its)."""
    s = s.copy()
    r = robot.residual(s)
    cost = float(r @ r)
    lam, its = 1e-12, 0
    eye = np.eye(len(cols))
    while its < MAX_ITER:
        its += 1
        jac = robot.constraint_jacobian(s)[:, cols]
        step = -np.linalg.solve(jac.T @ jac + lam * eye, jac.T @ r)
        norm = float(np.linalg.norm(step))
        if norm > MAX_STEP:
            step *= MAX_STEP / norm
        trial = s.copy()
        trial[cols] += step
        r_t = robot.residual(trial)
        cost_t = float(r_t @ r_t)
        if cost_t < cost:
            s, r, cost, lam = trial, r_t, cost_t, max(lam / 10.0, 1e-15)
            if norm < 1e-15:
                break
        elif cost <= ASSEMBLY_TOL ** 2:  # closed: no further progress in round-off
            break
        else:
            lam *= 10.0
    return s, float(np.max(np.abs(r))) if r.size else 0.0, its


def pose_to_u(robot: HybridRobot, values: Mapping[str, float | str], *,
              guess: np.ndarray | None = None) -> PoseResult:
    """u and the assembled state for a pose given by any tree joints (``{joint: value}``).

    Give as many values as fix the pose: n_u independent ones (an actuated stroke u or a
    dependent joint z such as a boom angle, each replacing the actuated joint of its loop), or
    fewer with ``guess``, whose actuated values are kept for the others. Text values may carry
    units (``"45deg"``, ``"620mm"``; :func:`parse_value`); numbers are SI [rad or m].

    The loops are closed with the given joints held (damped Newton from the start, then from
    up to :data:`MAX_SEEDS` starts over the solved joints' limits); a solution is accepted only
    with every loop on the description's branch, the solved u within their limits and
    ``robot.assemble(u)`` returning the same state (to :data:`RESTATE_TOL`), which is returned.
    A boom angle fixes its cylinder's stroke; but some dependent joints fix their loop in two
    ways on one branch (a four-bar's output angle is reached by two crank angles, a barrel's
    angle by two boom angles): then the solution reached from the start is returned, so give
    a ``guess`` near the pose meant (a motion: the previous pose).

    Args:
        robot: the robot (its loops' ``assembly_mode`` are the branches kept).
        values: ``{joint: value}``, any of ``robot.u_names`` and ``robot.z_names``.
        guess: (nq,) configuration to start from (Pinocchio's q order), e.g. the state of the
            previous pose; default: strokes mid-range, angles 0, with the given u.

    Raises:
        MissingReferenceError: an unknown joint (listing the tree joints).
        SpecError: a bad value; too few values without ``guess``; a dependent joint that
            over-determines its loop (naming both).
        AssemblyModeError: the given values close a loop only in its mirror branch.
        JointLimitError: a given or solved actuated joint beyond its limits.
        LoopClosureError: no start closes the loops with these values.
    """
    given = joint_values(robot, values)
    q_of = joint_indices(robot)
    lo, hi = robot.model.lowerPositionLimit, robot.model.upperPositionLimit
    for name, v in given.items():
        if name in robot.u_names and not lo[q_of[name]] <= v <= hi[q_of[name]]:
            raise JointLimitError(name, None, v, (lo[q_of[name]], hi[q_of[name]]))
    s0 = _start(robot, given, guess)
    solved = _choose_solved(robot, s0, q_of, given)
    kept = [u for u in robot.u_names if u not in given and u not in solved]
    if kept and guess is None:
        raise SpecError("values", sorted(given), f"values that fix the pose: {len(given)} "
                        f"given, {robot.n_u} needed; also give {kept} (or a start: guess=)")
    if not any(z in given for z in robot.z_names):  # strokes and angles u only: the assembly
        u = s0[robot.u_idx].copy()
        for k, name in enumerate(robot.u_names):
            u[k] = given.get(name, u[k])
        s = robot.assemble(u, None if guess is None else s0)
        return PoseResult(u, s, float(np.max(np.abs(robot.residual(s)), initial=0.0)), 0, ())
    cols = np.array(sorted([q_of[z] for z in robot.z_names if z not in given]
                           + [q_of[u] for u in solved]), dtype=int)
    failure: HybridPinError | None = None
    best = math.inf  # smallest residual of a start that did not close [m, rad]
    for seed in _seeds(robot, s0, solved, q_of):
        for name, v in given.items():
            seed[q_of[name]] = v
        s, res, its = _newton(robot, seed, cols)
        if res > ASSEMBLY_TOL:
            best = min(best, res)
            continue
        _wrap_z(robot, s, given)
        _near_start(robot, s, s0, solved, q_of)
        why = _reject(robot, s, solved, q_of)
        if why is not None:
            failure = why
            continue
        u = s[robot.u_idx].copy()
        try:
            s_asm = robot.assemble(u, s)
        except HybridPinError as exc:
            failure = exc
            continue
        if float(np.max(np.abs(s_asm - s))) <= RESTATE_TOL:
            res = float(np.max(np.abs(robot.residual(s_asm)), initial=0.0))
            return PoseResult(u, s_asm, res, its, tuple(solved))
    if failure is not None:
        raise failure
    z0 = next(q_of[z] for z in robot.z_names if z in given)
    loop = next(lp.name for lp in robot.loops if z0 in lp.cycle_q)
    raise LoopClosureError(loop, best, s0[robot.u_idx],
                           detail=f"no state closes the loops with "
                           f"{ {k: round(v, 9) for k, v in given.items()} } held (damped "
                           f"Newton from at most {MAX_SEEDS} starts)")


def _wrap_z(robot: HybridRobot, s: np.ndarray, keep: Mapping[str, float]) -> np.ndarray:
    """``s`` with its revolute z not in ``keep`` wrapped into [-π, π) (as the assembly's
    seeds are): a state a full turn off is the same state, written the package's way."""
    q_of = joint_indices(robot)
    for z in robot.z_names:
        if z not in keep and robot.joint_types[z] == "revolute":
            s[q_of[z]] = (s[q_of[z]] + math.pi) % (2.0 * math.pi) - math.pi
    return s


def _near_start(robot: HybridRobot, s: np.ndarray, s0: np.ndarray, solved: Sequence[str],
                q_of: Mapping[str, int]) -> None:
    """A solved revolute actuated joint a full turn off: the value nearest the start's, if
    within its limits (the same placement; the limits keep the value the designer means)."""
    for name in solved:
        iq = q_of[name]
        if robot.joint_types[name] == "revolute":
            v = s[iq] + 2.0 * math.pi * round((s0[iq] - s[iq]) / (2.0 * math.pi))
            if robot.model.lowerPositionLimit[iq] <= v <= robot.model.upperPositionLimit[iq]:
                s[iq] = v


def _seeds(robot: HybridRobot, s0: np.ndarray, solved: Sequence[str], q_of: Mapping[str, int]):
    """The start, then assembled states over a grid of the solved joints' limits."""
    yield s0.copy()
    grids = []
    for name in solved:
        lo = robot.model.lowerPositionLimit[q_of[name]]
        hi = robot.model.upperPositionLimit[q_of[name]]
        if not (np.isfinite(lo) and np.isfinite(hi)) or hi - lo > 2 * math.pi:
            lo, hi = s0[q_of[name]] - math.pi, s0[q_of[name]] + math.pi
        grids.append(np.linspace(lo, hi, SEED_VALUES))
    for values in itertools.islice(itertools.product(*grids), MAX_SEEDS - 1):
        u = s0[robot.u_idx].copy()
        for name, v in zip(solved, values, strict=True):
            u[list(robot.u_names).index(name)] = v
        try:
            yield robot.assemble(u, s0)
        except HybridPinError:
            continue


def _reject(robot: HybridRobot, s: np.ndarray, solved: Sequence[str],
            q_of: Mapping[str, int]) -> HybridPinError | None:
    """Why a closed state is not the pose asked for (mirror branch, a solved u beyond its
    limits), else None."""
    modes = compute_assembly_modes(robot, s)
    for lp in robot.loops:
        if lp.assembly_mode and modes[lp.name] != lp.assembly_mode:
            return AssemblyModeError(lp.name, lp.assembly_mode, modes[lp.name],
                                     "the given joint values close it only in this branch")
    for name in solved:
        iq = q_of[name]
        lo, hi = robot.model.lowerPositionLimit[iq], robot.model.upperPositionLimit[iq]
        if not lo <= s[iq] <= hi:
            return JointLimitError(name, None, s[iq], (lo, hi))
    return None


def tool_to_u(robot: HybridRobot, xyz, *, guess: np.ndarray | None = None,
              fix: Mapping[str, float | str] | None = None) -> PoseResult:
    """u that puts the end effector at ``xyz`` [m, world], by the package's inverse kinematics
    (:func:`hybrid_pin.kinematics.solve_inverse_kinematics`, every trial assembled on the
    description's branches), with the actuated joints in ``fix`` held (a redundant arm).

    Args:
        robot: the robot.
        xyz: (3,) target of the end-effector frame's origin [m], world frame.
        guess: (nq,) configuration to start from; default: strokes mid-range, angles 0.
        fix: ``{actuated joint: value}`` held during the search (text may carry units).

    Raises:
        UnreachableTargetError: no u within the limits reaches ``xyz``; its ``nearest`` is the
            closest tool point found [m] and ``error`` its distance [m].
        MissingReferenceError: ``fix`` names no actuated joint (listing them).
        SpecError: a bad ``fix`` value; ValueError: ``xyz`` not 3 finite numbers.
    """
    held = joint_values(robot, fix or {}, "fix")
    dependent = [n for n in held if n not in robot.u_names]
    if dependent:
        raise MissingReferenceError("fix joint", dependent[0], list(robot.u_names))
    s0 = _start(robot, held, guess)
    u0 = s0[robot.u_idx].copy()
    for k, name in enumerate(robot.u_names):
        u0[k] = held.get(name, u0[k])
    try:
        s0 = robot.assemble(u0, s0)
    except (LoopClosureError, AssemblyModeError) as exc:
        raise HybridPinError(f"fix {short_repr(held)}: the start does not close ({exc})"
                             ) from exc
    ik = solve_inverse_kinematics(robot, xyz, u0, guess=s0, held=tuple(held))
    try:  # polish below the IK's tolerance where round-off allows
        ik = solve_inverse_kinematics(robot, xyz, ik.u, tol=TOOL_POLISH_TOL, max_iter=5,
                                      guess=ik.s, held=tuple(held))
    except UnreachableTargetError:
        pass
    return PoseResult(ik.u, _wrap_z(robot, ik.s.copy(), {}), ik.error, ik.iterations,
                      tuple(n for n in robot.u_names if n not in held))
