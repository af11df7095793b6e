"""A slewing two-boom arm on two described hydraulic cylinders (``cylinders:``), as a mapping,
and the same arm with the two cylinders written out by hand as type-A loops (the oracle of
the expansion): shared by the tests of spec.cylinders, hydraulics and the CLI outputs."""

from __future__ import annotations

import copy
import math

STEEL = 7850.0  # [kg/m^3], the density the expansion states
LIFT = {"name": "lift", "base": "column", "link": "boom", "base_pin": [0.35, 0.0, 0.6],
        "link_pin": [1.0, 0.0, -0.25], "closed_length": 1.0, "stroke": 0.6, "bore": 0.11,
        "rod": 0.07, "relief_pressure": 250e5, "velocity": 0.2, "assembly_mode": -1}
FOLD = {"name": "fold", "base": "boom", "link": "outer", "base_pin": [1.3, 0.0, 0.3],
        "link_pin": [-0.35, 0.0, 0.15], "closed_length": 1.1, "stroke": 0.45, "bore": 0.10,
        "rod": 0.06, "relief_pressure": 250e5, "assembly_mode": 1}
BOOM_ORIGIN = [0.1, 0.0, 1.6]  # boom foot on the column [m]
OUTER_ORIGIN = [2.5, 0.0, 0.0]  # outer boom pivot on the boom [m]

ARM = {
    "name": "two_cyl", "gravity": [0.0, 0.0, -9.81],
    "actuated": ["q1", "lift_stroke", "fold_stroke"],
    "end_effector": {"name": "tip", "link": "outer", "xyz": [2.0, 0.0, 0.0]},
    "main_links": [
        {"name": "column",
         "joint": {"name": "q1", "type": "revolute", "origin": {"xyz": [0, 0, 0.5]},
                   "axis": [0, 0, 1], "limits": {"lower": -3, "upper": 3, "effort": 5e4}},
         "inertial": {"mass": 300.0, "com": [0, 0, 0.8],
                      "shape": {"type": "box", "size": [0.4, 0.4, 1.6]}}},
        {"name": "boom",
         "joint": {"name": "q2", "type": "revolute", "origin": {"xyz": BOOM_ORIGIN},
                   "axis": [0, -1, 0]},
         "inertial": {"mass": 150.0, "com": [1.25, 0, 0],
                      "shape": {"type": "box", "size": [2.5, 0.2, 0.3]}}},
        {"name": "outer",
         "joint": {"name": "q3", "type": "revolute", "origin": {"xyz": OUTER_ORIGIN},
                   "axis": [0, -1, 0]},
         "inertial": {"mass": 100.0, "com": [1.0, 0, 0],
                      "shape": {"type": "box", "size": [2.2, 0.15, 0.25]}}},
    ],
    "cylinders": [LIFT, FOLD],
}


def described() -> dict:
    """The arm with its two ``cylinders:`` entries (a fresh copy)."""
    return copy.deepcopy(ARM)


def hand_loop(cyl: dict, link_origin: list[float]) -> dict:
    """The type-A loop a designer would write for ``cyl`` by hand: barrel frame at the base
    pin turned about the pin axis (−y) onto the pin-to-pin line in the x-z plane, rod frame
    at closed length along x, a steel tube (wall bore/10, closed length long) and a steel rod
    ((closed + stroke)/2 long), push = relief · π bore²/4 as the stroke's effort."""
    bx, _, bz = cyl["base_pin"]
    px, _, pz = (link_origin[0] + cyl["link_pin"][0], 0.0, link_origin[2] + cyl["link_pin"][2])
    pitch = -math.atan2(pz - bz, px - bx)  # a turn about −y by θ is pitch −θ
    bore, rod, closed, stroke = cyl["bore"], cyl["rod"], cyl["closed_length"], cyl["stroke"]
    r_i, r_o = bore / 2, bore / 2 + 0.1 * bore
    rod_len = (closed + stroke) / 2
    m_barrel = STEEL * math.pi * (r_o**2 - r_i**2) * closed
    m_rod = STEEL * math.pi * (rod / 2) ** 2 * rod_len
    name = cyl["name"]
    loop = {
        "name": name, "type": "A", "base": cyl["base"], "link": cyl["link"],
        "lk1": {"name": f"{name}_barrel",
                "joint": {"name": f"{name}_pivot", "type": "revolute",
                          "origin": {"xyz": cyl["base_pin"], "rpy": [0.0, pitch, 0.0]},
                          "axis": [0, -1, 0]},
                "inertial": {"mass": m_barrel, "com": [closed / 2, 0, 0],
                             "shape": {"type": "tube", "radius": r_o, "inner_radius": r_i,
                                       "length": closed, "axis": "x"}}},
        "lk2": {"name": f"{name}_rod",
                "joint": {"name": f"{name}_stroke", "type": "prismatic",
                          "origin": {"xyz": [closed, 0, 0]}, "axis": [1, 0, 0],
                          "limits": {"lower": 0.0, "upper": stroke,
                                     "effort": cyl["relief_pressure"] * math.pi * bore**2 / 4,
                                     "velocity": cyl.get("velocity", 10.0)}},
                "inertial": {"mass": m_rod, "com": [-rod_len / 2, 0, 0],
                             "shape": {"type": "rod", "radius": rod / 2, "length": rod_len,
                                       "axis": "x"}}},
        "closure": {"joint": f"{name}_pin", "kind": "point", "axis": [0, -1, 0],
                    "predecessor": {"xyz": [0, 0, 0]}, "successor": {"xyz": cyl["link_pin"]}},
        "assembly_mode": cyl["assembly_mode"],
    }
    return loop


def hand_written() -> dict:
    """The same arm with both cylinders written as hand loops (no ``cylinders:``)."""
    arm = described()
    del arm["cylinders"]
    arm["loops"] = [hand_loop(LIFT, BOOM_ORIGIN), hand_loop(FOLD, OUTER_ORIGIN)]
    return arm
