"""Tests of hybrid_pin.spec.inertia: the inertia tensors of simple shapes.

Oracles: closed-form inertias of homogeneous solids derived here, and the table of
robots/forging/README.md."""

from __future__ import annotations

import numpy as np
import pytest
from _arms import forging_yaml_path

import hybrid_pin
from hybrid_pin.spec.inertia import shape_inertia

#: closed-form inertias are a few flops from the same inputs: agree to rounding [kg m^2]
INERTIA_RTOL = 1e-13


def _solid_cylinder(m: float, r: float, length: float) -> tuple[float, float]:
    """(about the axis, about a diameter through the centre) of a solid cylinder [kg m^2]."""
    return 0.5 * m * r**2, m * (3.0 * r**2 + length**2) / 12.0


def _diag_along(i_axis: float, i_perp: float, axis: str) -> np.ndarray:
    k = "xyz".index(axis)
    out = np.full(3, i_perp)
    out[k] = i_axis
    return np.diag(out)


@pytest.mark.parametrize("axis", ["x", "y", "z"])
@pytest.mark.parametrize("kind", ["rod", "cylinder"])
def test_rod_inertia_closed_form(kind, axis):
    """Solid cylinder: I_axis = m r^2 / 2, I_perp = m (3 r^2 + L^2) / 12."""
    m, r, length = 3.7, 0.045, 0.83
    got = shape_inertia(m, {"type": kind, "radius": r, "length": length, "axis": axis}, "f")
    want = _diag_along(*_solid_cylinder(m, r, length), axis)
    np.testing.assert_allclose(got, want, rtol=INERTIA_RTOL, atol=0.0)


@pytest.mark.parametrize("axis", ["x", "y", "z"])
def test_tube_inertia_is_outer_minus_inner_cylinder(axis):
    """Hollow cylinder = solid outer cylinder minus the solid core of the same density."""
    m, ro, ri, length = 25.6, 0.05, 0.04, 0.4
    m_per_r2 = m / (ro**2 - ri**2)  # mass per unit r^2 (the common factor pi L rho)
    outer = _solid_cylinder(m_per_r2 * ro**2, ro, length)
    inner = _solid_cylinder(m_per_r2 * ri**2, ri, length)
    want = _diag_along(outer[0] - inner[0], outer[1] - inner[1], axis)
    got = shape_inertia(
        m, {"type": "tube", "radius": ro, "inner_radius": ri, "length": length, "axis": axis},
        "f",
    )
    np.testing.assert_allclose(got, want, rtol=1e-12, atol=0.0)  # subtraction loses 2 digits


def test_box_inertia_closed_form():
    """Box: I_xx = m (s_y^2 + s_z^2) / 12 and cyclic."""
    m, (sx, sy, sz) = 12.9, (0.05, 0.07, 0.2)
    got = shape_inertia(m, {"type": "box", "size": [sx, sy, sz]}, "f")
    want = np.diag([m * (sy * sy + sz * sz), m * (sx * sx + sz * sz),
                    m * (sx * sx + sy * sy)]) / 12.0
    np.testing.assert_allclose(got, want, rtol=INERTIA_RTOL, atol=0.0)


def test_sphere_inertia_closed_form():
    """Solid sphere: I = 2 m r^2 / 5 about every axis."""
    m, r = 2.5, 0.11
    got = shape_inertia(m, {"type": "sphere", "radius": r}, "f")
    np.testing.assert_allclose(got, np.eye(3) * 0.4 * m * r * r, rtol=INERTIA_RTOL, atol=0.0)


#: the inertia table of robots/forging/README.md is printed to 3 or 4 significant digits
README_TABLE_RTOL = 5e-3  # half a unit of the 3rd significant digit


def test_spec_inertia_of_forging_links_matches_closed_forms():
    """The forging spec's tensors: the closed forms, and the table of robots/forging/README.md."""
    spec = hybrid_pin.load_spec(forging_yaml_path())
    boom = spec.link("l2").inertial  # box 0.7 x 0.1 x 0.1
    np.testing.assert_allclose(
        boom.tensor(), np.diag([50.6 * 0.02, 50.6 * (0.49 + 0.01), 50.6 * (0.49 + 0.01)]) / 12,
        rtol=INERTIA_RTOL)
    barrel = spec.link("l11").inertial  # tube r_o 0.06, r_i 0.03, length 0.4
    s = 0.06**2 + 0.03**2
    np.testing.assert_allclose(
        barrel.tensor(), np.diag([25.6 * s / 2, 25.6 * (3 * s + 0.16) / 12,
                                  25.6 * (3 * s + 0.16) / 12]), rtol=INERTIA_RTOL)
    level = spec.link("l32").inertial  # box 0.09 x 0.09 x 0.2
    np.testing.assert_allclose(
        level.tensor(),
        np.diag([12.9 * (0.09**2 + 0.2**2), 12.9 * (0.09**2 + 0.2**2), 12.9 * 2 * 0.09**2]) / 12,
        rtol=INERTIA_RTOL)
    assert boom.mass == 50.6 and boom.com == (0.35, 0.0, 0.0)
    table = {  # robots/forging/README.md, "Inertia": Ixx, Iyy, Izz about the COM [kg m^2]
        "l1": (0.813, 0.813, 0.4065), "l2": (0.0843, 2.108, 2.108), "l11": (0.0576, 0.370, 0.370),
        "l12": (0.00164, 0.0768, 0.0768), "l3": (0.0973, 3.163, 3.163), "l42": (0.141, 0.196, 0.196),
        "l4": (0.526, 0.507, 0.507), "l31": (0.00144, 0.295, 0.295), "l32": (0.0517, 0.0517, 0.0174),
        "l41": (0.0013, 0.196, 0.196),
    }
    for name, diag in table.items():
        np.testing.assert_allclose(np.diag(spec.link(name).inertial.tensor()), diag,
                                   rtol=README_TABLE_RTOL, err_msg=name)
