"""Mass properties of a link: validation and the inertia tensors of simple shapes.

Shapes (solid, homogeneous, centred on the centre of mass, main axis along ``axis``):

* ``rod`` / ``cylinder`` — solid cylinder of radius r and length L:
  I_axis = m r² / 2,  I_perp = m (3 r² + L²) / 12.
* ``tube`` — hollow cylinder of outer radius r_o, inner radius r_i and length L
  (a hydraulic barrel): I_axis = m (r_o² + r_i²) / 2, I_perp = m (3 (r_o² + r_i²) + L²) / 12.
* ``box`` — box of edge lengths (s_x, s_y, s_z): I_xx = m (s_y² + s_z²) / 12 and cyclic.
* ``sphere`` — solid sphere of radius r: I = 2 m r² / 5.

A tensor is physical when its pseudo-inertia (Wensing et al. 2017, Pinocchio's
``Inertia.toPseudoInertia``) is positive definite, which for a positive mass means: symmetric,
positive definite, and each principal moment no larger than the sum of the other two
(triangle inequality).
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np

from hybrid_pin.exceptions import InertiaError
from hybrid_pin.spec.limits import MAX_INERTIA, MAX_MAGNITUDE, MAX_NUMBER_CHARS

__all__ = ["shape_inertia", "validate_mass_properties", "AXES"]

#: index of a shape's ``axis`` name (x, y, z) in the link frame
AXES = {"x": 0, "y": 1, "z": 2}

#: relative slack on the triangle inequality: tensors computed from shapes land on it exactly
#: for degenerate shapes (a thin plate) and rounding must not reject them.
TRIANGLE_RTOL = 1e-12

#: what a mass must be (quoted in errors)
MASS_EXPECTED = f"a finite mass > 0 [kg] of at most {MAX_MAGNITUDE:g}"


_SHAPE_KEYS = {
    "rod": {"type", "radius", "length", "axis"},
    "cylinder": {"type", "radius", "length", "axis"},
    "tube": {"type", "radius", "inner_radius", "length", "axis"},
    "box": {"type", "size"},
    "sphere": {"type", "radius"},
}


def _axis_tensor(i_axis: float, i_perp: float, axis: str) -> np.ndarray:
    diag = np.full(3, i_perp)
    diag[AXES[axis]] = i_axis
    return np.diag(diag)


def shape_inertia(mass: float, shape: dict, field: str) -> np.ndarray:
    """Return the 3x3 inertia tensor [kg m²] about the centre of mass of a homogeneous shape.

    Args:
        mass: the body's mass [kg].
        shape: mapping with ``type`` (rod, cylinder, tube, box, sphere) and its dimensions [m].
        field: the description path of ``shape``, used in error messages.
    """
    kind = shape.get("type")
    allowed = _SHAPE_KEYS.get(kind) if isinstance(kind, str) else None
    if allowed is not None:
        for key in shape:
            if key not in allowed:
                raise InertiaError(f"{field}.{key}", shape[key],
                                   f"no such dimension for a {kind}; known: {sorted(allowed)}")

    def dim(key: str) -> float:
        if key not in shape:
            raise InertiaError(f"{field}.{key}", None, f"a length [m] for a {kind} shape")
        return dim_value(shape[key], f"{field}.{key}")

    axis = shape.get("axis", "x")
    if kind in ("rod", "cylinder", "tube") and (not isinstance(axis, str) or axis not in AXES):
        raise InertiaError(f"{field}.axis", axis, "one of 'x', 'y', 'z'")
    if kind in ("rod", "cylinder"):
        r, length = dim("radius"), dim("length")
        return _axis_tensor(mass * r * r / 2.0, mass * (3 * r * r + length**2) / 12.0, axis)
    if kind == "tube":
        ro, ri, length = dim("radius"), dim("inner_radius"), dim("length")
        if ri >= ro:
            raise InertiaError(f"{field}.inner_radius", ri, f"smaller than radius {ro}")
        s = ro * ro + ri * ri
        return _axis_tensor(mass * s / 2.0, mass * (3 * s + length**2) / 12.0, axis)
    if kind == "box":
        size = shape.get("size")
        if not isinstance(size, Sequence) or isinstance(size, str) or len(size) != 3:
            raise InertiaError(f"{field}.size", size, "three positive edge lengths [m]")
        sx, sy, sz = (dim_value(v, f"{field}.size[{i}]") for i, v in enumerate(size))
        return np.diag(
            [mass * (sy**2 + sz**2) / 12, mass * (sx**2 + sz**2) / 12, mass * (sx**2 + sy**2) / 12]
        )
    if kind == "sphere":
        r = dim("radius")
        return np.eye(3) * (2.0 * mass * r * r / 5.0)
    raise InertiaError(f"{field}.type", kind, "one of 'rod', 'cylinder', 'tube', 'box', 'sphere'")


#: what a shape dimension must be (quoted in errors)
_LENGTH = f"a positive length [m] of at most {MAX_MAGNITUDE:g}"


def dim_value(val: object, field: str) -> float:
    """Return ``val`` as a positive finite length of at most MAX_MAGNITUDE [m].

    Raises:
        InertiaError: naming ``field`` otherwise (also for a bool, an int beyond float range
            or a text longer than MAX_NUMBER_CHARS).
    """
    if isinstance(val, bool) or (isinstance(val, str) and len(val) > MAX_NUMBER_CHARS):
        raise InertiaError(field, val, _LENGTH)
    try:
        fval = float(val)  # type: ignore[arg-type]
    except (TypeError, ValueError, OverflowError):
        raise InertiaError(field, val, _LENGTH) from None
    if not math.isfinite(fval) or fval <= 0.0 or fval > MAX_MAGNITUDE:
        raise InertiaError(field, val, _LENGTH)
    return fval


def validate_mass_properties(mass: float, inertia: np.ndarray, field: str) -> None:
    """Raise :class:`InertiaError` unless (mass, inertia) is physical.

    Args:
        mass: [kg], must be finite, > 0 and at most MAX_MAGNITUDE.
        inertia: (3, 3) tensor about the centre of mass [kg m²], entries finite and at most
            MAX_INERTIA in magnitude.
        field: description path of the link's ``inertial`` block.
    """
    if not math.isfinite(mass) or mass <= 0.0 or mass > MAX_MAGNITUDE:
        raise InertiaError(f"{field}.mass", mass, MASS_EXPECTED)
    inertia = np.asarray(inertia, dtype=float)
    if inertia.shape != (3, 3) or not np.all(np.isfinite(inertia)) \
            or np.abs(inertia).max() > MAX_INERTIA:
        raise InertiaError(f"{field}.inertia", inertia.tolist(),
                           f"a finite 3x3 tensor [kg m^2] with entries of at most {MAX_INERTIA:g}")
    if not np.allclose(inertia, inertia.T, rtol=0.0, atol=1e-12 * max(1.0, np.abs(inertia).max())):
        raise InertiaError(f"{field}.inertia", inertia.tolist(), "a symmetric tensor")
    try:
        eig = np.linalg.eigvalsh(inertia)
    except np.linalg.LinAlgError as exc:  # not expected for finite bounded entries
        raise InertiaError(f"{field}.inertia", inertia.tolist(), "a tensor with real principal "
                           "moments") from exc
    if eig[0] <= 0.0:
        raise InertiaError(
            f"{field}.inertia",
            inertia.tolist(),
            f"a positive-definite tensor (smallest principal moment is {eig[0]:.3e})",
        )
    a, b, c = eig
    if c > (a + b) * (1.0 + TRIANGLE_RTOL):
        raise InertiaError(
            f"{field}.inertia",
            inertia.tolist(),
            f"principal moments that satisfy the triangle inequality ({c:.6g} > {a:.6g} + {b:.6g})",
        )
    # Pinocchio's pseudo-inertia is the physical-consistency certificate (PD <=> physical).
    import pinocchio as pin

    pseudo = pin.Inertia(mass, np.zeros(3), inertia).toPseudoInertia().toMatrix()
    if not np.all(np.isfinite(pseudo)) or np.linalg.eigvalsh(pseudo)[0] <= 0.0:
        raise InertiaError(f"{field}.inertia", inertia.tolist(), "a positive-definite pseudo-inertia")
