"""Tests of hybrid_pin.symbolic.model: the symbolic model against Pinocchio.

Oracles: ``scripts/compare_symbolic.py`` (the symbolic and the Pinocchio models of the same
description, and the paper's printed entries), the Christoffel form of the Coriolis term."""

from __future__ import annotations

import dataclasses
import importlib.util
import json

import numpy as np
import pytest
import sympy as sp
from _arms import ROOT

import hybrid_pin as hp
from hybrid_pin import examples
from hybrid_pin.symbolic import build_symbolic_model

SCRIPT = ROOT / "scripts" / "compare_symbolic.py"
#: symbolic vs Pinocchio, relative to max(1, |ref|): both are exact, only rounding differs
TOL = 1e-9
SEED = 7


def _load_script():
    spec = importlib.util.spec_from_file_location("compare_symbolic", SCRIPT)
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


@pytest.fixture(scope="module")
def compare_script():
    return _load_script()


@pytest.mark.parametrize("arm", ["A", "B", "C", "D", "A_cylinder"])
def test_comparison_passes_on_example_arms(compare_script, arm, arm_a):
    res = compare_script.compare(arm, samples=3, symbolic=arm_a[2] if arm == "A" else None)
    failed = [r["quantity"] for r in res["symbolic"] if not r["pass"]]
    assert res["pass"], failed
    assert {r["quantity"] for r in res["symbolic"]} >= {"R", "M_bar", "C_bar u_dot", "G_bar",
                                                        "tau_u", "J_u", "J_z"}


def test_comparison_fails_when_a_loop_length_changes(compare_script):
    spec = hp.spec_from_dict(examples.single_loop_arm("A"))
    k2 = spec.link("k2")
    xyz = k2.joint.origin.xyz
    moved = dataclasses.replace(k2, joint=dataclasses.replace(
        k2.joint, origin=dataclasses.replace(k2.joint.origin, xyz=(xyz[0] + 0.01, *xyz[1:]))))
    links = tuple(moved if lk.name == "k2" else lk for lk in spec.links)
    wrong = dataclasses.replace(spec, links=links)
    res = compare_script.compare("A", samples=3, spec_override=wrong)
    failed = {r["quantity"] for r in res["symbolic"] if not r["pass"]}
    assert not res["pass"]
    assert {"residual", "R", "tau_u"} <= failed


@pytest.mark.hostile
def test_a_6d_robot_is_refused_with_the_reason_not_a_traceback(compare_script, tmp_path, capsys):
    """The symbolic model has point closures only: the script names the loop and exits 2."""
    path = tmp_path / "arm_6d.yaml"
    path.write_text(json.dumps(examples.set_closure_kind(examples.single_loop_arm("A"), "6d")))
    assert compare_script.main(["--robot", str(path), "--samples", "1"]) == 2
    err = capsys.readouterr().err
    assert "loop 'fourbar'" in err and "'6d'" in err and "Traceback" not in err


def test_forging_comparison_lists_only_excluded_paper_entries(compare_script, forging_sm):
    res = compare_script.compare("forging", samples=4, symbolic=forging_sm)
    assert res["pass"], [r for r in res["symbolic"] if not r["pass"]]
    paper = compare_script.load_paper()
    listed = {r["excluded_as"] for r in res["paper"]["disagreements"]}
    assert listed <= set(paper.EXCLUDED)
    assert "omega_9 z component" in listed and compare_script.JZ_KEY in listed
    json.dumps(res)  # the result is JSON-serialisable


def test_rows_and_orders_match_the_pinocchio_model(arm_a):
    _, robot, sm = arm_a
    assert sm.joint_names == tuple(robot.model.names[1:])
    assert sm.u_names == robot.u_names and sm.z_names == robot.z_names
    for lp in robot.loops:
        np.testing.assert_allclose(sm.rows[lp.name], lp.rows, atol=1e-12)


def test_coriolis_equals_christoffel_form(arm_a):
    """C ṡ from the per-body Lagrange form equals Σ Γ_ijk ṡ_j ṡ_k of M (Christoffel)."""
    _, robot, sm = arm_a
    s_vec, ds_vec = sp.Matrix(sm.s), sp.Matrix(sm.ds)
    n = sm.nq
    dM = [sm.M.diff(q) for q in sm.s]
    c = [sum(sp.Rational(1, 2) * (dM[k][i, j] + dM[j][i, k] - dM[i][j, k])
             * ds_vec[j] * ds_vec[k] for j in range(n) for k in range(n)) for i in range(n)]
    f = sp.lambdify([s_vec, ds_vec], c, "numpy", cse=True)
    rng = np.random.default_rng(SEED)
    for _ in range(3):
        s = robot.assemble(rng.uniform(-1.0, 1.0, robot.n_u))
        ds = robot.velocity(s, rng.normal(size=robot.n_u))
        ref = np.array(f(s, ds), dtype=float)
        got = sm.compute_coriolis(s, ds)
        assert np.abs(got - ref).max() <= TOL * max(1.0, np.abs(ref).max())


def test_6d_closure_is_rejected_naming_the_loop():
    spec = hp.spec_from_dict(examples.set_closure_kind(examples.single_loop_arm("A"), "6d"))
    with pytest.raises(hp.HybridPinError, match="fourbar"):
        build_symbolic_model(spec)


def test_bad_joint_order_is_rejected_naming_the_joints(arm_a):
    spec, _, _ = arm_a
    with pytest.raises(hp.HybridPinError, match="qk2"):
        build_symbolic_model(spec, ["q1", "q2", "qk1", "q3"])


class _Draws:
    """A stand-in rng: uniform() returns the given values in turn (the trajectory's ends)."""

    def __init__(self, values):
        self.values = list(values)

    def uniform(self, lo, hi):
        return self.values.pop(0)


def test_a_trajectory_through_a_dead_centre_is_named_not_a_traceback(compare_script, capsys,
                                                                       monkeypatch):
    """Arm B's parallelogram has its change point at q2 = 0 (the crank parallel to the ground
    link O-G, both on the x axis): the straight line q2 = 0.4 -> -0.4 crosses it; the script
    names the loop and the sample, and main exits 2 with one line."""
    arm = examples.single_loop_arm("B")
    arm["main_links"][1]["joint"]["limits"] = {"lower": -0.4, "upper": 1.2}
    spec = hp.spec_from_dict(arm)
    robot = hp.build_robot(spec)
    ranges = [(0.0, 0.0), (-0.4, 1.2), (0.0, 0.0)]
    draws = _Draws([0.0, 0.4, 0.0, 0.0, -0.4, 0.0])  # a, then b
    with pytest.raises(compare_script.TrajectoryCrossesDeadCentre,
                       match=r"dead centre of loop 'parallelogram' near sample \d+") as info:
        compare_script.trajectory_states(spec, robot, ranges, 41, draws)
    assert 20 <= info.value.sample <= 21  # q2 = 0 is between samples 20 and 21 of 41

    def crossing(*args, **kwargs):
        raise info.value

    monkeypatch.setattr(compare_script, "compare", crossing)
    assert compare_script.main(["--robot", "B"]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "parallelogram" in err and "Traceback" not in err
