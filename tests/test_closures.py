"""Tests of hybrid_pin.closures: residuals, J_u/J_z, velocity and acceleration level.

Oracles: finite differences at assembled states; for the spatial Bennett weld (all six rows)
its closed-form input/output relation and its derivatives, which give ṡ and s̈ along the
closed motion without any solver (J ṡ = 0 and J s̈ + γ = 0 then test the Jacobian and the
drift); for the coupled bipod, states built by hand from its geometry."""

from __future__ import annotations

import functools
import math
import tempfile
from pathlib import Path
from types import SimpleNamespace

import _closure_oracle as closure_oracle
import numpy as np
import pinocchio as pin
import pytest
from _arms import random_u, robot_by_name
from _spatial import (
    BIPOD_POSES,
    bennett,
    bennett_cases,
    bennett_motion,
    bipod,
    bipod_state,
    full_jacobian,
    iq,
    wrapped,
)

import hybrid_pin
from hybrid_pin import SingularConfigurationError, examples
from hybrid_pin.kernels.at_state import state_velocity_maps
from hybrid_pin.reduction import ReducedDynamics

#: step of the central differences [rad, m]: truncation ~h² ≈ 1e-12, round-off ~1e-16/h ≈ 1e-10
FD_STEP = 1e-6
#: step along the assembled path: truncation ~h² ≈ 1e-10, assembly error ~1e-15/h ≈ 1e-10
PATH_STEP = 1e-5
#: the issue's bound for J_u, J_z against finite differences (relative, Frobenius norm)
FD_RTOL = 1e-6
#: second differences: h = 1e-4 gives truncation ~1e-8 and round-off ~1e-16/h² ≈ 1e-8
FD2_STEP = 1e-4
FD2_RTOL = 1e-5
N_STATES = 50
ROBOTS = ["forging", "A", "B", "C", "D", "A_cylinder", "mixed"]


def _fd_jacobian(robot, s):
    jac = np.empty((robot.n_constraints, robot.nq))
    for j in range(robot.nq):
        e = np.zeros(robot.nq)
        e[j] = FD_STEP
        jac[:, j] = (robot.residual(s + e) - robot.residual(s - e)) / (2 * FD_STEP)
    return jac


@pytest.mark.parametrize("kind", ["point", "6d"])
@pytest.mark.parametrize("name", ROBOTS)
def test_ju_jz_match_finite_differences_at_assembled_states(name, kind):
    robot = robot_by_name(name, kind)
    rng = np.random.default_rng(7)
    n = N_STATES if kind == "point" else 10
    guess = None
    for _ in range(n):
        s = robot.assemble(random_u(name, rng), guess)
        ju, jz = robot.split_jacobian(s)
        fd = _fd_jacobian(robot, s)
        fd_u, fd_z = fd[:, robot.u_idx], fd[:, robot.z_idx]
        assert np.linalg.norm(ju - fd_u) <= FD_RTOL * max(np.linalg.norm(fd_u), 1.0)
        assert np.linalg.norm(jz - fd_z) <= FD_RTOL * np.linalg.norm(fd_z)


@pytest.mark.parametrize("name", ROBOTS)
def test_velocity_is_derivative_of_assembled_path(name):
    """ṡ = R u̇ equals the central difference of s(u) along u̇ (assembly as the oracle)."""
    robot = robot_by_name(name)
    rng = np.random.default_rng(11)
    for _ in range(10):
        u = random_u(name, rng)
        du = rng.normal(size=robot.n_u)
        s = robot.assemble(u)
        sp = robot.assemble(u + PATH_STEP * du, s)
        sm = robot.assemble(u - PATH_STEP * du, s)
        fd = (sp - sm) / (2 * PATH_STEP)
        ds = robot.velocity(s, du)
        assert np.linalg.norm(ds - fd) <= FD_RTOL * np.linalg.norm(fd)
        # and it is tangent to the constraints
        assert np.max(np.abs(robot.constraint_jacobian(s) @ ds)) < 1e-10


