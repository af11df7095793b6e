"""Tests of hybrid_pin.kernels.compiled_batch: the compiled engine over N states.

Oracles, none of which runs compiled code: Pinocchio's frame placements (the closure residual
of :func:`hybrid_pin.closures.compute_residual`), frame Jacobians (``compute_jacobian``) and
classical accelerations (``classical_drift`` below, ``getFrameClassicalAcceleration``), which
fix ṡ and s̈ uniquely (J ṡ = 0, J s̈ + γ = 0 with their u rows given, J_z regular); numpy's
dense solve for the block substitution, and numpy's products and solve for the projections.

Tolerances: the same kinematics as products in another order, 1e-12 relative to the size of the
quantity (KIN_TOL); the states are closed to ASSEMBLY_TOL (1e-12), so J ṡ and J s̈ + γ are
round-off there too."""

from __future__ import annotations

import _closure_oracle as closure_oracle
import numpy as np
import pinocchio as pin
import pytest
from _arms import forging, random_u, rel, robot_by_name

from hybrid_pin import build_robot, examples, spec_from_dict
from hybrid_pin.assembly import ASSEMBLY_TOL, compute_assembly_modes
from hybrid_pin.assembly.trajectory import walk_trajectory, walks
from hybrid_pin.kernels import compiled_batch as cb
from hybrid_pin.kernels import stacked_kernel
from hybrid_pin.kernels.compiled import compiled_available

pytestmark = pytest.mark.skipif(not compiled_available(), reason="numba is not installed")

#: the same kinematics evaluated by two codes in double precision (relative to max(1, |x|))
KIN_TOL = 1e-12

#: robots the compiled walk serves (point loops, block-triangular J_z, structural monitor)
WALKED = ["forging", "A", "B", "C", "D", "A_cylinder", "mixed"]


def classical_drift(robot, s: np.ndarray, ds: np.ndarray) -> np.ndarray:
    """γ = P R_Cᵀ (a_succ - a_pred) from Pinocchio's classical accelerations with s̈ = 0."""
    model = robot.model
    data = model.createData()
    pin.forwardKinematics(model, data, s, ds, np.zeros(model.nv))
    pin.updateFramePlacements(model, data)
    lwa = pin.ReferenceFrame.LOCAL_WORLD_ALIGNED
    out = np.zeros(robot.n_constraints)
    for lp in robot.loops:
        acc = [pin.getFrameClassicalAcceleration(model, data, fid, lwa).linear
               for fid in (lp.pred_frame, lp.succ_frame)]
        out[lp.row_slice] = lp.rows @ data.oMf[lp.pred_frame].rotation.T @ (acc[1] - acc[0])
    return out


def motion(name: str, n: int, seed: int = 3):
    """A smooth motion about a random assembled pose: (U, dU, ddU), (n, n_u) each."""
    robot = robot_by_name(name)
    rng = np.random.default_rng(seed)
    u0 = random_u(name, rng)
    t = np.linspace(0.0, 1.0, n)[:, None]
    w = rng.uniform(0.5, 2.0, u0.size)
    amp = np.where(robot.model.upperPositionLimit[robot.u_idx] < 1.0, 0.01, 0.3)
    return robot, u0 + amp * np.sin(w * t), amp * w * np.cos(w * t), -amp * w * w * np.sin(w * t)


def assert_lifted(robot, s, ds, dds, du, ddu, R=None) -> None:
    """s closed in the description's modes; ṡ, s̈ (and R) fixed by Pinocchio's J and γ."""
    assert np.abs(closure_oracle.residual(robot, s)).max() < ASSEMBLY_TOL
    jac = closure_oracle.jacobian(robot, s)
    np.testing.assert_array_equal(ds[robot.u_idx], du)
    assert rel(jac @ ds, np.zeros(robot.n_constraints)) < KIN_TOL * max(1.0, np.abs(ds).max())
    gamma = classical_drift(robot, s, ds)
    assert np.abs(dds[robot.u_idx] - ddu).max() <= KIN_TOL * max(1.0, np.abs(ddu).max())
    assert np.abs(jac @ dds + gamma).max() <= KIN_TOL * max(1.0, np.abs(dds).max(),
                                                            np.abs(gamma).max())
    if R is not None:
        np.testing.assert_array_equal(R[robot.u_idx], np.eye(robot.n_u))
        assert np.abs(jac @ R).max() <= KIN_TOL * max(1.0, np.abs(R).max())


