"""A loop's assembly branch from a drawn pose: the sign of ``assembly_mode`` derived from an
``assembly_hint`` (a dependent joint's approximate value in the drawn pose).

A four-bar closes in two mirror branches (see :mod:`hybrid_pin.assembly`). A description may
give the branch the way a CAD assembly is drawn, ``assembly_hint: {joint, value, u}``, instead
of the sign. :func:`derive_assembly_modes` assembles the arm at the drawn u (the hint's ``u``;
other actuated joints at mid-range of their limits, revolute joints without limits at 0) in
both branches of each hinted loop and keeps the branch whose hint joint is nearest the hint
value (wrapped to (-π, π] for a revolute joint). The result is a spec with the derived signs
(and the assembled values in the hints), from which the URDF is written with
``hp:assembly_mode`` as for a sign given by hand: the URDF needs no hint.

The hinted loops' branches are enumerated together (2^k combinations for k hinted loops at one
drawn u, the other loops in their given branches), since a loop may close only when a coupled
loop is in a given branch.

Also the report of a loop's branch at a pose, shared by ``hybrid-pin check`` and
``hybrid-pin view`` (:func:`describe_branches`, :func:`branch_source`), and each loop's mirror
state at the same u (:func:`solve_mirror_branches`, drawn by ``view --branches``).
"""

from __future__ import annotations

import dataclasses
import itertools
import math

import numpy as np

from hybrid_pin.assembly import solve_assembly
from hybrid_pin.closures import compute_assembly_modes
from hybrid_pin.exceptions import (
    AssemblyModeError,
    LoopClosureError,
    SingularConfigurationError,
    SpecError,
)
from hybrid_pin.kernels.at_state import state_rows
from hybrid_pin.model import HybridModel
from hybrid_pin.model_data import ModelData
from hybrid_pin.spec import ArmSpec, LoopSpec

__all__ = ["ASSEMBLY_HINT_TIE_TOL", "MAX_HINTED_LOOPS", "MirrorBranch", "branch_source",
           "derive_assembly_modes", "describe_branches", "drawn_u", "solve_mirror_branches",
           "with_assembly_modes"]

#: two branches whose hint joints lie within this distance [rad or m] of equally near to the
#: hint cannot be told apart by it (a drawing is read to ~0.1 deg or ~1 mm): a sign is needed
ASSEMBLY_HINT_TIE_TOL = 1e-3
#: hinted loops sharing one drawn u whose 2^k branch combinations are tried (2^6 = 64 assemblies)
MAX_HINTED_LOOPS = 6


def drawn_u(provisional: ModelData, lp: LoopSpec) -> np.ndarray:
    """The drawn actuated coordinates of a hinted loop [rad or m], in ``u_names`` order: the
    hint's ``u`` where given, else mid-range of the joint's limits (0 without limits)."""
    lo = provisional.model.lowerPositionLimit[provisional.u_idx]
    hi = provisional.model.upperPositionLimit[provisional.u_idx]
    bounded = np.isfinite(lo) & np.isfinite(hi)
    u = np.where(bounded, 0.5 * (np.where(bounded, lo, 0.0) + np.where(bounded, hi, 0.0)), 0.0)
    given = dict(lp.assembly_hint.u) if lp.assembly_hint is not None else {}
    for k, name in enumerate(provisional.u_names):
        if name in given:
            u[k] = given[name]
    return u


def _distance(value: float, hint: float, revolute: bool) -> float:
    d = value - hint
    if revolute:
        d = math.remainder(d, 2.0 * math.pi)
    return abs(d)


