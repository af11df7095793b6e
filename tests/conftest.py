"""Session-wide fixtures: the forging robot and the example arms, each built once.

Fixture names are shared by every test module: ``forging_robot``, ``example_specs``,
``example_robots``, ``cylinder_arm_yaml``, ``cylinder_arm`` and ``compiled_off``. Spec dicts handed out by
``example_specs`` are the session's copies: tests that mutate a spec must ``copy.deepcopy``
it first.
"""

from __future__ import annotations

from pathlib import Path

import pytest
from _arms import compiled_switched_off

import hybrid_pin
from hybrid_pin import examples

#: example arm name -> builder of its description (a fresh dict per call)
EXAMPLE_BUILDERS = {
    "A": lambda: examples.single_loop_arm("A"),
    "B": lambda: examples.single_loop_arm("B"),
    "C": lambda: examples.single_loop_arm("C"),
    "D": lambda: examples.single_loop_arm("D"),
    "A_cylinder": lambda: examples.single_loop_arm("A", cylinder=True),
    "mixed": examples.mixed_arm,
}
EXAMPLE_NAMES = tuple(EXAMPLE_BUILDERS)

FORGING_YAML = Path("robots") / "forging" / "forging.yaml"


def repo_root() -> Path:
    """The repository's root directory (the parent of ``tests/``)."""
    return Path(__file__).resolve().parent.parent


def forging_yaml_path() -> Path:
    """Absolute path of the forging robot's description."""
    return repo_root() / FORGING_YAML


@pytest.fixture(scope="session")
def forging_robot() -> hybrid_pin.HybridRobot:
    """The paper's forging robot, loaded from its YAML description once per session."""
    return hybrid_pin.load(forging_yaml_path())


@pytest.fixture(scope="session")
def example_specs() -> dict[str, dict]:
    """Example arm descriptions (plain dicts) keyed by A, B, C, D, A_cylinder, mixed."""
    return {name: build() for name, build in EXAMPLE_BUILDERS.items()}


@pytest.fixture(scope="session")
def example_robots(example_specs: dict[str, dict]) -> dict[str, hybrid_pin.HybridRobot]:
    """The example arms built with :func:`hybrid_pin.build_robot`, keyed like ``example_specs``."""
    return {
        name: hybrid_pin.build_robot(hybrid_pin.spec_from_dict(spec))
        for name, spec in example_specs.items()
    }


@pytest.fixture(scope="session")
def cylinder_arm_yaml(tmp_path_factory) -> Path:
    """The type-A cylinder example arm written as a YAML description (the designer commands'
    input in test_workspace and test_designer_cli)."""
    import yaml

    path = tmp_path_factory.mktemp("cylinder_arm") / "arm.yaml"
    path.write_text(yaml.safe_dump(examples.single_loop_arm("A", cylinder=True)))
    return path


@pytest.fixture(scope="session")
def cylinder_arm(cylinder_arm_yaml) -> hybrid_pin.HybridRobot:
    """The robot of :func:`cylinder_arm_yaml`, loaded from the file."""
    return hybrid_pin.load(cylinder_arm_yaml)


@pytest.fixture
def compiled_off(monkeypatch):
    """The test runs with HYBRID_PIN_COMPILED=0 (see ``_arms.compiled_switched_off``)."""
    with compiled_switched_off(monkeypatch):
        yield