@pytest.mark.parametrize("name", WALKED)
def test_walk_states_and_lift_match_pinocchio(name):
    """Every sample of the walk: closed, in the description's modes, ṡ and s̈ and R fixed by
    Pinocchio's frame Jacobians and classical accelerations (J ṡ = 0, J s̈ + γ = 0, J R = 0)."""
    robot, U, dU, ddU = motion(name, 60)
    assert walks(robot)
    maps = {}
    S, dS, ddS = walk_trajectory(robot, U, dU, ddU,
                                 chunk=lambda sl, *arrays: maps.update(R=arrays[3].copy()))
    wanted = {lp.name: lp.assembly_mode for lp in robot.loops}
    for k in range(0, len(U), 7):
        assert_lifted(robot, S[k], dS[k], ddS[k], dU[k], ddU[k], maps["R"][k])
        assert compute_assembly_modes(robot, S[k]) == wanted


@pytest.mark.parametrize("m", [1, 4])
def test_walk_on_chain_arms_matches_pinocchio(m):
    """Chain arms (m cylinder loops in series, each with a diagonal block of its own)."""
    robot = build_robot(spec_from_dict(examples.chain_arm(m)))
    n = robot.n_u
    t = np.linspace(0.0, 1.0, 50)[:, None]
    strokes = np.array([name.startswith("qr") for name in robot.u_names])
    amp = np.where(strokes, 0.02, 0.4)
    U = np.where(strokes, 0.05, 0.1) + amp * np.sin(t + np.arange(n))
    dU, ddU = amp * np.cos(t + np.arange(n)), -amp * np.sin(t + np.arange(n))
    S, dS, ddS = walk_trajectory(robot, U, dU, ddU)
    for k in (0, 17, 49):
        assert_lifted(robot, S[k], dS[k], ddS[k], dU[k], ddU[k])


def test_walk_restarts_after_a_sample_it_does_not_close(monkeypatch):
    """A jump between two held poses: the walk stops at the sample its Newton does not close,
    the robust solver decides it (once: a spy counts its calls, sample 0 and the jump), and the
    walk goes on from there (every sample still lifted correctly, those after the jump too)."""
    from hybrid_pin.assembly import robust as robust_module  # (robust_step's solver)

    calls = []
    robust = robust_module.solve_assembly
    monkeypatch.setattr(robust_module, "solve_assembly",
                        lambda *a, **kw: calls.append(a[1].copy()) or robust(*a, **kw))
    robot = forging()
    ua, ub = np.array([0.3, 0.05, 0.05, 0.4]), np.array([0.3, 0.3, 0.28, 0.4])  # strokes [m]
    U = np.vstack([np.tile(ua, (10, 1)), np.tile(ub, (10, 1))])
    zero = np.zeros_like(U)
    S, dS, ddS = walk_trajectory(robot, U, zero, zero)
    assert len(calls) == 2 and (calls[0] == ua).all() and (calls[1] == ub).all()
    for k in (0, 9, 10, 11, 19):
        assert_lifted(robot, S[k], dS[k], ddS[k], zero[k], zero[k])
    np.testing.assert_allclose(S[10], robot.assemble(ub), rtol=0, atol=1e-9)


@pytest.mark.parametrize("name", ["forging", "chain", "bipod", "forging6d", "bennett"])
def test_block_solve_equals_a_dense_solve(name):
    """J_z⁻¹ rhs by the one block solve against numpy's dense solve of the oracle's J_z, at an
    assembled state: the forging robot (its loops theta3 and theta4 read the z of earlier
    loops: off-diagonal blocks), a chain arm (block diagonal), the coupled bipod (one block),
    the forging robot with 6d welds (3x3 blocks) and the Bennett arm; a singular diagonal block
    is refused."""
    from hybrid_pin.kernels import compiled_math as cm

    if name.startswith("forging"):
        robot = forging("6d" if name.endswith("6d") else "point")
        s = robot.assemble(np.array([0.4, 0.15, 0.2, -0.3]))
    elif name == "chain":
        robot = build_robot(spec_from_dict(examples.chain_arm(3)))
        s = robot.assemble(np.r_[0.2, np.full(robot.n_u - 1, 0.05)])
    else:
        arm = examples.coupled_arm() if name == "bipod" else examples.bennett_arm()
        robot = build_robot(spec_from_dict(arm))
        lo, hi = (robot.model.lowerPositionLimit[robot.u_idx],
                  robot.model.upperPositionLimit[robot.u_idx])
        s = robot.assemble(np.array([0.7, 1.5]) if name == "bennett" else 0.5 * (lo + hi))
    ck = stacked_kernel(robot).compiled
    jac = closure_oracle.jacobian(robot, s)
    rhs = np.random.default_rng(1).normal(size=(robot.n_constraints, 3))
    out = np.full((robot.nq, 3), np.nan)
    assert cm.block_solve(ck.bl, jac, rhs, out)
    ref = np.linalg.solve(jac[:, robot.z_idx], rhs)
    assert rel(out[robot.z_idx], ref) < KIN_TOL
    if name == "bipod":
        assert ck.bl.shape[0] == 1  # (coupled: one block)
    jac[:, robot.z_idx[0]] = 0.0  # a z column of zeros: a singular diagonal block
    assert not cm.block_solve(ck.bl, jac, rhs, out)


