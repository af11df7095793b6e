"""Load charts of a crane-like arm: rated capacity [kg] over outreach × height (issue 26, item 3).

:mod:`~hybrid_pin.load_chart.chart` computes the chart (inverse kinematics per grid point,
holding forces linear in the payload, actuator limits and tipping);
:mod:`~hybrid_pin.load_chart.targets` where the grid points lie (the arm's plane, the tool
point's lateral offset from the slew axis); :mod:`~hybrid_pin.load_chart.tipping` the
payload each footprint edge allows;
:mod:`~hybrid_pin.load_chart.output` writes it as CSV, JSON and a PNG chart.
"""

from hybrid_pin.load_chart.chart import (
    DEFAULT_SAFETY,
    MAX_CHART_POINTS,
    PROBE_MASS,
    LoadChart,
    compute_capacity,
    compute_load_chart,
    slew_axis,
    slew_axis_tilt,
)
from hybrid_pin.load_chart.output import (
    OUTPUT_FILES,
    load_chart_csv,
    require_matplotlib,
    write_load_chart,
)
from hybrid_pin.load_chart.tipping import Footprint, compute_body_masses, compute_tipping_bounds

__all__ = ["DEFAULT_SAFETY", "MAX_CHART_POINTS", "OUTPUT_FILES", "PROBE_MASS", "Footprint",
           "LoadChart", "compute_body_masses", "compute_capacity", "compute_load_chart",
           "compute_tipping_bounds", "load_chart_csv", "require_matplotlib", "slew_axis",
           "slew_axis_tilt", "write_load_chart"]
