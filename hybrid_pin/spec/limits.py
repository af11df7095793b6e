"""Input limits of an arm description and the rule every name follows.

A description is untrusted input: its size (file bytes, YAML nodes, nesting, links, loops),
the magnitude of its numbers and the form of its names are bounded where they are read, and a
value beyond a bound raises :class:`~hybrid_pin.exceptions.InputLimitError` (or another
:class:`~hybrid_pin.exceptions.SpecError` subclass) that names the field and states the limit.
The URDF reader can apply the same rules through :func:`check_name`, :func:`check_number` and
:func:`hybrid_pin.spec.inertia.validate_mass_properties`.

=====================  ==========  =========================================================
limit                  value       reason
=====================  ==========  =========================================================
MAX_FILE_BYTES         2 000 000   forging.yaml is 6 kB; a 2 MB description is not a typo
MAX_YAML_NODES         100 000     nodes with every alias counted per use (forging: ~700);
                                   stops alias bombs ("billion laughs") before they expand
MAX_YAML_DEPTH         64          nesting of collections (descriptions nest 8 deep)
MAX_NUMBER_CHARS       1 000       characters of one number (a float64 needs 25)
MAX_LINKS              100         bodies of the tree: a Pinocchio data object holds four
                                   links³ tensors (32 MB at 100 links, 540 MB at 256)
MAX_LOOPS              32          loops (each adds 2 links and a constraint)
MAX_VISUALS            64          visual shapes of one link
MAX_NAME_LENGTH        128         characters of a name
MAX_MESH_LENGTH        4 096       characters of a mesh file name (PATH_MAX)
MAX_MAGNITUDE          1e9         any number read: lengths [m], masses [kg], angles [rad],
                                   limits, efforts, velocities, gravity
MAX_INERTIA            1e27        an inertia entry [kg m²]: MAX_MAGNITUDE³, the largest mass
                                   times the largest length squared
=====================  ==========  =========================================================
"""

from __future__ import annotations

import math
import re
from collections.abc import Callable
from typing import Any

import numpy as np

from hybrid_pin.exceptions import InputLimitError, SpecError

__all__ = [
    "WORLD",
    "MAX_FILE_BYTES",
    "MAX_YAML_NODES",
    "MAX_YAML_DEPTH",
    "MAX_NUMBER_CHARS",
    "MAX_LINKS",
    "MAX_LOOPS",
    "MAX_VISUALS",
    "MAX_NAME_LENGTH",
    "MAX_MESH_LENGTH",
    "MAX_MAGNITUDE",
    "MAX_INERTIA",
    "check_name",
    "check_number",
    "check_count",
    "UNIT_STRINGS",
    "unit_hint",
]

#: a number written with a unit, ``"110 mm"``, ``"-30deg"``: refused with its SI value
_WITH_UNIT = re.compile(r"\s*([-+]?(?:\d+\.?\d*|\.\d+)(?:[eE][-+]?\d+)?)\s*([A-Za-z°]+)\s*")
#: unit -> (SI unit, its conversion to SI, on floats and arrays): the one table of the units
#: a designer writes for a length, angle, mass, pressure, force or time (``poses.UNITS``, the units
#: a pose takes, are its joint units; a description takes none: :func:`unit_hint`)
UNIT_STRINGS: dict[str, tuple[str, Callable[[Any], Any]]] = {
    "mm": ("m", lambda x: x / 1000.0), "cm": ("m", lambda x: x / 100.0), "m": ("m", lambda x: x),
    "deg": ("rad", np.radians), "°": ("rad", np.radians), "rad": ("rad", lambda x: x),
    "g": ("kg", lambda x: x / 1000.0), "kg": ("kg", lambda x: x), "t": ("kg", lambda x: x * 1e3),
    "bar": ("Pa", lambda x: x * 1e5), "MPa": ("Pa", lambda x: x * 1e6),
    "kPa": ("Pa", lambda x: x * 1e3), "Pa": ("Pa", lambda x: x), "N": ("N", lambda x: x),
    "kN": ("N", lambda x: x * 1e3), "s": ("s", lambda x: x), "ms": ("s", lambda x: x / 1000.0)}

#: the reserved name of the fixed world frame (the root of every tree)
WORLD = "world"

