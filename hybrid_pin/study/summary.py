"""A study's summary: the best candidates per metric, the Pareto front, the failures.

From the table of :func:`hybrid_pin.study.run` (one row per candidate):

* the best candidates by each metric among the rows with status ``ok``: lowest peak forces
  (``push:<u>``, ``pull:<u>``) and ``peak_effort_ratio``; highest ``workspace_area``,
  ``reachable_fraction``, ``min_sigma_jz`` and ``min_transmission_deg``;
* the Pareto front of force against workspace area (minimise ``peak_effort_ratio``, or the
  largest push/pull of any actuator if the ratio is not recorded; maximise
  ``workspace_area``) among the ``ok`` rows: the candidates no other ``ok`` candidate beats in
  both (ties: the one with the lower index);
* the counts by status and the failures by error type.

:func:`summarize` returns it as plain data, :func:`format_summary` as text,
:func:`write_summary` writes ``summary.json`` and ``pareto.png`` into a folder (atomically,
never over a file hybrid_pin did not write: :mod:`hybrid_pin._files`).
"""

from __future__ import annotations

import io
import json
import math
import warnings
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from hybrid_pin._extras import require_plots
from hybrid_pin._files import png_with_marker, write_files
from hybrid_pin.study.spec import Study

__all__ = ["MAXIMISED", "SUMMARY_FILES", "TOP", "best_by_metric", "force_measure", "format_summary",
           "pareto_front", "plot_pareto", "require_matplotlib", "summarize", "write_summary"]

#: the files :func:`write_summary` writes into the study's ``--out`` (checked before the run)
SUMMARY_FILES = ("summary.json", "pareto.png")

#: metrics where more is better (every other metric column, the forces, is minimised)
MAXIMISED = ("workspace_area", "reachable_fraction", "min_sigma_jz", "min_transmission_deg",
             "rated_capacity")
#: candidates listed per metric
TOP = 3
#: unit of each metric column (forces: N for a prismatic actuator, N*m for a revolute one)
_UNITS = {"workspace_area": "m^2", "reachable_fraction": "-", "min_sigma_jz": "-",
          "min_transmission_deg": "deg", "peak_effort_ratio": "-"}


def require_matplotlib() -> None:
    """Raise MissingDependencyError (with the pip command) unless matplotlib imports."""
    require_plots("the study's Pareto plot")


def _num(x: Any) -> float | None:
    """A JSON-safe number (None for NaN/inf)."""
    x = float(x)
    return x if math.isfinite(x) else None


def force_measure(study: Study, df: Any) -> tuple[str, np.ndarray]:
    """The force axis of the Pareto front: ``peak_effort_ratio`` if recorded (and finite
    somewhere: an actuator without an effort limit makes it infinite), else the largest
    push/pull of any actuator per row (label, values)."""
    if "peak_effort_ratio" in df.columns:
        ratio = df["peak_effort_ratio"].to_numpy(dtype=float)
        if np.isfinite(ratio).any():
            return "peak_effort_ratio", ratio
    cols = [c for c in df.columns if c.startswith(("push:", "pull:"))]
    if not cols:
        return "", np.full(len(df), np.nan)
    with warnings.catch_warnings():  # rows of error candidates are all NaN: NaN, no warning
        warnings.simplefilter("ignore", RuntimeWarning)
        values = np.nanmax(df[cols].to_numpy(dtype=float), axis=1) if len(df) else np.zeros(0)
    return "largest push/pull", values


def _candidate(study: Study, row: Any) -> dict[str, Any]:
    return {"index": int(row["index"]), "key": str(row["key"]),
            "parameters": {p: float(row[p]) for p in study.param_names}}


def best_by_metric(study: Study, df: Any, top: int = TOP) -> dict[str, dict[str, Any]]:
    """metric column -> {"sense": "min"|"max", "best": [candidates with "value"]} over the
    ``ok`` rows with a finite value (ties: lower index first)."""
    ok = df[df["status"] == "ok"]
    out: dict[str, dict[str, Any]] = {}
    for col in study.metric_columns():
        if col not in ok.columns:
            continue
        values = ok[col].to_numpy(dtype=float)
        keep = np.isfinite(values)
        sense = "max" if col.split(":")[0] in MAXIMISED else "min"  # (per item: its kind's)
        sub, vals = ok[keep], values[keep]
        order = np.lexsort((sub["index"].to_numpy(), -vals if sense == "max" else vals))
        out[col] = {"sense": sense, "best": [
            {**_candidate(study, sub.iloc[i]), "value": float(vals[i])} for i in order[:top]]}
    return out


def pareto_front(x: np.ndarray, y: np.ndarray) -> np.ndarray:
    """Indices (into x, y) of the points not dominated when minimising x and maximising y,
    by increasing x; NaNs are never on the front."""
    x, y = np.asarray(x, dtype=float), np.asarray(y, dtype=float)
    idx = np.flatnonzero(np.isfinite(x) & np.isfinite(y))
    order = idx[np.lexsort((idx, -y[idx], x[idx]))]
    front, best = [], -np.inf
    for i in order:
        if y[i] > best:
            front.append(i)
            best = y[i]
    return np.array(front, dtype=int)


