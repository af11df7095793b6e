"""Joint values as a designer writes them: ``45deg``, ``0.5rad``, ``0.62m``, ``620mm``.

A bare number keeps its old meaning (rad for a revolute joint, m for a prismatic one). The one
parser of a pose's values (``--pose``, ``--fix``, CSV headers, study ``fix``, the Python API):
:func:`parse_quantity` (syntax), :func:`parse_value` (with the joint type), :func:`parse_assignment`
(``JOINT=VALUE``), :func:`joint_values` and :func:`parse_pose_text` (checked against a robot).
"""

from __future__ import annotations

import re
from collections.abc import Callable, Mapping
from typing import Any

import numpy as np

from hybrid_pin.exceptions import MissingReferenceError, SpecError
from hybrid_pin.robot import HybridRobot
from hybrid_pin.spec.limits import MAX_MAGNITUDE, UNIT_STRINGS, check_number

__all__ = ["UNITS", "Quantity", "default_u", "joint_indices", "joint_values",
           "parse_assignment", "parse_point", "parse_pose_text", "parse_quantity", "parse_rates_text",
           "parse_value"]

#: unit -> (the joint type it fits, its conversion to SI [rad or m], on floats and arrays);
#: written right after the number (the conversions: :data:`~hybrid_pin.spec.limits.UNIT_STRINGS`)
UNITS: dict[str, tuple[str, Callable[[Any], Any]]] = {
    unit: (kind, UNIT_STRINGS[unit][1]) for unit, kind in (
        ("deg", "revolute"), ("rad", "revolute"), ("m", "prismatic"), ("mm", "prismatic"))}
_NUMBER = r"[+-]?(?:\d+\.?\d*|\.\d+)(?:[eE][+-]?\d+)?"
_VALUE = re.compile(rf"({_NUMBER})([A-Za-z]*)")


class Quantity(float):
    """A joint value in SI [rad or m] that remembers the unit it was written in.

    Attributes:
        unit: ``deg``, ``rad``, ``m``, ``mm`` or None (a bare number: rad or m by joint type).
        text: the text it was read from (``30deg``), quoted by errors, or None.
    """

    unit: str | None
    text: str | None

    def __new__(cls, value: float, unit: str | None = None, text: str | None = None
                ) -> Quantity:
        obj = super().__new__(cls, value)
        obj.unit = unit
        obj.text = text
        return obj

    @property
    def joint_type(self) -> str | None:
        """``revolute`` or ``prismatic`` when a unit was written, else None."""
        return None if self.unit is None else UNITS[self.unit][0]


def parse_quantity(text: str | float, field: str = "value",
                   limit: float = MAX_MAGNITUDE) -> Quantity:
    """``45deg``, ``0.5rad``, ``0.62m``, ``620mm`` or a bare ``0.62`` as a :class:`Quantity`.

    Raises:
        SpecError: naming ``field``: not a number, a space between number and unit, an
            unknown unit (listing the valid ones), not finite.
        InputLimitError: beyond ``limit`` (MAX_MAGNITUDE, 1e9) in magnitude, or too long a
            text (a caller that checks magnitudes later with the joint's limits passes inf).
    """
    if isinstance(text, (int, float)) and not isinstance(text, bool):
        return text if isinstance(text, Quantity) else Quantity(check_number(text, field,
                                                                             limit=limit))
    if not isinstance(text, str):
        raise SpecError(field, text, "a number with an optional unit, e.g. 45deg or 620mm")
    raw = text.strip()
    if raw.lower().lstrip("+-") in ("nan", "inf", "infinity"):
        raise SpecError(field, text, "a finite number (this one is not finite)")
    match = _VALUE.fullmatch(raw)
    if match is None:
        glued = "".join(raw.split())
        spaced = _VALUE.fullmatch(glued) if glued != raw else None
        if spaced is not None and spaced.group(2):  # "45 deg"
            raise SpecError(field, text, f"the unit right after the number, no space "
                            f"(e.g. {glued!r})")
        raise SpecError(field, text, f"a finite number with an optional unit "
                        f"{sorted(UNITS)} (e.g. 45deg, 0.5rad, 0.62m, 620mm)")
    number, unit = match.group(1), match.group(2)
    if unit and unit not in UNITS:
        raise SpecError(field, text, f"a unit of {sorted(UNITS)} (deg, rad: a revolute joint; "
                        f"m, mm: a prismatic one)")
    value = check_number(number, field, limit=limit)
    if unit:
        value = check_number(float(UNITS[unit][1](value)), field, limit=limit)
    return Quantity(value, unit or None, raw)


