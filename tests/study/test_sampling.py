"""Tests of hybrid_pin.study.sampling: grid, Latin hypercube and random draws.

References: the grid's size is the product of the counts and its values are the linspace of
each range; a Latin hypercube has exactly one sample per stratum of every parameter (checked
by counting); random/LHS draws are reproducible from the seed."""

from __future__ import annotations

import copy
import itertools

import numpy as np
import pytest
from _studies import FOOT_X, foot_x_study_raw

from hybrid_pin.exceptions import StudyError
from hybrid_pin.study import candidate_count, candidates, study_from_dict
from hybrid_pin.study.sampling import MAX_CANDIDATES


def test_a_huge_grid_is_refused_without_building_it():
    params = [{"name": f"p{k}", "path": "gravity[2]", "range": [0.0, 1.0], "count": 1000}
              for k in range(3)]
    params = [dict(p, path=path) for p, path in zip(params, ("gravity[0]", "gravity[1]",
                                                            "gravity[2]"))]
    with pytest.raises(StudyError, match=str(MAX_CANDIDATES)):
        study_from_dict(foot_x_study_raw(parameters=params))


def test_grid_is_the_product_of_the_axes():
    params = [{"name": "a", "path": FOOT_X, "range": [0.4, 0.6], "count": 3},
              {"name": "b", "path": "loops[boom_cyl].closure.successor.xyz[0]",
               "values": [0.9, 1.1]},
              {"name": "c", "path": "loops[boom_cyl].lk1.joint.origin.xyz[2]",
               "range": [-0.35, -0.25], "count": 2}]
    study = study_from_dict(foot_x_study_raw(parameters=params))
    cands = candidates(study)
    want = list(itertools.product(np.linspace(0.4, 0.6, 3), [0.9, 1.1], [-0.35, -0.25]))
    assert [c.values for c in cands] == [tuple(map(float, w)) for w in want]
    assert [c.index for c in cands] == list(range(12))
    assert candidate_count(study) == 12
    assert len({c.key for c in cands}) == 12


@pytest.mark.parametrize("method", ["lhs", "random"])
def test_lhs_and_random_are_seeded_and_in_range(method):
    params = [{"name": "a", "path": FOOT_X, "range": [0.4, 0.6]},
              {"name": "b", "path": "loops[boom_cyl].closure.successor.xyz[0]",
               "values": [0.9, 1.0, 1.1, 1.2]},
              {"name": "c", "path": "loops[boom_cyl].lk1.joint.origin.xyz[2]",
               "distribution": {"type": "normal", "mean": -0.3, "std": 0.01}}]
    n = 40
    raw = foot_x_study_raw(parameters=params, sampling={"method": method, "samples": n, "seed": 7})
    v1 = np.array([c.values for c in candidates(study_from_dict(raw))])
    v2 = np.array([c.values for c in candidates(study_from_dict(copy.deepcopy(raw)))])
    v3 = np.array([c.values for c in candidates(study_from_dict(
        dict(raw, sampling={"method": method, "samples": n, "seed": 8})))])
    assert v1.shape == (n, 3)
    assert candidate_count(study_from_dict(raw)) == n
    assert np.array_equal(v1, v2)
    assert not np.array_equal(v1, v3)
    assert np.all((0.4 <= v1[:, 0]) & (v1[:, 0] <= 0.6))
    assert set(v1[:, 1]) <= {0.9, 1.0, 1.1, 1.2}
    assert abs(np.mean(v1[:, 2]) + 0.3) < 0.01  # 40 draws of std 0.01: mean within 6 sigma
    if method == "lhs":  # one sample per stratum of each parameter
        strata = np.floor((v1[:, 0] - 0.4) / 0.2 * n).astype(int)
        assert sorted(strata) == list(range(n))
        counts = [int(np.sum(v1[:, 1] == v)) for v in (0.9, 1.0, 1.1, 1.2)]
        assert counts == [10, 10, 10, 10]


def test_equal_values_are_separate_candidates():
    """LHS over a list draws repeated values: each draw is its own candidate and key."""
    params = [{"name": "lug_x", "path": "loops[boom_cyl].closure.successor.xyz[0]",
               "values": [0.9, 1.1]}]
    cands = candidates(study_from_dict(foot_x_study_raw(parameters=params, sampling={
        "method": "lhs", "samples": 6, "seed": 1})))
    assert len({c.values for c in cands}) == 2
    assert len({c.key for c in cands}) == 6