#: largest description file [bytes]: forging.yaml is 6 kB; more is not a description
MAX_FILE_BYTES = 2_000_000
#: largest YAML document [nodes, every alias counted once per use]: stops alias bombs
MAX_YAML_NODES = 100_000
#: deepest nesting of YAML collections: descriptions nest 8 deep; keeps recursion shallow
MAX_YAML_DEPTH = 64
#: longest text of one number [characters]: a float64 needs 25; Python refuses ints > 4300
MAX_NUMBER_CHARS = 1_000
#: most bodies in the tree: each Pinocchio data object holds four links³ tensors of second
#: derivatives (32 MB at 100 links, 540 MB at 256), and a robot keeps several
MAX_LINKS = 100
#: most loops: each adds two links and one constraint (the benchmarks' largest arm has 32)
MAX_LOOPS = 32
#: most visual shapes of one link
MAX_VISUALS = 64
#: longest name of a robot, link, joint, loop or frame [characters]
MAX_NAME_LENGTH = 128
#: longest mesh file name [characters] (PATH_MAX on Linux)
MAX_MESH_LENGTH = 4096
#: largest magnitude of a number read from a description (lengths [m], masses [kg], angles
#: [rad], limits, efforts, velocities, gravity): far beyond any arm, far below float overflow
MAX_MAGNITUDE = 1.0e9
#: largest magnitude of an inertia entry [kg m^2]: the largest mass times the largest length²
MAX_INERTIA = MAX_MAGNITUDE**3


def check_name(value: Any, field: str, source: str | None = None) -> str:
    """Return ``value`` if it is a valid name, else raise a :class:`SpecError`.

    A name is a non-empty string of at most :data:`MAX_NAME_LENGTH` printable characters with
    no whitespace (``"q\\t2"``, ``"q\\n2"`` and ``"q 2"`` are refused: XML attribute
    normalisation would turn them into one another), other than the reserved ``"world"``.

    Args:
        value: the name as given.
        field: the description path of the name, e.g. ``main_links[1].name``.
        source: the file it came from, quoted in the message.

    Raises:
        InputLimitError: the name is longer than :data:`MAX_NAME_LENGTH`.
        SpecError: it is not a string, is empty, holds whitespace or a non-printable
            character, or is ``"world"``.
    """
    if not isinstance(value, str) or not value:
        raise SpecError(field, value, "a non-empty string", source)
    if len(value) > MAX_NAME_LENGTH:
        raise InputLimitError(field, value, MAX_NAME_LENGTH, "characters", source)
    for i, ch in enumerate(value):
        if ch.isspace() or not ch.isprintable():
            raise SpecError(field, value, f"printable characters and no whitespace (character "
                                          f"{ch!r} at index {i})", source)
    if value == WORLD:
        raise SpecError(field, value, f"a name other than the reserved {WORLD!r}", source)
    return value


def check_number(value: Any, field: str, source: str | None = None,
                 limit: float = MAX_MAGNITUDE) -> float:
    """Return ``value`` as a finite float of magnitude at most ``limit``, else raise.

    Numbers may be given as text (YAML reads ``1e-3`` as a string); text longer than
    :data:`MAX_NUMBER_CHARS` is refused before it is parsed. Booleans are refused.

    Args:
        value: the number as given (int, float or numeric string).
        field: the description path of the number.
        source: the file it came from, quoted in the message.
        limit: the largest magnitude accepted.

    Raises:
        SpecError: not a finite number.
        InputLimitError: a finite number beyond ``limit`` in magnitude, or too long a text.
    """
    if isinstance(value, bool):
        raise SpecError(field, value, "a finite number", source)
    if isinstance(value, str) and len(value) > MAX_NUMBER_CHARS:
        raise InputLimitError(field, value, MAX_NUMBER_CHARS, "characters of a number", source)
    try:
        val = float(value)
    except OverflowError:  # an int beyond float range
        raise InputLimitError(field, value, f"{limit:g}", "in magnitude", source) from None
    except (TypeError, ValueError):
        raise SpecError(field, value, "a finite number" + unit_hint(value), source) from None
    if not math.isfinite(val):
        raise SpecError(field, value, "a finite number", source)
    if abs(val) > limit:
        raise InputLimitError(field, value, f"{limit:g}", "in magnitude", source)
    return val


def unit_hint(value: Any) -> str:
    """``" in SI units, ...: 110 mm = 0.11 m"`` for a number written with a known unit
    (``"...: write 5 (kg is implied)"`` where that unit is the SI one)."""
    match = _WITH_UNIT.fullmatch(value) if isinstance(value, str) else None
    if match is None or match.group(2) not in UNIT_STRINGS:
        return ""
    unit, to_si = UNIT_STRINGS[match.group(2)]
    si = float(to_si(float(match.group(1))))
    head = " in SI units (m, rad, kg, Pa, N, s; a description takes no unit strings): "
    if match.group(2) == unit:
        return head + f"write {si:.6g} ({unit} is implied)"
    return head + f"{match.group(1)} {match.group(2)} = {si:.6g} {unit}"


def check_count(items: Any, limit: int, field: str, what: str, source: str | None = None) -> None:
    """Raise :class:`InputLimitError` if the sized ``items`` holds more than ``limit`` entries.

    Args:
        items: a sized collection (a list read from the description).
        limit: the largest count accepted.
        field: the description path of the list.
        what: what is counted, e.g. ``"links"``.
        source: the file it came from, quoted in the message.
    """
    if len(items) > limit:
        raise InputLimitError(field, items, limit, what, source)
