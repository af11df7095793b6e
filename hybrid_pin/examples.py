"""Example arm descriptions: one minimal arm per loop type, a mixed arm, a serial arm, and two
arms beyond the planar block-triangular case (a spatial Bennett loop, a coupled bipod).

Every arm is a mapping ready for :func:`hybrid_pin.spec_from_dict` (the same structure as a YAML
file). The loops are planar crank-rocker four-bars (Grashof: s + l < p + q with the crank the
shortest link, driven at its ground pivot), so they close for every input angle and never
reach a dead centre; the type-B loop is an exact parallelogram (its input swings away from the
change points at 0 and π). All loop joints turn about the arm plane's normal ``[0, -1, 0]``.

Two examples leave that family on purpose, to test the branches the planar arms never reach:

* :func:`bennett_arm`: a spatial loop (a Bennett linkage, skew joint axes) closed by a ``6d``
  weld; its input/output relation has a closed form (:func:`bennett_output_angle`).
* :func:`coupled_arm`: two cylinders from the turntable to the forearm (a planar bipod); both
  loops run through the same dependent joints q2 and q3, so J_z is not block-triangular.
"""

from __future__ import annotations

import copy
import math
from typing import Any

from hybrid_pin.paper import forging_spec_path
from hybrid_pin.spec import load_spec, spec_from_dict

__all__ = ["single_loop_arm", "mixed_arm", "serial_arm", "chain_arm", "bennett_arm",
           "bennett_output_angle", "BENNETT", "coupled_arm", "LOOP_TYPES", "set_closure_kind",
           "EXAMPLE_NAMES", "example_spec"]

#: the paper's four loop types, one example arm each
LOOP_TYPES = ("A", "B", "C", "D")
Y = [0.0, -1.0, 0.0]
H = 0.3  # [m] height of the arm plane's pivots above the turntable


def _rod(name: str, length: float, mass: float, joint: dict, com_x: float | None = None,
         radius: float = 0.02) -> dict:
    return {
        "name": name,
        "joint": joint,
        "inertial": {"mass": mass, "com": [length / 2 if com_x is None else com_x, 0.0, 0.0],
                     "shape": {"type": "rod", "radius": radius, "length": length, "axis": "x"}},
    }


def _rev(name: str, xyz, rpy=(0.0, 0.0, 0.0), axis=None, limits=None) -> dict:
    j = {"name": name, "type": "revolute", "origin": {"xyz": list(xyz), "rpy": list(rpy)},
         "axis": list(axis or Y)}
    if limits:
        j["limits"] = dict(zip(("lower", "upper"), limits))
    return j


def _turntable() -> dict:
    return {
        "name": "l1",
        "joint": _rev("q1", (0, 0, 0), axis=[0, 0, 1], limits=(-3.1, 3.1)),
        "inertial": {"mass": 8.0, "com": [0, 0, 0.15],
                     "shape": {"type": "cylinder", "radius": 0.08, "length": 0.3, "axis": "z"}},
    }


def _loop(name: str, ltype: str, base: str, link: str, lk1: dict, lk2: dict, cut: str,
          pred_xyz, succ_xyz, mode: int = 1) -> dict:
    return {
        "name": name, "type": ltype, "base": base, "link": link, "lk1": lk1, "lk2": lk2,
        "closure": {"joint": cut, "kind": "point", "axis": Y,
                    "predecessor": {"xyz": list(pred_xyz)}, "successor": {"xyz": list(succ_xyz)}},
        "assembly_mode": mode,
    }


