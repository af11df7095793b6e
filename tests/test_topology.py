"""Tests of hybrid_pin.topology: the loops on the tree, their rows and blocks of J_z."""

from __future__ import annotations

import numpy as np
import pytest
from _spatial import BIPOD_POSES, bennett, bipod, bipod_state

from hybrid_pin.exceptions import HybridPinError


@pytest.mark.hostile
@pytest.mark.usefixtures("budget")
def test_theta3_type_c_is_split_into_coupled_groups(theta3_c) -> None:
    """The mutation couples theta1 and theta3 (l2 now hangs from l31): one coupled group of
    two loops over four coordinates, between two single loops."""
    rob = theta3_c
    assert not rob.sequential
    groups = [sorted(lp.name for lp in lps) for lps, _ in rob.assembly_blocks]
    assert groups == [["theta2"], ["theta1", "theta3"], ["theta4"]]
    sizes = [len(cols) for _, cols in rob.assembly_blocks]
    assert sizes == [2, 4, 2]
    all_cols = np.concatenate([cols for _, cols in rob.assembly_blocks])
    assert sorted(all_cols.tolist()) == sorted(rob.z_idx.tolist())


@pytest.mark.hostile
@pytest.mark.usefixtures("budget")
def test_block_triangular_robot_keeps_one_loop_per_group(loaded_forging) -> None:
    """The forging robot's solve order is unchanged: one loop per group, its own z."""
    assert loaded_forging.sequential
    assert [lps for lps, _ in loaded_forging.assembly_blocks] == [(lp,) for lp in loaded_forging.loop_order]
    for (lp,), cols in loaded_forging.assembly_blocks:
        assert tuple(cols) == lp.own_z


def test_bennett_arm_keeps_the_angular_rows_and_checks_the_rest() -> None:
    """The spatial weld keeps [0 | I3] (3 rows for its 3 dependent joints), is flagged for the
    full check (the compiled engine evaluates it per state, but walks no trajectory of it) and
    stays out of the symbolic model."""
    from hybrid_pin.assembly.trajectory import walks

    rob = bennett()
    (lp,) = rob.loops
    assert not lp.planar and lp.full_check and rob.full_check_loops == (lp,)
    np.testing.assert_array_equal(lp.rows, np.hstack([np.zeros((3, 3)), np.eye(3)]))
    assert rob.n_constraints == len(rob.z_idx) == 3 and rob.sequential
    assert not walks(rob)
    assert rob.kernel.compiled is not None and rob.kernel.full_check
    from hybrid_pin.symbolic import build_symbolic_model

    with pytest.raises(HybridPinError, match="bennett"):
        build_symbolic_model(rob.spec)


def test_bipod_loops_share_their_dependent_joints() -> None:
    """Both loops' rows involve q2, q3 and a barrel angle: no loop can be solved alone."""
    rob = bipod()
    assert not rob.sequential
    s = bipod_state(*BIPOD_POSES[0])
    _, jz = rob.split_jacobian(s)
    shared = [rob.z_names.index(n) for n in ("q2", "q3")]
    for lp in rob.loops:
        assert np.linalg.matrix_rank(jz[lp.row_slice][:, shared]) == 2, lp.name
        assert np.count_nonzero(np.abs(jz[lp.row_slice]).max(axis=0) > 1e-9) == 3, lp.name
