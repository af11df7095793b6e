"""Descriptions and URDFs of the tests, and the edits that break them (shared helpers)."""

from __future__ import annotations

import copy
import dataclasses
import functools
import math
import re
import struct
from collections.abc import Callable
from pathlib import Path
from typing import Any

import yaml
from _arms import (
    EXAMPLE_BUILDERS,
    EXCAVATOR_YAML,
    FORGING_URDF,
    FORGING_YAML,
    ROOT,
    URDFPLUS_DATA,
    forging_yaml_path,
)
from lxml import etree

import hybrid_pin
from hybrid_pin import examples
from hybrid_pin.description.urdf_loops import UrdfRecords
from hybrid_pin.description.xacro_gen import HP_NAMESPACE
from hybrid_pin.spec import ArmSpec


def readme_arm() -> dict:
    """The arm of the guide's "Describing an arm" (docs/guide/describing.md; it was the
    README's until the docs site): its first YAML block."""
    text = (ROOT / "docs" / "guide" / "describing.md").read_text(encoding="utf-8")
    return yaml.safe_load(re.findall(r"```yaml\n(.+?)\n```", text, flags=re.S)[0])


def excavator_description() -> dict:
    return yaml.safe_load(EXCAVATOR_YAML.read_text())


def excavator_with_boom_stroke(lower: float, upper: float) -> dict:
    """The mini excavator with its boom cylinder's declared stroke [lower, upper] m; its loop
    closes only for strokes up to ~0.809 m (the closed form ``check`` prints), so [0.5, 1.5]
    m reaches past the closable end inside the declared range."""
    data = excavator_description()
    loop = next(lp for lp in data["loops"] if lp["name"] == "boom_cyl")
    loop["lk2"]["joint"]["limits"].update(lower=lower, upper=upper)
    return data


def with_hint(data: dict, loop: str, hint: dict) -> dict:
    out = copy.deepcopy(data)
    for lp in out["loops"]:
        if lp["name"] == loop:
            lp.pop("assembly_mode", None)
            lp["assembly_hint"] = hint
    return out


def mode_of(data: dict, loop: str) -> int:
    return next(lp for lp in data["loops"] if lp["name"] == loop).get("assembly_mode", 1)


def tilted_arm(axis: list[float]) -> dict:
    arm = examples.single_loop_arm("A", cylinder=True)
    arm["loops"][0]["lk1"]["joint"]["axis"] = axis
    return arm


def example_arm(case: str = "A") -> dict:
    """A fresh example description: A-D, A_cylinder or mixed_6d."""
    if case == "A_cylinder":
        return examples.single_loop_arm("A", cylinder=True)
    if case == "mixed_6d":
        return examples.set_closure_kind(examples.mixed_arm(), "6d")
    return examples.single_loop_arm(case)


def renamed(obj: Any, old: str, new: str) -> Any:
    """``obj`` with every string equal to ``old`` replaced by ``new`` (the example arms use
    each name once across links, joints and loops, so this renames one item everywhere)."""
    if isinstance(obj, dict):
        return {k: renamed(v, old, new) for k, v in obj.items()}
    if isinstance(obj, list):
        return [renamed(v, old, new) for v in obj]
    return new if obj == old else obj


def strict_parse(path: Path) -> etree._Element:
    """Parse with a strict lxml parser of the test's own (no recovery, no entities)."""
    parser = etree.XMLParser(recover=False, resolve_entities=False)
    return etree.parse(str(path), parser).getroot()


def edit_urdf_text(text: str, edit: Callable[[etree._Element], None], path: Path) -> Path:
    root = etree.fromstring(text.encode("utf-8"))
    edit(root)
    path.write_bytes(etree.tostring(root.getroottree(), xml_declaration=True, encoding="utf-8"))
    return path