def single_loop_arm(loop_type: str, cylinder: bool = False) -> dict[str, Any]:
    """A three-dof arm (turntable q1, one loop, a distal joint q3) with one loop of a type.

    Args:
        loop_type: ``"A"``, ``"B"``, ``"C"`` or ``"D"``.
        cylinder: for type A, drive the loop with a hydraulic cylinder (prismatic rod) instead
            of a revolute crank.

    The ground link of the four-bar joins O = (0, 0, H) and G = (-0.4, 0, H) on l1.
    """
    t = loop_type
    main = [_turntable()]
    loops: list[dict] = []
    if t == "A":
        main.append(_rod("l2", 0.6, 4.0, _rev("q2", (0, 0, H))))
        if cylinder:
            lk1 = {"name": "k1", "joint": _rev("qk1", (-0.4, 0, H)),
                   "inertial": {"mass": 2.0, "com": [0.15, 0, 0],
                                "shape": {"type": "tube", "radius": 0.03, "inner_radius": 0.02,
                                          "length": 0.3, "axis": "x"}}}
            lk2 = _rod("k2", 0.3, 1.0, {"name": "qk2", "type": "prismatic",
                                        "origin": {"xyz": [0.35, 0, 0]}, "axis": [1, 0, 0],
                                        "limits": {"lower": 0.0, "upper": 0.25}}, com_x=-0.15)
            loops.append(_loop("cyl", "A", "l1", "l2", lk1, lk2, "mk", (0, 0, 0), (0.3, 0, 0)))
            actuated = ["q1", "qk2", "q3"]
        else:
            lk1 = _rod("k1", 0.1, 0.5, _rev("qk1", (-0.4, 0, H)))
            lk2 = _rod("k2", 0.35, 1.0, _rev("qk2", (0.1, 0, 0)))
            loops.append(_loop("fourbar", "A", "l1", "l2", lk1, lk2, "mk", (0.35, 0, 0),
                               (0.3, 0, 0)))
            actuated = ["q1", "qk1", "q3"]
        main.append(_rod("l3", 0.4, 2.0, _rev("q3", (0.6, 0, 0))))
    elif t == "B":
        main.append(_rod("l2", 0.5, 4.0, _rev("q2", (0, 0, H), limits=(0.2, 2.9))))
        lk1 = _rod("k1", 0.5, 1.0, _rev("qk1", (-0.4, 0, H)))           # parallel to l2
        lk2 = _rod("k2", 0.4, 1.5, _rev("qk2", (0.5, 0, 0)))             # level coupler
        loops.append(_loop("parallelogram", "B", "l1", "l2", lk1, lk2, "mk", (0.5, 0, 0),
                           (-0.4, 0, 0)))
        # the next main link hangs from the output link k2 (type B)
        main.append(_rod("l3", 0.4, 2.0, _rev("q3", (0, 0, 0))))
        actuated = ["q1", "q2", "q3"]
    elif t == "C":
        lk1 = _rod("k1", 0.1, 0.5, _rev("qk1", (0, 0, H)))               # crank at O
        main.append(_rod("l2", 0.6, 4.0, _rev("q2", (0.1, 0, 0))))       # coupler, on k1
        lk2 = _rod("k2", 0.3, 1.0, _rev("qk2", (-0.4, 0, H)))            # rocker at G
        loops.append(_loop("fourbar", "C", "l1", "l2", lk1, lk2, "mk", (0.3, 0, 0),
                           (0.35, 0, 0)))
        main.append(_rod("l3", 0.4, 2.0, _rev("q3", (0.6, 0, 0))))
        actuated = ["q1", "qk1", "q3"]
    elif t == "D":
        lk1 = _rod("k1", 0.1, 0.5, _rev("qk1", (0, 0, H)))               # crank at O
        main.append(_rod("l2", 0.35, 4.0, _rev("q2", (0.1, 0, 0))))      # coupler, on k1
        lk2 = _rod("k2", 0.3, 1.0, _rev("qk2", (0.35, 0, 0)))            # rocker, on l2
        loops.append(_loop("fourbar", "D", "l1", "l2", lk1, lk2, "mk", (0.3, 0, 0),
                           (-0.4, 0, H)))
        # type D: the next main link hangs from the output link k2
        main.append(_rod("l3", 0.4, 2.0, _rev("q3", (0.0, 0, 0))))
        actuated = ["q1", "qk1", "q3"]
    else:
        raise ValueError(f"loop_type {loop_type!r}; expected one of {LOOP_TYPES}")
    name = f"arm_{t}" + ("_cylinder" if cylinder else "")
    return {
        "name": name,
        "main_links": main,
        "loops": loops,
        "actuated": actuated,
        "end_effector": {"name": "tool", "link": "l3", "xyz": [0.4, 0.0, 0.0]},
    }


