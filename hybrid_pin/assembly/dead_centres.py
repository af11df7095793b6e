"""Dead centres between sampled poses: where a closed branch ends along an actuated range.

A loop that closes at every sampled pose of its actuated ranges may still pass a dead centre
(a change point: σ_min of its J_z block → 0) between two samples; every motion through it then
changes branch (:class:`~hybrid_pin.exceptions.AssemblyModeError`) or cannot go on. A
parallelogram's change point (the coupler parallel to the ground link) is one: there its
parallelogram and anti-parallelogram branches cross, the mode sign and det J_z keep their
signs on both, and a warm step across it may land on the other branch without an error.

:func:`find_dead_centres` follows the closed branch along lines of one actuated coordinate
(the others fixed) with warm steps: Newton alone from the first-order continuation
(:func:`~hybrid_pin.assembly.quick.quick_newton`), and the robust solver
(:func:`~hybrid_pin.assembly.trajectory.assemble_warm`) for a step of the final width only.
A step u_a → u_b is *continuous* when it closes (no typed error), det J_z keeps its sign and
the secant agrees with the tangents at both ends: |z_b - z_a - (dz/du)|_e Δu| ≤
:data:`JUMP_RATIO` · max(|(dz/du)|_e Δu|, |Δu|) at e = a and at e = b (on a smooth branch the
difference is O(Δu²); a step that lands on the crossing branch of a change point, the two
branches' slopes s₁ ≠ s₂, leaves at least |s₂ - s₁| |Δu| / 2 at one of its ends however
short the step is past the crossing). A step that is not is halved (and
doubled again after one that is, an adaptive continuation) until a step of ``tol`` still
fails: the middle of that step is the dead centre (a step shorter than the distance to a
singular point passes, so the walk gets within ~tol / JUMP_RATIO of it).

Budget: per line a cold assembly, then in each direction at most :data:`MAX_WALK_STEPS`
steps (a clear range takes :data:`DEAD_CENTRE_SAMPLES`); the first dead centre in each
direction ends that direction's walk.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
import pinocchio as pin

from hybrid_pin.assembly.branches import resolve_branches
from hybrid_pin.assembly.continuity import branch_jump
from hybrid_pin.assembly.quick import quick_newton
from hybrid_pin.assembly.trajectory import assemble_warm
from hybrid_pin.closures import check_jz_conditioning, compute_loop_mode_value
from hybrid_pin.exceptions import (
    AssemblyModeError,
    LoopClosureError,
    SingularConfigurationError,
    SolverBudgetError,
)
from hybrid_pin.kernels import compiled_calls as cc
from hybrid_pin.kernels import stacked_kernel
from hybrid_pin.kernels.at_state import state_rows
from hybrid_pin.model_data import ModelData
from hybrid_pin.tolerances import ASSEMBLY_TOL, SINGULAR_TOL

__all__ = ["DEAD_CENTRE_SAMPLES", "DEAD_CENTRE_TOL", "JUMP_RATIO", "MAX_WALK_STEPS",
           "SINGULAR_FRACTION", "DeadCentre", "find_dead_centres"]

#: warm steps over an actuated range (a line): spacing ~0.05 rad on a range of 1.6 rad
DEAD_CENTRE_SAMPLES = 32
#: width of the final bracket [rad or m]: the located dead centre is within half of it
#: (plus the ~1e-5 rad band of SINGULAR_TOL where the solver refuses to close)
DEAD_CENTRE_TOL = 1e-4
#: a warm step whose secant differs from a tangent by more than this fraction of its
#: first-order motion left the branch (a smooth branch's is O(Δu²): ~0.05 of the motion at
#: 0.05 rad steps on a curvature ~1, and halves with the step; a jump to the crossing branch
#: of a change point leaves |s₂ - s₁| / 2 of it, ~0.7 for the example parallelogram);
#: STATE_TOL absorbs the round-off of a closed state
JUMP_RATIO = 0.25
#: σ_min at the end of a branch below this fraction of its value at the walk's start counts as
#: a dead centre (within tol = 1e-4 of one it is ~κ·1e-4 at a crossing, ~κ·1e-2 at a fold,
#: κ ~ 1 against ~0.1-1 at a base pose)
SINGULAR_FRACTION = 0.05
#: steps of one walk at most (the 32 of a clear range, and ~30 per halving down to tol)
MAX_WALK_STEPS = 400
_ERRORS = (LoopClosureError, AssemblyModeError, SingularConfigurationError, SolverBudgetError)


@dataclass(frozen=True)
class DeadCentre:
    """A dead centre located along an actuated range.

    Attributes:
        loop: name of the loop (as in the description).
        joint: the actuated joint swept.
        value: its value at the dead centre [rad or m] (within ``tol`` / 2).
        lower, upper: the joint's swept range [rad or m].
        u: (n,) actuated coordinates of the line (``joint``'s entry is ``value``).
        closes_beyond: whether the loop closes (cold, in its declared mode) just past it
            (a change of branch), or not (the branch ends: the loop cannot close beyond).
        sigma_min: σ_min of J_z (its smallest over the loop blocks) at the last state of the
            branch, within ``tol`` of it [m/rad or 1].
        sigma_start: the same at the walk's start (the base pose).
    """

    loop: str
    joint: str
    value: float
    lower: float
    upper: float
    u: np.ndarray
    closes_beyond: bool
    sigma_min: float
    sigma_start: float

    @property
    def singular(self) -> bool:
        """Whether σ_min fell to :data:`SINGULAR_FRACTION` of its start or below (a dead
        centre), rather than the loop leaving its declared assembly mode on a regular branch
        (its triangle AMB flattening where J_z is not singular)."""
        return self.sigma_min <= SINGULAR_FRACTION * self.sigma_start


def _det_sign(jz: np.ndarray) -> float:
    """The sign of det J_z (0 for a non-square J_z)."""
    if jz.shape[0] != jz.shape[1] or not jz.size:
        return 0.0
    return float(np.sign(np.linalg.det(jz)))


def _jz(robot: ModelData, s: np.ndarray) -> np.ndarray:
    """J_z at s (the engine's J, :func:`~hybrid_pin.kernels.at_state.state_rows`)."""
    return state_rows(robot, s)[1][:, robot.z_idx]


def _first_order(robot: ModelData, s: np.ndarray, du: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(J_z at s, (dz/du) Δu there): the z rows of R Δu, R by the engine's one block solve
    (:func:`~hybrid_pin.kernels.compiled_calls.r_map`); a zero tangent where a diagonal block
    of J_z is exactly singular (the walk then steps from s itself)."""
    jac = state_rows(robot, s)[1]
    ck = stacked_kernel(robot).compiled
    assert ck is not None  # (a robot with loops)
    rmap = np.empty((robot.nq, robot.n_u))
    if not cc.r_map(ck.bl, ck.ix, jac, rmap):
        return jac[:, robot.z_idx], np.zeros(len(robot.z_idx))
    return jac[:, robot.z_idx], rmap[robot.z_idx] @ du


def _continued(robot: ModelData, s_a: np.ndarray, u_b: np.ndarray, lin_a: np.ndarray
               ) -> np.ndarray | None:
    """The state at u_b by Newton alone (:func:`~hybrid_pin.assembly.quick.quick_newton`)
    from the first-order continuation of s_a (z_a + ``lin_a``): None where that does not
    close in the branch (the walk then halves its step; the robust solver judges the last
    bracket only)."""
    robot = resolve_branches(robot, s_a)
    start = s_a.copy()
    start[robot.z_idx] += lin_a
    return quick_newton(stacked_kernel(robot), u_b, start, ASSEMBLY_TOL, SINGULAR_TOL)[0]


def _step(robot: ModelData, s_a: np.ndarray, u_b: np.ndarray, sign: float, robust: bool
          ) -> tuple[np.ndarray | None, str | None]:
    """Warm step to u_b: (state, None) if continuous, else (None, the loop that left; None
    where Newton alone did not close and ``robust`` is off). With ``robust`` the seeded
    search of :func:`~hybrid_pin.assembly.trajectory.assemble_warm` closes it (and names the
    loop that cannot close); without, :func:`_continued` (the walk's usual step: a failed
    search costs up to a CPU second on a coupled arm, and each halving tried one)."""
    du = u_b - s_a[robot.u_idx]
    lin_a = _first_order(robot, s_a, du)[1]
    s_b: np.ndarray | None
    if robust:
        try:
            s_b = assemble_warm(robot, u_b, s_a)
        except _ERRORS as exc:
            return None, getattr(exc, "loop", None) or robot.loops[0].name
    else:
        s_b = _continued(robot, s_a, u_b, lin_a)
        if s_b is None:
            return None, None
    jz_b, lin_b = _first_order(robot, s_b, du)  # (J at s_b once: the det sign and the tangent)
    if sign and _det_sign(jz_b) != sign:
        return None, _weakest_loop(robot, s_b)
    # the secant against the tangents at both ends (continuity.branch_jump, at JUMP_RATIO)
    jump = branch_jump(robot, s_a, s_b, du, lin_a, lin_b, JUMP_RATIO)
    return (s_b, None) if jump is None else (None, jump[0])


def _weakest_loop(robot: ModelData, s: np.ndarray) -> str:
    """The loop check_jz_conditioning names at s (the first loop if none is singular)."""
    try:
        check_jz_conditioning(robot, _jz(robot, s))
    except SingularConfigurationError as exc:
        return str(exc.loop)
    return robot.loops[0].name


def _flattest_loop(robot: ModelData, s: np.ndarray) -> str:
    """The loop whose assembly-mode triangle AMB is flattest at s (|n·((A-M)×(B-M))|)."""
    pin.framesForwardKinematics(robot.model, robot.data, s)
    return min(robot.loops, key=lambda lp: abs(compute_loop_mode_value(robot.data, lp))).name


def _sigma(robot: ModelData, s: np.ndarray) -> float:
    """σ_min of J_z at s over its loop blocks (:func:`check_jz_conditioning`)."""
    try:
        return check_jz_conditioning(robot, _jz(robot, s))
    except SingularConfigurationError as exc:
        return float(exc.sigma_min)


def _closes(robot: ModelData, u: np.ndarray) -> bool:
    try:
        assemble_warm(robot, u, None)
    except _ERRORS:
        return False
    return True


def _walk(robot: ModelData, s0: np.ndarray, k: int, end: float, h0: float, tol: float,
          lower: float, upper: float) -> DeadCentre | None:
    """Follow the branch from s0 along u[k] to ``end`` with steps of at most h0, halved on a
    step that is not continuous and doubled again after one that is; the first dead centre
    met (a step of ``tol`` that still fails), or None (also past :data:`MAX_WALK_STEPS`)."""
    s_a, sign, h = s0, _det_sign(_jz(robot, s0)), h0
    direction = 1.0 if end > s0[robot.u_idx][k] else -1.0
    for _ in range(MAX_WALK_STEPS):
        a = float(s_a[robot.u_idx][k])
        if direction * (end - a) <= 0.0:
            return None
        u_b = s_a[robot.u_idx].copy()
        u_b[k] = a + direction * min(h, direction * (end - a))
        s_b, loop = _step(robot, s_a, u_b, sign, robust=False)
        if s_b is None and loop is None and h <= tol:  # the last bracket: the robust solver's
            s_b, loop = _step(robot, s_a, u_b, sign, robust=True)
        if s_b is not None:
            s_a, h = s_b, min(2.0 * h, h0)
            continue
        if h > tol:
            h *= 0.5
            continue
        u_c = u_b.copy()
        u_c[k] = 0.5 * (a + float(u_b[k]))
        beyond = u_b.copy()
        beyond[k] = a + 2.0 * direction * tol
        name = str(loop) if loop else robot.loops[0].name
        sigma, sigma0 = _sigma(robot, s_a), _sigma(robot, s0)
        if sigma > SINGULAR_FRACTION * sigma0:  # a regular pose: the loop whose label flips
            name = _flattest_loop(robot, s_a)
        return DeadCentre(name, robot.u_names[k], float(u_c[k]), lower, upper, u_c,
                          _closes(robot, beyond), sigma, sigma0)
    return None


def find_dead_centres(robot: ModelData, bases: Sequence[np.ndarray], lower: np.ndarray,
                      upper: np.ndarray, tol: float = DEAD_CENTRE_TOL,
                      samples: int = DEAD_CENTRE_SAMPLES) -> list[DeadCentre]:
    """The dead centres met along each actuated coordinate's range from each base pose.

    Args:
        robot: the hybrid robot.
        bases: (n,) actuated poses [rad or m]; from each, every coordinate k is swept over
            [lower[k], upper[k]] with the others at the base's values (a base that does not
            close is skipped).
        lower, upper: (n,) swept ranges of u [rad or m]; a coordinate whose range is not
            finite and increasing (NaN) is not swept.
        tol: width of the final bracket [rad or m].
        samples: warm steps over a whole range.

    Returns:
        One :class:`DeadCentre` per (loop, joint), the first found (bases in order).
    """
    found: dict[tuple[str, str], DeadCentre] = {}
    if not robot.loops:
        return []
    for base in bases:
        base = np.asarray(base, dtype=float)
        try:
            s0 = assemble_warm(robot, base, None)
        except _ERRORS:
            continue
        for k in range(robot.n_u):
            lo, hi = float(lower[k]), float(upper[k])
            if not hi > lo:
                continue
            for end in (hi, lo):
                dc = _walk(robot, s0, k, end, (hi - lo) / samples, tol, lo, hi)
                if dc is not None and (dc.loop, dc.joint) not in found:
                    found[(dc.loop, dc.joint)] = dc
    return list(found.values())
