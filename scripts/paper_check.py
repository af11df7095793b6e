"""The forging robot's printed model (robots/forging/paper_equations.py) against Pinocchio and
the symbolic model; helper module of scripts/compare_symbolic.py, loaded by path.

``Stat`` keeps the running maximum of one compared quantity; ``PaperCheck`` compares every
printed entry of the paper (the constraint rows (26)-(33), J_z, R, angular velocities, the
potential energy) at the same states, listing the entries that disagree with both models.
"""

from __future__ import annotations

import importlib.util
from pathlib import Path
from types import ModuleType

import numpy as np
import pinocchio as pin

import hybrid_pin as hp
from hybrid_pin.kernels.at_state import state_velocity_maps
from hybrid_pin.symbolic import SymbolicModel

ROOT = Path(__file__).resolve().parent.parent
#: off-closure perturbation of s for the residual comparison [rad, m]
PERTURBATION = 0.05
PAPER_FILE = ROOT / "robots" / "forging" / "paper_equations.py"

#: the printed model vs both: its entries are exact closed forms on the closure
TOL_PAPER = 1e-9

#: how each row of the printed f (26)-(33) reads in our terms: (loop, frame link, component
#: of the frame, sign of p_succ - p_pred); from the docstring of constraint_residuals and
#: checked off the closure by the 'paper' section below
PAPER_ROWS = [("theta1", "l1", 0, 1.0), ("theta1", "l1", 2, 1.0),
              ("theta2", "l2", 0, -1.0), ("theta2", "l2", 2, -1.0),
              ("theta3", "l1", 0, 1.0), ("theta3", "l1", 2, 1.0),
              ("theta4", "l2", 0, 1.0), ("theta4", "l2", 2, -1.0)]
JZ_KEY = "J_z[7,q32], J_z[7,q41], J_z[8,q32], J_z[8,q41] (L3-b3 parts)"


class Stat:
    """Running maximum of the absolute and scaled difference of one quantity."""

    def __init__(self, tol: float) -> None:
        self.tol, self.abs, self.rel, self.err, self.n = tol, 0.0, 0.0, 0.0, 0

    def add(self, a, b) -> float:
        a, b = np.atleast_1d(np.asarray(a, float)), np.atleast_1d(np.asarray(b, float))
        d = float(np.abs(a - b).max()) if a.size else 0.0
        ref = float(np.abs(b).max()) if b.size else 0.0
        self.abs = max(self.abs, d)
        self.rel = max(self.rel, d / ref if ref > 0 else (0.0 if d == 0 else np.inf))
        err = d / max(1.0, ref)
        self.err = max(self.err, err)
        self.n += 1
        return err

    @property
    def ok(self) -> bool:
        """Whether every sample is within the tolerance."""
        return self.err <= self.tol

    def row(self, name: str) -> dict:
        """A table row."""
        return {"quantity": name, "max_abs": self.abs, "max_rel": self.rel,
                "max_err": self.err, "tolerance": self.tol, "samples": self.n,
                "pass": bool(self.ok)}


def load_paper() -> ModuleType:
    """robots/forging/paper_equations.py, imported by path."""
    spec = importlib.util.spec_from_file_location("forging_paper_equations", PAPER_FILE)
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