def derive_assembly_modes(provisional: ModelData, spec: ArmSpec) -> ArmSpec:
    """``spec`` with the sign of every hinted loop derived from its hint (see the module
    docstring).

    Args:
        provisional: the arm built from ``spec`` with any sign (+1) in the hinted loops.
        spec: the description, its hinted loops with ``assembly_mode`` 0.

    Raises:
        LoopClosureError: a hinted loop closes in neither branch at its drawn u (naming it).
        SpecError: both branches are equally near the hint (within
            :data:`ASSEMBLY_HINT_TIE_TOL`): the description must give ``assembly_mode``; or more
            than :data:`MAX_HINTED_LOOPS` hinted loops share a drawn u.
    """
    hinted = [lp for lp in spec.loops if lp.assembly_hint is not None]
    if not hinted:
        return spec
    by_u: dict[tuple[float, ...], list[LoopSpec]] = {}
    for lp in hinted:
        by_u.setdefault(tuple(drawn_u(provisional, lp)), []).append(lp)
    derived: dict[str, tuple[int, float]] = {}
    for u_key, group in by_u.items():
        if len(group) > MAX_HINTED_LOOPS:
            raise SpecError(f"loops[{group[-1].name}].assembly_hint", group[-1].assembly_hint,
                            f"at most {MAX_HINTED_LOOPS} hinted loops at one drawn u (give "
                            "some loops assembly_mode, or a distinct u)", spec.source)
        derived.update(_derive_group(provisional, spec, group, np.array(u_key)))
    loops = []
    for lp in spec.loops:
        if lp.name in derived:
            mode, value = derived[lp.name]
            assert lp.assembly_hint is not None
            hint = dataclasses.replace(lp.assembly_hint, assembled=value)
            lp = dataclasses.replace(lp, assembly_mode=mode, assembly_hint=hint)
        loops.append(lp)
    return dataclasses.replace(spec, loops=tuple(loops))


def with_assembly_modes(provisional: ModelData, modes: dict[str, int]) -> ModelData:
    """A model like ``provisional`` (same ``pin.Model``, spec and URDF) whose loops named in
    ``modes`` close in the given branch (+1 or -1); the others keep theirs."""
    recs = tuple(dataclasses.replace(rec, assembly_mode=modes.get(rec.loop, rec.assembly_mode))
                 for rec in provisional.records.loops)
    return ModelData(HybridModel(
        provisional.model, dataclasses.replace(provisional.records, loops=recs),
        provisional.spec, provisional.urdf_path, provisional.urdf_text))


def _derive_group(provisional: ModelData, spec: ArmSpec, group: list[LoopSpec],
                  u: np.ndarray) -> dict[str, tuple[int, float]]:
    """(mode, assembled hint-joint value) of each loop of ``group``, all drawn at ``u``."""
    model = provisional.model
    # nearest distance to the hint and its value, per loop and branch, over closed combinations
    best: dict[tuple[str, int], tuple[float, float]] = {}
    failure: dict[str, Exception] = {}
    for signs in itertools.product((1, -1), repeat=len(group)):
        modes = {lp.name: m for lp, m in zip(group, signs, strict=True)}
        trial = with_assembly_modes(provisional, modes)
        try:
            s = solve_assembly(trial, u, check_conditioning=False).s
        except (LoopClosureError, AssemblyModeError, SingularConfigurationError) as exc:
            for lp in group:
                failure.setdefault(lp.name, exc)
            continue
        for lp in group:
            hint = lp.assembly_hint
            assert hint is not None
            jid = model.getJointId(hint.joint)
            value = float(s[model.joints[jid].idx_q])
            revolute = provisional.joint_types[hint.joint] == "revolute"
            if revolute:
                value = math.remainder(value, 2.0 * math.pi)
            dist = _distance(value, hint.value, revolute)
            key = (lp.name, modes[lp.name])
            if key not in best or dist < best[key][0]:
                best[key] = (dist, value)
    out: dict[str, tuple[int, float]] = {}
    for lp in group:
        hint = lp.assembly_hint
        assert hint is not None
        plus, minus = best.get((lp.name, 1)), best.get((lp.name, -1))
        if plus is None and minus is None:
            why = failure.get(lp.name)
            residual = getattr(why, "residual", float("nan"))
            if isinstance(why, LoopClosureError) and why.loop != lp.name:
                # another loop cannot close at this drawn u: name it (and its stroke range)
                raise LoopClosureError(
                    why.loop, why.residual, u, why.closable_range,
                    detail=f"met while deriving the branch of loops[{lp.name}] from its "
                    f"assembly_hint at the drawn u (loops[{lp.name}].assembly_hint.u, mid-range "
                    f"limits elsewhere): loops[{why.loop}] cannot close there") from why
            raise LoopClosureError(
                lp.name, float(residual), u,
                detail=f"assembly_hint: closes in neither branch at the drawn u (from "
                f"loops[{lp.name}].assembly_hint.u and mid-range limits): {why}") from why
        if plus is not None and minus is not None and abs(plus[0] - minus[0]) \
                <= ASSEMBLY_HINT_TIE_TOL:
            raise SpecError(
                f"loops[{lp.name}].assembly_hint", {"joint": hint.joint, "value": hint.value},
                f"a hint nearer one branch: both branches put {hint.joint} as near "
                f"({plus[1]:.6g} and {minus[1]:.6g}, within {ASSEMBLY_HINT_TIE_TOL:g}); give "
                f"loops[{lp.name}].assembly_mode (+1 or -1) instead", spec.source)
        if minus is None or (plus is not None and plus[0] < minus[0]):
            assert plus is not None
            out[lp.name] = (1, plus[1])
        else:
            out[lp.name] = (-1, minus[1])
    return out


