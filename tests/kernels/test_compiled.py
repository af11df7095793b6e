"""Tests of hybrid_pin.kernels.compiled: the compiled per-state kernel (issue 13).

Oracles, none of which runs the package's code: Pinocchio's placements (``forwardKinematics``),
the closure oracle's f, J and γ (tests/_closure_oracle.py: frame placements, frame Jacobians,
classical accelerations) and, end to end, the minimal-form oracle (tests/_minimal_oracle.py:
rnea, crba and the closure oracle's R and Ṙu̇; an RK4 written in the test for simulate).

Tolerances: the kinematics are the same products in another order, 1e-12 relative to the size
of the quantity; dynamics along a motion 1e-9 relative (the issue's bound: both routes close
the loops to round-off and then solve the same equations, with different round-off)."""

from __future__ import annotations

import _closure_oracle as closure_oracle
import _minimal_oracle as minimal
import numpy as np
import pinocchio as pin
import pytest
from _arms import (
    ROOT,
    arm,
    forging,
    random_u,
    rel,
    run_without,
)

from hybrid_pin import build_robot, examples, spec_from_dict
from hybrid_pin.exceptions import SpecError
from hybrid_pin.kernels import compiled_cache, stacked_kernel
from hybrid_pin.kernels.compiled import compiled_available
from hybrid_pin.paper import paper_input
from hybrid_pin.reduction import ReducedDynamics

KIN_TOL = 1e-12
DYN_TOL = 1e-9
POINT_ARMS = ("forging", "A", "B", "C", "D", "A_cylinder", "mixed")


def robot_of(name: str):
    return forging() if name == "forging" else arm(name)


@pytest.mark.skipif(not compiled_available(), reason="numba is not installed")
@pytest.mark.parametrize("name", POINT_ARMS)
def test_kinematics_equal_pinocchio_at_any_state(name):
    """At random configurations and velocities (closed or not): placements, f, J and γ."""
    robot = robot_of(name)
    kern = stacked_kernel(robot)
    ck = kern.compiled
    assert ck is not None, f"{name}: the compiled kernel should serve this arm"
    model = robot.model
    data = model.createData()
    rng = np.random.default_rng(7)
    f, jac = np.zeros(robot.n_constraints), np.zeros((robot.n_constraints, model.nv))
    for _ in range(25):
        s = rng.uniform(-np.pi, np.pi, model.nq)
        ds = rng.normal(size=model.nv)
        ck.rows(s, f, jac)
        pin.forwardKinematics(model, data, s)
        for j in range(1, model.njoints):
            assert rel(ck.kw[j, :9].reshape(3, 3), data.oMi[j].rotation) < KIN_TOL
            assert rel(ck.kw[j, 9:12], data.oMi[j].translation) < KIN_TOL
        assert rel(f, closure_oracle.residual(robot, s)) < KIN_TOL
        assert rel(jac, closure_oracle.jacobian(robot, s)) < KIN_TOL
        assert rel(ck.drift(ds), closure_oracle.drift(robot, s, ds)) < KIN_TOL


def test_projections_equal_numpy():
    """The compiled projections of Eq. (17) and the Cholesky solve (the package's one
    implementation) against numpy's products and solve on random SPD cases (1e-12 relative:
    the same sums in another order)."""
    from hybrid_pin.kernels import compiled_terms as ct

    rng = np.random.default_rng(5)
    for nq, n in ((3, 2), (9, 4), (14, 6)):
        a = rng.normal(size=(nq, nq))
        m_full = a @ a.T + nq * np.eye(nq)
        mu = np.triu(m_full)  # (pin.crba fills the upper triangle only)
        rmap = rng.normal(size=(nq, n))
        h, g = rng.normal(size=nq), rng.normal(size=nq)
        m_out, mbar, cg, x = np.empty((nq, nq)), np.empty((n, n)), np.empty((2, n)), np.empty(n)
        ct.project(mu, rmap, h, g, m_out, mbar, cg)
        m_ref = rmap.T @ m_full @ rmap
        assert rel(m_out, m_full) < KIN_TOL and rel(mbar, m_ref) < KIN_TOL
        assert rel(cg[0], rmap.T @ (h - g)) < KIN_TOL and rel(cg[1], rmap.T @ g) < KIN_TOL
        assert ct.cholesky_solve(mbar, cg[1], x)
        assert rel(x, np.linalg.solve(m_ref, rmap.T @ g)) < KIN_TOL
        assert ct.project_force(rmap, h, x) and rel(x, rmap.T @ h) < KIN_TOL
        rhs = rng.normal(size=n)
        assert ct.solve_projected(mu, rmap, h, rhs, m_out, x)
        assert rel(x, np.linalg.solve(m_ref, rhs - rmap.T @ h)) < KIN_TOL
        assert not ct.cholesky_solve(-mbar, cg[1], x)  # (not positive definite: refused)
        # τ_u = Rᵀ τ, and Rᵀ (τ - Jᵀ w) with loads, with the state rows [s; ṡ; s̈] copied out
        wide, s = np.hstack([rmap, g[:, None]]), rng.normal(size=nq)
        lw, state, tau = rng.normal(size=(3, nq)), np.empty((3, nq)), rng.normal(size=nq)
        assert ct.project_state(wide, tau, lw, s, x, state)
        assert rel(x, rmap.T @ tau) < KIN_TOL and rel(state, np.vstack([s, lw[0], lw[2]])) < KIN_TOL
        jac, w = rng.normal(size=(2, nq)), rng.normal(size=2)
        assert ct.project_loaded_state(wide, tau, jac, w, lw, s, x, state)
        assert rel(x, rmap.T @ (tau - jac.T @ w)) < KIN_TOL