class PaperCheck:
    """Printed entries of the paper against Pinocchio and the symbolic model."""

    def __init__(self, paper: ModuleType, robot: hp.HybridRobot, sm: SymbolicModel) -> None:
        self.paper, self.robot, self.sm = paper, robot, sm
        names = list(robot.model.names[1:])
        self.perm = np.array([names.index(n) for n in paper.S_NAMES])
        self.stats: dict[str, tuple[Stat, Stat, str | None]] = {}
        self.body_jid = {b: robot.model.getJointId(robot.spec.link(b).joint.name)
                         for b in paper.BODIES}
        self.link_pos = {n: k for k, n in enumerate(sm.link_names)}
        self.loop_pos = {n: k for k, n in enumerate(sm.loop_names)}

    def _add(self, entry: str, printed, ref_pin, ref_sym, excluded: str | None = None) -> None:
        st = self.stats.setdefault(entry, (Stat(TOL_PAPER), Stat(TOL_PAPER), excluded))
        st[0].add(printed, ref_pin)
        st[1].add(printed, ref_sym)

    def _paper_frame_rows(self, s):
        """(f, J) in the paper's row convention from Pinocchio and from the symbolic model."""
        model, data, robot, sm = self.robot.model, self.robot.data, self.robot, self.sm
        pin.computeJointJacobians(model, data, s)
        pin.updateFramePlacements(model, data)
        rot_s, _ = sm.compute_placements(s)
        p_pred, p_succ, rot_c = sm.compute_closure_points(s)
        jac_sym = sm.compute_jacobian(s)
        f_pin, f_sym = np.zeros(8), np.zeros(8)
        j_pin, j_sym = np.zeros((8, robot.nq)), np.zeros((8, robot.nq))
        lwa = pin.ReferenceFrame.LOCAL_WORLD_ALIGNED
        for k, (loop, frame, comp, sign) in enumerate(PAPER_ROWS):
            lp = robot.loop(loop)
            o_p, o_s = data.oMf[lp.pred_frame], data.oMf[lp.succ_frame]
            rf = data.oMf[model.getFrameId(frame)].rotation
            f_pin[k] = sign * (rf.T @ (o_s.translation - o_p.translation))[comp]
            jd = (pin.getFrameJacobian(model, data, lp.succ_frame, lwa)
                  - pin.getFrameJacobian(model, data, lp.pred_frame, lwa))[:3]
            j_pin[k] = sign * (rf.T @ jd)[comp]
            li = self.loop_pos[loop]
            rfs = rot_s[self.link_pos[frame]]
            f_sym[k] = sign * (rfs.T @ (p_succ[li] - p_pred[li]))[comp]
            rows = sm.rows[loop]
            t_row = sign * (rfs.T @ rot_c[li] @ rows.T)[comp]
            j_sym[k] = t_row @ jac_sym[robot.loop(loop).row_slice]
        return f_pin, f_sym, j_pin, j_sym

    def add_state(self, s, ds, rng) -> None:
        """All printed entries at one assembled state (s, ṡ)."""
        p, robot, sm, model, data = self.paper, self.robot, self.sm, self.robot.model, \
            self.robot.data
        sp_, dsp = s[self.perm], ds[self.perm]
        # (26)-(33) on the closure, and off it in the paper's own frames
        zeros = np.zeros(8)
        f_dec = p.constraint_residuals(sp_)
        f_pr = p.constraint_residuals_as_printed(sp_)
        for k in range(8):
            self._add(f"f{k + 1} (26)-(33) decoded, on the closure", f_dec[k], zeros[k],
                      zeros[k])
            self._add(f"f{k + 1} as printed, on the closure", f_pr[k], zeros[k], zeros[k],
                      {6: "(32) as printed", 7: "(33) as printed"}.get(k))
        s_off = s + PERTURBATION * rng.normal(size=s.size)
        f_pin, f_sym, _, _ = self._paper_frame_rows(s_off)
        f_off = p.constraint_residuals(s_off[self.perm])
        for k in range(8):
            self._add(f"f{k + 1} (26)-(33) decoded, off the closure", f_off[k], f_pin[k],
                      f_sym[k])
        # (37)
        ee_p, ee_s = robot.frame_position(s), sm.compute_end_effector(s)
        for c, ax in enumerate("xyz"):
            self._add(f"E (37) {ax}", p.end_effector(sp_)[c], ee_p[c], ee_s[c])
        # Appendix A: centres of mass, angular velocities, potential energy
        pin.forwardKinematics(model, data, s, ds)
        rc = p.centres_of_mass(sp_)
        w_dec = p.angular_velocities(sp_, dsp)
        w_pr = p.angular_velocities(sp_, dsp, as_printed=True)
        com_s = sm.compute_centres_of_mass(s)
        om_s = sm.compute_angular_velocities(s, ds)
        for j, body in enumerate(p.BODIES):
            jid = self.body_jid[body]
            com_p = data.oMi[jid].act(model.inertias[jid].lever)
            om_p = data.oMi[jid].rotation @ data.v[jid].angular
            li = self.link_pos[body]
            for c, ax in enumerate("xyz"):
                self._add(f"rc{j + 1} ({body}) {ax}", rc[j, c], com_p[c], com_s[li, c])
                self._add(f"w{j + 1} ({body}) {ax}, decoded", w_dec[j, c], om_p[c],
                          om_s[li, c])
                self._add(f"w{j + 1} ({body}) {ax}, as printed", w_pr[j, c], om_p[c],
                          om_s[li, c], "omega_9 z component" if (j, c) == (8, 2) else None)
        self._add("Pi (App. A)", p.potential_energy(sp_, g=-robot.spec.gravity[2]),
                  pin.computePotentialEnergy(model, data, s), sm.compute_potential_energy(s))
        # J_u, J_z as printed (rows: the paper's convention σ · ∂f/∂(u, z))
        _, _, j_pin, j_sym = self._paper_frame_rows(s)
        sigma = p.SIGMA[:, None]
        u_cols = np.array([list(robot.model.names[1:]).index(n) for n in p.U_NAMES])
        z_cols = np.array([list(robot.model.names[1:]).index(n) for n in p.Z_NAMES])
        ju_pr, jz_pr = p.J_u(sp_), p.J_z(sp_, as_printed=True)
        for i in range(8):
            for c, n in enumerate(p.U_NAMES):
                self._add(f"J_u[{i + 1},{n}]", ju_pr[i, c], (sigma * j_pin)[i, u_cols[c]],
                          (sigma * j_sym)[i, u_cols[c]])
            for c, n in enumerate(p.Z_NAMES):
                bad = i in (6, 7) and n in ("q32", "q41")
                self._add(f"J_z[{i + 1},{n}]", jz_pr[i, c], (sigma * j_pin)[i, z_cols[c]],
                          (sigma * j_sym)[i, z_cols[c]], JZ_KEY if bad else None)
        # R = [E; -J_z⁻¹ J_u] from the printed and the corrected Jacobians
        r_pin = state_velocity_maps(robot, s)[0][self.perm]
        r_sym = sm.compute_R(s)[self.perm]
        r_pr, r_fix = p.R_matrix(sp_, as_printed=True), p.R_matrix(sp_, as_printed=False)
        for i, n in enumerate(p.S_NAMES):
            self._add(f"R[{n},:] from the printed J_z", r_pr[i], r_pin[i], r_sym[i], JZ_KEY)
            self._add(f"R[{n},:] from J_z(as_printed=False)", r_fix[i], r_pin[i], r_sym[i])

    def report(self) -> tuple[list[dict], bool]:
        """Rows of the disagreeing entries, and whether every disagreement is excluded."""
        rows, ok = [], True
        for entry, (st_pin, st_sym, key) in self.stats.items():
            if st_pin.ok or st_sym.ok:
                continue
            listed = key is not None and key in self.paper.EXCLUDED
            ok &= listed
            rows.append({"entry": entry, "vs_pinocchio_max_abs": st_pin.abs,
                         "vs_symbolic_max_abs": st_sym.abs, "tolerance": TOL_PAPER,
                         "excluded_as": key if listed else None, "pass": bool(listed)})
        return rows, ok

    def n_entries(self) -> int:
        """Number of printed entries compared."""
        return len(self.stats)
