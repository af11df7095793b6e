"""Tests of hybrid_pin.reduction.terms: the projected terms for any velocity map R.

Oracle: Pinocchio's own ``buildReducedModel`` of the UR5 with joints locked."""

from __future__ import annotations

import importlib.metadata
from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest
from _dynamics import N_STATES

from hybrid_pin.reduction import compute_projected_inverse_dynamics, compute_projected_terms

#: UR5 projected through R vs Pinocchio's reduced model: rounding (measured ~1e-16): ~1000x
SERIAL_REL_TOL = 1e-13


def _ur5_urdf() -> Path:
    try:
        dist = importlib.metadata.distribution("example-robot-data")
    except importlib.metadata.PackageNotFoundError:
        pytest.skip("example-robot-data is not installed (pip install example-robot-data)")
    path = Path(str(dist.locate_file(
        "cmeel.prefix/share/example-robot-data/robots/ur_description/urdf/ur5_robot.urdf")))
    if not path.exists():
        pytest.skip(f"UR5 URDF not found at {path}")
    return path


def test_ur5_projection_onto_locked_joints_is_the_reduced_model() -> None:
    """UR5 (no hybrid_pin records): projecting its dynamics with R = the columns of three free
    joints (the other three locked, ṡ = R u̇, Ṙ = 0) equals Pinocchio's own
    ``buildReducedModel`` with those joints locked: another model, another rnea."""
    model = pin.buildModelFromUrdf(str(_ur5_urdf()))
    data = model.createData()
    rng = np.random.default_rng(5)
    free = [1, 2, 4]                      # joint ids kept; 3, 5, 6 locked
    locked = [j for j in range(1, model.njoints) if j not in free]
    R = np.zeros((model.nv, len(free)))
    for k, j in enumerate(free):
        R[model.joints[j].idx_v, k] = 1.0
    zero = np.zeros(model.nv)
    worst = 0.0
    for _ in range(N_STATES):
        q = pin.randomConfiguration(model)
        reduced_model = pin.buildReducedModel(model, locked, q)
        rdata = reduced_model.createData()
        u = np.array([q[model.joints[j].idx_q] for j in free])
        du, ddu = rng.normal(size=3), rng.normal(size=3)
        expected = pin.rnea(reduced_model, rdata, u, du, ddu)
        tau_u = compute_projected_inverse_dynamics(model, data, q, R @ du, R @ ddu, R)
        _, m_bar, c_bar, g_bar, _ = compute_projected_terms(model, data, q, R @ du, R, zero)
        scale = float(np.max(np.abs(expected)))
        worst = max(worst, float(np.max(np.abs(tau_u - expected))) / scale,
                    float(np.max(np.abs(m_bar @ ddu + c_bar + g_bar - expected))) / scale)
    print(f"UR5 projection vs reduced model: rel {worst:.1e}")
    assert worst < SERIAL_REL_TOL
