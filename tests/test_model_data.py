"""Tests of hybrid_pin.model_data: a robot holds one model and one data of its own.

Oracle: the HybridModel itself (what a robot forwards is the model's own object) and
Pinocchio's data on a fresh ``createData`` (a robot's data belongs to its model)."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

from hybrid_pin.exceptions import HybridPinError
from hybrid_pin.model import HybridModel
from hybrid_pin.model_data import DATA_ATTRIBUTES, MODEL_ATTRIBUTES, ModelData
from hybrid_pin.robot import HybridRobot


def test_every_public_attribute_of_the_model_is_forwarded(loaded_forging) -> None:
    """Nothing of the model is copied: a robot reads the model's own objects, and
    MODEL_ATTRIBUTES is every public attribute a HybridModel has, read from the model's own
    ``vars`` and properties (so a new one cannot be forgotten)."""
    model = loaded_forging.hybrid_model
    public = {n for n in vars(model) if not n.startswith("_")} | {
        n for n, v in vars(HybridModel).items() if isinstance(v, property)}
    assert public == set(MODEL_ATTRIBUTES)
    robot = ModelData(model)
    for name in MODEL_ATTRIBUTES:
        assert getattr(robot, name) is getattr(model, name) or \
            getattr(robot, name) == getattr(model, name), name
    u, z = np.arange(model.n_u) * 0.1, np.arange(model.nq - model.n_u) * 0.01
    np.testing.assert_array_equal(robot.s_from(u, z), model.s_from(u, z))
    assert robot.loop(model.loops[1].name) is model.loops[1]
    assert robot.loop_at_row(model.loops[1].row_slice.start) is model.loops[1]


def test_a_robot_s_model_and_data_cannot_be_replaced(loaded_forging) -> None:
    """The model and the data are read-only attributes of the robot."""
    robot = ModelData(loaded_forging.hybrid_model)
    for name in (*DATA_ATTRIBUTES, *MODEL_ATTRIBUTES):
        with pytest.raises(AttributeError, match=rf"robot's '{name}' is its model's or its data's"):
            setattr(robot, name, None)
    robot.note = "a caller's own attribute"  # other names stay the caller's
    assert robot.note == "a caller's own attribute"


def test_each_robot_has_a_data_of_its_model(loaded_forging) -> None:
    """A new robot on a model gets a new data, shaped as a fresh ``pin.Data`` of it."""
    model = loaded_forging.hybrid_model
    a, b = ModelData(model), ModelData(model)
    assert a.hybrid_model is b.hybrid_model and a.hybrid_data is not b.hybrid_data
    fresh = model.model.createData()
    assert len(a.data.oMf) == len(fresh.oMf) == model.model.nframes
    assert a.zero_v.shape == (model.model.nv,) and not np.any(a.zero_v)
    assert len(a.constraint_datas) == len(model.constraint_models) == len(model.loops)
    assert all(isinstance(cd, pin.RigidConstraintData) for cd in a.constraint_datas)
    assert repr(a).startswith("ModelData(") and repr(loaded_forging).startswith("HybridRobot(")


@pytest.mark.hostile
@pytest.mark.usefixtures("budget")
def test_a_robot_of_something_else_than_a_model_is_refused(loaded_forging) -> None:
    """The old call ``HybridRobot(pin_model, records, ...)`` and a ``pin.Model`` alone: the
    error names what is expected and how to build it."""
    with pytest.raises(HybridPinError, match=r"HybridRobot\(hybrid_model\) takes a "
                                             r"hybrid_pin.model.HybridModel, got Model: build it"):
        HybridRobot(loaded_forging.model)
    with pytest.raises(TypeError):
        HybridRobot(loaded_forging.model, loaded_forging.records)  # type: ignore[call-arg]