def mixed_arm() -> dict[str, Any]:
    """A five-link arm with one loop of each type A, B, C, D chained along it (u has 5 entries).

    A (cylinder) lifts l2 from l1; B (parallelogram) spans l2-l3 and carries a level link kb2;
    C hangs l4 on the crank kc1 of kb2; D hangs l5 on the crank kd1 of l4.
    """
    main = [_turntable()]
    main.append(_rod("l2", 0.6, 4.0, _rev("q2", (0, 0, H))))
    ka1 = {"name": "ka1", "joint": _rev("qa1", (-0.4, 0, H)),
           "inertial": {"mass": 2.0, "com": [0.15, 0, 0],
                        "shape": {"type": "tube", "radius": 0.03, "inner_radius": 0.02,
                                  "length": 0.3, "axis": "x"}}}
    ka2 = _rod("ka2", 0.3, 1.0, {"name": "qa2", "type": "prismatic",
                                 "origin": {"xyz": [0.35, 0, 0]}, "axis": [1, 0, 0],
                                 "limits": {"lower": 0.0, "upper": 0.25}}, com_x=-0.15)
    # l3 on l2 (elbow), parallelogram B: kb1 on l1 parallel to l2 is replaced by a short
    # parallelogram on l2: kb1 on l2 at 0.2, parallel to l3, coupler kb2 at l3's 0.3.
    main.append(_rod("l3", 0.5, 3.0, _rev("q3", (0.6, 0, 0), limits=(-2.9, -0.2))))
    kb1 = _rod("kb1", 0.3, 0.6, _rev("qb1", (0.4, 0, 0)))
    kb2 = _rod("kb2", 0.2, 0.8, _rev("qb2", (0.3, 0, 0)))
    # C: base kb2 (output of B) <- kc1 (crank at kb2's origin) <- l4 (coupler); rocker kc2 on kb2
    kc1 = _rod("kc1", 0.08, 0.3, _rev("qc1", (0.0, 0, 0)))
    main.append(_rod("l4", 0.4, 2.0, _rev("q4", (0.08, 0, 0))))
    kc2 = _rod("kc2", 0.25, 0.5, _rev("qc2", (0.2, 0, 0)))
    # D: base l4 <- kd1 (crank at l4's 0.4) <- l5 (coupler) <- kd2 (rocker) -> cut on l4
    kd1 = _rod("kd1", 0.06, 0.2, _rev("qd1", (0.4, 0, 0)))
    main.append(_rod("l5", 0.3, 1.0, _rev("q5", (0.06, 0, 0))))
    kd2 = _rod("kd2", 0.22, 0.3, _rev("qd2", (0.3, 0, 0)))
    loops = [
        _loop("A_cyl", "A", "l1", "l2", ka1, ka2, "ma", (0, 0, 0), (0.3, 0, 0)),
        _loop("B_par", "B", "l2", "l3", kb1, kb2, "mb", (0.3, 0, 0), (-0.2, 0, 0), mode=-1),
        _loop("C_fb", "C", "kb2", "l4", kc1, kc2, "mc", (0.25, 0, 0), (0.27, 0, 0)),
        _loop("D_fb", "D", "l4", "l5", kd1, kd2, "md", (0.22, 0, 0), (0.6, 0, 0)),
    ]
    main[2]["parent"] = "l2"
    return {
        "name": "arm_mixed",
        "main_links": main,
        "loops": loops,
        "actuated": ["q1", "qa2", "q3", "qc1", "qd1"],
        "end_effector": {"name": "tool", "link": "l5", "xyz": [0.3, 0.0, 0.0]},
    }


def serial_arm(n: int = 3) -> dict[str, Any]:
    """A serial arm with n revolute joints and no loops (for the loop-free limit)."""
    main = [_turntable()]
    for i in range(2, n + 1):
        origin = (0, 0, H) if i == 2 else (0.4, 0, 0)
        main.append(_rod(f"l{i}", 0.4, 2.0, _rev(f"q{i}", origin)))
    return {
        "name": f"serial_{n}",
        "main_links": main,
        "loops": [],
        "actuated": [f"q{i}" for i in range(1, n + 1)],
        "end_effector": {"name": "tool", "link": f"l{n}", "xyz": [0.4, 0, 0]},
    }


