"""The trajectory stepper: predictor, quick Newton on the stacked kernel, robust fallback.

:class:`TrajectoryStepper` assembles the samples one after the other: z is predicted to first
order from the previous sample, z ≈ z_prev + (dz/du)(u - u_prev) with dz/du = -J_z⁻¹ J_u, then
a quick Newton on the stacked kernel (:func:`quick_newton`, all loops in one kinematics
pass per iteration) closes it; a sample where that does not
converge, changes branch or nears a dead centre goes to the robust solver
(:func:`hybrid_pin.assembly.robust.solve_assembly`). Branch monitoring: for a loop whose own
dependent coordinates are the two pivots A and B of its assembly-mode triangle, det J_kk of its
diagonal J_z block is proportional to n·((A-M)×(B-M)); its sign is compared at every sample
and the geometric check is used when it changes.
"""

from __future__ import annotations

import numpy as np

from hybrid_pin._validate import vector_text
from hybrid_pin.assembly.quick import quick_newton
from hybrid_pin.assembly.robust import solve_assembly
from hybrid_pin.closures import check_jz_conditioning
from hybrid_pin.exceptions import AssemblyModeError, HybridPinError
from hybrid_pin.kernels import stacked_kernel
from hybrid_pin.model import HybridModel
from hybrid_pin.tolerances import ASSEMBLY_TOL, SINGULAR_TOL

__all__ = ["TrajectoryStepper", "quick_newton"]  # (quick_newton: hybrid_pin.assembly.quick)


