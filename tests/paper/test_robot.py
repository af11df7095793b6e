"""Tests of hybrid_pin.paper.robot: the shipped forging description and the paper's inputs."""

from __future__ import annotations

import numpy as np
from _arms import ROOT

from hybrid_pin.paper import forging_spec_path, paper_input


def test_shipped_description_is_the_canonical_one():
    """hybrid_pin/paper/forging.yaml (package data) is robots/forging/forging.yaml, byte for byte
    (refresh it with ``python scripts/generate_forging.py``)."""
    canonical = (ROOT / "robots" / "forging" / "forging.yaml").read_bytes()
    assert (ROOT / "hybrid_pin" / "paper" / "forging.yaml").read_bytes() == canonical
    assert forging_spec_path().read_bytes() == canonical  # what the studies load


def test_paper_input_derivatives() -> None:
    u, du, ddu = paper_input(np.array([0.0, 15.0]))
    np.testing.assert_allclose(u[-1], [np.pi, 0.25, 0.225, np.pi])
    np.testing.assert_allclose(du[0], [np.pi / 15, 0.01, 0.005, np.pi / 15])
    assert not ddu.any()
    u1, du1, _ = paper_input(3.0)
    assert u1.shape == du1.shape == (4,)