@pytest.mark.parametrize("name", ROBOTS)
def test_acceleration_is_second_derivative_of_assembled_path(name):
    """s̈ = R ü + Ṙ u̇ equals the second difference of s(u(t)), u(t) = u0 + u̇ t + ü t²/2."""
    robot = robot_by_name(name)
    rng = np.random.default_rng(12)
    for _ in range(5):
        u0 = random_u(name, rng)
        du, ddu = rng.normal(size=robot.n_u), rng.normal(size=robot.n_u)
        h = FD2_STEP
        s0 = robot.assemble(u0)
        sp = robot.assemble(u0 + du * h + 0.5 * ddu * h * h, s0)
        sm = robot.assemble(u0 - du * h + 0.5 * ddu * h * h, s0)
        fd = (sp - 2 * s0 + sm) / (h * h)
        ds = robot.velocity(s0, du)
        dds = robot.acceleration(s0, ds, ddu)
        assert np.linalg.norm(dds - fd) <= FD2_RTOL * np.linalg.norm(fd)


def test_lemma_R_annihilates_J():
    """Eq. (14): J R = 0 (R from the Lemma, Eq. 25)."""
    robot = robot_by_name("forging")
    rng = np.random.default_rng(3)
    s = robot.assemble(random_u("forging", rng))
    r_mat = state_velocity_maps(robot, s)[0]
    assert np.max(np.abs(robot.constraint_jacobian(s) @ r_mat)) < 1e-10
    assert np.array_equal(r_mat[robot.u_idx], np.eye(robot.n_u))


def test_dead_centre_raises_singular_error_naming_the_loop():
    """The parallelogram of arm B at q2 = 0 is flat (all four pivots on a line)."""
    robot = robot_by_name("B")
    with pytest.raises(SingularConfigurationError, match="parallelogram"):
        robot.assemble([0.0, 0.0, 0.0])
    # within round-off of the dead centre the closure residual is tiny but z is not pinned
    with pytest.raises(SingularConfigurationError, match="parallelogram") as err:
        robot.assemble([0.0, 1e-10, 0.0])
    assert err.value.sigma_min < 1e-5
    # away from it: fine, and the velocity level reports the conditioning
    s = robot.assemble([0.0, 0.3, 0.0])
    assert np.all(np.isfinite(robot.velocity(s, np.ones(3))))


#: the closed-form Bennett state closes the weld to round-off (O(1) lengths and angles)
CLOSED_FORM_TOL = 1e-13
#: J ṡ = 0 and J s̈ + γ = 0 on the closed-form motion: round-off of O(1) terms (measured
#: ≤ 6e-16 and ≤ 5e-15, relative: ~200x)
IDENTITY_TOL = 1e-12
#: central differences of the residual, step FD_STEP: truncation h²|f'''| ~ 1e-10 on O(1)
#: terms and rounding eps/h ~ 1e-11 (measured ≤ 2.2e-11), relative to the largest entry
SPATIAL_FD_STEP = 1e-5
FD_REL_TOL = 1e-9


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


BENNETT_STATES = [(0.4, 0.3, 0.7, 1.3), (-1.0, 1.0, -0.5, 2.0), (2.0, 2.0, 1.5, -0.8),
                  (0.0, -0.7, 0.3, 1.1)]


def test_bennett_weld_closes_on_the_closed_form() -> None:
    model, lp = bennett_tree()
    data = model.createData()
    for q1, t1, _, _ in BENNETT_STATES:
        s, _, _ = bennett_motion(model, q1, t1, 0.0, 0.0)
        pin.computeJointJacobians(model, data, s)
        pin.updateFramePlacements(model, data)
        f, _ = closure_oracle.loop_rows(model, data, lp)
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
        return closure_oracle.loop_rows(model, data, lp)[0]

    worst = 0.0
    for q1, t1, _, _ in BENNETT_STATES:
        s, _, _ = bennett_motion(model, q1, t1, 0.0, 0.0)
        pin.computeJointJacobians(model, data, s)
        pin.updateFramePlacements(model, data)
        _, jac = closure_oracle.loop_rows(model, data, lp)
        fd = np.column_stack([(residual(s + SPATIAL_FD_STEP * e) - residual(s - SPATIAL_FD_STEP * e))
                              / (2 * SPATIAL_FD_STEP) for e in np.eye(model.nq)])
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
        _, jac = closure_oracle.loop_rows(model, data, lp)
        pin.forwardKinematics(model, data, s, ds, np.zeros(model.nv))
        pin.updateFramePlacements(model, data)
        gamma = closure_oracle.loop_drift(model, data, lp)
        assert np.linalg.norm(gamma[3:]) > 0.1          # angular drift of the spatial loop
        worst_v = max(worst_v, float(np.max(np.abs(jac @ ds)) / np.max(np.abs(ds))))
        worst_a = max(worst_a, float(np.max(np.abs(jac @ dds + gamma)) / np.max(np.abs(gamma))))
    print(f"Bennett: |J ṡ| rel {worst_v:.1e}, |J s̈ + γ| rel {worst_a:.1e}")
    assert worst_v < IDENTITY_TOL
    assert worst_a < IDENTITY_TOL