@pytest.mark.parametrize("name", ["forging", "A_cylinder", "D", "mixed"])
def test_at_states_match_pinocchio(name):
    """f, σ_min, J ṡ (closed states and not) and R and Ṙu̇ (closed states), against Pinocchio's
    residual, Jacobian (σ_min by SVD of each diagonal block) and classical accelerations."""
    robot = robot_by_name(name)
    ck = stacked_kernel(robot).compiled
    rng = np.random.default_rng(5)
    S = np.array([robot.assemble(random_u(name, rng)) for _ in range(4)])
    dS = np.array([robot.velocity(s, rng.normal(size=robot.n_u)) for s in S])
    S[3, robot.z_idx] += 1e-3  # not closed
    dS[2, robot.z_idx[0]] += 0.1  # not compatible
    n, m = len(S), robot.n_constraints
    err, sig, vres = np.empty(n), np.empty(n), np.empty((n, m))
    R, rdot = np.empty((n, robot.nq, robot.n_u)), np.empty((n, robot.nq))
    cb.at_states(ck.ji, ck.jf, ck.li, ck.lf, ck.bl, ck.ix, ck.kw, S, dS, err, sig, vres, R, rdot)
    col = {int(q): i for i, q in enumerate(robot.z_idx)}
    for k, s in enumerate(S):
        f, jac = closure_oracle.residual(robot, s), closure_oracle.jacobian(robot, s)
        assert abs(err[k] - np.abs(f).max()) <= KIN_TOL
        jz = jac[:, robot.z_idx]
        ref_sig = min(np.linalg.svd(jz[lp.row_slice][:, [col[q] for q in lp.own_z]],
                                    compute_uv=False)[-1] for lp in robot.loops)
        assert abs(sig[k] - ref_sig) <= KIN_TOL
        assert rel(vres[k], jac @ dS[k]) < KIN_TOL
        if k == 3:  # (R and Ṙu̇ hold at closed states: the caller refuses this one)
            continue
        assert rel(R[k][robot.z_idx], -np.linalg.solve(jz, jac[:, robot.u_idx])) < KIN_TOL
        gamma = classical_drift(robot, s, dS[k])
        assert rel(rdot[k][robot.z_idx], -np.linalg.solve(jz, gamma)) < KIN_TOL
        assert not rdot[k][robot.u_idx].any()


def test_projections_equal_numpy():
    """τ_u = Rᵀ τ row by row and ü from M̄ ü = τ_u - Rᵀ h against numpy; a non-finite τ and an
    indefinite M̄ are reported."""
    rng = np.random.default_rng(2)
    nq, n = 7, 3
    R, tau = rng.normal(size=(5, nq, n)), rng.normal(size=(5, nq))
    out = np.empty((5, n))
    assert cb.project_forces(R, tau, out) == -1
    assert rel(out, np.einsum("kia,ki->ka", R, tau)) < KIN_TOL
    tau[3, 2] = np.inf
    assert cb.project_forces(R, tau, out) == 3
    a = rng.normal(size=(nq, nq))
    mu = np.triu(a @ a.T + nq * np.eye(nq))  # pin.crba's upper triangle
    h, tau_u = rng.normal(size=nq), rng.normal(size=n)
    m_full, m_bar, cg, x = np.empty((nq, nq)), np.empty((n, n)), np.empty((2, n)), np.empty(n)
    assert cb.project_solve(mu, R[0], h, tau_u, m_full, m_bar, cg, x)
    m_ref = np.triu(mu) + np.triu(mu, 1).T
    assert rel(x, np.linalg.solve(R[0].T @ m_ref @ R[0], tau_u - R[0].T @ h)) < KIN_TOL
    assert not cb.project_solve(-mu, R[0], h, tau_u, m_full, m_bar, cg, x)