def theta3_type_c() -> hybrid_pin.HybridRobot:
    """forging.yaml with one word changed: loop theta3 ``type: B`` -> ``C``."""
    data = forging_description()
    (lp,) = [lp for lp in data["loops"] if lp["name"] == "theta3"]
    assert lp["type"] == "B"
    lp["type"] = "C"
    return hybrid_pin.build_robot(hybrid_pin.spec_from_dict(data))


def with_loop_record(records: UrdfRecords, loop: str, **changes: Any) -> UrdfRecords:
    return dataclasses.replace(records, loops=tuple(
        dataclasses.replace(r, **changes) if r.loop == loop else r for r in records.loops))


def mutated_forging_urdf(tmp_path: Path, old: str, new: str, count: int = 1) -> Path:
    text = FORGING_URDF.read_text(encoding="utf-8")
    assert old in text
    out = tmp_path / "mutated.urdf"
    out.write_text(text.replace(old, new, count), encoding="utf-8")
    return out


#: longest error message accepted: the field, the quoted value (MAX_QUOTED) and the expectation
MAX_MESSAGE_CHARS = 1200

FORGING_PARSED: dict[str, Any] = {}


def forging_copy() -> dict[str, Any]:
    """A fresh copy of the forging robot's description (parsed once)."""
    if not FORGING_PARSED:
        FORGING_PARSED.update(yaml.safe_load(forging_yaml_path().read_text(encoding="utf-8")))
    return copy.deepcopy(FORGING_PARSED)


def check_message(exc: BaseException) -> None:
    assert len(str(exc)) <= MAX_MESSAGE_CHARS, f"message of {len(str(exc))} characters"


FOUR_BAR = URDFPLUS_DATA / "grbda_four_bar.urdf"
SIX_BAR = URDFPLUS_DATA / "grbda_six_bar.urdf"
GRBDA_LOOP = "constraint1"


def edit_urdf_file(src: Path, edit, dest: Path) -> Path:
    root = etree.parse(str(src)).getroot()
    edit(root)
    dest.write_bytes(etree.tostring(root, xml_declaration=True, encoding="utf-8"))
    return dest


def write_stl(path: Path) -> Path:
    """A one-triangle binary STL."""
    path.parent.mkdir(parents=True, exist_ok=True)
    with path.open("wb") as fh:
        fh.write(b"\0" * 80 + struct.pack("<I", 1))
        fh.write(struct.pack("<12fH", 0, 0, 1, 0, 0, 0, 0.1, 0, 0, 0, 0.1, 0, 0))
    return path


def forging_description_of_kind(kind: str = "point") -> dict:
    data = yaml.safe_load(FORGING_YAML.read_text(encoding="utf-8"))
    for lp in data["loops"]:
        lp["closure"]["kind"] = kind
    return data


def forging_description() -> dict:
    with forging_yaml_path().open(encoding="utf-8") as fh:
        return yaml.safe_load(fh)


BASE_DESCRIPTIONS: dict[str, Callable[[], dict]] = {
    "forging": forging_description,
    "A": lambda: examples.single_loop_arm("A"),
    "B": lambda: examples.single_loop_arm("B"),
    "C": lambda: examples.single_loop_arm("C"),
    "A_cylinder": lambda: examples.single_loop_arm("A", cylinder=True),
    "mixed": examples.mixed_arm,
}

FORGING_DESCRIPTION_CACHE: dict[str, dict] = {}


def base_description(name: str) -> dict:
    """A deep copy of a valid description (the forging YAML is parsed once)."""
    if name == "forging":
        if "forging" not in FORGING_DESCRIPTION_CACHE:
            FORGING_DESCRIPTION_CACHE["forging"] = forging_description()
        return copy.deepcopy(FORGING_DESCRIPTION_CACHE["forging"])
    return copy.deepcopy(BASE_DESCRIPTIONS[name]())


def set_at(path: tuple, value):
    """A mutation that sets ``data[path[0]][path[1]]... = value``."""

    def mutate(d: dict) -> None:
        node = d
        for key in path[:-1]:
            node = node[key]
        node[path[-1]] = value

    return mutate


