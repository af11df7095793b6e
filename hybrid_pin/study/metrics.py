"""A study's metrics and constraints: which columns a result row has, checked at load.

Metrics are named in the study's ``metrics`` list (:data:`METRICS`); three of them also come
*per item*, one column each, so that one loop or actuator can be studied without the others
dominating it:

* ``min_transmission_deg:<loop>``: the smallest min(μ, 180° − μ) [deg] of that loop;
* ``peak_effort_ratio:<actuator>``: its largest push / upper limit or pull / |lower limit|
  (:func:`hybrid_pin.actuators.effort_bounds`) over the poses and samples [-];
* ``rated_capacity:<radius>``: the load chart's rated capacity [kg] at that outreach
  (``evaluation.load_chart``; the smallest over the chart's heights reachable there),
  recorded for every radius of the chart;
* ``peak_pressure:<cylinder>``: the largest chamber pressure [bar] of that described cylinder
  (``cylinders:``) over the poses and samples, bore side pushing, rod side pulling
  (:func:`hybrid_pin.hydraulics.peak_pressures`).

Constraints (:data:`CONSTRAINTS`) bound metrics; ``min_transmission_deg``,
``max_effort_ratio``, ``min_rated_capacity`` and ``max_pressure_bar`` take a number (every
loop / actuator / chart radius / cylinder) or a mapping per item (``{boom_cyl: 20}``,
``{2.5: 500}``, ``{lift: 230}``). A constraint records the metric columns it bounds.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any

from hybrid_pin.exceptions import StudyError
from hybrid_pin.study.parameters import check_fields, number_field

__all__ = ["CONSTRAINTS", "ITEMISED", "METRICS", "UPPER_BOUNDED", "WORKSPACE_METRICS",
           "Constraints", "metric_columns", "parse_metrics_and_constraints", "radius_key"]

#: metric -> what it records (the columns are :func:`metric_columns`)
METRICS = {
    "peak_force": "push:<u> and pull:<u>, the largest positive and negative force [N, N*m] per "
                  "actuator over every pose and sample, and peak_effort_ratio (the largest "
                  "|force| / effort limit over the actuators)",
    "workspace_area": "area [m^2] of the surface the end effector sweeps over the two swept "
                      "coordinates (grid cells whose four corners close)",
    "reachable_fraction": "share of the workspace grid points that close",
    "min_sigma_jz": "smallest sigma_min(J_z) over the poses and samples (dead-centre margin)",
    "min_transmission_deg": "smallest transmission angle, min(mu, 180 - mu) [deg], over "
                            "loops, poses and samples",
}
#: itemised metric -> what its item names (the column is ``<metric>:<item>``)
ITEMISED = {"min_transmission_deg": "loop", "peak_effort_ratio": "actuator",
            "rated_capacity": "radius", "peak_pressure": "cylinder"}
#: itemised metrics bounded from above by their constraint (the others from below)
UPPER_BOUNDED = ("peak_effort_ratio", "peak_pressure")
#: the metrics read from the workspace grid
WORKSPACE_METRICS = ("workspace_area", "reachable_fraction")
#: constraint -> (kind, the metric it needs); "item": a number or a mapping per item
CONSTRAINTS = {"strokes_closable": ("bool", None), "force_limits": ("bool", "peak_force"),
               "min_sigma_jz": ("float", "min_sigma_jz"),
               "min_transmission_deg": ("item", "min_transmission_deg"),
               "min_workspace_area": ("float", "workspace_area"),
               "min_reachable_fraction": ("float", "reachable_fraction"),
               "max_effort_ratio": ("item", "peak_effort_ratio"),
               "min_rated_capacity": ("item", "rated_capacity"),
               "max_pressure_bar": ("item", "peak_pressure")}


@dataclass(frozen=True)
class Constraints:
    """Design constraints; a candidate that violates one is recorded as ``infeasible``.

    ``by_item`` holds the bounds per item: ``{"min_transmission_deg:boom_cyl": 20.0,
    "rated_capacity:2.5": 500.0, "peak_effort_ratio:boom_stroke": 0.9,
    "peak_pressure:lift": 230.0}`` (a lower bound for the first two kinds, an upper bound for
    the effort ratio and the pressure [bar]: :data:`UPPER_BOUNDED`).
    """

    strokes_closable: bool = False
    force_limits: bool = False
    min_sigma_jz: float | None = None
    min_transmission_deg: float | None = None
    min_workspace_area: float | None = None
    min_reachable_fraction: float | None = None
    max_effort_ratio: float | None = None
    by_item: dict[str, float] = field(default_factory=dict)


def radius_key(radius: float) -> str:
    """The item text of a chart radius in a column name: ``rated_capacity:2.5``."""
    return repr(float(radius))


def metric_columns(metrics: Sequence[str], u_names: Sequence[str]) -> tuple[str, ...]:
    """The metric columns of the results, in order."""
    cols: list[str] = []
    for m in metrics:
        if m == "peak_force":
            cols += [f"{side}:{u}" for u in u_names for side in ("push", "pull")]
            cols.append("peak_effort_ratio")
        else:
            cols.append(m)
    return tuple(cols)


def _items(kind: str, loops: Sequence[str], u_names: Sequence[str],
           radii: Sequence[float], cyls: Sequence[str]) -> list[str]:
    return {"loop": list(loops), "actuator": list(u_names),
            "radius": [radius_key(r) for r in radii], "cylinder": list(cyls)}[kind]


def _item(metric: str, item: Any, fld: str, loops: Sequence[str], u_names: Sequence[str],
          radii: Sequence[float], cyls: Sequence[str] = ()) -> str:
    """The column ``metric:item`` after the item is checked against the robot / chart."""
    kind = ITEMISED[metric]
    valid = _items(kind, loops, u_names, radii, cyls)
    if kind == "cylinder" and not cyls:
        raise StudyError(fld, f"{metric}:{item}", "a described cylinder (``cylinders:`` with "
                         "an actuated stroke): the base description has none")
    if kind == "radius":
        if not radii:
            raise StudyError(fld, f"{metric}:{item}", "evaluation.load_chart for a rated "
                             "capacity")
        try:
            item = radius_key(float(item))
        except (TypeError, ValueError):
            pass
    if item not in valid:
        raise StudyError(fld, f"{metric}:{item}", f"a {kind} of the "
                         f"{'chart' if kind == 'radius' else 'base description'}: one of {valid}")
    return f"{metric}:{item}"


def _parse_metric(m: Any, fld: str, loops, u_names, radii, cyls) -> str:
    if isinstance(m, str) and m in METRICS:
        return m
    if isinstance(m, str) and m.partition(":")[0] in ITEMISED and m.partition(":")[2]:
        name, _, item = m.partition(":")
        return _item(name, item, fld, loops, u_names, radii, cyls)
    raise StudyError(fld, m, f"one of {list(METRICS)} or <metric>:<item> for "
                     f"{sorted(ITEMISED)} (a loop, an actuator, a chart radius, a cylinder)")


def _check_metrics(metrics: Sequence[str], ev: Any, field_of: dict[str, str]) -> None:
    """Each metric can be computed from the evaluation (``field_of``: the study field that
    asked for it, a constraint or ``metrics``)."""
    for m in metrics:
        if ev.grid is None and m in WORKSPACE_METRICS:
            raise StudyError(field_of[m], m, "evaluation.workspace for this metric")
        if ev.grid is None and ev.trajectory is None and not m.startswith("rated_capacity:"):
            raise StudyError(field_of[m], m, "evaluation.workspace or evaluation.trajectory "
                             "for this metric (a load chart gives rated capacities only)")
    if "workspace_area" in metrics and len(ev.swept) != 2:
        raise StudyError(field_of["workspace_area"], "workspace_area", f"exactly two swept "
                         f"coordinates in evaluation.workspace (swept: {list(ev.swept)}; fix "
                         "the others)")


def parse_metrics_and_constraints(raw: dict[str, Any], ev: Any, loops: Sequence[str],
                                  u_names: Sequence[str], radii: Sequence[float],
                                  cyls: Sequence[str] = ()
                                  ) -> tuple[tuple[str, ...], Constraints]:
    """The study's metrics (canonical order: :data:`METRICS`, then the itemised ones as given)
    and constraints.

    Args:
        raw: the study; ev: its :class:`~hybrid_pin.study.spec.Evaluation`; loops, u_names:
            the base description's loops and actuators; radii: the load chart's radii [m];
            cyls: its described cylinders whose stroke is actuated.

    Raises:
        StudyError: an unknown metric or item (listing the valid ones), a bad constraint.
    """
    cons = check_fields(raw.get("constraints", {}) or {}, set(CONSTRAINTS), "constraints")
    sweeps = ev.grid is not None or ev.trajectory is not None
    # the default: every metric this evaluation can give (the area only over two coordinates)
    default = [m for m in METRICS if sweeps and (ev.grid is not None or m not in
               WORKSPACE_METRICS) and (m != "workspace_area" or len(ev.swept) == 2)]
    given = raw.get("metrics", default)
    if not isinstance(given, list) or not (given or radii) or len(given) > 64:
        raise StudyError("metrics", given, f"a list of metrics from {list(METRICS)}")
    metrics: list[str] = []
    field_of: dict[str, str] = {}

    def add(m: str, fld: str) -> None:
        if m not in metrics:
            metrics.append(m)
            field_of[m] = fld

    for k, m in enumerate(given):
        add(_parse_metric(m, f"metrics[{k}]", loops, u_names, radii, cyls), "metrics")
    for r in radii:  # a load chart always records its rated capacities
        add(f"rated_capacity:{radius_key(r)}", "evaluation.load_chart")
    kw: dict[str, Any] = {}
    by_item: dict[str, float] = {}
    for name, value in cons.items():
        kind, needs = CONSTRAINTS[name]
        fld = f"constraints.{name}"
        if kind == "bool":
            if not isinstance(value, bool):
                raise StudyError(fld, value, "true or false")
            kw[name] = value
            if value and needs is not None:
                add(needs, fld)
        elif kind == "item" and isinstance(value, dict):  # a bound per loop/actuator/radius
            if not value:
                raise StudyError(fld, value, "a number or a mapping of items to numbers")
            assert needs is not None  # (every "item" constraint bounds a metric)
            for item, bound in value.items():
                col = _item(needs, item, f"{fld}.{item}", loops, u_names, radii, cyls)
                by_item[col] = number_field(bound, f"{fld}.{item}")
                add(col, fld)
        elif name in ("min_rated_capacity", "max_pressure_bar"):  # a number: every item
            bound = number_field(value, fld)
            assert needs is not None
            items = _items(ITEMISED[needs], loops, u_names, radii, cyls)
            if not items:
                raise StudyError(fld, value, "evaluation.load_chart for a rated capacity"
                                 if needs == "rated_capacity" else "a described cylinder "
                                 "(``cylinders:`` with an actuated stroke)")
            for item in items:
                by_item[f"{needs}:{item}"] = bound
                add(f"{needs}:{item}", fld)
        else:  # a number: over every loop / actuator, as the global metric
            kw[name] = number_field(value, fld)
            add("peak_force" if needs == "peak_effort_ratio" else str(needs), fld)
    itemised = [m for m in metrics if m.startswith("peak_effort_ratio:")]
    if itemised:  # the per-actuator ratios come with the peak forces
        add("peak_force", field_of[itemised[0]])
    _check_metrics(metrics, ev, field_of)
    base = [m for m in METRICS if m in metrics]
    return tuple(base + [m for m in metrics if m not in METRICS]), \
        Constraints(**kw, by_item=by_item)
