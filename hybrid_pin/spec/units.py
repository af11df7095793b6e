"""Unit guards: a number that is right in degrees, millimetres or grams is caught where it is
read, with its field path and the conversion the designer probably meant.

A description is in SI (rad, m, kg). The magnitude bounds of :mod:`hybrid_pin.spec.limits`
stop absurd input (1e9); these stop plausible input in the wrong unit, which would otherwise
build a valid-looking arm: slewing limits of ±180 taken as radians (28 turns), an
``assembly_hint`` of -30 that picks the mirror branch, a 2500 mm boom 2.5 km long.

=================================  =========  =======  ==================================
quantity                           bound      outcome  why
=================================  =========  =======  ==================================
revolute limit, DH θ/α, rpy        ±2π (*)    refused  beyond one turn the assembly
                                                       (which wraps revolutes over a turn)
                                                       and the sweeps mean nothing; 180 or
                                                       90 is degrees
revolute ``assembly_hint`` value   ±π rad     refused  a drawn angle is one turn's point;
                                                       -30 (degrees) picks a mirror branch
revolute ``assembly_hint.u``,      ±2π rad    refused  as a limit
a revolute ``--fix`` value
length (origins, DH d/a, end       100 m      refused  no arm of this toolkit has a 100 m
effector, shapes, strokes,                             link; 2500 (mm) builds one 2.5 km
a prismatic hint)                                      long whose numbers all look valid
gravity                            100 m/s²   refused  10 g; Earth's 9.81 written in
                                   (norm)              cm/s² is 981, in mm/s² 9810
mass                               1e6 kg     warned   a 1000 t body exists (a mining
                                                       shovel's upper works); grams of a
                                                       2 t counterweight are 2e6: logged
                                                       and reported by ``check`` (exit 1)
=================================  =========  =======  ==================================

(*) plus 0.02 rad (:data:`MAX_ANGLE`): the paper's forging robot limits its gripper to ±6.3.

The checks are plain functions of (value, field path) so that the CLI's pose options
(``--fix``) and any other reader share them: :func:`check_angle`, :func:`check_length`,
:func:`mass_warning`.
"""

from __future__ import annotations

import logging
import math

from hybrid_pin.exceptions import UnitError

__all__ = ["MAX_ANGLE", "MAX_HINT_ANGLE", "MAX_LENGTH", "MAX_GRAVITY", "MAX_MASS",
           "check_angle", "check_length", "check_position", "check_gravity", "mass_warning",
           "log_mass_warning"]

log = logging.getLogger(__name__)

#: the largest revolute value [rad] accepted: one turn either way (the default loop-joint
#: limit), with 0.02 rad for a turn written rounded up to one decimal (the forging gripper's
#: limits ±6.3 rad); the smallest angle in degrees that passes is then 6.3 deg
MAX_ANGLE = 2.0 * math.pi + 0.02
#: the largest revolute ``assembly_hint`` value [rad]: a drawn angle, within half a turn
MAX_HINT_ANGLE = math.pi
#: the largest length [m] accepted
MAX_LENGTH = 100.0
#: the largest gravity [m/s², its norm] accepted: 10 g (Earth's 9.81 in cm/s² is 981)
MAX_GRAVITY = 100.0
#: masses above this [kg] are warned about
MAX_MASS = 1.0e6
#: slack on the bounds, so that a bound written to 16 digits (2π as 6.283185307179586) passes
_BOUND_RTOL = 1e-12


def check_angle(value: float, field: str, source: str | None = None,
                limit: float = MAX_ANGLE) -> float:
    """Return ``value`` [rad] if ``|value| <= limit``, else raise with a degrees hint.

    Args:
        value: an angle read as a finite float [rad].
        field: its path in the description (``main_links[1].joint.limits.upper``) or the
            option (``--fix q1``).
        source: the file it came from, quoted in the message.
        limit: the bound [rad] (:data:`MAX_ANGLE`, or :data:`MAX_HINT_ANGLE` for a hint).

    Raises:
        UnitError: beyond the bound; the message gives ``value`` deg in rad.
    """
    if abs(value) <= limit * (1.0 + _BOUND_RTOL):
        return value
    turns = "one turn" if limit >= MAX_ANGLE else "half a turn"
    raise UnitError(field, value, f"an angle in rad within ±{limit:.4f} ({turns}); degrees? "
                    f"{value:g} deg = {math.radians(value):.5g} rad", source)


def check_length(value: float, field: str, source: str | None = None) -> float:
    """Return ``value`` [m] if ``|value| <= MAX_LENGTH``, else raise with a millimetres hint.

    Raises:
        UnitError: beyond :data:`MAX_LENGTH`; the message gives ``value`` mm in m.
    """
    if abs(value) <= MAX_LENGTH:
        return value
    raise UnitError(field, value, f"a length in m within ±{MAX_LENGTH:g} m; mm? {value:g} mm = "
                    f"{value / 1000.0:.6g} m", source)


def check_position(xyz: tuple[float, float, float], field: str, source: str | None = None
                   ) -> tuple[float, float, float]:
    """Return ``xyz`` [m] if every coordinate passes :func:`check_length` (named ``field[i]``)."""
    for i, v in enumerate(xyz):
        check_length(v, f"{field}[{i}]", source)
    return xyz


def check_gravity(g: tuple[float, float, float], field: str, source: str | None = None
                  ) -> tuple[float, float, float]:
    """Return ``g`` [m/s²] if its norm is at most :data:`MAX_GRAVITY`, else raise with the
    cm/s² and mm/s² readings.

    Raises:
        UnitError: a norm beyond :data:`MAX_GRAVITY`.
    """
    norm = math.hypot(*g)
    if norm <= MAX_GRAVITY:
        return g
    raise UnitError(field, list(g), f"gravity in m/s² of norm within {MAX_GRAVITY:g} (Earth: "
                    f"9.81); cm/s²? norm {norm:g} cm/s² = {norm / 100.0:.6g} m/s², in mm/s² "
                    f"{norm / 1000.0:.6g} m/s²", source)


def mass_warning(mass: float, field: str) -> str | None:
    """The warning for a mass [kg] above :data:`MAX_MASS` (grams?), else None."""
    if mass <= MAX_MASS:
        return None
    return (f"{field}: mass {mass:g} kg is above {MAX_MASS:g} kg; grams? {mass:g} g = "
            f"{mass / 1000.0:.6g} kg")


def log_mass_warning(mass: float, field: str, source: str | None = None) -> None:
    """Log :func:`mass_warning` of ``mass`` (if any) at WARNING, with the file."""
    text = mass_warning(mass, field)
    if text is not None:
        log.warning("%s%s", f"{source}: " if source else "", text)
