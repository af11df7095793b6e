"""The compiled per-state kernel: one state's closure kinematics in a few compiled calls.

A controller or a simulator asks for one state at a time; on Pinocchio plus numpy that would
cost some forty Python calls per state, against one C++ call for ``pin.constraintDynamics``.
:class:`CompiledKernel` does the arithmetic in compiled loops
(:mod:`hybrid_pin.kernels.compiled_math`, numba): the quick Newton with the det-sign branch
monitor, f and J at a state, R and H from one block solve, and γ = J̇ṡ with ṡ = R u̇, Ṙu̇ and s̈ =
R ü + Ṙu̇. It serves the robot kernel's per-state callers
(:func:`hybrid_pin.assembly.quick.quick_newton`, the stepper, the dynamics), which fall back to
the robust solver for anything it does not decide. The tree's dynamics are Pinocchio's
(``rnea``, ``crba``): the only tree code here is the kinematics of the loop frames that the
compiled Newton step needs (placements, point Jacobians and classical accelerations of the cut
points), because one compiled call per step is what makes a per-state call cheaper than
``pin.constraintDynamics``.

Which robots: every robot with loops the package accepts (every joint of the tree a 1-DoF
revolute or prismatic joint, any axis): point and 6d loops, planar or spatial rows, loops with
the full gap check (:meth:`CompiledKernel.full_gap`; J_z is square: the model refuses any
other). The det-sign monitor decides the branch where each loop's own z are its two pivots
(``quick_ok``); elsewhere the Newton's closed state is UNDECIDED and the geometric check
decides. This is the package's one closure engine: there is no second one to fall back to (the
robust solver is the fallback of a step it does not decide, and Pinocchio is its oracle in the
tests). At construction it checks its joint placements against Pinocchio's at a few random
configurations (a model it reads wrongly raises, it is never served). numba is a core
dependency; the first build in a process whose numba cache lacks the engine says so
(:func:`.compiled_cache.announce_compile`); with ``HYBRID_PIN_COMPILED=0`` when hybrid_pin is
imported, or without numba, the same functions run as plain Python.

Not thread-safe (its work arrays belong to the robot's data, like the robot kernel's).
The geometry is copied at construction: an in-place edit of the
joint placements or axes of ``robot.model`` afterwards is not seen (rebuild, or edit a fresh
``robot.copy()``); inertias, armature and gravity are Pinocchio's, read at every call.
"""

from __future__ import annotations

from typing import Any

import numpy as np
import pinocchio as pin

from hybrid_pin.exceptions import HybridPinError
from hybrid_pin.kernels import compiled_calls as cc
from hybrid_pin.kernels import compiled_math as cm
from hybrid_pin.kernels import compiled_terms as ct
from hybrid_pin.kernels.compiled_cache import COMPILING, announce_compile, compiled_notice

__all__ = ["CompiledKernel", "compiled_available", "tree_arrays", "block_layout", "SELF_CHECK_TOL"]

#: the placement check at construction (relative to the size of the quantity)
SELF_CHECK_TOL = 1e-9
_REVOLUTE = ("JointModelRX", "JointModelRY", "JointModelRZ", "JointModelRevoluteUnaligned")
_PRISMATIC = ("JointModelPX", "JointModelPY", "JointModelPZ", "JointModelPrismaticUnaligned")


def compiled_available() -> bool:
    """Whether the engine's functions run compiled by numba in this process (numba installed,
    ``HYBRID_PIN_COMPILED`` not off when hybrid_pin was imported); else the same functions run
    as plain Python."""
    return COMPILING