def summarize(study: Study, df: Any, top: int = TOP) -> dict[str, Any]:
    """The summary as plain data (JSON-ready; see the module docstring)."""
    status = df["status"].astype(str)
    errors = df[status == "error"]["error_type"].astype(str).value_counts()
    counts = {s: int((status == s).sum()) for s in ("ok", "infeasible", "error")}
    summary: dict[str, Any] = {
        "study": study.name, "digest": study.digest, "source": study.source,
        "candidates": int(len(df)), "status": counts,
        "skipped": int(df.attrs.get("skipped", 0)), "computed": int(df.attrs.get("computed", 0)),
        "failures_by_error_type": {str(k): int(v) for k, v in errors.items()},
        "best": best_by_metric(study, df, top), "pareto": None}
    label, force = force_measure(study, df)
    if label and "workspace_area" in df.columns:
        ok = (status == "ok").to_numpy()
        area = df["workspace_area"].to_numpy(dtype=float)
        sel = np.flatnonzero(ok)
        front = sel[pareto_front(force[ok], area[ok])]
        summary["pareto"] = {"force": label, "area": "workspace_area", "front": [
            {**_candidate(study, df.iloc[i]), "force": _num(force[i]), "area": _num(area[i])}
            for i in front]}
    return summary


def _fmt(v: Any) -> str:
    return "-" if v is None or (isinstance(v, float) and not math.isfinite(v)) else f"{v:.6g}"


def format_summary(summary: dict[str, Any], params: Sequence[str]) -> str:
    """The summary as a text table."""
    c = summary["status"]
    lines = [f"study {summary['study']}: {summary['candidates']} candidates ({c['ok']} ok, "
             f"{c['infeasible']} infeasible, {c['error']} error); {summary['skipped']} found "
             f"in the results, {summary['computed']} computed"]
    w = max([28, *(len(col) for col in summary["best"])])  # per-item names run longer
    head = f"  {'metric':<{w}} {'sense':<5} {'best':>12} {'index':>6}  " + "  ".join(
        f"{p:>10}" for p in params)
    lines += ["best candidates (status ok):", head]
    for col, entry in summary["best"].items():
        if not entry["best"]:
            lines.append(f"  {col:<{w}} {entry['sense']:<5} {'-':>12} {'-':>6}")
            continue
        b = entry["best"][0]
        lines.append(f"  {col:<{w}} {entry['sense']:<5} {_fmt(b['value']):>12} {b['index']:>6}  "
                     + "  ".join(f"{_fmt(b['parameters'][p]):>10}" for p in params))
    fails = summary["failures_by_error_type"]
    lines.append("failures by error type: " + (", ".join(f"{k} {v}" for k, v in fails.items())
                                               if fails else "none"))
    pareto = summary["pareto"]
    if pareto is not None:
        front = pareto["front"]
        lines.append(f"Pareto front ({pareto['force']} down, workspace_area up): {len(front)} "
                     f"candidate(s)")
        for p in front:
            lines.append(f"  index {p['index']:>6}  {pareto['force']} {_fmt(p['force'])}  "
                         f"area {_fmt(p['area'])} m^2")
    return "\n".join(lines)


def plot_pareto(study: Study, df: Any) -> bytes:
    """PNG bytes of force against workspace area: ok points, infeasible ones in grey, the
    Pareto front highlighted."""
    require_matplotlib()
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    label, force = force_measure(study, df)
    area = (df["workspace_area"].to_numpy(dtype=float) if "workspace_area" in df.columns
            else np.full(len(df), np.nan))
    status = df["status"].astype(str).to_numpy()
    fig = Figure(figsize=(7, 5))
    FigureCanvasAgg(fig)
    ax = fig.add_subplot(1, 1, 1)
    bad = status == "infeasible"
    ok = status == "ok"
    ax.scatter(area[bad], force[bad], c="0.75", s=18, label=f"infeasible ({int(bad.sum())})")
    ax.scatter(area[ok], force[ok], c="tab:blue", s=22, label=f"ok ({int(ok.sum())})")
    sel = np.flatnonzero(ok)
    front = sel[pareto_front(force[ok], area[ok])]
    if front.size:
        ax.plot(area[front], force[front], "o-", c="tab:red", mfc="none", ms=9,
                label=f"Pareto front ({front.size})")
        for i in front:
            ax.annotate(str(int(df["index"].iloc[i])), (area[i], force[i]), fontsize=7,
                        xytext=(4, 4), textcoords="offset points")
    unit = "[-]" if label == "peak_effort_ratio" else "[N or N*m]"
    ax.set_xlabel("workspace area [m^2]")
    ax.set_ylabel(f"{label or 'force'} {unit}")
    ax.set_title(f"study {study.name}: force vs workspace area ({len(df)} candidates)")
    ax.grid(True, alpha=0.3)
    ax.legend(loc="best", fontsize=8)
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=110, bbox_inches="tight")
    return png_with_marker(buf.getvalue())


def write_summary(study: Study, df: Any, out: str | Path, *, force: bool = False,
                  plot: bool = True) -> list[Path]:
    """Write ``summary.json`` and (if ``plot``) ``pareto.png`` into ``out``; returns the paths.

    Raises:
        MissingDependencyError: ``plot`` without matplotlib (nothing written).
        OutputFileError: a target is refused (see :mod:`hybrid_pin._files`).
    """
    out = Path(out)
    json_name, png_name = SUMMARY_FILES
    files: dict[str | Path, bytes | str] = {
        out / json_name: json.dumps(summarize(study, df), indent=1, allow_nan=False) + "\n"}
    if plot:
        files[out / png_name] = plot_pareto(study, df)
    return write_files(files, force=force, manifest=True)