#: assembly (Newton polished to round-off) vs the closed form [rad] (measured 1.3e-15: ~80x)
ASSEMBLY_CF_TOL = 1e-13
#: ṡ = R u̇ vs the closed-form ṡ relative to its largest entry, and s̈ (robot.acceleration,
#: inverse dynamics) vs the closed-form s̈ relative to the drift's scale max(|s̈|, |ṡ|²)
#: (measured 9.8e-16 and 5e-15: ~100x, ~200x)
MOTION_REL_TOL = 1e-13
ACC_REL_TOL = 1e-12

#: the other branch of the orientation equations at θ1 = 1: a position gap of 0.48 m
OPEN_GAP_MIN = 0.1


def test_bennett_split_jacobian_matches_central_differences() -> None:
    """J_u and J_z of the library (angular rows) vs central differences of its residual."""
    worst = 0.0
    for rob, s_cf, _, _ in bennett_cases():
        s = rob.assemble(s_cf[rob.u_idx], guess=s_cf)
        ju, jz = rob.split_jacobian(s)
        fd = np.column_stack([(rob.residual(s + SPATIAL_FD_STEP * e) - rob.residual(s - SPATIAL_FD_STEP * e))
                              / (2 * SPATIAL_FD_STEP) for e in np.eye(rob.nq)])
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


def test_bennett_folded_pose_is_a_dead_centre_of_the_angular_rows() -> None:
    """A documented limit (README, Limits): at the folded poses θ1 = 0, π the three dependent
    axes are coplanar, so the angular rows' J_z is singular and the library raises
    SingularConfigurationError naming the loop, although all six rows have rank 3 there
    (σ_min 0.30): the linkage itself passes the pose smoothly."""
    rob = bennett()
    s = np.zeros(rob.nq)
    for name, val in (("q1", 0.4), ("q2", 0.0), ("qk2", 0.0), ("qk1", math.pi), ("mb", math.pi)):
        s[iq(rob.model, name)] = val
    gap, jac_full = full_jacobian(rob, s)
    assert np.max(np.abs(gap)) < CLOSED_FORM_TOL
    assert np.linalg.svd(jac_full[:, rob.z_idx], compute_uv=False)[-1] > 0.1
    with pytest.raises(SingularConfigurationError, match="bennett"):
        rob.velocity(s, np.ones(rob.n_u))


def test_bipod_jacobian_matches_finite_differences() -> None:
    rob = bipod()
    worst = 0.0
    for pose in BIPOD_POSES:
        s = bipod_state(*pose)
        jac = rob.constraint_jacobian(s)
        step = SPATIAL_FD_STEP
        fd = np.column_stack([(rob.residual(s + step * e) - rob.residual(s - step * e)) / (2 * step)
                              for e in np.eye(rob.nq)])
        worst = max(worst, float(np.max(np.abs(jac - fd)) / np.max(np.abs(fd))))
    print(f"bipod J vs central differences: rel {worst:.1e}")
    assert worst < FD_REL_TOL


#: the lift cylinder's dead centre: l2 and l3 in line (q3 = 0) on the line from its barrel
#: pivot (-0.25, 0, H - 0.05) through the shoulder (0, 0, H): q2 = atan2(0.05, 0.25)
DEAD_Q2 = math.atan2(0.05, 0.25)


@pytest.mark.parametrize("offset", [0.0, -1e-7])
def test_bipod_dead_centre_raises(offset: float) -> None:
    """At (and 1e-7 rad from) the lift cylinder's dead centre J_z is singular (its stroke
    row is zero on z): the coupled-J_z check raises instead of returning a huge ż."""
    rob = bipod()
    s = bipod_state(0.3, DEAD_Q2 + offset, 0.0)
    assert np.max(np.abs(closure_oracle.residual(rob, s))) < CLOSED_FORM_TOL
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
