"""Tests of hybrid_pin.study.evaluate: one candidate, against independent routes.

* the candidate's model carries the value at its path (read back from the Pinocchio model);
* ``workspace_area`` on a polar map equals the closed-form area of the inscribed polygon
  (exact: 1e-12), and on the excavator agrees with the integral of |∂p/∂u₁ × ∂p/∂u₂| by the
  midpoint rule with central differences of ``robot.frame_position`` at per-state assemblies
  (both second-order discretisations of the same area: 1 % at 8 x 8 cells, measured 0.3 %);
* peak forces equal the extremes of per-state ``ReducedDynamics.inverse_dynamics`` at states
  assembled one by one (the evaluation uses the batch routes), with payload and tool force;
* constraints and typed errors become ``infeasible`` / ``error`` rows, never an exception."""

from __future__ import annotations

import numpy as np
import pytest
from _arms import EXCAVATOR_YAML

from hybrid_pin.reduction import ExternalLoad, ReducedDynamics
from hybrid_pin.study import build_candidate, candidates, evaluate_candidate, study_from_dict
from hybrid_pin.study.evaluate import workspace_area
from hybrid_pin.workspace import UNREACHABLE_ERRORS, compute_sweep_ranges

FOOT_X = "loops[boom_cyl].lk1.joint.origin.xyz[0]"
FIX = {"q1": 0.0, "q4": -0.5}
#: per-state vs batch inverse dynamics (both close the loops to ~1e-12)
FORCE_RTOL = 1e-9
#: triangle sum vs midpoint-rule integral at 8 x 8 cells (both O(h^2); measured 0.3 %)
AREA_RTOL = 0.01


def _study(parameters, **changes):
    raw = {"name": "t", "base": str(EXCAVATOR_YAML), "parameters": parameters,
           "evaluation": {"workspace": {"grid": 4, "fix": FIX}}}
    raw.update(changes)
    return study_from_dict(raw, here=EXCAVATOR_YAML.parent)  # a trajectory: beside the base


def test_the_candidate_model_has_the_value_at_its_path():
    study = _study([{"name": "foot_x", "path": FOOT_X, "values": [0.42, 0.58]}])
    for cand in candidates(study):
        robot = build_candidate(study, cand)
        jid = robot.model.getJointId("boom_pivot")
        assert robot.model.jointPlacements[jid].translation[0] == pytest.approx(
            cand.values[0], abs=1e-15)


@pytest.mark.parametrize("m", [3, 9, 40])
def test_area_of_a_polar_grid_is_the_inscribed_polygon(m):
    r = np.linspace(1.0, 2.0, 5)
    phi = np.linspace(0.0, np.pi / 2, m)
    R, P = np.meshgrid(r, phi, indexing="ij")
    U = np.column_stack([R.ravel(), P.ravel()])
    tool = np.column_stack([U[:, 0] * np.cos(U[:, 1]), U[:, 0] * np.sin(U[:, 1]),
                            np.zeros(len(U))])
    order = np.random.default_rng(0).permutation(len(U))  # rows in any order
    want = 0.5 * (2.0**2 - 1.0**2) * (m - 1) * np.sin(np.pi / 2 / (m - 1))
    got = workspace_area(tool[order], U[order], np.ones(len(U), bool), [r, phi])
    assert got == pytest.approx(want, rel=1e-12)
    # one unreachable corner removes the cells around it (here the corner cell only)
    reach = np.ones(len(U), bool)
    reach[0] = False  # r = 1, phi = 0
    cell = 0.5 * (r[1]**2 - r[0]**2) * np.sin(phi[1])
    assert workspace_area(tool, U, reach, [r, phi]) == pytest.approx(want - cell, rel=1e-12)


