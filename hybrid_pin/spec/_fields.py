"""Field readers shared by the parser of arm descriptions: each checks one value of the parsed
mapping and raises a :class:`~hybrid_pin.exceptions.SpecError` naming its field path (such as
``loops[theta1].lk2.joint.axis``), the value and what was expected.

Nobody's API: used by :mod:`hybrid_pin.spec.parse` and :mod:`hybrid_pin.spec.tree`.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np

from hybrid_pin.exceptions import SpecError, short_repr
from hybrid_pin.spec.limits import MAX_NAME_LENGTH, check_name, check_number
from hybrid_pin.spec.types import Origin
from hybrid_pin.spec.units import check_angle, check_position

__all__ = [
    "FieldContext",
    "as_mapping",
    "check_keys",
    "as_name",
    "as_ref",
    "as_float",
    "as_vec3",
    "as_unit_axis",
    "parse_origin",
    "origin_from_matrix",
]


class FieldContext:
    """The file being parsed (``None`` for a mapping given in Python), quoted in every error."""

    def __init__(self, source: str | None) -> None:
        self.source = source

    def err(self, field: str, value: Any, expected: str) -> SpecError:
        return SpecError(field, value, expected, self.source)


def as_mapping(obj: Any, field: str, ctx: FieldContext) -> Mapping[str, Any]:
    if not isinstance(obj, Mapping):
        raise ctx.err(field, obj, "a mapping")
    return obj


def _key_text(key: Any) -> str:
    """An unknown key as it appears in a field path (bounded: a key is user data)."""
    if isinstance(key, str) and len(key) <= MAX_NAME_LENGTH and key.isprintable():
        return key
    return short_repr(key, 60)


def check_keys(obj: Mapping[str, Any], allowed: set[str], field: str, ctx: FieldContext) -> None:
    for key in obj:
        if not isinstance(key, str) or key not in allowed:
            raise ctx.err(f"{field}.{_key_text(key)}", obj[key], f"a known key: {sorted(allowed)}")


def as_name(obj: Any, field: str, ctx: FieldContext) -> str:
    return check_name(obj, field, ctx.source)


def as_ref(obj: Any, field: str, ctx: FieldContext, what: str) -> Any:
    """A reference to a name (``base``, ``parent``...): a string, or ``None`` when absent."""
    if obj is not None and not isinstance(obj, str):
        raise ctx.err(field, obj, f"a {what} name (a string)")
    return obj


def as_float(obj: Any, field: str, ctx: FieldContext) -> float:
    return check_number(obj, field, ctx.source)


def as_vec3(obj: Any, field: str, ctx: FieldContext) -> tuple[float, float, float]:
    if not isinstance(obj, Sequence) or isinstance(obj, str) or len(obj) != 3:
        raise ctx.err(field, obj, "a list of 3 finite numbers")
    x, y, z = (as_float(v, f"{field}[{i}]", ctx) for i, v in enumerate(obj))
    return (x, y, z)


def as_unit_axis(obj: Any, field: str, ctx: FieldContext) -> tuple[float, float, float]:
    vec = np.array(as_vec3(obj, field, ctx))
    norm = float(np.linalg.norm(vec))
    if norm < 1e-9:
        raise ctx.err(field, list(obj), "a non-zero axis vector")
    if abs(norm - 1.0) > 1e-9:
        raise ctx.err(field, list(obj), f"a unit axis vector (its norm is {norm:.6g})")
    return (float(vec[0]), float(vec[1]), float(vec[2]))


def parse_origin(obj: Any, field: str, ctx: FieldContext) -> Origin:
    if obj is None:
        return Origin()
    obj = as_mapping(obj, field, ctx)
    check_keys(obj, {"xyz", "rpy"}, field, ctx)
    xyz = check_position(as_vec3(obj.get("xyz", [0, 0, 0]), f"{field}.xyz", ctx),
                         f"{field}.xyz", ctx.source)  # [m]: mm? (spec.units)
    rpy = as_vec3(obj.get("rpy", [0, 0, 0]), f"{field}.rpy", ctx)
    for i, angle in enumerate(rpy):
        check_angle(angle, f"{field}.rpy[{i}]", ctx.source)  # [rad]: degrees?
    return Origin(xyz, rpy)


def origin_from_matrix(mat: np.ndarray) -> Origin:
    rot = mat[:3, :3]
    pitch = math.asin(max(-1.0, min(1.0, -rot[2, 0])))
    if abs(math.cos(pitch)) > 1e-12:
        roll = math.atan2(rot[2, 1], rot[2, 2])
        yaw = math.atan2(rot[1, 0], rot[0, 0])
    else:  # gimbal lock: put everything in yaw
        roll = 0.0
        yaw = math.atan2(-rot[0, 1], rot[1, 1])
    t = mat[:3, 3]
    return Origin((float(t[0]), float(t[1]), float(t[2])), (roll, pitch, yaw))


