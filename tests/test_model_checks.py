"""Tests of hybrid_pin.model_checks: records and models checked however they were made.

Every input below once crashed (an IndexError, a LinAlgError, "Several frames match") or hung;
each must now give a typed error naming the loop or joint."""

from __future__ import annotations

import dataclasses

import numpy as np
import pinocchio as pin
import pytest
from _arms import FORGING_URDF
from _descriptions import mutated_forging_urdf, with_loop_record

import hybrid_pin
from hybrid_pin.exceptions import HybridPinError, MissingReferenceError, SpecError, UrdfLoopError
from hybrid_pin.model import HybridModel


@pytest.mark.hostile
@pytest.mark.usefixtures("budget")
def test_urdf_actuated_joint_listed_twice(tmp_path) -> None:
    path = mutated_forging_urdf(tmp_path, '<hp:joint name="q1"/>',
                                '<hp:joint name="q1"/>\n    <hp:joint name="q1"/>')
    with pytest.raises(HybridPinError, match=r"'q1'.*(listed twice|each joint once)"):
        hybrid_pin.load(path)
    # the model's own check, however the records were made
    forging = hybrid_pin.load(FORGING_URDF)
    recs = dataclasses.replace(forging.records, actuated=("q1", "q12", "q22", "q4", "q1"))
    with pytest.raises(SpecError, match=r"hp:actuated.*'q1'.*each joint once"):
        HybridModel(forging.hybrid_model._fresh_model(), recs, urdf_path=FORGING_URDF)


@pytest.mark.hostile
@pytest.mark.usefixtures("budget")
def test_urdf_loop_predecessor_equal_successor_is_rejected_at_load(tmp_path) -> None:
    path = mutated_forging_urdf(tmp_path, '<predecessor link="l12">', '<predecessor link="l2">')
    with pytest.raises(UrdfLoopError, match=r"loop '(theta1|m1)'.*same link 'l2'"):
        hybrid_pin.load(path)
    forging = hybrid_pin.load(FORGING_URDF)
    recs = with_loop_record(forging.records, "theta1", predecessor="l2")
    with pytest.raises(UrdfLoopError, match=r"loop 'theta1'.*same link 'l2'"):
        HybridModel(forging.hybrid_model._fresh_model(), recs, urdf_path=FORGING_URDF)


@pytest.mark.hostile
@pytest.mark.usefixtures("budget")
def test_loop_recorded_twice_is_rejected(loaded_forging) -> None:
    recs = dataclasses.replace(loaded_forging.records,
                               loops=loaded_forging.records.loops + loaded_forging.records.loops[:1])
    with pytest.raises(UrdfLoopError, match=r"loop 'theta1'.*second loop record"):
        HybridModel(loaded_forging.hybrid_model._fresh_model(), recs, urdf_path=FORGING_URDF)


@pytest.mark.hostile
@pytest.mark.usefixtures("budget")
@pytest.mark.parametrize("axis", [(0.0, 0.0, 0.0), (np.nan, 0.0, 0.0), (1e308, 0.0, 0.0)],
                         ids=["zero", "nan", "huge"])
def test_bad_loop_axis_names_the_loop(loaded_forging, axis) -> None:
    """Once `LinAlgError: SVD did not converge`; the URDF reader refuses these too (naming
    the line), the model checks records however they were made."""
    recs = with_loop_record(loaded_forging.records, "theta2", axis=axis)
    with pytest.raises(UrdfLoopError, match=r"loop 'theta2'.*axis"):
        HybridModel(loaded_forging.hybrid_model._fresh_model(), recs, urdf_path=FORGING_URDF)


@pytest.mark.hostile
@pytest.mark.usefixtures("budget")
def test_bad_loop_origin_names_the_loop(loaded_forging) -> None:
    rec = loaded_forging.loop("theta1").record
    bad = dataclasses.replace(rec.succ_origin, xyz=(np.nan, 0.0, 0.0))
    recs = with_loop_record(loaded_forging.records, "theta1", succ_origin=bad)
    with pytest.raises(UrdfLoopError, match=r"loop 'theta1'.*successor origin"):
        HybridModel(loaded_forging.hybrid_model._fresh_model(), recs, urdf_path=FORGING_URDF)


@pytest.mark.hostile
@pytest.mark.usefixtures("budget")
def test_missing_joint_with_whitespace_is_named(loaded_forging) -> None:
    """Once an IndexError (model.py:130): a listed joint the model lacks is named."""
    recs = dataclasses.replace(loaded_forging.records, actuated=("q1", "q 12", "q22", "q4"))
    with pytest.raises(MissingReferenceError, match=r"hp:actuated.*'q 12'.*'q12'"):
        HybridModel(loaded_forging.hybrid_model._fresh_model(), recs, urdf_path=FORGING_URDF)


@pytest.mark.hostile
@pytest.mark.usefixtures("budget")
def test_joint_named_like_a_link_names_both(tmp_path) -> None:
    """Once `Several frames match the filter`; the joint q2 renamed l3 (a link's name)."""
    text = FORGING_URDF.read_text(encoding="utf-8")
    text = text.replace('name="q2"', 'name="l3"')
    path = tmp_path / "clash.urdf"
    path.write_text(text, encoding="utf-8")
    with pytest.raises(HybridPinError, match=r"'l3'.*(link|links)"):
        hybrid_pin.load(path)
    # the model's own check (whatever built the records): names the joint and its child link
    model = pin.buildModelFromXML(text)
    recs = dataclasses.replace(hybrid_pin.load(FORGING_URDF).records,
                               dependent=(), actuated=("q1", "q12", "q22", "q4"))
    with pytest.raises(SpecError, match=r"joint 'l3'.*link 'l3'.*link 'l2'"):
        HybridModel(model, recs, urdf_path=path)


@pytest.mark.hostile
@pytest.mark.usefixtures("budget")
def test_huge_inertia_is_typed(loaded_forging) -> None:
    """Once a LinAlgError in the dynamics: an inertia of 1e308 is refused at build."""
    model = loaded_forging.hybrid_model._fresh_model()
    jid = model.getJointId("q2")
    old = model.inertias[jid]
    model.inertias[jid] = pin.Inertia(old.mass, old.lever, np.diag([1e308, 1.0, 1.0]))
    with pytest.raises(SpecError, match=r"inertial of the body of joint 'q2'"):
        HybridModel(model, loaded_forging.records, urdf_path=FORGING_URDF)


@pytest.mark.hostile
@pytest.mark.usefixtures("budget")
def test_non_finite_joint_placement_is_typed(loaded_forging) -> None:
    model = loaded_forging.hybrid_model._fresh_model()
    jid = model.getJointId("q3")
    model.jointPlacements[jid] = pin.SE3(np.eye(3), np.array([np.nan, 0.0, 0.0]))
    with pytest.raises(SpecError, match=r"joint 'q3'\.origin"):
        HybridModel(model, loaded_forging.records, urdf_path=FORGING_URDF)
