"""The trajectory stepper: the compiled warm step, one geometric verdict, the robust fallback.

:class:`TrajectoryStepper` assembles the samples one after the other in one compiled call each
(:func:`hybrid_pin.kernels.compiled_calls.step`): z is predicted from the previous sample, to
first order z ≈ z_prev + (dz/du)(u - u_prev) with dz/du = -J_z⁻¹ J_u, and to third order along
u̇ when the dynamics recorded u̇ and Ṙu̇ there (:meth:`note_drift`); then the compiled quick
Newton (all loops in one kinematics pass per iteration) closes it. Branch monitoring: for a
loop whose own dependent coordinates are the two pivots A and B of its assembly-mode triangle,
det J_kk of its diagonal J_z block is proportional to n·((A-M)×(B-M)); its sign is compared at
every sample. A state the step closed but whose branch the signs do not decide (a changed sign,
a robot without that structure, signs not calibrated yet) gets one geometric check
(:func:`hybrid_pin.assembly.quick.undecided`); a sample where the step does not converge,
changes branch or nears a dead centre goes to the robust solver
(:func:`hybrid_pin.assembly.robust.solve_assembly`) once. Without a compiled kernel (switched
off, or a failed self-check) the robust solver takes every sample.

The maps of the current state are kept in configuration order (rows of all nq coordinates):
R = [E; -J_z⁻¹ J_u] and H = [0; J_z⁻¹] (so that a Newton step is s - H f and Ṙu̇ = -H γ),
both from the engine's one block solve with J_z, which spares the per-state path every
scatter into the z rows.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from hybrid_pin._validate import vector_text
from hybrid_pin.assembly.branches import resolve_branches
from hybrid_pin.assembly.continuity import MAX_HALVINGS, branch_jump
from hybrid_pin.assembly.quick import undecided
from hybrid_pin.assembly.robust import robust_step, solve_assembly
from hybrid_pin.exceptions import AssemblyModeError, HybridPinError
from hybrid_pin.kernels import stacked_kernel
from hybrid_pin.kernels.compiled_calls import (
    CLOSED,
    REFUSED,
    ST,
    ST_COEF,
    ST_PAR,
    UNDECIDED,
    stepper_arrays,
)
from hybrid_pin.kernels.compiled_calls import step as compiled_step
from hybrid_pin.model_data import ModelData
from hybrid_pin.tolerances import (
    ASSEMBLY_TOL,
    QUICK_MAX_RESIDUAL,
    QUICK_NEWTON_ITERS,
    QUICK_POLISH_TOL,
    SINGULAR_TOL,
)

__all__ = ["TrajectoryStepper", "note_sample", "TAYLOR_MAX_STEP"]

# positions of the predictor's flags and scalars in the stepper's state array (both paths)
_RDOT_OK, _DU_SQ, _BEFORE_OK, _BEFORE_PENDING = (ST[k] for k in ("rdot_ok", "du_sq", "before_ok",
                                                                 "before_pending"))
_H_BEFORE, _H, _TAYLOR = ST["h_before"], ST["h"], ST["taylor"]
_SIGMA, _RESIDUAL = ST["sigma"], ST_PAR + 5  # σ_min and max |f| of the state a step closed

#: the predictor's Taylor terms along u̇ only for a step of u up to this (Euclidean norm)
#: [rad, m]: a controller's or a simulator's tick (~1e-3 at 1 kHz), not a jump (first order)
TAYLOR_MAX_STEP = 0.05


class TrajectoryStepper:
    """Assembles states one after the other (predictor + quick Newton, robust fallback) and
    keeps, for the current state, R and H (module docstring; f and J at it stay in
    the stacked kernel until its next evaluation).

    This is also the per-state fast path (:class:`hybrid_pin.reduction.ReducedDynamics`, its
    trackers): from the last state, one predictor step, a quick Newton, a residual check and
    the branch check of the final state; the robust solver only when that does not close to
    ASSEMBLY_TOL, nears a dead centre or changes an assembly mode.

    Args:
        robot: the model (its stacked kernel serves every step).
        guess: (nq,) state to start from, or None (the first step is then a cold solve).
        continuation: True for a sampled motion: a quick step that closes in another branch
            raises :class:`AssemblyModeError` (the motion crossed a dead centre); False for
            independent calls: the robust solver then finds the wanted branch (or raises).
        polish_tol: the quick Newton's polish threshold
            (:func:`hybrid_pin.assembly.quick.quick_newton`).
    """

    def __init__(self, robot: ModelData, guess: np.ndarray | None = None,
                 continuation: bool = True, polish_tol: float = QUICK_POLISH_TOL) -> None:
        # a loop whose branch is unknown takes the one of ``guess`` (BranchUnknownError
        # without a guess): the kernel below compares against known branches only
        robot = resolve_branches(robot, guess)
        self.robot = robot
        self.polish_tol = polish_tol
        self.kern = stacked_kernel(robot)
        self.kern.det_sign = None
        self.continuation = continuation
        self._halvings = 0  # the sub-steps under way (_substep)
        self.prev = None if guess is None else np.asarray(guess, dtype=float)
        self.prev_u: np.ndarray | None = None
        self.sigma_min = np.nan   # σ_min of the J_z blocks at the current state [m/rad]
        self.fallbacks = 0        # steps that needed the robust solver
        self.residual = np.nan    # max |f| at the state of a compiled step (NaN: not known)
        nq, n, nc = robot.nq, robot.n_u, robot.n_constraints
        self._ready = False       # R, G and J_z⁻¹ are those of prev
        # predictor matrix [R | Ṙu̇ | Ṙu̇ of the state before] and its coefficients
        self._work, self._st, self._pred, self._h_own = stepper_arrays(nq, n, nc)  # (one array)
        self.R = self._pred[:, :n]  # (a view) R of the current state, configuration order
        #: (nq, n + 2) C-contiguous, R in its first n columns (for a compiled projection)
        self.maps = self._pred
        self.H = np.zeros((nq, nc))
        # the predictor's state, shared with the compiled step (compiled_calls.ST): flags,
        # scalars, the quick Newton's parameters, the coefficients (n + 2) and the last u̇;
        # _h_own: H of the compiled step (written in place)
        self._st[ST["taylor_max"]] = TAYLOR_MAX_STEP
        self._st[ST_PAR:ST_PAR + 5] = (ASSEMBLY_TOL, polish_tol, SINGULAR_TOL, QUICK_MAX_RESIDUAL,
                                       QUICK_NEWTON_ITERS)
        self._du = self._st[ST_COEF + n + 2:]  # the u̇ of the last note_drift
        self._empty = np.zeros(0)
        self._lw0 = np.zeros((5, nq))          # the lift's rows when nobody asks for them
        self._no_lim = np.zeros((2, 0))        # no limits checked by the compiled step
        self._nq = nq
        self._ck: Any = None                   # the compiled kernel of the last compiled step,
        self._ck_args: tuple = ()              # and its fixed arguments
        #: the last step's compiled call also lifted the state into the caller's lw rows
        self.lifted = False

    @property
    def jz_inv(self) -> np.ndarray | None:
        """(nz, nc) J_z⁻¹ at the current state (a copy), None before the first step."""
        return self.H[self.robot.z_idx] if self._ready else None

    @property
    def dzdu(self) -> np.ndarray | None:
        """(nz, n) dz/du = -J_z⁻¹ J_u at the current state (a copy), None before the first step."""
        return self.R[self.robot.z_idx] if self._ready else None

    def note_drift(self, du: np.ndarray, rdot: np.ndarray) -> None:
        """Record u̇ and Ṙu̇ (nq,), configuration order, zero on u; its z rows are
        d²z/du²[u̇, u̇]) at the state of the last step, as the dynamics computed them there:
        the next step's predictor is then of higher order along u̇."""
        col, st = self.robot.n_u, self._st
        if st[_BEFORE_PENDING]:  # the previous one becomes the state before
            self._pred[:, col + 1] = self._pred[:, col]
            st[_BEFORE_OK], st[_BEFORE_PENDING] = 1.0, 0.0
        self._pred[:, col] = rdot
        np.copyto(self._du, du)
        st[_DU_SQ], st[_RDOT_OK] = du.dot(du), 1.0

    def step(self, u: np.ndarray, sample: int | None = None,
             guess: np.ndarray | None = None, du: np.ndarray | None = None,
             ddu: np.ndarray | None = None, lw: np.ndarray | None = None) -> np.ndarray:
        """The assembled configuration for u (raises the robust solver's typed errors; with
        ``sample`` given, the error carries it as ``.sample`` and in a note).

        One fast path, then the robust solver once: the compiled warm step
        (:func:`hybrid_pin.kernels.compiled_calls.step`; a closed state it leaves UNDECIDED
        gets one geometric branch check); where it does not decide, or no compiled kernel is
        built, :func:`~hybrid_pin.assembly.robust.solve_assembly` (no fast path is tried
        twice).

        Args:
            u: (n,) actuated coordinates.
            sample: index of the sample, for error messages.
            guess: (nq,) state to start from instead of the previous one (no predictor then,
                unless it is the previous state: :meth:`_new_start`).
            du, ddu, lw: with u̇ (and ü) and the (5, nq) rows of a dynamics' buffers, the
                compiled step also lifts the state into lw (ṡ, Ṙu̇, s̈, γ) and records u̇ for the
                next predictor; :attr:`lifted` says whether it did (else the caller lifts).
        """
        try:
            s = self._step(u, guess, du, ddu, lw, self._no_lim)
        except (HybridPinError, ValueError) as exc:
            if sample is not None:
                note_sample(exc, sample)
            raise
        assert s is not None  # (refused only with limits, by step_checked)
        return s

    def step_checked(self, u: np.ndarray, du: np.ndarray, ddu: np.ndarray | None,
                     lw: np.ndarray, lim: np.ndarray, guess: np.ndarray | None = None
                     ) -> np.ndarray | None:
        """:meth:`step` for a caller that has checked only the types and shapes of its arrays
        (float64, C-contiguous, writeable): the compiled step checks that u, u̇, ü and the start
        are finite and u within ``lim`` ((2, n) lower and upper, or (2, 0)) before anything, and
        returns None, nothing changed, where it refuses them (the caller's full checks then name
        the input), and where the compiled step does not serve now (no compiled kernel, not
        calibrated yet, no state to start from)."""
        kern = self.kern
        ck = kern.compiled_if_built
        guessed = guess is not None and self._new_start(guess)  # (as _step reads a guess)
        if ck is None or ck is not self._ck or kern.det_sign is None \
                or not (guessed or (self._ready and self.prev_u is not None)):
            ck = self._compiled_ready()
            if ck is None or (self.prev is None and guess is None):
                return None
            return self._step(u, guess, du, ddu, lw, lim, ck, plain=True)
        # the usual call (ck: the last compiled step's, quick_ok then): from the previous
        # state's predictor or from the guess, the compiled step once (_step's own choice)
        ck.sync_signs()
        s, status = self._compiled_step(ck, u, guess if guessed else None, du, ddu, lw, lim,
                                        True)
        if status == CLOSED:
            return s
        if status == REFUSED:
            return None
        # (the rest of _step decides, without a second compiled step)
        return self._step(u, guess, du, ddu, lw, lim, ck, plain=True, done=(s, status))

    def _new_start(self, guess) -> bool:
        """Whether ``guess`` is a start other than the previous state: not that array itself,
        nor an array of its bits (a controller passing back the state of the last call gets
        the predictor of that state, not a Newton from it with Δu taken as 0; bits, not a
        distance: a byte compare costs a tenth of a numpy subtraction here)."""
        prev = self.prev
        if guess is prev:
            return False
        return not (self._ready and type(guess) is np.ndarray and prev is not None
                    and guess.dtype is prev.dtype and guess.shape == prev.shape
                    and guess.tobytes() == prev.tobytes())

    def _compiled_step(self, ck: Any, u: np.ndarray, start: np.ndarray | None,
                       du: np.ndarray | None, ddu: np.ndarray | None, lw: np.ndarray | None,
                       lim: np.ndarray, plain: bool = False) -> tuple[np.ndarray, int]:
        """One compiled warm step to u: from the predictor of the previous state, or from
        ``start`` (the first-order term then vanishes: Δu is taken as zero, and the Taylor
        record is dropped). Returns (s, status); the stepper's state changes only when CLOSED.
        Arrays that are not C-contiguous and writeable are copied (another layout would make
        numba compile the step again), unless ``plain`` (the caller checked them)."""
        if self._ck is not ck:  # the fixed arguments of the compiled call, gathered once
            kern = self.kern
            self._ck = ck
            self._ck_args = (ck.ib, ck.fb, self._work, kern.J, kern.f)
        s = np.empty(self._nq)
        lift = du is not None and lw is not None
        if not plain:
            u = _contiguous(u)
            du = _contiguous(du) if du is not None and lift else self._empty
            ddu = _contiguous(ddu) if lift and ddu is not None else self._empty
        elif ddu is None:
            ddu = self._empty
        if start is None:
            prev, prev_u = self.prev, self.prev_u
        else:
            prev, prev_u = (start if plain else _contiguous(start)), u
            self._st[_RDOT_OK] = 0.0
        # (the compiled step clears the Taylor flag itself before anything)
        status = compiled_step(*self._ck_args, prev, prev_u, u, s, du, ddu,
                               lw if lw is not None else self._lw0, lim)
        if status == CLOSED:  # the stepper's state at s (as _closed, inlined: the hot path)
            st, kern = self._st, self.kern
            kern.last_sigma = self.sigma_min = st[_SIGMA]
            self.residual = st[_RESIDUAL]
            ck.last_s = s
            self.H = self._h_own
            self.prev, self.prev_u, self._ready = s, u, True
            self.lifted = lift
        else:
            ck.last_s = None
        return s, status

    def _compiled_ready(self) -> Any:
        """The compiled kernel (it takes every warm step; None where it is not built: the
        switch off, or a self-check that failed)."""
        ck = self.kern.compiled
        if ck is None:
            return None
        ck.sync_signs()
        return ck

    def _step(self, u: np.ndarray, guess: np.ndarray | None, du: np.ndarray | None,
              ddu: np.ndarray | None, lw: np.ndarray | None, lim: np.ndarray,
              ck: Any = None, plain: bool = False,
              done: tuple[np.ndarray, int] | None = None) -> np.ndarray | None:
        # (done: the (s, status) of the compiled step step_checked took already)
        robot, kern = self.robot, self.kern
        self.residual = np.nan
        self.lifted = False
        u_idx = robot.u_idx
        if not robot.loops:  # s = u: nothing to close
            s_tree = solve_assembly(robot, u, guess, quick=False).s
            self.sigma_min, self.prev, self.prev_u = np.inf, s_tree, u
            self._ready = True
            self.R[:] = 0.0
            self.R[u_idx, np.arange(robot.n_u)] = 1.0
            self._st[[_RDOT_OK, _BEFORE_OK, _BEFORE_PENDING]] = 0.0
            return s_tree
        predict = self._ready and self.prev_u is not None
        start = None  # a start without the predictor: a new guess, or a state never stepped from
        if guess is not None and self._new_start(guess):
            start, predict = np.asarray(guess, dtype=float), False
        elif not predict and self.prev is not None:
            start = self.prev
        s: np.ndarray | None = None
        flipped = None
        self._st[_TAYLOR] = 0.0
        if ck is None and (predict or start is not None):
            ck = self._compiled_ready()
        if ck is not None:  # the fast path: the compiled warm step
            s_new, status = (self._compiled_step(ck, u, start, du, ddu, lw, lim, plain)
                             if done is None else done)
            if status == CLOSED:
                return s_new
            if status == REFUSED:
                return None
            if status == UNDECIDED:  # closed: the branch decided by one geometric check
                s, flipped = undecided(kern, s_new, SINGULAR_TOL)
        if s is None:  # the robust solver, once (the only path without a compiled kernel)
            self.fallbacks += 1
            self._st[_TAYLOR] = 0.0
            s = robust_step(robot, u, start if start is not None else self.prev,
                            flipped if self.continuation and predict else None, self.prev_u)
        self.sigma_min = kern.last_sigma
        r_map, self.H = kern.velocity_maps()
        if predict and self.continuation and not kern.monitor and self.prev is not None:
            step, z = u - self.prev_u, robot.z_idx
            jump = branch_jump(robot, self.prev, s, step, self.R[z] @ step, r_map[z] @ step)
            if jump is not None:  # (the continuity test of assembly.continuity)
                return self._substep(u, du, ddu, lw, lim, jump)
        np.copyto(self.R, r_map)
        self.prev, self.prev_u, self._ready = s, u, True
        # Ṙu̇ at prev comes with note_drift; the one of the state left becomes "before"
        st = self._st
        st[_BEFORE_PENDING], st[_H_BEFORE] = st[_TAYLOR], st[_H]
        st[_RDOT_OK] = st[_BEFORE_OK] = 0.0
        return s


    def _substep(self, u, du, ddu, lw, lim, jump: tuple[str, float]) -> np.ndarray | None:
        """The step to u in two halves from the previous state (each tested again), after a
        step that left the branch (:func:`~.continuity.branch_jump`); AssemblyModeError (in the
        loop's own mode) after MAX_HALVINGS halvings."""
        if self._halvings >= MAX_HALVINGS:
            mode = dict(zip((lp.name for lp in self.kern.loops), self.kern.wanted))[jump[0]]
            raise AssemblyModeError(jump[0], mode, mode, (
                f"continuing the motion from u = {vector_text(self.prev_u)} to u = "
                f"{vector_text(u)}, the closed state lies {jump[1]:.3g} from the branch: a fold "
                "or dead centre of the loops between the samples"))
        self._halvings += 1
        try:
            assert self.prev_u is not None
            self._step(self.prev_u + 0.5 * (u - self.prev_u), None, None, None, None, lim)
            return self._step(u, None, du, ddu, lw, lim)
        finally:
            self._halvings -= 1


def note_sample(exc: Exception, sample: int) -> Exception:
    """``exc`` carrying the index of the trajectory sample it happened at (``.sample`` and a
    note), unless it names one already; returned for ``raise``."""
    if getattr(exc, "sample", None) is None:
        setattr(exc, "sample", sample)  # noqa: B010 (not every error class has it)
        if hasattr(exc, "add_note"):  # Python >= 3.11
            exc.add_note(f"at sample {sample} of the trajectory")
    return exc


def _contiguous(x: np.ndarray) -> np.ndarray:
    """``x`` itself if C-contiguous and writeable, else a fresh copy: a strided, read-only or
    broadcast view would make
    numba compile the kernel again for its layout (seconds, once, inside a real-time loop)."""
    if x.flags.c_contiguous and x.flags.writeable:
        return x
    return np.array(x, dtype=np.float64)  # contiguous and writeable (a read-only copy would
    # be another numba type too)