def test_serves_every_arm_and_refuses_a_model_it_reads_wrongly(monkeypatch):
    """6d loops and the spatial Bennett weld are served (their numbers:
    tests/kernels/test_compiled_math.py); a joint axis read reversed fails the placement
    check, and a kernel whose check fails is never built: the robot's build raises."""
    from hybrid_pin.exceptions import HybridPinError
    from hybrid_pin.kernels.compiled import CompiledKernel

    assert stacked_kernel(arm("A", "6d")).compiled is not None
    assert stacked_kernel(build_robot(spec_from_dict(examples.bennett_arm()))).compiled is not None
    ck = stacked_kernel(forging().copy()).compiled
    assert ck is not None and ck.self_check()
    ck.jf[3, 0:3] = -ck.jf[3, 0:3]  # one joint axis reversed: its self-check must fail
    assert not ck.self_check()
    monkeypatch.setattr(CompiledKernel, "self_check", lambda self: False)
    with pytest.raises(HybridPinError, match="differ from Pinocchio's"):
        _ = stacked_kernel(forging().copy()).compiled


@pytest.mark.skipif(not compiled_available(), reason="numba is not installed")
@pytest.mark.parametrize("name", POINT_ARMS)
def test_dynamics_equal_the_oracle_along_a_motion(name):
    """Inverse and forward dynamics, terms and warm assembly along a motion against the
    minimal-form oracle (Pinocchio's rnea/crba and the closure oracle, tests/_minimal_oracle)."""
    robot = robot_of(name)
    fast = ReducedDynamics(robot.copy())
    assert stacked_kernel(fast.robot).compiled is not None
    rng = np.random.default_rng(3)
    if name == "forging":
        U, dU, ddU = paper_input(np.arange(40) * 1e-3)
    else:
        u0 = random_u(name, rng)
        t = np.arange(40)[:, None] * 1e-3
        w = rng.normal(size=u0.size)
        U, dU, ddU = u0 + 0.05 * np.sin(w * t), 0.05 * w * np.cos(w * t), -0.05 * w * w * np.sin(w * t)
    s_prev = None
    for k in range(U.shape[0]):
        a = fast.inverse_dynamics(U[k], dU[k], ddU[k])
        minimal.check_assembled(robot, a.s, U[k])
        tau_u, ds, dds = minimal.inverse_dynamics(robot, a.s, dU[k], ddU[k])
        for x, y in ((a.tau_u, tau_u), (a.ds, ds), (a.dds, dds)):
            assert rel(x, y) < DYN_TOL
        ta, want = fast.compute_terms(a.s, a.ds), minimal.terms(robot, a.s, a.ds)
        for field in ("R", "Rdot_du", "M", "M_bar", "C_bar_du", "G_bar", "g"):
            assert rel(getattr(ta, field), getattr(want, field)) < DYN_TOL, field
        assert rel(np.array(ta.sigma_min), np.array(minimal.sigma_min(robot, a.s))) < DYN_TOL
        fa = fast.forward_dynamics(a.s, a.ds, a.tau_u)
        assert rel(fa, minimal.forward_dynamics(robot, a.s, a.ds, a.tau_u)) < DYN_TOL
        if s_prev is not None:  # the same branch: 1 ms of a smooth motion moves s little
            assert rel(a.s, s_prev) < 0.05
            assert rel(fast.robot.assemble(U[k], guess=s_prev), a.s) < DYN_TOL
        s_prev = a.s


@pytest.mark.skipif(not compiled_available(), reason="numba is not installed")
def test_simulation_equals_an_rk4_of_the_oracle():
    """0.3 s of the forging robot under a constant τ_u: the compiled simulate against a
    classical RK4 in (u, u̇) written here on the oracle's forward dynamics (z of each stage
    assembled by the robot and checked closed by the closure oracle); the recorded residual is
    that of the oracle to round-off."""
    robot = forging()
    U, dU, ddU = paper_input(np.array([0.0]))
    rd = ReducedDynamics(robot.copy())
    tau = rd.inverse_dynamics(U[0], dU[0], ddU[0]).tau_u
    dt, n_steps = 1e-3, 300
    a = rd.simulate(U[0], dU[0], tau, n_steps * dt, dt)
    want_u, want_du = minimal.simulate_rk4(robot, U[0], dU[0], tau, dt, n_steps)
    assert rel(a.U, want_u) < DYN_TOL and rel(a.dU, want_du) < DYN_TOL
    for k in range(0, n_steps + 1, 50):
        minimal.check_assembled(robot, a.S[k], a.U[k])
        assert a.residual[k] < 1e-14
        worst = float(np.max(np.abs(closure_oracle.residual(robot, a.S[k]))))
        assert abs(a.residual[k] - worst) < 1e-14


