"""Beyond planar, block-triangular arms: a spatial loop closed by a 6d weld (a Bennett linkage)
and a coupled bipod whose loops share their dependent joints (J_z not block-triangular).

The Bennett arm is checked twice: its raw Pinocchio tree with all six weld rows (the closure
kernels on their own), and through the library (``build_robot``), which keeps the three angular
rows and checks the full gap of every accepted state: assembly = closed form, J_u/J_z vs
central differences, ṡ = R u̇ and s̈ vs the closed-form derivatives, forward dynamics and the
generalized constraint force vs ``constraintDynamics``, energy along a simulation, and states
that close the orientation only (refused, naming the loop).

Oracles: the Bennett linkage's closed-form input/output relation (and its derivatives, which
give ṡ and s̈ along the closed motion without any solver: J ṡ = 0 and J s̈ + γ = 0 then test
the Jacobian and the drift of the weld, angular rows included); for the bipod, states built
by hand from its geometry (each barrel points at its pin, each stroke is the pivot-pin
distance), central differences of the residual at those states, Pinocchio's
``constraintDynamics``, and the work-energy balance along a motion.
"""

from __future__ import annotations

import functools
import math
import tempfile
from pathlib import Path
from types import SimpleNamespace

import numpy as np
import pinocchio as pin
import pytest
from _arms import kkt_dynamics

import hybrid_pin
from hybrid_pin import SingularConfigurationError, examples
from hybrid_pin.closures import compute_loop_drift, compute_loop_rows, compute_residual
from hybrid_pin.reduction import ReducedDynamics

#: the closed-form Bennett state closes the weld to round-off (O(1) lengths and angles)
CLOSED_FORM_TOL = 1e-13
#: J ṡ = 0 and J s̈ + γ = 0 on the closed-form motion: round-off of O(1) terms (measured
#: ≤ 6e-16 and ≤ 5e-15, relative: ~200x)
IDENTITY_TOL = 1e-12
#: central differences of the residual, step FD_STEP: truncation h²|f'''| ~ 1e-10 on O(1)
#: terms and rounding eps/h ~ 1e-11 (measured ≤ 2.2e-11), relative to the largest entry
FD_STEP = 1e-5
FD_REL_TOL = 1e-9
#: s̈ of the reduction vs constraintDynamics (mu = 1e-12) and λ vs lambda_c, relative
#: (measured ≤ 4e-15 and ≤ 1e-15: ~250x)
DDS_REL_TOL = 1e-12
FORCE_REL_TOL = 1e-12
#: ∫ τ_u·u̇ dt by Simpson (h = 10 ms, smooth motion: error ~h⁴) vs Δ(K + P), relative to the
#: gross energy flow (measured 2.8e-10: ~100x)
ENERGY_REL_TOL = 3e-8


def _iq(model: pin.Model, name: str) -> int:
    return model.joints[model.getJointId(name)].idx_q


# ---------------------------------------------------------------------- Bennett linkage
def test_bennett_closed_form_is_a_bennett_relation() -> None:
    """The example obeys the Bennett condition and its output derivative is -sin θ2 / sin θ1."""
    g = examples.BENNETT
    assert math.sin(g["alpha"]) / g["a"] == pytest.approx(math.sin(g["beta"]) / g["b"], rel=1e-15)
    for t1 in (0.3, 1.0, 2.0, -0.7):
        t2, h = examples.bennett_output_angle(t1), 1e-6
        fd = (examples.bennett_output_angle(t1 + h) - examples.bennett_output_angle(t1 - h)) / 2 / h
        assert fd == pytest.approx(-math.sin(t2) / math.sin(t1), rel=1e-8)


