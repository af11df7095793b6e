"""Tests of hybrid_pin.kernels.compiled: the compiled per-state kernel (issue 13).

Oracles, none of which runs compiled code: Pinocchio's placements (``forwardKinematics``), the
stacked Pinocchio kernel's f and J (``LoopKernel.evaluate``), the classical frame accelerations
(``getFrameClassicalAcceleration``) for γ, and, end to end, the same robot with the compiled
kernel switched off (``HYBRID_PIN_COMPILED=0``), whose dynamics run on Pinocchio and numpy only.

Tolerances: the kinematics are the same products in another order, 1e-12 relative to the size
of the quantity; dynamics along a motion 1e-9 relative (the issue's bound: both paths close the
loops to round-off and then solve the same equations, with different round-off)."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest
from _arms import (
    ROOT,
    arm,
    compiled_switched_off,
    forging,
    pinocchio_robot,
    random_u,
    rel,
    run_without,
)

from hybrid_pin import build_robot, examples, spec_from_dict
from hybrid_pin.exceptions import SpecError
from hybrid_pin.kernels import compiled, stacked_kernel
from hybrid_pin.kernels.compiled import compiled_algebra, compiled_available
from hybrid_pin.paper import paper_input
from hybrid_pin.reduction import ReducedDynamics

KIN_TOL = 1e-12
DYN_TOL = 1e-9
POINT_ARMS = ("forging", "A", "B", "C", "D", "A_cylinder", "mixed")


def robot_of(name: str):
    return forging() if name == "forging" else arm(name)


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
    ref = type(kern)(robot)  # a Pinocchio kernel of its own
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
        f_ref, j_ref = ref.evaluate(s)
        assert rel(f, f_ref) < KIN_TOL
        assert rel(jac, j_ref) < KIN_TOL
        assert rel(ck.drift(ds), classical_drift(robot, s, ds)) < KIN_TOL


@pytest.mark.skipif(not compiled_available(), reason="numba is not installed")
def test_compiled_projections_serve():
    """Where numba is installed the compiled projections of Eq. (17) pass their self-check."""
    assert compiled_algebra()


@pytest.mark.skipif(not compiled_available(), reason="numba is not installed")
def test_declines_what_it_does_not_serve(monkeypatch):
    """The switch and a model it reads wrongly (6d loops and the spatial Bennett weld it
    serves: tests/kernels/test_compiled_math.py)."""
    assert stacked_kernel(arm("A", "6d")).compiled is not None
    assert stacked_kernel(build_robot(spec_from_dict(examples.bennett_arm()))).compiled is not None
    with compiled_switched_off(monkeypatch):
        assert not compiled_available()
        assert stacked_kernel(forging().copy()).compiled is None
    ck = stacked_kernel(forging().copy()).compiled
    assert ck is not None and ck.self_check()
    ck.jf[3, 0:3] = -ck.jf[3, 0:3]  # one joint axis reversed: its self-check must fail
    assert not ck.self_check()


@pytest.mark.skipif(not compiled_available(), reason="numba is not installed")
@pytest.mark.parametrize("name", POINT_ARMS)
def test_dynamics_equal_the_pinocchio_path(name, monkeypatch):
    """Inverse and forward dynamics, terms and assembly along a motion: compiled vs off."""
    robot = robot_of(name)
    other = pinocchio_robot(robot, monkeypatch)
    fast, slow = ReducedDynamics(robot.copy()), ReducedDynamics(other)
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
        ta, fa = fast.compute_terms(a.s, a.ds), fast.forward_dynamics(a.s, a.ds, a.tau_u)
        with compiled_switched_off(monkeypatch):
            b = slow.inverse_dynamics(U[k], dU[k], ddU[k])
            tb, fb = slow.compute_terms(a.s, a.ds), slow.forward_dynamics(a.s, a.ds, a.tau_u)
        for x, y in ((a.tau_u, b.tau_u), (a.s, b.s), (a.ds, b.ds), (a.dds, b.dds), (fa, fb)):
            assert rel(x, y) < DYN_TOL
        for field in ("R", "Rdot_du", "M", "M_bar", "C_bar_du", "G_bar", "g"):
            assert rel(getattr(ta, field), getattr(tb, field)) < DYN_TOL, field
        assert rel(np.array(ta.sigma_min), np.array(tb.sigma_min)) < DYN_TOL
        if s_prev is not None:
            assert rel(fast.robot.assemble(U[k], guess=s_prev), b.s) < DYN_TOL
        s_prev = b.s


@pytest.mark.skipif(not compiled_available(), reason="numba is not installed")
def test_simulation_equals_the_pinocchio_path(monkeypatch):
    """0.3 s of the forging robot under the Fig. 10 forces: compiled vs off, state by state,
    and the recorded residual is that of an independent evaluation (closures) to round-off."""
    robot = forging()
    other = pinocchio_robot(robot, monkeypatch)
    U, dU, ddU = paper_input(np.array([0.0]))
    with compiled_switched_off(monkeypatch):
        tau = ReducedDynamics(other).inverse_dynamics(U[0], dU[0], ddU[0]).tau_u
        b = ReducedDynamics(other).simulate(U[0], dU[0], tau, 0.3, 1e-3)
    a = ReducedDynamics(robot.copy()).simulate(U[0], dU[0], tau, 0.3, 1e-3)
    for field in ("U", "dU", "S", "kinetic", "potential", "work"):
        assert rel(getattr(a, field), getattr(b, field)) < DYN_TOL, field
    assert np.max(a.residual) < 1e-14 and np.max(b.residual) < 1e-14
    assert abs(a.energy_drift - b.energy_drift) < 1e-9


@pytest.mark.skipif(not compiled_available(), reason="numba is not installed")
def test_tracker_equals_the_pinocchio_path(monkeypatch):
    robot = forging()
    other = pinocchio_robot(robot, monkeypatch)
    U, dU, ddU = paper_input(np.arange(30) * 1e-3)
    fast = ReducedDynamics(robot.copy()).tracker(U[0])
    with compiled_switched_off(monkeypatch):
        slow = ReducedDynamics(other).tracker(U[0])
    for k in range(U.shape[0]):
        a = fast.inverse_dynamics(U[k], dU[k], ddU[k])
        fa = fast.forward_dynamics(U[k], dU[k], a.tau_u)
        with compiled_switched_off(monkeypatch):
            b = slow.inverse_dynamics(U[k], dU[k], ddU[k])
            fb = slow.forward_dynamics(U[k], dU[k], a.tau_u)
        assert rel(a.tau_u, b.tau_u) < DYN_TOL
        assert rel(fa, fb) < DYN_TOL
    assert fast.fallbacks == slow.fallbacks == 1  # (the cold assembly at u0 only)


@pytest.mark.skipif(not compiled_available(), reason="numba is not installed")
def test_works_without_numba():
    """Without numba the package imports, the compiled kernel is off and the dynamics run."""
    out = run_without(["numba"], (
        "from hybrid_pin.kernels import stacked_kernel\n"
        "from hybrid_pin.kernels.compiled import compiled_available\n"
        "from hybrid_pin.paper import load_forging, paper_input\n"
        "from hybrid_pin.reduction import ReducedDynamics\n"
        "import numpy as np\n"
        "r = load_forging()\n"
        "U, dU, ddU = paper_input(np.array([0.0, 1e-3]))\n"
        "d = ReducedDynamics(r)\n"
        "t = [d.inverse_dynamics(U[k], dU[k], ddU[k]).tau_u for k in range(2)]\n"
        "print(compiled_available(), stacked_kernel(r).compiled, np.isfinite(t).all())\n"))
    assert out.returncode == 0, out.stderr
    assert out.stdout.strip().splitlines()[-1] == "False None True"


@pytest.mark.hostile
@pytest.mark.parametrize("text, on", [("0", False), ("off", False), ("False", False),
                                      (" no ", False), ("1", True), ("on", True),
                                      ("TRUE", True), ("yes", True), ("", True)])
def test_the_switch_reads_the_usual_spellings(text, on):
    assert compiled.switch_value(text) is on


@pytest.mark.hostile
@pytest.mark.parametrize("text", ["maybe", "disable", "2", "0ff"])
def test_an_odd_switch_value_is_refused(text, monkeypatch):
    with pytest.raises(SpecError, match="HYBRID_PIN_COMPILED") as info:
        compiled.switch_value(text)
    assert "'off'" in str(info.value)
    monkeypatch.setenv("HYBRID_PIN_COMPILED", text)
    try:
        with pytest.raises(SpecError, match="HYBRID_PIN_COMPILED"):
            compiled.reread_switch()
    finally:
        monkeypatch.delenv("HYBRID_PIN_COMPILED")
        compiled.reread_switch()


@pytest.mark.hostile
def test_off_switches_the_compiled_code_off(monkeypatch):
    monkeypatch.setenv("HYBRID_PIN_COMPILED", "off")
    try:
        assert compiled.reread_switch() is False
    finally:
        monkeypatch.delenv("HYBRID_PIN_COMPILED")
        compiled.reread_switch()


def test_numba_is_a_core_dependency():
    """numba is installed with the package (no extra to ask for it: the ``fast`` extra is
    gone, and ``all`` does not name it)."""
    import tomllib

    project = tomllib.loads((ROOT / "pyproject.toml").read_text())["project"]
    assert any(dep.split(">")[0].strip() == "numba" for dep in project["dependencies"])
    extras = project["optional-dependencies"]
    assert "fast" not in extras and "fast" not in extras["all"][0]