def test_excavator_area_against_the_integral():
    grid = 9
    study = _study([{"name": "foot_x", "path": FOOT_X, "values": [0.5]}],
                   evaluation={"workspace": {"grid": grid, "fix": FIX}},
                   metrics=["workspace_area"])
    (cand,) = candidates(study)
    row = evaluate_candidate(study, cand)
    assert row["status"] == "ok", row
    robot = build_candidate(study, cand)
    axes = compute_sweep_ranges(robot, grid, FIX)
    a, b = axes["boom_stroke"], axes["stick_stroke"]
    h1, h2 = (a[1] - a[0]) * 1e-4, (b[1] - b[0]) * 1e-4
    u = np.array([FIX["q1"], 0.0, 0.0, FIX["q4"]])

    def tip(x1, x2):
        u[1], u[2] = x1, x2
        return robot.frame_position(robot.assemble(u))

    total = 0.0
    for x1 in 0.5 * (a[1:] + a[:-1]):
        for x2 in 0.5 * (b[1:] + b[:-1]):
            d1 = (tip(x1 + h1, x2) - tip(x1 - h1, x2)) / (2 * h1)
            d2 = (tip(x1, x2 + h2) - tip(x1, x2 - h2)) / (2 * h2)
            total += np.linalg.norm(np.cross(d1, d2)) * (a[1] - a[0]) * (b[1] - b[0])
    print(f"area: triangles {row['workspace_area']:.6g} m^2, integral {total:.6g} m^2")
    assert row["workspace_area"] == pytest.approx(total, rel=AREA_RTOL)


def test_peak_forces_against_per_state_inverse_dynamics():
    tool_force = [0.0, 0.0, -800.0]
    study = _study([{"name": "foot_x", "path": FOOT_X, "values": [0.45]}],
                   evaluation={"workspace": {"grid": 4, "fix": FIX},
                               "trajectory": {"file": "dig.csv"},
                               "payload": 40.0, "tool_force": tool_force},
                   metrics=["peak_force", "min_sigma_jz"])
    (cand,) = candidates(study)
    row = evaluate_candidate(study, cand)
    assert row["status"] == "ok", row
    robot = build_candidate(study, cand)
    dyn = ReducedDynamics(robot)
    loads = [ExternalLoad(frame=robot.ee_name, force=tuple(tool_force), reference="world")]
    axes = compute_sweep_ranges(robot, 4, FIX)
    taus, sig = [], np.inf
    zero = np.zeros(4)
    for x1 in axes["boom_stroke"]:
        for x2 in axes["stick_stroke"]:
            u = np.array([FIX["q1"], x1, x2, FIX["q4"]])
            try:
                s = robot.assemble(u)
            except UNREACHABLE_ERRORS:
                continue
            taus.append(dyn.inverse_dynamics(u, zero, zero, guess=s, loads=loads,
                                             payload=40.0).tau_u)
            sig = min(sig, np.linalg.svd(robot.split_jacobian(s)[1], compute_uv=False)[-1])
    U, dU, ddU = study.evaluation.trajectory
    s = None
    for k in range(len(U)):
        r = dyn.inverse_dynamics(U[k], dU[k], ddU[k], guess=s, loads=loads, payload=40.0)
        s = r.s
        taus.append(r.tau_u)
        sig = min(sig, np.linalg.svd(robot.split_jacobian(s)[1], compute_uv=False)[-1])
    tau = np.array(taus)
    for k, name in enumerate(robot.u_names):
        scale = np.abs(tau[:, k]).max()
        assert row[f"push:{name}"] == pytest.approx(max(tau[:, k].max(), 0.0),
                                                    abs=FORCE_RTOL * scale)
        assert row[f"pull:{name}"] == pytest.approx(max(-tau[:, k].min(), 0.0),
                                                    abs=FORCE_RTOL * scale)
    assert row["min_sigma_jz"] == pytest.approx(sig, rel=1e-9)