def chain_arm(m: int, n_main: int = 6, link_length: float = 0.3) -> dict[str, Any]:
    """A planar arm of max(n_main, m + 1) links whose first m elbows are driven by cylinders.

    Loop k (a type-A hydraulic cylinder) stands on main link l_k and pushes l_(k+1): barrel
    pivot B = (0.2 L, 0, 0.1) on l_k, rod tip pinned at (0.1, 0, 0.05) on l_(k+1), stroke
    |BM| = 0.2 m + q. Each loop's residual involves only its own cylinder and elbow, so J_z is
    block diagonal in loop order; the cost of a sample should grow linearly with m. u holds the
    turntable, the m strokes and the remaining main joints.
    """
    L = link_length
    n = max(n_main, m + 1)
    main = [_turntable()]
    for i in range(2, n + 1):
        origin = (0, 0, H) if i == 2 else (L, 0, 0)
        main.append(_rod(f"l{i}", L, 1.0, _rev(f"q{i}", origin)))
    loops = []
    for k in range(1, m + 1):
        base = f"l{k}"
        pivot = (-0.25, 0.0, H + 0.1) if k == 1 else (0.2 * L, 0.0, 0.1)
        barrel = {"name": f"b{k}", "joint": _rev(f"qb{k}", pivot),
                  "inertial": {"mass": 0.5, "com": [0.1, 0, 0],
                               "shape": {"type": "tube", "radius": 0.02, "inner_radius": 0.015,
                                         "length": 0.2, "axis": "x"}}}
        rod = _rod(f"r{k}", 0.2, 0.2, {"name": f"qr{k}", "type": "prismatic",
                                       "origin": {"xyz": [0.2, 0, 0]}, "axis": [1, 0, 0],
                                       "limits": {"lower": -0.03, "upper": 0.15}},
                   com_x=-0.1, radius=0.01)
        loops.append(_loop(f"cyl{k}", "A", base, f"l{k + 1}", barrel, rod, f"m{k}",
                           (0, 0, 0), (0.1, 0, 0.05)))
    actuated = ["q1"] + [f"qr{k}" for k in range(1, m + 1)] + [f"q{i}" for i in range(m + 2, n + 1)]
    return {
        "name": f"chain_{m}",
        "main_links": main,
        "loops": loops,
        "actuated": actuated,
        "end_effector": {"name": "tool", "link": f"l{n}", "xyz": [L, 0, 0]},
    }


#: the Bennett linkage of :func:`bennett_arm`: link lengths a, b [m] and twists alpha, beta
#: [rad] with the Bennett condition sin(alpha) / a = sin(beta) / b (opposite sides equal)
BENNETT = {"a": 0.3, "b": 0.4, "alpha": math.pi / 4,
           "beta": math.asin(0.4 * math.sin(math.pi / 4) / 0.3)}


def bennett_output_angle(theta1: float, geometry: dict[str, float] | None = None) -> float:
    """The closed-form output of a Bennett linkage [rad]: theta2 from the input theta1.

    With standard DH frames around the loop (joint i turns by theta_i, then the common normal
    a_i and the twist alpha_i lead to joint i + 1; a_1 = a_3 = a, a_2 = a_4 = b,
    alpha_1 = alpha_3 = alpha, alpha_2 = alpha_4 = beta), the loop closes with
    tan(theta1 / 2) tan(theta2 / 2) = sin((beta + alpha) / 2) / sin((beta - alpha) / 2),
    theta3 = -theta1 and theta4 = -theta2 (Bennett 1903). Returns theta2 in (-pi, pi].
    """
    g = BENNETT if geometry is None else geometry
    k = math.sin((g["beta"] + g["alpha"]) / 2) / math.sin((g["beta"] - g["alpha"]) / 2)
    return 2.0 * math.atan2(k * math.cos(theta1 / 2), math.sin(theta1 / 2))


def bennett_arm() -> dict[str, Any]:
    """A turntable carrying a Bennett linkage (a spatial four-bar, mobility 1), closed by a weld.

    The ground link of the loop is the turntable l1 (frame B4 at height H); the input joint q2
    (theta1) carries l2, the crank; lk1 (on qk1 = -theta4) and lk2 (on qk2 = -theta3) close the
    loop back to l2 at the cut pin ``mb`` (theta2), a ``6d`` weld. On the closed loop
    qk2 = q2 and qk1 = theta2 (the cut angle), see :func:`bennett_output_angle`.
    Joint axes are the DH z-axes, pairwise skew (twists alpha, beta): the loop is not planar.
    u = [q1, q2]; z = [qk1, qk2, mb]. The model keeps the weld's three angular rows (its six
    rows have rank 3) and checks the full gap of every accepted state
    (:attr:`hybrid_pin.model.LoopClosure.full_check`). Assembly mode +1 is the half
    theta1 in (0, pi) of the linkage's one circuit, -1 the half (-pi, 0); at the folded poses
    theta1 = 0, pi the three dependent axes are coplanar, so the angular rows' J_z is singular
    there (SingularConfigurationError) although the linkage passes them smoothly.
    """
    a, b, al, be = BENNETT["a"], BENNETT["b"], BENNETT["alpha"], BENNETT["beta"]
    z = [0.0, 0.0, 1.0]
    main = [_turntable(),
            _rod("l2", a, 1.0, _rev("q2", (b, 0, H), rpy=(be, 0, 0), axis=z))]
    lk1 = _rod("k1", b, 0.8, _rev("qk1", (0, 0, H), axis=z), com_x=-b / 2)
    lk2 = _rod("k2", a, 0.6, _rev("qk2", (-a, 0, 0), rpy=(-al, 0, 0), axis=z), com_x=-b / 2)
    loop = _loop("bennett", "A", "l1", "l2", lk1, lk2, "mb", (-b, 0, 0), (a, 0, 0))
    loop["closure"].update({"kind": "6d", "axis": z})
    loop["closure"]["predecessor"]["rpy"] = [-be, 0.0, 0.0]
    loop["closure"]["successor"]["rpy"] = [al, 0.0, 0.0]
    return {
        "name": "arm_bennett",
        "main_links": main,
        "loops": [loop],
        "actuated": ["q1", "q2"],
        "end_effector": {"name": "tool", "link": "l2", "xyz": [a, 0.0, 0.0]},
    }


