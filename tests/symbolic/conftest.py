"""Fixtures of the symbolic-model tests.

The symbolic models are built once per session (sympy takes ~2 s for arm A, ~15 s for the
forging robot); ``tests/conftest.py`` hands every module of this folder to one xdist worker,
so one worker builds them once. A :class:`SymbolicModel` is not changed by the tests that read
it (they evaluate and export it); a test that needs another build calls
``build_symbolic_model`` itself."""

from __future__ import annotations

import pytest

import hybrid_pin as hp
from hybrid_pin import examples
from hybrid_pin.symbolic import build_symbolic_model, export_latex


@pytest.fixture(scope="session")
def arm_a():
    """(spec, robot, symbolic model) of example arm A, in the Pinocchio model's orders."""
    spec = hp.spec_from_dict(examples.single_loop_arm("A"))
    robot = hp.build_robot(spec)
    sm = build_symbolic_model(spec, list(robot.model.names[1:]), list(robot.z_names))
    return spec, robot, sm


@pytest.fixture(scope="session")
def forging_sm():
    """The forging robot's symbolic model, built as ``scripts/compare_symbolic.py`` builds it
    (the packaged description, the Pinocchio model's joint and z orders)."""
    spec = examples.example_spec("forging")
    robot = hp.build_robot(spec)
    return build_symbolic_model(spec, list(robot.model.names[1:]), list(robot.z_names))


@pytest.fixture(scope="session")
def arm_a_tex(arm_a, tmp_path_factory) -> str:
    """The LaTeX export of :func:`arm_a`'s model (written to a file, read back), once per
    session: test_export.py and test_latex.py check the same text (~4 s of CPU)."""
    return export_latex(arm_a[2], tmp_path_factory.mktemp("tex_A") / "model.tex").read_text(
        encoding="utf-8")
