"""The files of a load chart: ``load_chart.csv``, ``load_chart.json`` and ``load_chart.png``.

The CSV has one row per grid point (radius, height, reachable, capacity, governing limit, the
pose u and the holding forces at the rated load, units in the headers); the JSON the grid,
the rule, the limits used and the chart as nested lists (rows: heights; ``null`` where a point
is unreachable or nothing bounds the payload; why a point is unreachable, a sentence per point
in ``unreachable_reason`` and counted per reason in ``unreachable``); the PNG the capacity
contours over outreach × height (a crane's sticker) over the governing limit, shaded
(matplotlib, the ``[plots]`` extra). All three are written together through :mod:`hybrid_pin._files`.
"""

from __future__ import annotations

import csv
import io
import json
from pathlib import Path

import numpy as np

from hybrid_pin import _extras
from hybrid_pin._extras import require_plots
from hybrid_pin._files import write_files
from hybrid_pin.load_chart.chart import LoadChart

__all__ = ["OUTPUT_FILES", "PLOTS_INSTALL", "load_chart_csv", "load_chart_json",
           "require_matplotlib", "write_load_chart"]

#: the files :func:`write_load_chart` writes into its folder (checked before the computing)
OUTPUT_FILES = ("load_chart.csv", "load_chart.json", "load_chart.png")
#: the pip command that installs matplotlib for ``load_chart.png``
PLOTS_INSTALL = _extras.PLOTS_INSTALL


def require_matplotlib() -> None:
    """Raise MissingDependencyError (with the pip command) unless matplotlib imports."""
    require_plots("the load chart plot (load_chart.png)")


def _unit(chart: LoadChart, k: int, unit_of_u: dict[str, str]) -> tuple[str, str]:
    u = chart.u_names[k]
    return unit_of_u[u], "N" if unit_of_u[u] == "m" else "N*m"


def load_chart_csv(chart: LoadChart, u_units: dict[str, str]) -> str:
    """CSV text: a row per grid point, rows by height then radius.

    Args:
        chart: the chart; u_units: joint -> "rad" or "m".
    """
    buf = io.StringIO(newline="")
    w = csv.writer(buf)
    units = [_unit(chart, k, u_units) for k in range(len(chart.u_names))]
    w.writerow(["radius [m]", "height [m]", "reachable [-]", "capacity [kg]", "governing",
                *[f"{u} [{a}]" for u, (a, _) in zip(chart.u_names, units, strict=True)],
                *[f"tau_{u} at capacity [{f}]" for u, (_, f) in zip(chart.u_names, units,
                                                                     strict=True)]])
    for i, h in enumerate(chart.height):
        for j, r in enumerate(chart.radius):
            cap = float(chart.capacity[i, j])
            m = cap if np.isfinite(cap) else np.nan
            tau = chart.tau0[i, j] + m * chart.tau1[i, j]
            w.writerow([repr(float(r)), repr(float(h)), repr(float(chart.reachable[i, j])),
                        repr(cap), chart.governing[i, j],
                        *[repr(float(v)) for v in chart.U[i, j]],
                        *[repr(float(v)) for v in tau]])
    return buf.getvalue()


def _nested(a: np.ndarray) -> list:
    return [[float(v) if np.isfinite(v) else None for v in row] for row in a]


def load_chart_json(chart: LoadChart, name: str = "") -> str:
    """JSON text: :meth:`LoadChart.summary`, the robot's name and the chart's grids."""
    out = {"robot": name, **chart.summary(),
           "capacity_kg": _nested(chart.capacity),
           "governing": [[str(g) or None for g in row] for row in chart.governing],
           "unreachable_reason": None if chart.reason is None else
           [[str(t) or None for t in row] for row in chart.reason]}
    return json.dumps(out, indent=2) + "\n"


def _figure(chart: LoadChart, title: str) -> bytes:
    require_matplotlib()
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.colors import ListedColormap
    from matplotlib.figure import Figure
    from matplotlib.patches import Patch

    fig = Figure(figsize=(8, 6))
    FigureCanvasAgg(fig)
    ax = fig.add_subplot(1, 1, 1)
    labels = sorted({str(g) for g in chart.governing[chart.reachable]})
    code = np.full(chart.capacity.shape, np.nan)
    for k, label in enumerate(labels):
        code[chart.governing == label] = k
    palette = ["#cfe2f3", "#f4cccc", "#d9ead3", "#fff2cc", "#d9d2e9", "#fce5cd", "#d0e0e3",
               "#ead1dc"]
    if labels:
        colours = [palette[k % len(palette)] for k in range(len(labels))]
        ax.pcolormesh(chart.radius, chart.height, np.ma.masked_invalid(code),
                      cmap=ListedColormap(colours), vmin=-0.5, vmax=len(labels) - 0.5,
                      shading="nearest")
        ax.legend(handles=[Patch(color=c, label=f"governed by {lab}")
                           for c, lab in zip(colours, labels, strict=True)],
                  loc="upper right", fontsize=7)
    cap = np.where(chart.reachable & np.isfinite(chart.capacity), chart.capacity, np.nan)
    if chart.radius.size > 1 and chart.height.size > 1 and np.isfinite(cap).sum() >= 4:
        cs = ax.contour(chart.radius, chart.height, np.ma.masked_invalid(cap), colors="k",
                        linewidths=0.8)
        ax.clabel(cs, fmt="%.0f kg", fontsize=7)
    ok = chart.reachable
    rr, hh = np.meshgrid(chart.radius, chart.height)
    ax.scatter(rr[~ok], hh[~ok], marker="x", color="0.6", s=10)
    ax.set_xlabel("outreach: tool point from the slew axis [m]")
    ax.set_ylabel("height of the tool point, world z [m]")
    ax.set_title(title, fontsize=9)
    ax.grid(True, alpha=0.3)
    fig.tight_layout()
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=110)
    return buf.getvalue()


def write_load_chart(chart: LoadChart, out: str | Path, u_units: dict[str, str], *,
                     name: str = "", inputs: tuple[str | Path, ...] = (),
                     force: bool = False) -> list[Path]:
    """Write load_chart.csv, load_chart.json and load_chart.png into ``out`` (all or none).

    Args:
        chart: the chart; out: the folder; u_units: joint -> "rad" or "m"; name: the robot's.
        inputs: files the command read (never overwritten); force: as :func:`write_files`.
    """
    out = Path(out)
    s = f" (tipping x{chart.safety:g})" if chart.footprint is not None else ""
    png = _figure(chart, f"rated capacity of {name or 'the arm'} [kg]{s}; x: unreachable")
    contents: tuple[bytes | str, ...] = (load_chart_csv(chart, u_units),
                                         load_chart_json(chart, name), png)
    files: dict[str | Path, bytes | str] = {out / n: c for n, c in zip(OUTPUT_FILES, contents)}
    return write_files(files, inputs=inputs, force=force, manifest=True)
