"""Minimal-form dynamics from Pinocchio's tree calls and the closure oracle: the test oracle
of the package's per-state dynamics (in place of the package's own Pinocchio-kernel route).

At an assembled state s (the oracle checks f(s) itself), with R, H from
:func:`_closure_oracle.velocity_maps` (numpy's inverse of the oracle's J_z):

* ṡ = R u̇, s̈ = R ü + Ṙu̇ with Ṙu̇ = −H γ (Eq. 15);
* τ_u = Rᵀ (rnea(s, ṡ, s̈) − τ_ext) (Eq. 17 by virtual power), τ_ext from ``pin.rnea`` with
  per-joint external forces (each wrench moved to its joint frame by the frame placement);
* M̄ = Rᵀ M R (``pin.crba``), C̄u̇ = Rᵀ (nle(s, ṡ) − g + M Ṙu̇), Ḡ = Rᵀ g (``pin.computeGeneralizedGravity``);
* ü = M̄⁻¹ (τ_u − C̄u̇ − Ḡ) by numpy's solve.

A payload is a point mass on the end-effector body (``_arms.model_with_point_mass``).
No function of the package is called.
"""

from __future__ import annotations

from dataclasses import dataclass

import _closure_oracle as closure
import numpy as np
import pinocchio as pin
from _arms import model_with_point_mass

#: f(s) at an assembled state: the package closes loops to ~1e-14; 1e-10 [m, rad] leaves
#: room for the warm step's stopping test while catching any open state
ASSEMBLED_TOL = 1e-10


@dataclass(frozen=True)
class Terms:
    R: np.ndarray
    Rdot_du: np.ndarray
    M: np.ndarray
    M_bar: np.ndarray
    C_bar_du: np.ndarray
    G_bar: np.ndarray
    g: np.ndarray


def _model(robot, payload: float) -> pin.Model:
    return model_with_point_mass(robot, payload) if payload else robot.model


def external_torque(robot, s: np.ndarray, loads=()) -> np.ndarray:
    """τ_ext (nv,) of ``loads`` (ExternalLoad records) at s, by rnea with fext."""
    model = robot.model
    data = model.createData()
    pin.framesForwardKinematics(model, data, s)
    fext = pin.StdVec_Force()
    for _ in range(model.njoints):
        fext.append(pin.Force.Zero())
    for ld in loads:
        fid = model.getFrameId(ld.frame)
        frame = model.frames[fid]
        f, m = np.asarray(ld.force, float), np.asarray(ld.moment, float)
        if ld.reference == "world":  # world axes at the frame origin -> frame axes
            rot = data.oMf[fid].rotation
            f, m = rot.T @ f, rot.T @ m
        fext[frame.parentJoint] += frame.placement.act(pin.Force(f, m))
    zero = np.zeros(model.nv)
    return pin.rnea(model, data, s, zero, zero) - pin.rnea(model, data, s, zero, zero, fext)


def check_assembled(robot, s: np.ndarray, u: np.ndarray | None = None) -> None:
    worst = float(np.max(np.abs(closure.residual(robot, s)), initial=0.0))
    assert worst < ASSEMBLED_TOL, f"the state is open: |f| = {worst:.3e}"
    if u is not None:
        assert np.array_equal(s[list(robot.u_idx)], u), "s does not carry the given u"


def terms(robot, s: np.ndarray, ds: np.ndarray, payload: float = 0.0) -> Terms:
    """R, Ṙu̇, M, M̄, C̄u̇, Ḡ, g at the assembled state (s, ṡ)."""
    check_assembled(robot, s)
    model = _model(robot, payload)
    data = model.createData()
    r, h = closure.velocity_maps(robot, s)
    rdot_du = -h @ closure.drift(robot, s, ds)
    mass = pin.crba(model, data, s).copy()
    mass = np.triu(mass) + np.triu(mass, 1).T
    g = pin.computeGeneralizedGravity(model, data, s).copy()
    nle = pin.nonLinearEffects(model, data, s, ds).copy()
    return Terms(R=r, Rdot_du=rdot_du, M=mass, M_bar=r.T @ mass @ r,
                 C_bar_du=r.T @ (nle - g + mass @ rdot_du), G_bar=r.T @ g, g=g)


def inverse_dynamics(robot, s: np.ndarray, du: np.ndarray, ddu: np.ndarray, loads=(),
                     payload: float = 0.0):
    """(τ_u, ṡ, s̈) at the assembled s for (u̇, ü), under ``loads`` and ``payload`` [kg]."""
    check_assembled(robot, s)
    model = _model(robot, payload)
    r, h = closure.velocity_maps(robot, s)
    ds = r @ du
    dds = r @ ddu - h @ closure.drift(robot, s, ds)
    tau = pin.rnea(model, model.createData(), s, ds, dds).copy()
    if loads:
        tau -= external_torque(robot, s, loads)
    return r.T @ tau, ds, dds


def forward_dynamics(robot, s: np.ndarray, ds: np.ndarray, tau_u: np.ndarray, loads=(),
                     payload: float = 0.0) -> np.ndarray:
    """ü at the assembled (s, ṡ) under τ_u."""
    t = terms(robot, s, ds, payload)
    rhs = np.asarray(tau_u, float) - t.C_bar_du - t.G_bar
    if loads:
        rhs = rhs + t.R.T @ external_torque(robot, s, loads)
    return np.linalg.solve(t.M_bar, rhs)


def sigma_min(robot, s: np.ndarray) -> float:
    """Smallest singular value over the diagonal J_z blocks of the assembly groups (numpy's
    SVD of the oracle's J; ``inf`` without loops)."""
    if not robot.loops:
        return float("inf")
    jac = closure.jacobian(robot, s)
    worst = float("inf")
    for group, cols in robot.assembly_blocks:
        rows = np.concatenate([np.arange(robot.n_constraints)[lp.row_slice] for lp in group])
        block = jac[np.ix_(rows, np.asarray(cols, int))]
        worst = min(worst, float(np.linalg.svd(block, compute_uv=False)[-1]))
    return worst


def simulate_rk4(robot, u0: np.ndarray, du0: np.ndarray, tau_u: np.ndarray, dt: float,
                 n_steps: int, payload: float = 0.0) -> tuple[np.ndarray, np.ndarray]:
    """(U, dU), (n_steps + 1, n): classical RK4 in (u, u̇) under a constant τ_u on
    :func:`forward_dynamics`; z of each stage from ``robot.assemble`` (warm-started from the
    previous stage) and checked closed here."""
    s_warm = [robot.assemble(u0)]

    def rate(u, du):
        s = robot.assemble(u, guess=s_warm[0])
        check_assembled(robot, s, u)
        s_warm[0] = s
        return du, forward_dynamics(robot, s, closure.velocity(robot, s, du), tau_u,
                                    payload=payload)

    U, dU = [np.array(u0, float)], [np.array(du0, float)]
    u, du = U[0], dU[0]
    for _ in range(n_steps):
        k1 = rate(u, du)
        k2 = rate(u + 0.5 * dt * k1[0], du + 0.5 * dt * k1[1])
        k3 = rate(u + 0.5 * dt * k2[0], du + 0.5 * dt * k2[1])
        k4 = rate(u + dt * k3[0], du + dt * k3[1])
        u = u + dt / 6 * (k1[0] + 2 * k2[0] + 2 * k3[0] + k4[0])
        du = du + dt / 6 * (k1[1] + 2 * k2[1] + 2 * k3[1] + k4[1])
        U.append(u)
        dU.append(du)
    return np.array(U), np.array(dU)
