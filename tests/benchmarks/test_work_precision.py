"""Tests of hybrid_pin.benchmarks.work_precision (section 7): ours and MuJoCo's simulation of
the same 1 s. No timing is asserted: the oracles are MuJoCo (an independent simulator on our
export) and RK4's order of convergence."""

from __future__ import annotations

import pytest

from hybrid_pin.benchmarks import load_case
from hybrid_pin.benchmarks import work_precision as wp

pytest.importorskip("mujoco")

#: MuJoCo's soft loops (solimp 0.9999) leave ~2e-7 between its converged state and the rigid
#: one; the section's own accuracy asked is 1e-6
TOL_MUJOCO_VS_OURS = wp.ACCURACY
#: RK4 halving the step divides the error by ~2⁴ = 16; between 8 and 32 allows for the
#: pre-asymptotic part at dt 40 ms
ORDER_RATIO_RANGE = (8.0, 32.0)


def test_ours_converges_at_fourth_order_to_where_mujoco_converges(monkeypatch) -> None:
    """Our simulate at 40 and 20 ms: the error falls by ~16 (RK4) against our 0.25 ms reference,
    and MuJoCo's run of our export at a small step lands on that reference."""
    monkeypatch.setattr(wp, "QUICK_OUR_DTS", (0.04, 0.02))
    monkeypatch.setattr(wp, "QUICK_MUJOCO_DTS", (1e-3,))
    monkeypatch.setattr(wp, "QUICK_MUJOCO_REF_DT", 2.5e-4)
    _, robot = load_case("forging")
    out = wp.bench_work_precision(robot, rounds=1, quick=True)
    assert out["mujoco_ref_vs_ours"] < TOL_MUJOCO_VS_OURS
    coarse, fine = (r["error"] for r in out["hybrid_pin"]["rows"])
    assert ORDER_RATIO_RANGE[0] < coarse / fine < ORDER_RATIO_RANGE[1]
    targets = wp.evaluate_work_precision(out)
    assert len(targets) == 1 and targets[0]["pass"] in (True, False)


def test_no_step_reaching_the_accuracy_is_a_miss() -> None:
    """When no step of a simulator reaches the accuracy there is no ratio, and the target is a
    MISS (never a ratio from a step that was not accurate enough)."""
    rows = [{"dt": 0.01, "error": 10 * wp.ACCURACY, "wall_ms": 1.0}]
    section = {"hybrid_pin": {"needed": wp.needed_step(rows)}, "ratio": None}
    assert section["hybrid_pin"]["needed"] is None
    (target,) = wp.evaluate_work_precision(section)
    assert not target["pass"]