def coupled_arm() -> dict[str, Any]:
    """A planar bipod: boom l2 and forearm l3 held by two cylinders from the turntable to l3.

    Cylinder ``lift`` (barrel pivot (-0.25, 0, H - 0.05) on l1, rod pinned 0.15 m out on l3)
    and cylinder ``reach`` (barrel pivot (0.25, 0, H - 0.25) on l1, rod pinned at the tip of
    l3) both close through the passive shoulder q2 and elbow q3: each loop's two rows involve
    q2, q3 and its own barrel angle, so neither loop can be solved alone and J_z is not
    block-triangular (the global assembly branch). u = [q1, lift stroke, reach stroke]; both
    loops in mode -1 (elbow down: pins below the barrel pivot - shoulder lines).
    A dead centre: the lift cylinder's line through the shoulder and the elbow (l2 and l3 in
    line with its barrel pivot), where its stroke no longer moves q2 or q3.
    """
    main = [_turntable(),
            _rod("l2", 0.6, 3.0, _rev("q2", (0, 0, H))),
            _rod("l3", 0.5, 2.0, _rev("q3", (0.6, 0, 0)))]

    def cylinder(tag: str, pivot, barrel_len: float, pin_xyz) -> dict:
        barrel = {"name": f"b_{tag}", "joint": _rev(f"qb_{tag}", pivot),
                  "inertial": {"mass": 1.0, "com": [barrel_len / 2, 0, 0],
                               "shape": {"type": "tube", "radius": 0.03, "inner_radius": 0.02,
                                         "length": barrel_len, "axis": "x"}}}
        rod = _rod(f"r_{tag}", barrel_len, 0.5, {
            "name": f"s_{tag}", "type": "prismatic", "origin": {"xyz": [barrel_len, 0, 0]},
            "axis": [1, 0, 0], "limits": {"lower": 0.0, "upper": 0.7}},
            com_x=-barrel_len / 2, radius=0.015)
        return _loop(tag, "A", "l1", "l3", barrel, rod, f"m_{tag}", (0, 0, 0), pin_xyz, mode=-1)

    loops = [cylinder("lift", (-0.25, 0, H - 0.05), 0.4, (0.15, 0, 0)),
             cylinder("reach", (0.25, 0, H - 0.25), 0.4, (0.5, 0, 0))]
    return {
        "name": "arm_coupled",
        "main_links": main,
        "loops": loops,
        "actuated": ["q1", "s_lift", "s_reach"],
        "end_effector": {"name": "tool", "link": "l3", "xyz": [0.5, 0.0, 0.0]},
    }


def set_closure_kind(arm: dict[str, Any], kind: str) -> dict[str, Any]:
    """A copy of ``arm`` with every loop closed by ``kind`` (``point`` or ``6d``)."""
    out = copy.deepcopy(arm)
    for lp in out.get("loops", []):
        lp["closure"]["kind"] = kind
    out["name"] = f"{out['name']}_{kind}"
    return out


#: the names :func:`example_spec` knows besides a path to a description
EXAMPLE_NAMES = ("forging", "A", "B", "C", "D", "A_cylinder", "mixed", "coupled")


def example_spec(name: str):
    """The validated description of an example by name (``forging``, ``A``-``D``,
    ``A_cylinder``, ``mixed``), or of a YAML file given by its path."""
    if name == "forging":
        return load_spec(forging_spec_path())
    if name in LOOP_TYPES:
        return spec_from_dict(single_loop_arm(name))
    if name == "A_cylinder":
        return spec_from_dict(single_loop_arm("A", cylinder=True))
    if name == "mixed":
        return spec_from_dict(mixed_arm())
    if name == "coupled":
        return spec_from_dict(coupled_arm())
    return load_spec(name)
