"""Tests of hybrid_pin.closure_derivatives: its views of Pinocchio's vectors (``element_view``)
and the closure frames' LOCAL derivatives against Pinocchio's ``getFrameAccelerationDerivatives``
(tests/_closure_oracle.py; B, A, Gv from either to 1e-12).

The second-order terms are also tested through the derivatives they feed
(``tests/reduction/test_derivatives.py``: central differences, Pinocchio's KKT derivatives, a
mutation of B, A and Gv killed). Here the oracle is Pinocchio itself: the per-element arrays it
returns (``data.oMf[i].rotation``, ``fext[j].vector``) and its ``rnea`` with external forces built
one ``pin.Force`` at a time. No timing.
"""

from __future__ import annotations

from types import SimpleNamespace

import numpy as np
import pinocchio as pin
import pytest
from _closure_oracle import frame_acceleration_derivatives
from _derivatives import DERIVATIVE_ARMS, robot_of, state_u

from hybrid_pin import closure_derivatives
from hybrid_pin.assembly import solve_assembly
from hybrid_pin.closure_derivatives import ClosureFrames, closure_row_derivatives, element_view
from hybrid_pin.exceptions import HybridPinError
from hybrid_pin.reduction import ReducedDynamics

#: a view reads the same memory as Pinocchio's own element arrays: bit-equal
EXACT = 0.0


@pytest.mark.parametrize("name", ["forging", "mixed:6d", "serial"])
def test_rotation_view_is_pinocchio_placements(name):
    robot = robot_of(name)
    model, data = robot.model, robot.model.createData()
    view = element_view(data.oMf, "rotation", model.nframes)
    assert view is not None and view.shape == (model.nframes, 3, 3)
    s = solve_assembly(robot, state_u(name, np.random.default_rng(3))).s
    pin.framesForwardKinematics(model, data, s)  # (the view follows the vector in place)
    ref = np.array([data.oMf[i].rotation for i in range(model.nframes)])
    assert np.abs(view - ref).max() <= EXACT
    assert np.abs(ref - np.eye(3)).max() > 0.1  # (a state away from the identity)
    used = [lp.succ_frame for lp in robot.loops]  # (checking only the elements a caller uses)
    assert np.array_equal(element_view(data.oMf, "rotation", model.nframes, used), view)


def test_force_view_writes_pinocchio_forces():
    robot = robot_of("forging")
    model = robot.model
    fext = pin.StdVec_Force()
    for _ in range(model.njoints):
        fext.append(pin.Force.Zero())
    view = element_view(fext, "vector", model.njoints)
    assert view is not None
    rng = np.random.default_rng(7)
    F = rng.normal(size=(model.njoints, 6))
    view[:] = F
    built = pin.StdVec_Force()
    for j in range(model.njoints):
        built.append(pin.Force(F[j]))
    q, v, a = (rng.normal(size=model.nq) for _ in range(3))
    ours = pin.rnea(model, model.createData(), q, v, a, fext).copy()
    ref = pin.rnea(model, model.createData(), q, v, a, built).copy()
    assert np.abs(ours - ref).max() <= EXACT
    assert np.abs(ours - pin.rnea(model, model.createData(), q, v, a)).max() > 1.0


@pytest.mark.hostile
def test_no_view_of_arrays_that_are_not_one_vector():
    """Arrays at no common stride (separate numpy arrays standing for the elements) give None:
    the callers then copy element by element."""
    class Item:
        def __init__(self) -> None:
            self.vector = np.zeros(6)

    items = [Item() for _ in range(5)]
    assert element_view(items, "vector", 5) is None


#: the compiled LOCAL frame derivatives against Pinocchio's: the same quantities by two
#: algorithms in double precision (measured worst 1.7e-15 relative to max(1, |entry|))
FRAME_TOL = 1e-12
LOOP_ARMS = tuple(a for a in DERIVATIVE_ARMS if a != "serial")


def _state_of(name: str, seed: int):
    robot = robot_of(name)
    rng = np.random.default_rng(seed)
    n = robot.n_u
    st = ReducedDynamics(robot).inverse_dynamics(state_u(name, rng), rng.normal(size=n),
                                                 rng.normal(size=n), check_limits=False)
    return robot, st.s, st.ds, st.dds


def _close(a, b) -> float:
    return float(np.abs(a - b).max() / max(1.0, float(np.abs(b).max())))


@pytest.mark.property
@pytest.mark.parametrize("name", LOOP_ARMS)
@pytest.mark.parametrize("pass_", ["rnea", "kinematics"])
def test_frame_derivatives_are_pinocchios(name, pass_):
    """ClosureFrames.gather (compiled, from the world kinematics) gives Pinocchio's own LOCAL
    frame derivatives and rotations, and the rows' B, A, Gv computed from either agree: on
    every example arm with loops (point planar, point spatial, 6d), after either of
    Pinocchio's derivative passes the package uses."""
    for seed in range(2):
        robot, s, ds, dds = _state_of(name, seed)
        model, data = robot.model, robot.model.createData()
        if pass_ == "rnea":
            pin.computeRNEADerivatives(model, data, s, ds, dds)
        else:
            pin.computeForwardKinematicsDerivatives(model, data, s, ds, dds)
        cf = ClosureFrames(robot)
        cf.gather(model, data)
        ref = frame_acceleration_derivatives(model, data, cf.frames)
        for got, want in zip((cf.vdq, cf.adq, cf.adv, cf.jac, cf.rot), ref):
            assert _close(got, want) <= FRAME_TOL
        pinocchio_route = ClosureFrames(robot)
        pinocchio_route.vdq[:], pinocchio_route.adq[:], pinocchio_route.adv[:] = ref[:3]
        pinocchio_route.jac[:], pinocchio_route.rot[:] = ref[3:]
        for c in (cf, pinocchio_route):
            closure_row_derivatives.py_func(c.rows6, c.loop_rows, c.rot, c.fd, ds, dds, c.bag,
                                            c.Q, c.j_rel)
        for part in ("B", "A", "Gv"):
            assert _close(getattr(cf, part), getattr(pinocchio_route, part)) <= FRAME_TOL


def test_frame_derivatives_without_views_of_pinocchio_vectors(monkeypatch):
    """Where no view of data.ov, oa, oMi can be made, the copies give the same numbers."""
    robot, s, ds, dds = _state_of("forging", 0)
    model, data = robot.model, robot.model.createData()
    pin.computeRNEADerivatives(model, data, s, ds, dds)
    cf = ClosureFrames(robot)
    cf.gather(model, data)
    monkeypatch.setattr(closure_derivatives, "element_view", lambda *a, **k: None)
    copied = ClosureFrames(robot)
    copied.gather(model, data)
    for part in ("vdq", "adq", "adv", "jac", "rot"):
        assert np.array_equal(getattr(copied, part), getattr(cf, part))


@pytest.mark.hostile
def test_a_joint_of_several_velocities_is_refused():
    """The frame-derivative formulas take 1-DoF joints: a spherical joint is named, not
    differentiated wrongly."""
    model = pin.Model()
    model.addJoint(0, pin.JointModelSpherical(), pin.SE3.Identity(), "ball")
    robot = SimpleNamespace(model=model, loops=[], n_constraints=0)
    with pytest.raises(HybridPinError, match="'ball' has 3 velocity coordinates"):
        ClosureFrames(robot)
