"""URDF+ as other tools write it: the ``independent`` rule, the tree, and a loop's members.

A URDF+ file (Chignoli et al. 2024) records each cut as a ``<loop>`` with only a predecessor,
a successor, an axis and a type; what hybrid_pin records beyond that (``hp:`` attributes) is
found here from the tree:

* :func:`read_independent`: the ``independent`` attribute of a ``<joint>``. Accepted values,
  case-insensitively: ``true``/``1`` and ``false``/``0``. A missing attribute reads as
  independent, the rule of the URDF+ reference parser (the MIT fork of urdfdom that grbda
  builds on sets ``independent = true`` unless the attribute says otherwise), on which the
  URDF+ files in the wild rely. hybrid_pin writes the attribute on every joint, so its own
  files never depend on this default.
* :func:`link_tree`: child link → (parent link, joint name, joint type) of the URDF's joints.
* :func:`loop_members`: the two paths of a cut from the predecessor and the successor up to
  their nearest common ancestor.
* :func:`infer_loop_type`: the paper's type A-D where the two paths match one of the trees of
  the README's table "Loop types as trees", else ``"generic"`` (the reduction through R needs
  no type: the label is informative only). Types B and C have the same tree
  (base ← X ← Y, base ← W, cut W | Y) and differ only in which of X and Y is the main link:
  ``hp:role`` decides (X ``loop`` → C), and without roles the loop is called B.
* :func:`build_tree_model`: the Pinocchio tree, a ``continuous`` joint as an unbounded
  revolute coordinate (nq = 1, not Pinocchio's 2).
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin
from lxml import etree

from hybrid_pin._validate import read_flag
from hybrid_pin.exceptions import HybridPinError
from hybrid_pin.spec.limits import WORLD

__all__ = ["GENERIC", "TRUE_WORDS", "FALSE_WORDS", "MOVING_TYPES", "read_independent",
           "link_tree", "loop_members", "infer_loop_type", "build_tree_model"]

#: the loop type of a loop that matches none of the paper's four-bar trees
GENERIC = "generic"
#: values of ``independent`` read as true / false (compared in lower case)
TRUE_WORDS = ("true", "1")
#: values of ``independent`` read as false (compared in lower case)
FALSE_WORDS = ("false", "0")
#: joint types with a coordinate (``continuous`` becomes an unbounded revolute coordinate)
MOVING_TYPES = ("revolute", "prismatic", "continuous")


def read_independent(el: etree._Element) -> bool | None:
    """``independent`` of a ``<joint>``: True (also when missing), False, or None when the
    value is none of :data:`TRUE_WORDS` and :data:`FALSE_WORDS` (the caller reports it)."""
    return read_flag(el.get("independent"), TRUE_WORDS, FALSE_WORDS)


def link_tree(root: etree._Element) -> dict[str, tuple[str, str, str]]:
    """child link → (parent link, joint name, joint type) for every ``<joint>`` of ``root``
    (a child named twice keeps its first joint: Pinocchio refuses such a file anyway)."""
    tree: dict[str, tuple[str, str, str]] = {}
    for j in root.findall("joint"):
        parent, child = j.find("parent"), j.find("child")
        if parent is None or child is None:
            continue
        tree.setdefault(child.get("link", ""), (parent.get("link", ""), j.get("name", ""),
                                                j.get("type", "")))
    return tree


def _up(tree: dict[str, tuple[str, str, str]], link: str) -> list[str]:
    """``link`` and its ancestors up to the root link (a cycle in the joints stops it)."""
    out = [link]
    while out[-1] in tree and tree[out[-1]][0] not in out:
        out.append(tree[out[-1]][0])
    return out


def loop_members(tree: dict[str, tuple[str, str, str]], pred: str, succ: str
                 ) -> tuple[str, list[str], list[str]] | None:
    """(nearest common ancestor, predecessor side, successor side) of a cut between the links
    ``pred`` and ``succ``; each side lists its links from the cut towards the ancestor (not
    included), skipping links welded on by fixed joints. None if they share no ancestor."""
    up_p, up_s = _up(tree, pred), _up(tree, succ)
    anc = next((lk for lk in up_p if lk in up_s), None)
    if anc is None:
        return None

    def side(up: list[str]) -> list[str]:
        return [lk for lk in up[: up.index(anc)] if tree[lk][2] != "fixed"]

    return anc, side(up_p), side(up_s)


def infer_loop_type(anc: str, side_p: list[str], side_s: list[str], roles: dict[str, str]
                    ) -> tuple[str, str, str, str, str]:
    """(loop type, base, link, lk1, lk2) of a cut from the two sides of its cycle (see the
    module docstring); a generic loop gets base = the ancestor, link = the successor side's
    first link (or the ancestor), and no lk1/lk2."""
    base = anc if anc else WORLD
    shape = (len(side_p), len(side_s))
    if shape == (2, 1):  # A: base <- l_i, base <- lk1 <- lk2, cut lk2 | l_i
        return "A", base, side_s[0], side_p[1], side_p[0]
    if shape == (1, 2):  # B: base <- l_i <- lk2, base <- lk1 (or C: base <- lk1 <- l_i, base <- lk2)
        x, y, w = side_s[1], side_s[0], side_p[0]
        if roles.get(x) == "loop" and roles.get(y) != "loop":
            return "C", base, y, x, w
        return "B", base, x, w, y
    if shape == (3, 0):  # D: base <- lk1 <- l_i <- lk2, cut lk2 | base
        return "D", base, side_p[1], side_p[2], side_p[0]
    return GENERIC, base, side_s[0] if side_s else base, "", ""


def build_tree_model(text: str, source: str = "URDF") -> pin.Model:
    """The Pinocchio tree of a URDF's text, every joint with one coordinate.

    Pinocchio models a ``continuous`` joint with nq = 2 (cos, sin) and nv = 1; hybrid_pin's
    configuration s has one coordinate per joint (``nq == nv``). A continuous joint is
    therefore built as a revolute joint (its ``<limit>`` effort and velocity kept) whose
    position limits are then set to ±inf: an unbounded revolute coordinate [rad]. The text
    itself is not changed (the robot keeps the file as read).

    Raises:
        HybridPinError: Pinocchio could not build the model (wrapping its error).
    """
    root = etree.fromstring(text.encode("utf-8"), etree.XMLParser(
        remove_comments=True, resolve_entities=False, no_network=True, huge_tree=False))
    continuous = []
    for j in root.findall("joint"):
        if j.get("type") != "continuous":
            continue
        continuous.append(j.get("name", ""))
        j.set("type", "revolute")
        limit = j.find("limit")
        if limit is None:
            limit = etree.SubElement(j, "limit")
        limit.set("lower", "-1.0")  # placeholders, replaced by +-inf below
        limit.set("upper", "1.0")
        limit.set("effort", limit.get("effort", "0.0"))
        limit.set("velocity", limit.get("velocity", "0.0"))
    xml = etree.tostring(root, encoding="unicode") if continuous else text
    try:
        model = pin.buildModelFromXML(xml)
    except Exception as exc:  # pinocchio raises RuntimeError/ValueError
        raise HybridPinError(f"Pinocchio could not build a model from {source}: {exc}") from exc
    for name in continuous:
        iq = model.joints[model.getJointId(name)].idx_q
        model.lowerPositionLimit[iq] = -np.inf
        model.upperPositionLimit[iq] = np.inf
    return model