@functools.cache
def bennett_tree():
    """The Bennett arm's Pinocchio tree (from the generated URDF) with the two weld frames,
    and a loop record as the closure kernels read it: all 6 rows of the weld, in C."""
    from hybrid_pin.description.xacro_gen import write_urdf

    spec = hybrid_pin.spec_from_dict(examples.bennett_arm())
    with tempfile.TemporaryDirectory() as tmp:
        path, _ = write_urdf(spec, Path(tmp) / "bennett.urdf")
        model = pin.buildModelFromXML(path.read_text(encoding="utf-8"))
    closure = spec.loops[0].closure
    body = model.frames[model.getFrameId("k2")]
    cut_body = model.frames[model.getFrameId("k2__cut")]
    mat = closure.in_predecessor.matrix()
    c_pred = body.placement * pin.SE3(mat[:3, :3], mat[:3, 3])
    f_pred = model.addFrame(pin.Frame("C@k2", body.parentJoint, c_pred, pin.FrameType.OP_FRAME))
    f_succ = model.addFrame(pin.Frame("C@k2__cut", cut_body.parentJoint, cut_body.placement,
                                      pin.FrameType.OP_FRAME))
    lp = SimpleNamespace(kind="6d", rows=np.eye(6), pred_frame=f_pred, succ_frame=f_succ)
    return model, lp


def bennett_motion(model: pin.Model, q1: float, t1: float, dq1: float, dt1: float):
    """(s, ṡ, s̈) on the closed Bennett motion with q̈1 = θ̈1 = 0, from the closed form."""
    t2 = examples.bennett_output_angle(t1)
    g1 = -math.sin(t2) / math.sin(t1)                       # dθ2/dθ1
    g2 = -(math.cos(t2) * g1 * math.sin(t1) - math.sin(t2) * math.cos(t1)) / math.sin(t1) ** 2
    s, ds, dds = (np.zeros(model.nq) for _ in range(3))
    for name, val, rate, acc in (("q1", q1, dq1, 0.0), ("q2", t1, dt1, 0.0),
                                 ("qk2", t1, dt1, 0.0), ("qk1", t2, g1 * dt1, g2 * dt1 ** 2),
                                 ("mb", t2, g1 * dt1, g2 * dt1 ** 2)):
        i = _iq(model, name)
        s[i], ds[i], dds[i] = val, rate, acc
    return s, ds, dds


BENNETT_STATES = [(0.4, 0.3, 0.7, 1.3), (-1.0, 1.0, -0.5, 2.0), (2.0, 2.0, 1.5, -0.8),
                  (0.0, -0.7, 0.3, 1.1)]


def test_bennett_weld_closes_on_the_closed_form() -> None:
    model, lp = bennett_tree()
    data = model.createData()
    for q1, t1, _, _ in BENNETT_STATES:
        s, _, _ = bennett_motion(model, q1, t1, 0.0, 0.0)
        pin.computeJointJacobians(model, data, s)
        pin.updateFramePlacements(model, data)
        f, _ = compute_loop_rows(model, data, lp)
        assert np.max(np.abs(f)) < CLOSED_FORM_TOL
        # the loop is spatial: the four joint axes are pairwise skew, no common normal plane
        axes = [data.oMi[model.getJointId(n)].rotation[:, 2] for n in ("q2", "qk1", "qk2", "mb")]
        assert np.linalg.matrix_rank(np.array(axes), tol=1e-3) == 3


def test_bennett_weld_jacobian_matches_finite_differences() -> None:
    """J of the 6d weld (all rows) against central differences of f at closed states."""
    model, lp = bennett_tree()
    data = model.createData()

    def residual(q: np.ndarray) -> np.ndarray:
        pin.computeJointJacobians(model, data, q)
        pin.updateFramePlacements(model, data)
        return compute_loop_rows(model, data, lp)[0]

    worst = 0.0
    for q1, t1, _, _ in BENNETT_STATES:
        s, _, _ = bennett_motion(model, q1, t1, 0.0, 0.0)
        pin.computeJointJacobians(model, data, s)
        pin.updateFramePlacements(model, data)
        _, jac = compute_loop_rows(model, data, lp)
        fd = np.column_stack([(residual(s + FD_STEP * e) - residual(s - FD_STEP * e))
                              / (2 * FD_STEP) for e in np.eye(model.nq)])
        worst = max(worst, float(np.max(np.abs(jac - fd)) / np.max(np.abs(fd))))
    print(f"Bennett weld J vs central differences: rel {worst:.1e}")
    assert worst < FD_REL_TOL