def test_constraints_make_infeasible_rows():
    study = _study([{"name": "boom_effort", "path": "loops[boom_cyl].lk2.joint.limits.effort",
                     "values": [60000.0, 100.0]},
                    {"name": "boom_upper", "path": "loops[boom_cyl].lk2.joint.limits.upper",
                     "values": [0.6, 0.9]}],
                   constraints={"force_limits": True, "strokes_closable": True})
    rows = {(r["boom_effort"], r["boom_upper"]): r for r in
            (evaluate_candidate(study, c) for c in candidates(study))}
    assert rows[(60000.0, 0.6)]["status"] == "ok"
    weak = rows[(100.0, 0.6)]
    assert weak["status"] == "infeasible"
    assert "boom_stroke needs" in weak["violations"] and "100" in weak["violations"]
    assert weak["push:boom_stroke"] > 100.0
    long = rows[(60000.0, 0.9)]
    assert long["status"] == "infeasible"
    assert "boom_stroke limits" in long["violations"] and "closable" in long["violations"]


def test_a_candidate_made_invalid_is_an_error_row():
    study = _study([{"name": "boom_mass", "path": "main_links[boom].inertial.mass",
                     "values": [85.0, -1.0]}])
    ok, bad = (evaluate_candidate(study, c) for c in candidates(study))
    assert ok["status"] == "ok"
    assert bad["status"] == "error"
    assert bad["error_type"] == "InertiaError"
    assert "boom" in bad["error_message"] and "mass" in bad["error_message"]
    assert np.isnan(bad["workspace_area"]) and bad["seconds"] >= 0.0


def test_a_field_left_at_its_default_can_be_varied():
    """``limits`` of the boom joint q2 is not written in the excavator's description."""
    study = _study([{"name": "v2", "path": "main_links[boom].joint.limits.velocity",
                     "values": [0.7, 1.3]}])
    assert study.parameters[0].base_value is None
    for cand in candidates(study):
        model = build_candidate(study, cand).model
        iv = model.joints[model.getJointId("q2")].idx_v
        assert model.velocityLimit[iv] == cand.values[0]


def test_a_cylinder_pulling_beyond_its_pull_limit_is_infeasible():
    """Issue 26: the loader crane folded with 800 kg on the extended telescope: the fold
    cylinder pulls more than relief × π (bore² − rod²)/4 (written out here) though less than
    its push limit (what the old symmetric limit allowed); the effort ratio is the larger of
    push/push-limit and pull/pull-limit over the actuators, from the row's own push and pull."""
    import math

    from _arms import ROOT

    crane = ROOT / "robots" / "examples" / "loader_crane" / "loader_crane.yaml"
    study = study_from_dict({
        "name": "t", "base": str(crane),
        "parameters": [{"name": "relief", "path": "cylinders[fold].relief_pressure",
                        "values": [250e5]}],
        "evaluation": {"workspace": {"grid": 3, "fix": {"q_slew": 0.0, "q_tele": 1.5}},
                       "payload": 800.0},
        "metrics": ["peak_force"], "constraints": {"force_limits": True}}, here=crane.parent)
    (cand,) = candidates(study)
    row = evaluate_candidate(study, cand)
    area = {"lift_stroke": (0.11, 0.07), "fold_stroke": (0.10, 0.06)}
    bounds = {n: (250e5 * math.pi * (b**2 - r**2) / 4, 250e5 * math.pi * b**2 / 4)
              for n, (b, r) in area.items()}
    bounds |= {"q_slew": (12000.0, 12000.0), "q_tele": (20000.0, 20000.0)}
    pull_limit, push_limit = bounds["fold_stroke"]
    assert push_limit > row["pull:fold_stroke"] > pull_limit
    assert row["status"] == "infeasible"
    assert "fold_stroke needs" in row["violations"] and f"{-pull_limit:.6g}" in row["violations"]
    ratio = max(max(row[f"push:{n}"] / up, row[f"pull:{n}"] / lo) for n, (lo, up) in bounds.items())
    assert row["peak_effort_ratio"] == pytest.approx(ratio, rel=1e-12)