def tree_arrays(model: pin.Model) -> tuple[np.ndarray, np.ndarray] | None:
    """(ji, jf) of the tree (:mod:`compiled_math`), or None if a joint is not a 1-DoF
    revolute or prismatic joint (its motion read from Pinocchio's joint model)."""
    nj = model.njoints
    ji, jf = np.zeros((nj, 3), dtype=np.int64), np.zeros((nj, 15))
    for j in range(1, nj):
        jm = model.joints[j]
        name = jm.shortname()
        if jm.nq != 1 or jm.nv != 1 or jm.idx_q != jm.idx_v or name not in _REVOLUTE + _PRISMATIC:
            return None
        jd = jm.createData()
        jm.calc(jd, np.zeros(1))
        motion = np.array(jd.S).reshape(6)  # [linear; angular] in the joint frame
        rev = name in _REVOLUTE
        ax, rest = (motion[3:], motion[:3]) if rev else (motion[:3], motion[3:])
        if abs(np.linalg.norm(ax) - 1.0) > 1e-12 or np.abs(rest).max() > 0.0:
            return None
        ji[j] = model.parents[j], 0 if rev else 1, jm.idx_q
        placement = model.jointPlacements[j]
        jf[j] = np.concatenate([ax, placement.rotation.ravel(), placement.translation])
    return ji, jf


def block_layout(robot: Any) -> np.ndarray:
    """The block structure of J_z for :func:`~.compiled_linalg.block_solve`: one row per group
    of ``robot.assembly_blocks`` in solve order (a loop of a block-triangular J_z, or all the
    coupled loops as one group), [r, o, W, its r rows of J (W slots), its r z columns
    (configuration indices, W slots), the o z of earlier groups on its loops' cycles], -1
    padded; W the largest group.

    Raises:
        HybridPinError: a group whose cycles hold z of a later group (J_z not block lower-
            triangular in this order: the model builds no such order).
    """
    groups = robot.assembly_blocks
    z_set = {int(q) for q in robot.z_idx}
    rows: list[list[int]] = []
    cols: list[list[int]] = []
    others: list[list[int]] = []
    done: set[int] = set()
    for lps, gcols in groups:
        own = [int(q) for q in gcols]
        rows.append([r for lp in lps for r in range(lp.row_slice.start, lp.row_slice.stop)])
        cols.append(own)
        cycle = sorted({int(q) for lp in lps for q in lp.cycle_q if int(q) in z_set} - set(own))
        if set(cycle) - done:
            raise HybridPinError(f"robot {robot.name!r}: loops {[lp.name for lp in lps]} read z "
                                 f"{sorted(set(cycle) - done)} of a later group")
        others.append(cycle)
        done |= set(own)
    width = max([1] + [len(r) for r in rows])
    n_other = max([0] + [len(o) for o in others])
    out = np.full((len(groups), 3 + 2 * width + n_other), -1, dtype=np.int64)
    for g, (r, c, o) in enumerate(zip(rows, cols, others)):
        out[g, :3] = len(r), len(o), width
        out[g, 3:3 + len(r)] = r
        out[g, 3 + width:3 + width + len(c)] = c
        out[g, 3 + 2 * width:3 + 2 * width + len(o)] = o
    return out


