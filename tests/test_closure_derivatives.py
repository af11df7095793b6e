"""Tests of hybrid_pin.closure_derivatives' views of Pinocchio's vectors (``element_view``).

The second-order terms themselves are tested through the derivatives they feed
(``tests/reduction/test_derivatives.py``: central differences, Pinocchio's KKT derivatives, a
mutation of B, A and Gv killed). Here the oracle is Pinocchio itself: the per-element arrays it
returns (``data.oMf[i].rotation``, ``fext[j].vector``) and its ``rnea`` with external forces built
one ``pin.Force`` at a time. No timing.
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest
from _derivatives import robot_of, state_u

from hybrid_pin.assembly import solve_assembly
from hybrid_pin.closure_derivatives import ClosureFrames, element_view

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


def test_closure_frames_gather_the_rotations_with_or_without_the_view():
    robot = robot_of("forging")
    data = robot.model.createData()
    s = solve_assembly(robot, state_u("forging", np.random.default_rng(5))).s
    pin.framesForwardKinematics(robot.model, data, s)
    ref = np.array([data.oMf[f].rotation for f in ClosureFrames(robot).frames])
    cf = ClosureFrames(robot)
    cf.gather_rotations(data)
    assert np.abs(cf.rot - ref).max() <= EXACT
    cf.views[id(data)] = (data, None)  # as where no view can be made
    cf.rot[:] = 0.0
    cf.gather_rotations(data)
    assert np.abs(cf.rot - ref).max() <= EXACT