#: (theta, d, a, alpha, joint type) of the hand-written 3-link DH arm
DH_ROWS = (
    (0.3, 0.4, 0.1, math.pi / 2, "revolute"),
    (-0.2, 0.05, 0.5, 0.0, "revolute"),
    (0.1, 0.2, 0.3, -math.pi / 3, "prismatic"),
)
DH_TOOL = (0.1, 0.02, -0.03)  # [m] tool point in the paper's frame O_3


def dh_arm_description() -> dict:
    links = []
    for i, (theta, d, a, alpha, kind) in enumerate(DH_ROWS, start=1):
        links.append({
            "name": f"l{i}",
            "joint": {"name": f"q{i}", "type": kind,
                      "dh": {"theta": theta, "d": d, "a": a, "alpha": alpha}},
            "inertial": {"mass": 1.0, "com": [-a / 2, 0.0, 0.0],
                         "shape": {"type": "sphere", "radius": 0.05}},
        })
    return {
        "name": "dh3",
        "main_links": links,
        "loops": [],
        "actuated": ["q1", "q2", "q3"],
        "end_effector": {"name": "tool", "link": "l3", "xyz": list(DH_TOOL)},
    }


@functools.cache
def spec_of_case(case: str) -> ArmSpec:
    if case == "forging":
        return hybrid_pin.load_spec(forging_yaml_path())
    if case == "mixed_6d":
        return hybrid_pin.spec_from_dict(examples.set_closure_kind(examples.mixed_arm(), "6d"))
    return hybrid_pin.spec_from_dict(EXAMPLE_BUILDERS[case]())


URDFPLUS_FILES = ("four_bar", "six_bar")


def urdfplus_path(name: str) -> Path:
    return URDFPLUS_DATA / f"{name}.urdf"


HP = f"{{{HP_NAMESPACE}}}"


CRANK, COUPLER = 0.2, 0.6  # [m] the slider-crank's crank and coupler lengths


def slider_crank_arm(mode: int, kind: str = "point") -> dict:
    """An in-line slider-crank on the world (type B): crank l2 (q2, driven) at the origin,
    coupler k2 on the crank pin, slider k1 (qk1) along x through the crank's pivot, all joints
    about [0, -1, 0]; its loop ``piston`` closed by ``kind`` in ``mode``."""
    y = [0.0, -1.0, 0.0]

    def body(mass: float, length: float) -> dict:
        return {"mass": mass, "com": [length / 2, 0, 0],
                "shape": {"type": "box", "size": [length, 0.1, 0.1]}}

    spec = {
        "name": "slider_crank", "actuated": ["q2"],
        "end_effector": {"name": "wrist", "link": "k1", "xyz": [0, 0, 0]},
        "main_links": [{"name": "l2", "joint": {"name": "q2", "type": "revolute",
                                                "origin": {"xyz": [0, 0, 0]}, "axis": y},
                        "inertial": body(2.0, CRANK)}],
        "loops": [{
            "name": "piston", "type": "B", "base": "world", "link": "l2",
            "lk1": {"name": "k1", "joint": {"name": "qk1", "type": "prismatic",
                                            "origin": {"xyz": [0, 0, 0]}, "axis": [1, 0, 0],
                                            "limits": {"lower": -0.9, "upper": 0.9}},
                    "inertial": body(1.0, 0.1)},
            "lk2": {"name": "k2", "joint": {"name": "qk2", "type": "revolute",
                                            "origin": {"xyz": [CRANK, 0, 0]}, "axis": y},
                    "inertial": body(1.5, COUPLER)},
            "closure": {"joint": "wrist_pin", "kind": "point", "axis": y,
                        "predecessor": {"xyz": [0, 0, 0]}, "successor": {"xyz": [COUPLER, 0, 0]}},
            "assembly_mode": mode}],
    }
    return examples.set_closure_kind(spec, kind)