def parse_value(text: str | float, *, joint_type: str | None = None,
                field: str = "value") -> float:
    """A joint value in SI [rad or m]; with ``joint_type`` (``revolute``/``prismatic``) a unit
    of the other kind (``620mm`` for a revolute joint) is refused.

    Raises:
        SpecError: as :func:`parse_quantity`, or a unit that does not fit the joint type.
    """
    q = parse_quantity(text, field)
    if joint_type is not None and q.joint_type not in (None, joint_type):
        fits = [u for u, (kind, _) in UNITS.items() if kind == joint_type]
        written = text if q.text is None else q.text  # '30deg', not its 0.5236 rad
        raise SpecError(field, written, f"a value for a {joint_type} joint: a bare number "
                        f"[{'rad' if joint_type == 'revolute' else 'm'}] or a unit of {fits}")
    return float(q)


def parse_assignment(text: str, field: str = "value",
                     limit: float = MAX_MAGNITUDE) -> tuple[str, Quantity]:
    """``JOINT=VALUE`` (VALUE as :func:`parse_quantity`) as ``(joint, Quantity)``.

    Raises:
        SpecError: naming ``field``: no ``=`` or no name, or a bad value.
    """
    name, sep, value = str(text).partition("=")
    name = name.strip()
    if not sep or not name:
        raise SpecError(field, text, "JOINT=VALUE, e.g. q2=45deg or boom_stroke=620mm")
    return name, parse_quantity(value, f"{field} {name}", limit)


def joint_indices(robot: HybridRobot) -> dict[str, int]:
    """Tree joint name -> its configuration index in s (u first, then z)."""
    return dict(zip([*robot.u_names, *robot.z_names],
                    [int(i) for i in (*robot.u_idx, *robot.z_idx)], strict=True))


def joint_values(robot: HybridRobot, values: Mapping[str, float | str],
                 field: str = "values") -> dict[str, float]:
    """``{joint: value}`` in SI [rad or m] for any tree joints of ``robot``; text values are
    parsed with units (:func:`parse_value`), a :class:`Quantity`'s unit is checked.

    Raises:
        MissingReferenceError: a name that is no tree joint (listing the valid ones).
        SpecError: a bad value or a unit that does not fit its joint.
    """
    if not isinstance(values, Mapping):
        raise SpecError(field, values, "a mapping {joint: value}")
    valid = list(joint_indices(robot))
    out = {}
    for name, value in values.items():
        if name not in valid:
            raise MissingReferenceError(f"{field} joint", name, valid)
        out[name] = parse_value(value, joint_type=robot.joint_types[name],
                                field=f"{field}[{name}]")
    return out


def parse_pose_text(robot: HybridRobot, text: str, field: str = "--pose") -> dict[str, float]:
    """``--pose``: ``JOINT=VALUE,...`` (any tree joints, units allowed) or, as before, one value
    per actuated joint in ``robot.u_names`` order; ``{joint: value}`` in SI [rad or m].

    Raises:
        SpecError: naming ``field``: a bad item, a joint given twice, a positional list of the
            wrong length (naming the actuated joints), an unknown joint (listing them).
    """
    items = [p.strip() for p in str(text).split(",")]
    if all("=" not in p for p in items):
        if len(items) != robot.n_u:
            raise SpecError(field, text, f"{robot.n_u} for {list(robot.u_names)} in that "
                            "order, or JOINT=VALUE items (e.g. q2=45deg)")
        pairs = [(n, parse_quantity(p, f"{field} {n}")) for n, p in zip(robot.u_names, items)]
    else:
        pairs = [parse_assignment(p, field) for p in items]
    names = [n for n, _ in pairs]
    twice = sorted({n for n in names if names.count(n) > 1})
    if twice:
        raise SpecError(field, text, f"each joint once ({twice} given twice)")
    return joint_values(robot, dict(pairs), field)