@pytest.mark.skipif(not compiled_available(), reason="numba is not installed")
def test_tracker_equals_the_oracle():
    robot = forging()
    U, dU, ddU = paper_input(np.arange(30) * 1e-3)
    fast = ReducedDynamics(robot.copy()).tracker(U[0])
    for k in range(U.shape[0]):
        a = fast.inverse_dynamics(U[k], dU[k], ddU[k])
        minimal.check_assembled(robot, a.s, U[k])
        assert rel(a.tau_u, minimal.inverse_dynamics(robot, a.s, dU[k], ddU[k])[0]) < DYN_TOL
        fa = fast.forward_dynamics(U[k], dU[k], a.tau_u)
        assert rel(fa, minimal.forward_dynamics(robot, a.s, a.ds, a.tau_u)) < DYN_TOL
    assert fast.fallbacks == 1  # (the cold assembly at u0 only)


#: the uncompiled engine: the same Python functions, one state of the forging robot
_UNCOMPILED = (
    "import sys, numpy as np\n"
    "sys.path.insert(0, 'tests')\n"
    "import _minimal_oracle as minimal\n"
    "from hybrid_pin.kernels import compiled_math as cm, stacked_kernel\n"
    "from hybrid_pin.kernels.compiled import compiled_available\n"
    "from hybrid_pin.paper import load_forging, paper_input\n"
    "from hybrid_pin.reduction import ReducedDynamics\n"
    "r = load_forging()\n"
    "U, dU, ddU = paper_input(np.array([0.0, 1e-3]))\n"
    "d = ReducedDynamics(r)\n"
    "err = 0.0\n"
    "for k in range(2):\n"
    "    a = d.inverse_dynamics(U[k], dU[k], ddU[k])\n"
    "    want = minimal.inverse_dynamics(r, a.s, dU[k], ddU[k])[0]\n"
    "    err = max(err, float(np.abs(a.tau_u - want).max() / max(1.0, np.abs(want).max())))\n"
    "print(compiled_available(), type(cm.closure_rows).__name__,\n"
    "      stacked_kernel(r).compiled is not None, err < 1e-9)\n")


@pytest.mark.skipif(not compiled_available(), reason="numba is not installed")
def test_works_without_numba():
    """Without numba the package imports and the same engine runs as plain Python: the
    forging robot's inverse dynamics equal the minimal-form oracle (1e-9 relative)."""
    out = run_without(["numba"], _UNCOMPILED)
    assert out.returncode == 0, out.stderr
    assert out.stdout.strip().splitlines()[-1] == "False function True True"


def test_switched_off_the_engine_runs_as_plain_python():
    """``HYBRID_PIN_COMPILED=0`` at import: the engine's functions are the plain Python ones
    (no second engine), and its numbers equal the minimal-form oracle (1e-9 relative)."""
    import os
    import subprocess
    import sys

    env = dict(os.environ, HYBRID_PIN_COMPILED="0")
    out = subprocess.run([sys.executable, "-c", _UNCOMPILED], cwd=ROOT, env=env,
                         capture_output=True, text=True, timeout=300)
    assert out.returncode == 0, out.stderr
    assert out.stdout.strip().splitlines()[-1] == "False function True True"


@pytest.mark.hostile
@pytest.mark.parametrize("text, on", [("0", False), ("off", False), ("False", False),
                                      (" no ", False), ("1", True), ("on", True),
                                      ("TRUE", True), ("yes", True), ("", True)])
def test_the_switch_reads_the_usual_spellings(text, on):
    assert compiled_cache.switch_value(text) is on


@pytest.mark.hostile
@pytest.mark.parametrize("text", ["maybe", "disable", "2", "0ff"])
def test_an_odd_switch_value_is_refused(text, monkeypatch):
    with pytest.raises(SpecError, match="HYBRID_PIN_COMPILED") as info:
        compiled_cache.switch_value(text)
    assert "'off'" in str(info.value)
    monkeypatch.setenv("HYBRID_PIN_COMPILED", text)
    with pytest.raises(SpecError, match="HYBRID_PIN_COMPILED"):
        compiled_cache.check_switch()


def test_numba_is_a_core_dependency():
    """numba is installed with the package (no extra to ask for it: the ``fast`` extra is
    gone, and ``all`` does not name it)."""
    import tomllib

    project = tomllib.loads((ROOT / "pyproject.toml").read_text())["project"]
    assert any(dep.split(">")[0].strip() == "numba" for dep in project["dependencies"])
    extras = project["optional-dependencies"]
    assert "fast" not in extras and "fast" not in extras["all"][0]