def test_bennett_weld_velocity_and_drift_on_the_closed_form_motion() -> None:
    """On the closed motion f(s(t)) = 0: J ṡ = 0 and J s̈ + γ = 0 with ṡ, s̈ from the closed
    form; the angular rows of γ are far from zero (a spatial loop), so their sign is tested."""
    model, lp = bennett_tree()
    data = model.createData()
    worst_v, worst_a = 0.0, 0.0
    for q1, t1, dq1, dt1 in BENNETT_STATES:
        s, ds, dds = bennett_motion(model, q1, t1, dq1, dt1)
        pin.computeJointJacobians(model, data, s)
        pin.updateFramePlacements(model, data)
        _, jac = compute_loop_rows(model, data, lp)
        pin.forwardKinematics(model, data, s, ds, np.zeros(model.nv))
        pin.updateFramePlacements(model, data)
        gamma = compute_loop_drift(model, data, lp)
        assert np.linalg.norm(gamma[3:]) > 0.1          # angular drift of the spatial loop
        worst_v = max(worst_v, float(np.max(np.abs(jac @ ds)) / np.max(np.abs(ds))))
        worst_a = max(worst_a, float(np.max(np.abs(jac @ dds + gamma)) / np.max(np.abs(gamma))))
    print(f"Bennett: |J ṡ| rel {worst_v:.1e}, |J s̈ + γ| rel {worst_a:.1e}")
    assert worst_v < IDENTITY_TOL
    assert worst_a < IDENTITY_TOL


# ------------------------------------------------- Bennett linkage through the library
#: assembly (Newton polished to round-off) vs the closed form [rad] (measured 1.3e-15: ~80x)
ASSEMBLY_CF_TOL = 1e-13
#: ṡ = R u̇ vs the closed-form ṡ relative to its largest entry, and s̈ (robot.acceleration,
#: inverse dynamics) vs the closed-form s̈ relative to the drift's scale max(|s̈|, |ṡ|²)
#: (measured 9.8e-16 and 5e-15: ~100x, ~200x)
MOTION_REL_TOL = 1e-13
ACC_REL_TOL = 1e-12
#: ü of the reduction vs s̈ of constraintDynamics (mu = 1e-12, redundant weld rows) and the
#: generalized constraint forces Jᵀ F vs J_cᵀ lambda_c, relative (measured 2.5e-15 and
#: 1.2e-15: ~100x)
BENNETT_DDS_REL_TOL = 3e-13
BENNETT_FORCE_REL_TOL = 1e-13
#: K + P - W of a 0.4 s RK4 simulation (dt = 2 ms: error ~dt⁴, θ1 in [1.5, 1.86], clear of
#: the folded poses) relative to the gross energy flow ptp(K + P) + max|W| (measured 4.5e-11)
BENNETT_ENERGY_REL_TOL = 5e-9
#: the other branch of the orientation equations at θ1 = 1: a position gap of 0.48 m
OPEN_GAP_MIN = 0.1

#: (q1, θ1, q̇1, θ̇1) in each half of the Bennett's circuit: θ1 in (0, π) is assembly mode +1
#: (the label is flat at the folded poses θ1 = 0, π), θ1 in (-π, 0) mode -1
BENNETT_PLUS = [(0.4, 0.3, 0.7, 1.3), (-1.0, 1.0, -0.5, 2.0), (2.0, 2.0, 1.5, -0.8),
                (0.1, 2.7, 0.2, 0.6)]
BENNETT_MINUS = [(0.0, -0.7, 0.3, 1.1), (1.2, -2.2, -0.4, 0.9)]


@functools.cache
def bennett(mode: int = 1) -> hybrid_pin.HybridRobot:
    arm = examples.bennett_arm()
    arm["loops"][0]["assembly_mode"] = mode
    return hybrid_pin.build_robot(hybrid_pin.spec_from_dict(arm))


def bennett_cases():
    """(robot, closed-form s, ṡ, s̈) at every test state, with the robot of its half."""
    for mode, states in ((1, BENNETT_PLUS), (-1, BENNETT_MINUS)):
        rob = bennett(mode)
        for q1, t1, dq1, dt1 in states:
            yield (rob, *bennett_motion(rob.model, q1, t1, dq1, dt1))


def all_rows(rob: hybrid_pin.HybridRobot) -> SimpleNamespace:
    """The Bennett weld with all six rows (the library keeps the three angular ones)."""
    lp = rob.loops[0]
    return SimpleNamespace(kind="6d", rows=np.eye(6), pred_frame=lp.pred_frame,
                           succ_frame=lp.succ_frame)