def parse_rates_text(robot: HybridRobot, text: str, field: str = "--du0") -> np.ndarray:
    """``--du0``: one rate per actuated joint in ``robot.u_names`` order, or ``JOINT=RATE``
    items of actuated joints (the others at rest); a rate is a bare number [rad/s or m/s by
    joint type] or a value in ``rad/s``, ``deg/s``, ``m/s`` or ``mm/s`` (``30deg/s``).
    Returns u̇ (n,) in SI [rad/s or m/s].

    Raises:
        SpecError: naming ``field``: a bad item, a unit without ``/s``, a unit that does not
            fit its joint, a joint given twice, a positional list of the wrong length.
        MissingReferenceError: a name that is no actuated joint (listing them).
    """
    items = [p.strip() for p in str(text).split(",")]
    if all("=" not in p for p in items):
        if len(items) != robot.n_u:
            raise SpecError(field, text, f"{robot.n_u} values, one rate per actuated joint "
                            f"{list(robot.u_names)} in that order, or JOINT=RATE items (e.g. "
                            "q2=10deg/s)")
        pairs = list(zip(robot.u_names, items))
    else:
        pairs = [(n.strip(), v) for n, _, v in (p.partition("=") for p in items)]
    out = np.zeros(robot.n_u)
    seen: set[str] = set()
    for name, rate in pairs:
        if name not in robot.u_names:
            raise MissingReferenceError(f"{field} joint", name, list(robot.u_names))
        if name in seen:
            raise SpecError(field, text, f"each joint once ({name!r} given twice)")
        seen.add(name)
        value = rate.strip()
        unit = re.sub(_NUMBER, "", value, count=1)
        if unit and not unit.endswith("/s"):
            raise SpecError(f"{field} {name}", rate, "a rate: a bare number [rad/s or m/s] "
                            "or a unit of ['deg/s', 'mm/s', 'm/s', 'rad/s'] (e.g. 10deg/s)")
        value = value[:-2] if unit else value
        out[robot.u_names.index(name)] = parse_value(
            value, joint_type=robot.joint_types[name], field=f"{field} {name} [per s]")
    return out


def parse_point(text: str, field: str = "--tool") -> np.ndarray:
    """``X,Y,Z`` [m] (each may carry ``m`` or ``mm``) as a (3,) array, e.g. ``5.0,0,2340mm``.

    Raises:
        SpecError: naming ``field`` (and the coordinate): not three values, a bad value.
    """
    parts = str(text).split(",")
    if len(parts) != 3:
        raise SpecError(field, text, "X,Y,Z: three lengths [m] (or with mm), world frame")
    return np.array([parse_value(p, joint_type="prismatic", field=f"{field} {axis}")
                     for axis, p in zip("xyz", parts, strict=True)])


def default_u(robot: HybridRobot) -> np.ndarray:
    """A start when none is given: strokes mid-range, angles 0, clipped to the limits [rad, m]."""
    lo = robot.model.lowerPositionLimit[robot.u_idx]
    hi = robot.model.upperPositionLimit[robot.u_idx]
    u = np.zeros(robot.n_u)
    for k, name in enumerate(robot.u_names):
        if robot.joint_types[name] == "prismatic" and np.isfinite(lo[k]) and np.isfinite(hi[k]):
            u[k] = 0.5 * (lo[k] + hi[k])
        else:
            u[k] = min(max(0.0, lo[k]), hi[k])
    return u