class TrajectoryStepper:
    """Assembles states one after the other (predictor + quick Newton, robust fallback) and
    keeps, for the current state, J_z⁻¹ and dz/du = -J_z⁻¹ J_u (f and J at it stay in the
    stacked kernel until its next evaluation).

    This is also the per-state fast path (:class:`hybrid_pin.reduction.ReducedDynamics`, its
    trackers): from the last state, one predictor step, one Newton step with J_z, a residual
    check and the branch check of the final state; the robust solver only when that does not
    close to ASSEMBLY_TOL, nears a dead centre or changes an assembly mode.

    Args:
        robot: the model (its stacked kernel serves every step).
        guess: (nq,) state to start from, or None (the first step is then a cold solve).
        continuation: True for a sampled motion: a quick step that closes in another branch
            raises :class:`AssemblyModeError` (the motion crossed a dead centre); False for
            independent calls: the robust solver then finds the wanted branch (or raises).
    """

    def __init__(self, robot: HybridModel, guess: np.ndarray | None = None,
                 continuation: bool = True) -> None:
        self.robot = robot
        self.kern = stacked_kernel(robot)
        self.kern.det_sign = None
        self.continuation = continuation
        self.prev = None if guess is None else np.asarray(guess, dtype=float)
        self.prev_u: np.ndarray | None = None
        self.dzdu: np.ndarray | None = None
        self.jz_inv: np.ndarray | None = None
        self.sigma_min = np.nan   # σ_min of the J_z blocks at the current state [m/rad]
        self.fallbacks = 0        # steps that needed the robust solver
        # the higher-order predictor: u̇ and (Ṙu̇)_z at the current state (note_drift), and
        # (Ṙu̇)_z at the state before with the parameter step h from it
        self._du: np.ndarray | None = None
        self._du_sq = 0.0
        self._rdot_z: np.ndarray | None = None
        self._rdot_before: np.ndarray | None = None
        self._h_before = 0.0

    def note_drift(self, du: np.ndarray, rdot_z: np.ndarray) -> None:
        """Record u̇ and (Ṙu̇)_z = d²z/du²[u̇, u̇] at the state of the last step (the dynamics
        computed them there): the next step's predictor is then second order along u̇."""
        self._du, self._rdot_z = du.copy(), rdot_z
        self._du_sq = float(du.dot(du))

    def step(self, u: np.ndarray, sample: int | None = None,
             guess: np.ndarray | None = None) -> np.ndarray:
        """The assembled configuration for u (raises the robust solver's typed errors; with
        ``sample`` given, the error carries it as ``.sample`` and in a note).

        Args:
            u: (n,) actuated coordinates.
            sample: index of the sample, for error messages.
            guess: (nq,) state to start from instead of the previous one (no predictor then,
                unless it is the previous state).
        """
        try:
            return self._step(u, guess)
        except (HybridPinError, ValueError) as exc:
            if sample is not None and getattr(exc, "sample", None) is None:
                setattr(exc, "sample", sample)  # noqa: B010 (not every error class has it)
                if hasattr(exc, "add_note"):  # Python >= 3.11
                    exc.add_note(f"at sample {sample} of the trajectory")
            raise

    def _correction(self, u: np.ndarray) -> np.ndarray:
        """z(u) - z_prev predicted from the previous state: dz/du Δu, and with the velocity
        terms of note_drift, the Taylor terms along the last u̇: with Δu = h u̇ + (a part
        normal to it), ½ h² d²z/du²[u̇, u̇] = ½ h² (Ṙu̇)_z, and ⅙ h³ times the change of (Ṙu̇)_z
        from the state before over its step h. Only a start: the quick Newton closes the rest
        and checks the result."""
        step = u - self.prev_u  # type: ignore[operator]
        corr = self.dzdu @ step  # type: ignore[operator]
        rdot = self._rdot_z
        if rdot is None or not self._du_sq > 0.0:
            self._rdot_before = None
            return corr
        h = float(step.dot(self._du)) / self._du_sq  # type: ignore[union-attr]
        if self._rdot_before is not None and self._h_before != 0.0:
            corr += (0.5 * h * h) * rdot + (h * h * h / (6.0 * self._h_before)) * (
                rdot - self._rdot_before)
        else:
            corr += (0.5 * h * h) * rdot
        self._rdot_before, self._h_before = rdot, h
        return corr

    def _step(self, u: np.ndarray, guess: np.ndarray | None = None) -> np.ndarray:
        robot, kern = self.robot, self.kern
        z_idx, u_idx = robot.z_idx, robot.u_idx
        if not robot.loops:  # s = u: nothing to close
            s_tree = solve_assembly(robot, u, guess, quick=False).s
            self.sigma_min, self.prev, self.prev_u = np.inf, s_tree, u
            self.jz_inv, self.dzdu = np.zeros((0, 0)), np.zeros((0, robot.n_u))
            self._rdot_z = None
            return s_tree
        predict = self.dzdu is not None and self.prev_u is not None
        if guess is not None and not (self.prev is not None
                                      and np.array_equal(guess, self.prev)):
            self.prev, predict = np.asarray(guess, dtype=float), False
        s: np.ndarray | None = None
        if self.prev is not None:
            s0 = self.prev.copy()
            if predict:
                s0[z_idx] += self._correction(u)
            else:
                self._rdot_before = None
            s, flipped = quick_newton(kern, u, s0, ASSEMBLY_TOL, SINGULAR_TOL,
                                      chord=self.jz_inv if predict else None)
            if s is None and flipped is not None and self.prev_u is not None \
                    and self.continuation and predict:
                # the continuation of the previous sample closes in the other branch: the
                # motion crossed a dead centre (or the samples are too far apart); the robust
                # solver would find the wanted branch elsewhere, a jump, not this motion
                loop, wanted, got = flipped
                raise AssemblyModeError(
                    loop, wanted, got,
                    f"continuing the motion from u = {vector_text(self.prev_u)} to u = "
                    f"{vector_text(u)}: it "
                    "passes a dead centre of this loop, or the samples are too far apart")
        if s is None:
            self.fallbacks += 1
            self._rdot_before = None
            s = solve_assembly(robot, u, self.prev, quick=False).s
            kern.evaluate(s)
            check_jz_conditioning(robot, kern.J[:, z_idx])
            kern.branch_ok(kern.J[:, z_idx], SINGULAR_TOL)  # calibrates the det signs
        self.sigma_min = kern.last_sigma
        jac = kern.J
        jz_inv = np.linalg.inv(jac.take(z_idx, axis=1))
        self.jz_inv = jz_inv
        self.dzdu = -(jz_inv @ jac.take(u_idx, axis=1))
        self.prev, self.prev_u = s, u
        self._rdot_z = None  # (until note_drift at this state)
        return s
