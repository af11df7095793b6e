"""Fixtures of the description tests."""

from __future__ import annotations

from pathlib import Path

import pytest
from _descriptions import example_arm, spec_of_case

import hybrid_pin


@pytest.fixture(scope="module")
def arm_urdf_text(tmp_path_factory) -> str:
    """The URDF of example arm A (read-only for the tests)."""
    urdf, _ = hybrid_pin.write_urdf(hybrid_pin.spec_from_dict(example_arm("A")),
                                    tmp_path_factory.mktemp("a") / "a.urdf")
    return urdf.read_text(encoding="utf-8")


@pytest.fixture(scope="module")
def forging_urdf(tmp_path_factory) -> Path:
    """The forging robot's generated URDF (read-only for the tests)."""
    urdf, _ = hybrid_pin.write_urdf(spec_of_case("forging"), tmp_path_factory.mktemp("f") / "f.urdf")
    return urdf