class CompiledKernel:
    """The compiled per-state arithmetic of one :class:`LoopKernel` (see the module docstring).

    Build it with :meth:`build`, which returns None for a robot it does not serve. Its arrays
    are those of :mod:`hybrid_pin.kernels.compiled_math` and :mod:`compiled_calls`.
    """

    def __init__(self, kern: Any, ji: np.ndarray, jf: np.ndarray) -> None:
        robot, model = kern.robot, kern.model
        self.kern = kern
        loops = robot.loops
        m, nc = len(loops), robot.n_constraints
        li, lf = np.zeros((m, 14), dtype=np.int64), np.zeros((m, 60))
        for k, lp in enumerate(loops):
            frames = [model.frames[fid] for fid in (lp.pred_frame, lp.succ_frame)]
            prow = np.zeros((6, 6))
            prow[:lp.rank, :lp.rows.shape[1]] = lp.rows
            li[k, :4] = frames[0].parentJoint, frames[1].parentJoint, lp.rank, lp.row_slice.start
            li[k, 12:] = lp.kind == "6d", lp.full_check
            lf[k] = np.concatenate([np.concatenate([fr.placement.rotation.ravel(),
                                                    fr.placement.translation]) for fr in frames]
                                   + [prow.ravel()])
        self.quick_ok = bool(kern.monitor and kern.all_structural)
        if kern.monitor:
            zcol = np.asarray(robot.z_idx)[kern.blk_cols]
            for k in range(m):
                r, c = kern.blk_rows[k], zcol[k]
                li[k, 4:12] = r[0], c[0], r[0], c[1], r[1], c[0], r[1], c[1]
        ix = np.concatenate([robot.z_idx, robot.u_idx]).astype(np.int64)
        # sg: calibrated det signs, signs of the last check; all eight arrays views of the two
        # flat buffers ib, fb the compiled step takes (compiled_calls.pack_model)
        self.ib, self.fb, self.ji, self.jf, self.li, self.lf, self.ix, self.sg, self.kw, \
            self.bl = cc.pack_model(ji, jf, li, lf, ix,
                                    np.vstack([np.full(m, np.nan), np.zeros(m)]),
                                    np.zeros((model.njoints, 27)), block_layout(robot))
        self.gamma = np.zeros(nc)
        self._sign_src: list[float] | None = None
        self._empty = np.zeros(0)
        self.par = np.zeros(6)  # the quick Newton's parameters, and max |f| it returns
        self._par_key: tuple = ()  # (the parameters last written into par)
        #: the configuration array whose kinematics ``kw`` holds (the last rows/quick/step)
        self.last_s: np.ndarray | None = None

    @classmethod
    def build(cls, kern: Any) -> CompiledKernel | None:
        """The compiled kernel of ``kern`` (None for a robot without loops: nothing to close).

        Raises:
            HybridPinError: a joint the engine does not read (not a 1-DoF revolute or
                prismatic joint: the model refuses those first), or joint placements that
                differ from Pinocchio's (:meth:`self_check`: a bug, never served).
        """
        robot = kern.robot
        if not robot.loops:
            return None
        tree = tree_arrays(kern.model)
        if tree is None:
            raise HybridPinError(f"robot {robot.name!r}: a joint of its tree is not a 1-DoF "
                                 "revolute or prismatic joint; the closure engine reads no other")
        ck = cls(kern, *tree)
        start = announce_compile(cc.step)  # (once per process, when numba will compile)
        if not ck.self_check():
            raise HybridPinError(f"robot {robot.name!r}: the closure engine's joint placements "
                                 "differ from Pinocchio's (a bug: please report it)")
        ck.compile_calls()
        compiled_notice(start)
        return ck

    # ------------------------------------------------------------------ the calls
    def rows(self, s: np.ndarray, f: np.ndarray, jac: np.ndarray) -> None:
        """f and J at s into f and jac (the kinematics of s kept for :meth:`lift`)."""
        cc.rows(self.ji, self.jf, self.li, self.lf, s, self.kw, f, jac)
        self.last_s = s

    def sync_signs(self) -> None:
        """Take the stacked kernel's calibrated det signs (when they changed). Where the det
        signs do not decide the branch (no 2x2 monitor, a loop whose own z are not its two
        pivots: not ``quick_ok``) or are not calibrated yet, NaN: the compiled Newton then
        returns every state it closes as UNDECIDED, for the geometric check."""
        kern = self.kern
        if kern.det_sign is not self._sign_src:
            self.sg[0] = kern.det_sign if kern.det_sign is not None and self.quick_ok else np.nan
            self._sign_src = kern.det_sign

    def quick(self, s: np.ndarray, tol: float, singular_tol: float, polish_tol: float,
              max_residual: float, iters: int, u: np.ndarray | None = None) -> tuple[int, float]:
        """The quick Newton in place on s (u set there, or set from ``u`` first): (status,
        σ_min); f and J of the kernel hold those of s when the status is CLOSED (see
        compiled_math.quick_newton)."""
        self.sync_signs()
        kern, par = self.kern, self.par
        key = (tol, polish_tol, singular_tol, max_residual, iters)
        if key != self._par_key:  # (par's first five entries, as floats)
            par[:5] = key
            self._par_key = key
        status, sigma = cc.quick(self.ib, self.fb, s, self._empty if u is None else u, par,
                                 kern.f, kern.J)
        self.last_s = s if status == cc.CLOSED else None
        return int(status), float(sigma)

    @property
    def max_residual(self) -> float:
        """max |f| at the state the last CLOSED :meth:`quick` returned."""
        return float(self.par[5])

    def at_state_checked(self, s: np.ndarray, ds: np.ndarray, rmap: np.ndarray,
                         hmap: np.ndarray, lw: np.ndarray, out: np.ndarray) -> bool:
        """:meth:`at_state` with ṡ and its checks' figures into ``out``
        (compiled_calls.at_state_checked); False, nothing evaluated, for a non-finite input."""
        kern = self.kern
        if not cc.at_state_checked(self.ib, self.fb, kern.monitor, s, ds, kern.f, kern.J,
                                   rmap, hmap, lw, out):
            return False
        self.last_s = s
        return True

    def at_state(self, s: np.ndarray, ds: np.ndarray | None, rmap: np.ndarray,
                 hmap: np.ndarray, lw: np.ndarray) -> tuple[float, bool]:
        """f, J (the kernel's), σ_min, R, H at a state given by the caller and, with ṡ, J ṡ,
        γ and Ṙu̇ into rows 4, 3, 1 of lw (compiled_calls.at_state): (σ_min, J_z regular)."""
        kern = self.kern
        sigma, regular = cc.at_state(self.ji, self.jf, self.li, self.lf, self.bl, self.ix,
                                     kern.monitor, self.sg, self.kw, s,
                                     self._empty if ds is None else ds, kern.f, kern.J, rmap,
                                     hmap, lw)
        self.last_s = s
        return float(sigma), bool(regular)

    def velocity_maps(self, jac: np.ndarray) -> tuple[np.ndarray, np.ndarray] | None:
        """(R, H) as :meth:`LoopKernel.velocity_maps` (new arrays) from J, by the one block
        solve (compiled_calls.maps); None if a diagonal block of J_z is singular."""
        nv, nc = jac.shape[1], jac.shape[0]
        rmap, hmap = np.empty((nv, nv - nc)), np.empty((nv, nc))
        if not cc.maps(self.bl, self.ix, jac, rmap, hmap):
            return None
        return rmap, hmap

    def lift(self, rmap: np.ndarray, du: np.ndarray, ddu: np.ndarray | None,
             lw: np.ndarray) -> None:
        """Rows of lw: ṡ = R u̇, Ṙu̇ = [0; -J_z⁻¹ γ], s̈ = R ü + Ṙu̇ (with ddu), γ, at the state
        of the last :meth:`rows`, :meth:`quick` or step (its J in the kernel)."""
        cc.lift(self.ji, self.li, self.lf, self.bl, self.ix, self.kw, self.kern.J, rmap, du,
                self._empty if ddu is None else ddu, lw)

    def full_gap(self, loops=None) -> tuple[str, float]:
        """(loop, max |gap|) of the worst loop with ``full_check`` (among ``loops``, default
        all) at the state of the last :meth:`rows`, :meth:`quick`, :meth:`at_state` or step,
        all components of its full closure gap (R_Cᵀ (p_succ - p_pred) and, 6d,
        log(R_Cᵀ R_succ): zero exactly when the loop is closed, whatever its rows); ("", 0.0)
        without one; a NaN gap counts as infinite."""
        li, lf, names = self.li, self.lf, self.kern.loops
        if loops is not None:  # (a subset: the rows of li and lf of those loops)
            idx = [k for k, lp in enumerate(names) if lp in loops]
            li, lf, names = li[idx], lf[idx], [names[k] for k in idx]
        k, gap = cm.full_gap(li, lf, self.kw)
        return (names[k].name, float(gap)) if k >= 0 else ("", 0.0)

    def drift(self, ds: np.ndarray) -> np.ndarray:
        """γ = J̇ ṡ at the state of the last :meth:`rows`, :meth:`quick` or step."""
        cm.closure_drift(self.ji, self.li, self.lf, ds, self.kw, self.gamma)
        return self.gamma

    def compile_calls(self) -> None:
        """Compile every entry point now, on throw-away arrays of the real types (numba compiles
        on first call): the first controller tick or simulator stage then does not wait for it
        (seconds once per machine, then read from numba's cache)."""
        kern = self.kern
        nq, nc, n = kern.nv, kern.nc, len(kern.u_idx)
        kw, sg = self.kw.copy(), self.sg.copy()
        jac, f, s = kern.J.copy(), np.zeros(nc), np.zeros(nq)
        u, lw = np.zeros(n), np.zeros((5, nq))
        rmap, hmap = np.zeros((nq, n)), np.zeros((nq, nc))
        args = (self.ji, self.jf, self.li, self.lf)
        fb = self.fb.copy()  # (the packed model arrays, their sg and kw not touched)
        cc.step(self.ib, fb, cc.stepper_arrays(nq, n, nc)[0], jac, f, s.copy(), u, u, s, u, u, lw,
                np.zeros((2, n)))
        cc.quick(self.ib, fb, s, u, np.zeros(6), f, jac)
        cc.maps(self.bl, self.ix, jac, rmap, hmap)
        cc.at_state(*args, self.bl, self.ix, kern.monitor, sg, kw, s, s, f, jac, rmap, hmap, lw)
        cc.at_state_checked(self.ib, fb, kern.monitor, s, s, f, jac, rmap, hmap, lw, np.zeros(5))
        cc.lift(self.ji, self.li, self.lf, self.bl, self.ix, kw, jac, rmap, u, u, lw)
        cm.full_gap(self.li, self.lf, kw)
        # the projections of Eq. (17) and the Cholesky solve (the terms, a forward dynamics,
        # a stage and the end of an inverse dynamics call them)
        m_full, mbar, cg, x = np.eye(nq), np.empty((n, n)), np.empty((2, n)), np.empty(n)
        wide, state = np.zeros((nq, n + 2)), np.empty((3, nq))
        ct.project(m_full, rmap, s, s, m_full.copy(), mbar, cg)
        ct.cholesky_solve(np.eye(n), u, x)
        ct.solve_projected(m_full, rmap, s, u, m_full.copy(), x)
        ct.project_force(rmap, s, x)
        ct.project_state(wide, s, lw, s, x, state)
        ct.project_loaded_state(wide, s, np.zeros((1, nq)), np.zeros(1), lw, s, x, state)

    # ------------------------------------------------------------------ self-check
    def self_check(self, samples: int = 3) -> bool:
        """The engine's world placements of every joint against Pinocchio's
        ``forwardKinematics`` at random configurations (what :func:`tree_arrays` read of the
        model: joint types, axes, placements); True if they agree to SELF_CHECK_TOL. The
        closure rows, Jacobians, drift and full gap built on them are checked against
        Pinocchio in the tests (``tests/_closure_oracle.py``)."""
        model = self.kern.model
        rng = np.random.default_rng(12345)
        data = model.createData()
        for _ in range(samples):
            s = rng.uniform(-1.0, 1.0, model.nq)
            cm.forward_kinematics(self.ji, self.jf, s, self.kw)
            pin.forwardKinematics(model, data, s)
            for j in range(1, model.njoints):
                if not (_close(self.kw[j, :9].reshape(3, 3), data.oMi[j].rotation)
                        and _close(self.kw[j, 9:12], data.oMi[j].translation)):
                    return False
        self.last_s = None
        return True


def _close(a: np.ndarray, b: np.ndarray) -> bool:
    scale = max(1.0, float(np.abs(b).max()) if np.size(b) else 1.0)
    return bool(np.all(np.isfinite(a)) and float(np.abs(np.asarray(a) - b).max()) <= SELF_CHECK_TOL * scale)