def full_jacobian(rob: hybrid_pin.HybridRobot, s: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(f, J) of all six rows of the weld at s (Pinocchio's frame Jacobians, in C)."""
    data = rob.model.createData()
    pin.computeJointJacobians(rob.model, data, s)
    pin.updateFramePlacements(rob.model, data)
    return compute_loop_rows(rob.model, data, all_rows(rob))


def wrapped(a: np.ndarray) -> np.ndarray:
    return (a + np.pi) % (2 * np.pi) - np.pi


def test_bennett_arm_keeps_the_angular_rows_and_checks_the_rest() -> None:
    """The spatial weld keeps [0 | I3] (3 rows for its 3 dependent joints), is flagged for the
    full check, stays out of the batched (planar point) kernels and the symbolic model."""
    from hybrid_pin.exceptions import HybridPinError
    from hybrid_pin.kernels import BatchKernel

    rob = bennett()
    (lp,) = rob.loops
    assert not lp.planar and lp.full_check and rob.full_check_loops == (lp,)
    np.testing.assert_array_equal(lp.rows, np.hstack([np.zeros((3, 3)), np.eye(3)]))
    assert rob.n_constraints == len(rob.z_idx) == 3 and rob.sequential
    assert not BatchKernel.supports(rob)
    assert rob.kernel.compiled is None and rob.kernel.full_check
    from hybrid_pin.symbolic import build_symbolic_model

    with pytest.raises(HybridPinError, match="bennett"):
        build_symbolic_model(rob.spec)


def test_bennett_assembly_reproduces_the_closed_form() -> None:
    """robot.assemble from a perturbed guess and from no guess (the seed search, which meets
    the open-position branch of the orientation rows) returns the closed-form state."""
    worst = 0.0
    for rob, s_cf, _, _ in bennett_cases():
        u = s_cf[rob.u_idx]
        for guess in (s_cf + 1e-3, s_cf - 0.2, None):
            s = rob.assemble(u, guess=guess)
            worst = max(worst, float(np.max(np.abs(wrapped(s - s_cf)))))
    print(f"Bennett assembly vs closed form: {worst:.1e} rad")
    assert worst < ASSEMBLY_CF_TOL


def test_bennett_split_jacobian_matches_central_differences() -> None:
    """J_u and J_z of the library (angular rows) vs central differences of its residual."""
    worst = 0.0
    for rob, s_cf, _, _ in bennett_cases():
        s = rob.assemble(s_cf[rob.u_idx], guess=s_cf)
        ju, jz = rob.split_jacobian(s)
        fd = np.column_stack([(rob.residual(s + FD_STEP * e) - rob.residual(s - FD_STEP * e))
                              / (2 * FD_STEP) for e in np.eye(rob.nq)])
        jac = np.empty_like(fd)
        jac[:, rob.u_idx], jac[:, rob.z_idx] = ju, jz
        worst = max(worst, float(np.max(np.abs(jac - fd)) / np.max(np.abs(fd))))
    print(f"Bennett J_u/J_z vs central differences: rel {worst:.1e}")
    assert worst < FD_REL_TOL


def test_bennett_velocity_and_acceleration_are_the_closed_form_derivatives() -> None:
    """ṡ = R u̇ closes all six rows (J_full ṡ = 0) and equals the closed-form ṡ; s̈ of
    robot.acceleration and of the inverse dynamics equal the closed-form s̈ (ü = 0)."""
    worst_j, worst_v, worst_a = 0.0, 0.0, 0.0
    for rob, s_cf, ds_cf, dds_cf in bennett_cases():
        rd = ReducedDynamics(rob)
        s = rob.assemble(s_cf[rob.u_idx], guess=s_cf)
        ds = rob.velocity(s, ds_cf[rob.u_idx])
        _, jac_full = full_jacobian(rob, s)
        worst_j = max(worst_j, float(np.max(np.abs(jac_full @ ds)) / np.max(np.abs(ds))))
        worst_v = max(worst_v, float(np.max(np.abs(ds - ds_cf)) / np.max(np.abs(ds_cf))))
        dds = rob.acceleration(s, ds, np.zeros(rob.n_u))
        res = rd.inverse_dynamics(s[rob.u_idx], ds_cf[rob.u_idx], np.zeros(rob.n_u), guess=s)
        scale = max(float(np.max(np.abs(dds_cf))), float(np.max(np.abs(ds_cf))) ** 2)
        for got in (dds, res.dds):
            worst_a = max(worst_a, float(np.max(np.abs(got - dds_cf))) / scale)
    print(f"Bennett: |J_full R u̇| rel {worst_j:.1e}, ṡ vs closed form rel {worst_v:.1e}, "
          f"s̈ rel {worst_a:.1e}")
    assert worst_j < IDENTITY_TOL
    assert worst_v < MOTION_REL_TOL
    assert worst_a < ACC_REL_TOL


def test_bennett_forward_dynamics_and_forces_match_constraint_dynamics() -> None:
    """ü of the reduction (Eq. 17) = s̈[u] of constraintDynamics under τ = [τ_u; 0], the lifted
    s̈ = R ü + Ṙ u̇ = its s̈, and the generalized constraint force of the reaction moments,
    Jᵀ F (F on the successor, angular rows), = J_cᵀ lambda_c of all six weld rows (λ itself
    is not unique: the six rows have rank 3, the proximal solver returns its own split)."""
    rng = np.random.default_rng(17)
    worst_u, worst_s, worst_f = 0.0, 0.0, 0.0
    for rob, s_cf, ds_cf, _ in bennett_cases():
        rd = ReducedDynamics(rob)
        s = rob.assemble(s_cf[rob.u_idx], guess=s_cf)
        ds = rob.velocity(s, ds_cf[rob.u_idx])
        tau_u = rng.normal(size=rob.n_u) * 5.0
        ddu = rd.forward_dynamics(s, ds, tau_u)
        tau = np.zeros(rob.nq)
        tau[rob.u_idx] = tau_u
        dds_pin, lam_c, jc = kkt_dynamics(rob, s, ds, tau)
        gen_pin = jc.T @ lam_c
        scale = np.max(np.abs(dds_pin))
        worst_u = max(worst_u, float(np.max(np.abs(ddu - dds_pin[rob.u_idx])) / scale))
        dds = rob.acceleration(s, ds, ddu)
        worst_s = max(worst_s, float(np.max(np.abs(dds - dds_pin)) / scale))
        forces = rd.reaction_forces(s, ds, ddu)
        gen = rob.constraint_jacobian(s)[rob.loops[0].row_slice].T @ forces["bennett"]
        worst_f = max(worst_f, float(np.max(np.abs(gen - gen_pin)) / np.max(np.abs(gen_pin))))
    print(f"Bennett: ü rel {worst_u:.1e}, s̈ rel {worst_s:.1e}, Jᵀ F vs J_cᵀ λ_c rel "
          f"{worst_f:.1e}")
    assert worst_u < BENNETT_DDS_REL_TOL
    assert worst_s < BENNETT_DDS_REL_TOL
    assert worst_f < BENNETT_FORCE_REL_TOL


def test_bennett_simulation_conserves_energy() -> None:
    """A 0.4 s simulation under gravity and constant τ_u: K + P - W stays constant."""
    rob = bennett()
    res = ReducedDynamics(rob).simulate([0.4, 1.5], [0.5, 0.8], np.array([0.3, 0.0]),
                                        t_end=0.4, dt=0.002)
    total = res.kinetic + res.potential
    flow = float(np.ptp(total) + np.max(np.abs(res.work)))
    err = res.energy_drift / flow
    print(f"Bennett simulation: energy drift {res.energy_drift:.1e} J, rel {err:.1e}, "
          f"θ1 in [{res.U[:, 1].min():.2f}, {res.U[:, 1].max():.2f}]")
    from hybrid_pin.assembly import ASSEMBLY_TOL

    # every state of the run closes all six weld components, not only the rows
    assert max(float(np.max(np.abs(full_jacobian(rob, s)[0]))) for s in res.S) < ASSEMBLY_TOL
    assert np.max(res.residual) < ASSEMBLY_TOL
    assert err < BENNETT_ENERGY_REL_TOL


def open_branch(rob: hybrid_pin.HybridRobot, u: np.ndarray) -> np.ndarray:
    """A state of the other branch of the orientation equations (the spherical four-bar of
    the same axes): its angular rows close, its position gap does not. Plain Newton on the
    three rows from a seed on that side (found by a seed scan)."""
    s = np.zeros(rob.nq)
    s[rob.u_idx] = u
    s[rob.z_idx] = [-1.5, -1.0, 1.5]
    for _ in range(30):
        f = rob.residual(s)
        s[rob.z_idx] -= np.linalg.solve(rob.split_jacobian(s)[1], f)
    return s


def test_bennett_state_closing_orientation_only_is_refused() -> None:
    """Its rows are zero, but the dynamics refuse it (NotAssembledError naming the loop) and
    assembly warm-started from it returns the closed-form state, not it."""
    from hybrid_pin.exceptions import NotAssembledError

    rob = bennett()
    q1, t1 = 0.4, 1.0
    s_bad = open_branch(rob, np.array([q1, t1]))
    gap, _ = full_jacobian(rob, s_bad)
    assert np.max(np.abs(rob.residual(s_bad))) < ASSEMBLY_CF_TOL   # the rows are closed
    assert np.linalg.norm(gap[:3]) > OPEN_GAP_MIN                  # the pin is not
    with pytest.raises(NotAssembledError, match="bennett") as err:
        rob.velocity(s_bad, np.ones(2))
    assert err.value.loop == "bennett" and err.value.residual > OPEN_GAP_MIN
    with pytest.raises(NotAssembledError, match="bennett"):
        rob.acceleration(s_bad, np.zeros(rob.nq), np.zeros(2))
    with pytest.raises(NotAssembledError, match="bennett"):
        ReducedDynamics(rob).compute_terms(s_bad, np.zeros(rob.nq))
    s_cf, _, _ = bennett_motion(rob.model, q1, t1, 0.0, 0.0)
    got = rob.assemble([q1, t1], guess=s_bad)
    assert np.max(np.abs(wrapped(got - s_cf))) < ASSEMBLY_CF_TOL
    # a trajectory warm-started from it: the quick all-loops Newton sees its rows closed,
    # the full check sends it to the robust solver
    got = rob.assemble_trajectory(np.array([[q1, t1]]), guess=s_bad)[0]
    assert np.max(np.abs(wrapped(got - s_cf))) < ASSEMBLY_CF_TOL


def test_spatial_4r_that_is_not_a_bennett_linkage_cannot_close() -> None:
    """Opposite sides unequal (a = 0.3 and 0.31): the 4R is rigid. Its orientation rows still
    close (the spherical four-bar), its position never: LoopClosureError naming the loop."""
    from hybrid_pin.exceptions import LoopClosureError

    arm = examples.bennett_arm()
    joint = arm["loops"][0]["lk2"]["joint"]
    joint["origin"]["xyz"] = [-0.31, 0.0, 0.0]
    rob = hybrid_pin.build_robot(hybrid_pin.spec_from_dict(arm))
    assert rob.loops[0].full_check
    with pytest.raises(LoopClosureError, match="bennett") as err:
        rob.assemble([0.4, 1.0])
    assert err.value.residual > 1e-3


def test_bennett_folded_pose_is_a_dead_centre_of_the_angular_rows() -> None:
    """A documented limit (README, Limits): at the folded poses θ1 = 0, π the three dependent
    axes are coplanar, so the angular rows' J_z is singular and the library raises
    SingularConfigurationError naming the loop, although all six rows have rank 3 there
    (σ_min 0.30): the linkage itself passes the pose smoothly."""
    rob = bennett()
    s = np.zeros(rob.nq)
    for name, val in (("q1", 0.4), ("q2", 0.0), ("qk2", 0.0), ("qk1", math.pi), ("mb", math.pi)):
        s[_iq(rob.model, name)] = val
    gap, jac_full = full_jacobian(rob, s)
    assert np.max(np.abs(gap)) < CLOSED_FORM_TOL
    assert np.linalg.svd(jac_full[:, rob.z_idx], compute_uv=False)[-1] > 0.1
    with pytest.raises(SingularConfigurationError, match="bennett"):
        rob.velocity(s, np.ones(rob.n_u))


# ---------------------------------------------------------------------- coupled bipod
@functools.cache
def bipod() -> hybrid_pin.HybridRobot:
    return hybrid_pin.build_robot(hybrid_pin.spec_from_dict(examples.coupled_arm()))


#: the barrel length of both cylinders [m]: stroke = |pivot - pin| - BARREL
BARREL = 0.4


def bipod_state(q1: float, q2: float, q3: float) -> np.ndarray:
    """An exactly closed bipod state built by hand: each barrel points at its pin (rotation
    about -y by the pin's elevation seen from the pivot), each stroke is the distance."""
    rob = bipod()
    model, data = rob.model, rob.model.createData()
    s = np.zeros(rob.nq)
    s[_iq(model, "q1")], s[_iq(model, "q2")], s[_iq(model, "q3")] = q1, q2, q3
    pin.framesForwardKinematics(model, data, s)
    for lp in rob.loops:
        pivot = data.oMi[model.getJointId(f"qb_{lp.name}")]
        d = pivot.rotation.T @ (data.oMf[lp.succ_frame].translation - pivot.translation)
        s[_iq(model, f"qb_{lp.name}")] = math.atan2(d[2], d[0])
        s[_iq(model, f"s_{lp.name}")] = float(np.linalg.norm(d)) - BARREL
    return s


BIPOD_POSES = [(0.0, 0.5, -0.8), (0.7, 0.3, -0.5), (-1.2, 0.8, -1.2), (2.0, 0.6, -0.4)]


def test_bipod_loops_share_their_dependent_joints() -> None:
    """Both loops' rows involve q2, q3 and a barrel angle: no loop can be solved alone."""
    rob = bipod()
    assert not rob.sequential
    s = bipod_state(*BIPOD_POSES[0])
    _, jz = rob.split_jacobian(s)
    shared = [rob.z_names.index(n) for n in ("q2", "q3")]
    for lp in rob.loops:
        assert np.linalg.matrix_rank(jz[lp.row_slice][:, shared]) == 2, lp.name
        assert np.count_nonzero(np.abs(jz[lp.row_slice]).max(axis=0) > 1e-9) == 3, lp.name


def test_bipod_hand_states_are_closed_and_assembled_back() -> None:
    """The hand-built states close to round-off (an independent residual: pin distance), and
    robot.assemble returns them from a nearby guess (the global assembly branch)."""
    rob = bipod()
    data = rob.model.createData()
    for pose in BIPOD_POSES:
        s = bipod_state(*pose)
        pin.framesForwardKinematics(rob.model, data, s)
        for lp in rob.loops:
            gap = data.oMf[lp.succ_frame].translation - data.oMf[lp.pred_frame].translation
            assert np.linalg.norm(gap) < CLOSED_FORM_TOL
        got = rob.assemble(s[rob.u_idx], guess=s + 1e-3)
        np.testing.assert_allclose(got, s, atol=1e-10)
        assert np.max(np.abs(compute_residual(rob, got))) < 1e-12


def test_bipod_jacobian_matches_finite_differences() -> None:
    rob = bipod()
    worst = 0.0
    for pose in BIPOD_POSES:
        s = bipod_state(*pose)
        jac = rob.constraint_jacobian(s)
        fd = np.column_stack([(compute_residual(rob, s + FD_STEP * e)
                               - compute_residual(rob, s - FD_STEP * e)) / (2 * FD_STEP)
                              for e in np.eye(rob.nq)])
        worst = max(worst, float(np.max(np.abs(jac - fd)) / np.max(np.abs(fd))))
    print(f"bipod J vs central differences: rel {worst:.1e}")
    assert worst < FD_REL_TOL


def test_bipod_dynamics_match_constraint_dynamics() -> None:
    """s̈ of the reduction and λ (in C, on the successor) equal constraintDynamics."""
    rob = bipod()
    rd = ReducedDynamics(rob)
    rng = np.random.default_rng(31)
    worst_a, worst_l = 0.0, 0.0
    for pose in BIPOD_POSES:
        s = bipod_state(*pose)
        du, ddu = rng.normal(size=3), rng.normal(size=3)
        res = rd.inverse_dynamics(s[rob.u_idx], du, ddu, guess=s)
        tau = np.zeros(rob.nq)
        tau[rob.u_idx] = res.tau_u
        dds_pin, lambda_c, _ = kkt_dynamics(rob, res.s, res.ds, tau)
        worst_a = max(worst_a, float(np.max(np.abs(res.dds - dds_pin)) / np.max(np.abs(dds_pin))))
        forces = rd.reaction_forces(res.s, res.ds, ddu)
        ours, theirs = [], []
        for k, lp in enumerate(rob.loops):
            n = np.asarray(lp.record.axis, float) / np.linalg.norm(lp.record.axis)
            lam = lambda_c[3 * k:3 * k + 3]
            ours.append(forces[lp.name] @ lp.rows)
            theirs.append(-(lam - n * (n @ lam)))
        a, b = np.concatenate(ours), np.concatenate(theirs)
        worst_l = max(worst_l, float(np.max(np.abs(a - b)) / np.max(np.abs(b))))
    print(f"bipod: s̈ vs constraintDynamics rel {worst_a:.1e}, λ rel {worst_l:.1e}")
    assert worst_a < DDS_REL_TOL
    assert worst_l < FORCE_REL_TOL


def test_bipod_work_equals_energy_change() -> None:
    """A 2 s motion of both strokes and the turntable: ∫ τ_u·u̇ dt = Δ(K + P)."""
    rob = bipod()
    rd = ReducedDynamics(rob)
    t = np.linspace(0.0, 2.0, 201)[:, None]
    s0 = bipod_state(*BIPOD_POSES[0])
    u0, amp, w = s0[rob.u_idx], np.array([0.5, 0.03, 0.04]), np.array([1.0, 2.0, 1.5])
    U, dU, ddU = u0 + amp * np.sin(w * t), amp * w * np.cos(w * t), -amp * w ** 2 * np.sin(w * t)
    data = rob.model.createData()
    power, energy = np.empty(len(t)), np.empty(len(t))
    s = s0
    for k in range(len(t)):
        res = rd.inverse_dynamics(U[k], dU[k], ddU[k], guess=s)
        s = res.s
        power[k] = res.tau_u @ dU[k]
        energy[k] = (pin.computeKineticEnergy(rob.model, data, s, res.ds)
                     + pin.computePotentialEnergy(rob.model, data, s))
    h = float(t[1, 0] - t[0, 0])

    def simpson(y: np.ndarray) -> float:
        return float(h / 3 * (y[0] + y[-1] + 4 * y[1:-1:2].sum() + 2 * y[2:-1:2].sum()))

    err = abs(simpson(power) - (energy[-1] - energy[0])) / simpson(np.abs(power))
    print(f"bipod: work vs energy rel {err:.1e}")
    assert err < ENERGY_REL_TOL


#: the lift cylinder's dead centre: l2 and l3 in line (q3 = 0) on the line from its barrel
#: pivot (-0.25, 0, H - 0.05) through the shoulder (0, 0, H): q2 = atan2(0.05, 0.25)
DEAD_Q2 = math.atan2(0.05, 0.25)


@pytest.mark.parametrize("offset", [0.0, -1e-7])
def test_bipod_dead_centre_raises(offset: float) -> None:
    """At (and 1e-7 rad from) the lift cylinder's dead centre J_z is singular (its stroke
    row is zero on z): the coupled-J_z check raises instead of returning a huge ż."""
    rob = bipod()
    s = bipod_state(0.3, DEAD_Q2 + offset, 0.0)
    assert np.max(np.abs(compute_residual(rob, s))) < CLOSED_FORM_TOL
    with pytest.raises(SingularConfigurationError) as err:
        rob.velocity(s, np.ones(rob.n_u))
    assert err.value.loop == "lift"
    with pytest.raises(SingularConfigurationError):
        ReducedDynamics(rob).compute_terms(s, np.zeros(rob.nq))


@pytest.mark.parametrize("offset", [0.0, -1e-7, 1e-7])
def test_bipod_dead_centre_names_the_lift_cylinder(offset: float) -> None:
    """The loop named is the one whose own row became dependent (the left singular vector of
    J_z lies on the lift rows: its stroke row is zero on z), not a round-off pick."""
    rob = bipod()
    s = bipod_state(0.3, DEAD_Q2 + offset, 0.0)
    with pytest.raises(SingularConfigurationError, match="lift") as err:
        rob.velocity(s, np.ones(rob.n_u))
    assert err.value.loop == "lift"
    with pytest.raises(SingularConfigurationError, match="lift"):
        ReducedDynamics(rob).compute_terms(s, np.zeros(rob.nq))