def branch_source(robot: ModelData, loop: str) -> str:
    """Where a loop's branch came from: the description's sign, its ``assembly_hint`` (with the
    hint joint, the drawn value and the value assembled in the chosen branch at the drawn u),
    the URDF's ``hp:assembly_mode``, the URDF's zero configuration (a loop stating none) or the
    caller's ``assembly_modes`` (``--assembly-mode``)."""
    source = robot.loop(loop).record.mode_source
    if source != "file":
        return {"zero": "(from the URDF's zero configuration: its loop states no "
                        "hp:assembly_mode)", "option": "(from assembly_modes / --assembly-mode)"}[source]
    spec = getattr(robot, "spec", None)
    lp = next((x for x in spec.loops if x.name == loop), None) if spec is not None else None
    if lp is None:
        return "(from the URDF's hp:assembly_mode)"
    hint = lp.assembly_hint
    if hint is None:
        return "(from the sign assembly_mode)"
    got = f"{hint.assembled:.6g}" if hint.assembled is not None else "?"
    unit = "m" if robot.joint_types.get(hint.joint) == "prismatic" else "rad"
    return (f"(from assembly_hint: {hint.joint} drawn ~{hint.value:.6g} {unit}, assembled "
            f"{got} {unit} at the drawn u in the branch nearest it)")


def describe_branches(robot: ModelData, s: np.ndarray) -> dict[str, str]:
    """``{loop: "branch (assembly mode) declared +1, measured +1 at this pose (from ...)"}``:
    each loop's declared sign, the sign measured at the configuration ``s`` (0 at a dead
    centre) and :func:`branch_source`, the wording of ``hybrid-pin check``."""
    modes = compute_assembly_modes(robot, s)
    return {lp.name: f"branch (assembly mode) declared {lp.assembly_mode:+d}, measured "
                     f"{modes[lp.name]:+d} at this pose {branch_source(robot, lp.name)}"
            for lp in robot.loops}


@dataclasses.dataclass(frozen=True)
class MirrorBranch:
    """One loop's mirror state: the robot with that loop's sign flipped, the others kept.

    Attributes:
        loop: the loop's name.
        mode: the flipped sign (+1 or -1).
        s: (nq,) the closed mirror configuration at the same u, or None if it does not close.
        residual: max |f(s)| of the mirror state [m, rad] (nan when it does not close).
        error: why it does not close (``Type: message``), or None.
    """

    loop: str
    mode: int
    s: np.ndarray | None
    residual: float
    error: str | None


def solve_mirror_branches(robot: ModelData, s: np.ndarray) -> dict[str, MirrorBranch]:
    """For each loop, assemble the robot at the u of ``s`` with that loop's ``assembly_mode``
    flipped (other loops in their declared branch), from a neutral start (the seeded search
    picks the branch).

    Args:
        robot: the robot as described.
        s: (nq,) an assembled configuration (its u is kept) [rad or m].
    """
    u = np.asarray(s, dtype=float)[robot.u_idx]
    out: dict[str, MirrorBranch] = {}
    for lp in robot.loops:
        mode = -lp.assembly_mode if lp.assembly_mode else -1
        trial = with_assembly_modes(robot, {lp.name: mode})
        try:
            mirror = solve_assembly(trial, u).s
        except (LoopClosureError, AssemblyModeError, SingularConfigurationError) as exc:
            why = f"{type(exc).__name__}: {' '.join(str(exc).split())}"
            out[lp.name] = MirrorBranch(lp.name, mode, None, float("nan"), why)
            continue
        res = float(np.abs(state_rows(trial, mirror)[0]).max()) if trial.loops else 0.0
        out[lp.name] = MirrorBranch(lp.name, mode, mirror, res, None)
    return out
