"""The load chart of a study's candidates: ``evaluation.load_chart`` (issue 26, item 3).

::

    evaluation:
      load_chart:
        radius: [2.0, 2.5, 3.0]        # outreach [m] of the rated capacities recorded
        height: [-0.5, 0.0, 0.5, 1.0]  # tool heights [m] (world z) the capacity is taken over
        fix: {q4: 0.0}                 # held joints [rad, m] (the slew joint at 0)
        footprint: {corners: [[-1, -0.8], [1.2, -0.8], [1.2, 0.8], [-1, 0.8]],
                    carrier_mass: 500.0, carrier_com: [0, 0, 0.3]}   # optional: tipping
        safety: 1.25                   # the tipping load / the rated load

Each candidate's chart is :func:`hybrid_pin.load_chart.compute_load_chart` over radius ×
height; the metric ``rated_capacity:<radius>`` [kg] is the smallest capacity over the heights
reachable at that radius (:meth:`~hybrid_pin.load_chart.LoadChart.capacity_at`). The chart is
the payload answer: ``evaluation.payload`` and ``tool_force`` do not enter it. Everything is
checked at load, the chart's first point computed on the base description (a redundant arm
without enough ``fix`` is refused there).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from hybrid_pin.exceptions import SpecError, StudyError
from hybrid_pin.load_chart import DEFAULT_SAFETY, Footprint, LoadChart, compute_load_chart
from hybrid_pin.robot import HybridRobot
from hybrid_pin.study.parameters import check_fields, number_field

__all__ = ["MAX_STUDY_CHART_POINTS", "ChartEvaluation", "compute_candidate_chart",
           "parse_load_chart"]

#: chart points per candidate at most (each an inverse kinematics and two statics)
MAX_STUDY_CHART_POINTS = 2_500


@dataclass(frozen=True)
class ChartEvaluation:
    """A study's load chart: radius (r,) [m] and height (h,) [m] values, held joints, tipping."""

    radius: tuple[float, ...]
    height: tuple[float, ...]
    fix: dict[str, float]
    footprint: Footprint | None
    safety: float

    def digest_items(self) -> list[Any]:
        fp = self.footprint
        return [list(self.radius), list(self.height), sorted(self.fix.items()), self.safety,
                None if fp is None else [fp.corners.tolist(), fp.carrier_mass,
                                         fp.carrier_com.tolist()]]


def _values(raw: Any, fld: str) -> tuple[float, ...]:
    if not isinstance(raw, list) or not 1 <= len(raw) <= MAX_STUDY_CHART_POINTS:
        raise StudyError(fld, raw, "a list of increasing numbers [m]")
    vals = tuple(number_field(v, f"{fld}[{k}]") for k, v in enumerate(raw))
    if any(b <= a for a, b in zip(vals, vals[1:])):
        raise StudyError(fld, raw, "a list of increasing numbers [m]")
    return vals


def parse_load_chart(raw: Any, robot: HybridRobot, fld: str = "evaluation.load_chart"
                     ) -> ChartEvaluation:
    """The checked ``evaluation.load_chart`` of a study (module docstring).

    Raises:
        StudyError: naming the field (``evaluation.load_chart.radius``, ``.fix.q4``, ...).
    """
    raw = check_fields(raw, {"radius", "height", "fix", "footprint", "safety"}, fld,
                       ("radius", "height"))
    radius, height = _values(raw["radius"], f"{fld}.radius"), _values(raw["height"],
                                                                        f"{fld}.height")
    if len(radius) * len(height) > MAX_STUDY_CHART_POINTS:
        raise StudyError(fld, f"{len(radius)} x {len(height)} points",
                         f"at most {MAX_STUDY_CHART_POINTS} chart points per candidate")
    fx = check_fields(raw.get("fix", {}) or {}, set(robot.u_names), f"{fld}.fix")
    fix = {k: number_field(v, f"{fld}.fix.{k}") for k, v in fx.items()}
    safety = number_field(raw.get("safety", DEFAULT_SAFETY), f"{fld}.safety", 1.0)
    footprint = None
    if raw.get("footprint") is not None:
        fp = check_fields(raw["footprint"], {"corners", "carrier_mass", "carrier_com"},
                          f"{fld}.footprint", ("corners", "carrier_mass", "carrier_com"))
        try:
            footprint = Footprint(np.array(fp["corners"], dtype=float),
                                  fp["carrier_mass"], np.array(fp["carrier_com"], dtype=float))
        except (SpecError, TypeError, ValueError) as exc:
            raise StudyError(f"{fld}.footprint", fp, getattr(exc, "expected", str(exc))
                             ) from None
    chart = ChartEvaluation(radius, height, fix, footprint, safety)
    try:  # the first point on the base: a bad fix or a redundant arm is refused now
        compute_candidate_chart(chart, robot, first_only=True)
    except SpecError as exc:
        raise StudyError(f"{fld}.fix" if exc.field.startswith("--fix") else fld, exc.value,
                         exc.expected) from None
    return chart


def compute_candidate_chart(chart: ChartEvaluation, robot: HybridRobot,
                            first_only: bool = False) -> LoadChart:
    """The candidate's load chart (with ``first_only``: its first grid point only)."""
    radius = chart.radius[:1] if first_only else chart.radius
    height = chart.height[:1] if first_only else chart.height
    return compute_load_chart(robot, radius, height, fix=chart.fix, footprint=chart.footprint,
                              safety=chart.safety)
