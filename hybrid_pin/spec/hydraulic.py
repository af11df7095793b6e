"""The hydraulic data of a cylinder described as a part: areas and push/pull limits.

One owner of the piston areas (:func:`cylinder_areas`) and of the force limits they give at
the relief pressure (:class:`CylinderSpec`); the description's ``cylinders:`` entries
(:mod:`hybrid_pin.spec.cylinders`), the URDF's ``<hp:cylinder>`` records and
:mod:`hybrid_pin.hydraulics` all use them.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

__all__ = ["CylinderSpec", "cylinder_areas"]


def cylinder_areas(bore: float, rod: float) -> tuple[float, float]:
    """Piston areas of a hydraulic cylinder: (A_bore, A_annulus) [m²] for diameters [m].

    A_bore = π bore² / 4 (the full piston, pushed on by the bore-side pressure) and
    A_annulus = π (bore² − rod²) / 4 (the ring around the rod, pulled on by the rod side).
    """
    return math.pi * bore * bore / 4.0, math.pi * (bore * bore - rod * rod) / 4.0


@dataclass(frozen=True)
class CylinderSpec:
    """The hydraulic data of a cylinder described as a part (``cylinders:``).

    The cylinder is a type-A loop of the same name (:mod:`hybrid_pin.spec.cylinders`);
    this record keeps what the loop does not: the diameters, the relief pressure and the dead
    volumes. Positive force on ``stroke_joint`` extends the cylinder (pushes).

    Attributes:
        name: the cylinder's (and its loop's) name.
        stroke_joint: the prismatic joint of the rod [m].
        bore: piston (bore) diameter [m]; rod: rod diameter [m], < bore.
        relief_pressure: the relief valve's setting [Pa].
        dead_volume_bore, dead_volume_rod: oil volume of each chamber at the stroke's ends
            (bore side fully retracted, rod side fully extended) [m³].
    """

    name: str
    stroke_joint: str
    bore: float
    rod: float
    relief_pressure: float
    dead_volume_bore: float = 0.0
    dead_volume_rod: float = 0.0

    @property
    def push(self) -> float:
        """Largest pushing force, relief × A_bore [N]."""
        return self.relief_pressure * cylinder_areas(self.bore, self.rod)[0]

    @property
    def pull(self) -> float:
        """Largest pulling force (a magnitude), relief × A_annulus [N]."""
        return self.relief_pressure * cylinder_areas(self.bore, self.rod)[1]
