"""A design study: its file, validated before any candidate is built (``hybrid-pin study``).

A study file (YAML) names a base arm description, the parameters to vary (each a path into
the description, :mod:`hybrid_pin.study.paths`), how to sample them, what to evaluate for
every candidate and which metrics and constraints to record::

    name: boom_mounts
    base: ../mini_excavator/mini_excavator.yaml    # relative to this file
    parameters:
      - {name: foot_x, path: "loops[boom_cyl].lk1.joint.origin.xyz[0]", range: [0.4, 0.6], count: 5}
      - {name: lug_z,  path: "loops[boom_cyl].closure.successor.xyz[2]", values: [-0.26, -0.22]}
      - {name: lug_x,  path: "loops[boom_cyl].closure.successor.xyz[0]",
         distribution: {type: normal, mean: 1.0, std: 0.05}}          # lhs / random only
    sampling: {method: grid}            # grid | lhs | random; lhs/random: samples, seed
    evaluation:
      workspace: {grid: 7, fix: {q1: 0.0, q4: 0.0}}   # statics envelope over this grid
      trajectory: {file: dig.csv}                     # and/or inverse dynamics of a motion
      payload: 50.0                                   # [kg] at the end effector
      tool_force: [0, 0, -500]                        # [N] at the end effector, world axes
    metrics: [peak_force, workspace_area, reachable_fraction, min_sigma_jz,
              min_transmission_deg]
    constraints: {strokes_closable: true, force_limits: true, min_sigma_jz: 0.02}
    chunk_size: 8                       # candidates per task

Everything a worker needs travels inside :class:`Study` (the base description as plain data,
the trajectory as arrays), so workers on other hosts need no files. The study's
:attr:`Study.digest` hashes what determines a candidate's result; a candidate's key hashes the
digest and its parameter values (resume skips keys already in the results).
"""

from __future__ import annotations

import hashlib
import json
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from hybrid_pin.designer import differentiate_samples, load_trajectory_table
from hybrid_pin.exceptions import SpecError, StudyError
from hybrid_pin.robot import HybridRobot, build_robot
from hybrid_pin.spec import check_name, spec_from_dict
from hybrid_pin.spec.io import read_yaml_file
from hybrid_pin.study.paths import (
    PathStep,
    first_missing,
    parse_path,
    plain_copy,
    resolve_path,
    set_path,
)
from hybrid_pin.study.sampling import Sampling, sample_values

__all__ = ["Parameter", "Evaluation", "Constraints", "Study", "Candidate", "METRICS",
           "MAX_WORKSPACE_POINTS", "load_study", "study_from_dict", "candidates",
           "candidate_key"]

#: metric -> what it records (the columns are :meth:`Study.metric_columns`)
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
_WORKSPACE_METRICS = ("workspace_area", "reachable_fraction")
#: constraint -> (kind, the metric it needs)
_CONSTRAINTS = {"strokes_closable": ("bool", None), "force_limits": ("bool", "peak_force"),
                "min_sigma_jz": ("float", "min_sigma_jz"),
                "min_transmission_deg": ("float", "min_transmission_deg"),
                "min_workspace_area": ("float", "workspace_area"),
                "min_reachable_fraction": ("float", "reachable_fraction")}
#: workspace grid points per candidate at most (grid ** swept coordinates)
MAX_WORKSPACE_POINTS = 10_000
#: the study file format's version (part of the digest)
FORMAT_VERSION = 1


@dataclass(frozen=True)
class Parameter:
    """One varied field: ``path`` into the description; a range (low, high, count), a list of
    ``values`` or a ``distribution`` (type, a, b: uniform low/high or normal mean/std)."""

    name: str
    path: str
    steps: tuple[PathStep, ...]
    base_value: float | None  # None: the base leaves the field at its default
    low: float | None = None
    high: float | None = None
    count: int | None = None
    values: tuple[float, ...] | None = None
    distribution: tuple[str, float, float] | None = None


@dataclass(frozen=True)
class Evaluation:
    """What is computed for each candidate (see the module docstring)."""

    grid: int | None
    fix: dict[str, float]
    swept: tuple[str, ...]
    trajectory_file: str | None
    trajectory: tuple[np.ndarray, np.ndarray, np.ndarray] | None  # U, dU, ddU
    payload: float | None
    tool_force: tuple[float, float, float] | None


@dataclass(frozen=True)
class Constraints:
    """Design constraints; a candidate that violates one is recorded as ``infeasible``."""

    strokes_closable: bool = False
    force_limits: bool = False
    min_sigma_jz: float | None = None
    min_transmission_deg: float | None = None
    min_workspace_area: float | None = None
    min_reachable_fraction: float | None = None


@dataclass(frozen=True)
class Candidate:
    """One design: its place in the sampling, its resume key and its parameter values."""

    index: int
    key: str
    values: tuple[float, ...]


@dataclass(frozen=True)
class Study:
    """A validated study (everything a worker needs; picklable)."""

    name: str
    source: str | None
    base: dict[str, Any] = field(repr=False)
    base_source: str | None
    parameters: tuple[Parameter, ...]
    sampling: Sampling
    evaluation: Evaluation
    metrics: tuple[str, ...]
    constraints: Constraints
    chunk_size: int
    u_names: tuple[str, ...]
    digest: str

    @property
    def param_names(self) -> tuple[str, ...]:
        return tuple(p.name for p in self.parameters)

    def metric_columns(self) -> tuple[str, ...]:
        """The metric columns of the results, in order."""
        cols: list[str] = []
        for m in self.metrics:
            if m == "peak_force":
                cols += [f"{side}:{u}" for u in self.u_names for side in ("push", "pull")]
                cols.append("peak_effort_ratio")
            else:
                cols.append(m)
        return tuple(cols)

    def columns(self) -> tuple[str, ...]:
        """Every column of a result row, in order."""
        return ("index", "key", *self.param_names, *self.metric_columns(), "status",
                "violations", "error_type", "error_message", "seconds")


def _keys(obj: Any, allowed: set[str], fld: str, required: tuple[str, ...] = ()) -> dict:
    if not isinstance(obj, dict):
        raise StudyError(fld, obj, "a mapping")
    unknown = sorted(map(str, set(obj) - allowed))
    if unknown:
        raise StudyError(f"{fld}.{unknown[0]}", obj[unknown[0]],
                         f"one of the fields {sorted(allowed)}")
    for key in required:
        if key not in obj:
            raise StudyError(f"{fld}.{key}", None, "a value (required)")
    return obj


def _number(obj: Any, fld: str, low: float = -1e9, high: float = 1e9) -> float:
    if isinstance(obj, bool) or not isinstance(obj, (int, float)) or not low <= obj <= high:
        raise StudyError(fld, obj, f"a finite number in [{low:g}, {high:g}]")
    return float(obj)


def _integer(obj: Any, fld: str, low: int, high: int) -> int:
    if isinstance(obj, bool) or not isinstance(obj, int) or not low <= obj <= high:
        raise StudyError(fld, obj, f"an integer in [{low}, {high}]")
    return int(obj)


def _parameter(raw: Any, i: int, base: dict[str, Any]) -> Parameter:
    fld = f"parameters[{i}]"
    raw = _keys(raw, {"name", "path", "range", "count", "values", "distribution"}, fld, ("path",))
    steps = parse_path(raw["path"], f"{fld}.path")
    base_value = resolve_path(base, steps, raw["path"], f"{fld}.path", missing_ok=True)
    name = check_name(raw.get("name", raw["path"]), f"{fld}.name")
    given = [k for k in ("range", "values", "distribution") if k in raw]
    if len(given) != 1:
        raise StudyError(fld, sorted(raw), "exactly one of range (with count), values or "
                         "distribution")
    kw: dict[str, Any] = {}
    if "range" in raw:
        rng = raw["range"]
        if not isinstance(rng, list) or len(rng) != 2:
            raise StudyError(f"{fld}.range", rng, "[low, high]")
        lo, hi = (_number(v, f"{fld}.range") for v in rng)
        if not lo < hi:
            raise StudyError(f"{fld}.range", rng, "low < high")
        kw.update(low=lo, high=hi)
        if "count" in raw:
            kw["count"] = _integer(raw["count"], f"{fld}.count", 1, 10_000)
    elif "count" in raw:
        raise StudyError(f"{fld}.count", raw["count"], "a count only beside a range")
    if "values" in raw:
        vals = raw["values"]
        if not isinstance(vals, list) or not 1 <= len(vals) <= 10_000:
            raise StudyError(f"{fld}.values", vals, "a list of 1 to 10000 numbers")
        kw["values"] = tuple(_number(v, f"{fld}.values[{k}]") for k, v in enumerate(vals))
    if "distribution" in raw:
        d = _keys(raw["distribution"], {"type", "low", "high", "mean", "std"},
                  f"{fld}.distribution", ("type",))
        kind = d["type"]
        if kind == "uniform":
            a, b = (_number(d.get(k), f"{fld}.distribution.{k}") for k in ("low", "high"))
            if not a < b:
                raise StudyError(f"{fld}.distribution", d, "low < high")
        elif kind == "normal":
            a = _number(d.get("mean"), f"{fld}.distribution.mean")
            b = _number(d.get("std"), f"{fld}.distribution.std", 0.0)
            if not b > 0.0:
                raise StudyError(f"{fld}.distribution.std", b, "a positive number")
        else:
            raise StudyError(f"{fld}.distribution.type", kind, "uniform or normal")
        kw["distribution"] = (kind, a, b)
    if base_value is None:
        _check_default_field(base, steps, raw["path"], f"{fld}.path")
    return Parameter(name=name, path=raw["path"], steps=steps, base_value=base_value, **kw)


def _check_default_field(base: dict, steps: tuple[PathStep, ...], path: str, fld: str) -> None:
    """A path that the base leaves out must name fields of the description format: each key
    from the first missing one on is set in a copy and the description's own reader says
    whether it knows the key (any other complaint is about the trial value 1.0, which the
    candidates' own values replace)."""
    k = first_missing(base, steps)
    assert k is not None  # resolve_path returned None: some key is missing
    for end in range(k + 1, len(steps) + 1):
        if steps[end - 1].key is None:
            raise StudyError(fld, path, f"{steps[k].key!r} written in the base description: "
                             "it is left at its default there, so there is no element to "
                             "select in it")
        trial = plain_copy(base)
        set_path(trial, steps[:end], 1.0, path, fld)
        try:
            spec_from_dict(trial, source="study parameter check")
        except SpecError as exc:
            if exc.expected.startswith("a known key"):
                raise StudyError(fld, path, f"a field of the description format: {exc.field} "
                                 f"is not one ({exc.expected})") from None


def _evaluation(raw: Any, robot: HybridRobot, here: Path, metrics: tuple[str, ...]) -> Evaluation:
    fld = "evaluation"
    raw = _keys(raw, {"workspace", "trajectory", "payload", "tool_force"}, fld)
    if "workspace" not in raw and "trajectory" not in raw:
        raise StudyError(fld, sorted(raw), "a workspace and/or a trajectory to evaluate")
    grid, fix = None, {}
    swept: tuple[str, ...] = ()
    if "workspace" in raw:
        ws = _keys(raw["workspace"], {"grid", "fix"}, f"{fld}.workspace")
        grid = _integer(ws.get("grid", 7), f"{fld}.workspace.grid", 2, 1000)
        fx = _keys(ws.get("fix", {}), set(robot.u_names), f"{fld}.workspace.fix")
        fix = {k: _number(v, f"{fld}.workspace.fix.{k}") for k, v in fx.items()}
        swept = tuple(u for u in robot.u_names if u not in fix)
        if not swept:
            raise StudyError(f"{fld}.workspace.fix", sorted(fix), "at least one actuated "
                             "coordinate left to sweep")
        if grid ** len(swept) > MAX_WORKSPACE_POINTS:
            raise StudyError(f"{fld}.workspace.grid", grid, f"grid ** {len(swept)} swept "
                             f"coordinates {list(swept)} <= {MAX_WORKSPACE_POINTS} points (fix "
                             "some coordinates or lower the grid)")
    traj, tfile = None, None
    if "trajectory" in raw:
        tr = _keys(raw["trajectory"], {"file"}, f"{fld}.trajectory", ("file",))
        if not isinstance(tr["file"], str):
            raise StudyError(f"{fld}.trajectory.file", tr["file"], "a CSV file name")
        path = (here / tr["file"]).resolve()
        t, U, dU, ddU = load_trajectory_table(path, robot)
        if dU is None or ddU is None:
            dU_f, ddU_f = differentiate_samples(t, U)
            dU = dU_f if dU is None else dU
            ddU = ddU_f if ddU is None else ddU
        traj, tfile = (U, dU, ddU), str(path)
    payload = None
    if raw.get("payload") is not None:
        payload = _number(raw["payload"], f"{fld}.payload", 0.0)
    tool = raw.get("tool_force")
    if tool is not None:
        if not isinstance(tool, list) or len(tool) != 3:
            raise StudyError(f"{fld}.tool_force", tool, "[fx, fy, fz] in N (world axes)")
        tool = tuple(_number(v, f"{fld}.tool_force[{k}]") for k, v in enumerate(tool))
    if (payload is not None or tool is not None) and robot.ee_name is None:
        raise StudyError(f"{fld}.payload", payload, "an end effector in the base description "
                         "for payload and tool force")
    for m in metrics:
        if grid is None and m in _WORKSPACE_METRICS:
            raise StudyError("metrics", m, "evaluation.workspace for this metric")
    if "workspace_area" in metrics and len(swept) != 2:
        raise StudyError("metrics", "workspace_area", f"exactly two swept coordinates in "
                         f"evaluation.workspace (swept: {list(swept)}; fix the others)")
    return Evaluation(grid, fix, swept, tfile, traj, payload, tool)  # type: ignore[arg-type]


def _metrics_and_constraints(raw: dict[str, Any], has_workspace: bool
                             ) -> tuple[tuple[str, ...], Constraints]:
    cons = _keys(raw.get("constraints", {}) or {}, set(_CONSTRAINTS), "constraints")
    default = [m for m in METRICS if has_workspace or m not in _WORKSPACE_METRICS]
    given = raw.get("metrics", default)
    if not isinstance(given, list) or not given:
        raise StudyError("metrics", given, f"a list of metrics from {list(METRICS)}")
    metrics = []
    for k, m in enumerate(given):
        if m not in METRICS:
            raise StudyError(f"metrics[{k}]", m, f"one of {list(METRICS)}")
        if m not in metrics:
            metrics.append(m)
    kw: dict[str, Any] = {}
    for name, value in cons.items():
        kind, needs = _CONSTRAINTS[name]
        if kind == "bool":
            if not isinstance(value, bool):
                raise StudyError(f"constraints.{name}", value, "true or false")
            kw[name] = value
        else:
            kw[name] = _number(value, f"constraints.{name}")
        if needs is not None and needs not in metrics and value is not False:
            metrics.append(needs)  # a constraint records the metric it bounds
    return tuple(m for m in METRICS if m in metrics), Constraints(**kw)


def _digest(base: dict, parameters: tuple[Parameter, ...], ev: Evaluation,
            metrics: tuple[str, ...], cons: Constraints) -> str:
    h = hashlib.sha256()
    doc = {"version": FORMAT_VERSION, "base": base,
           "parameters": [[p.name, p.path] for p in parameters],
           "evaluation": [ev.grid, sorted(ev.fix.items()), ev.payload, ev.tool_force],
           "metrics": list(metrics), "constraints": repr(cons)}
    h.update(json.dumps(doc, sort_keys=True, default=repr).encode())
    if ev.trajectory is not None:
        for arr in ev.trajectory:
            h.update(np.ascontiguousarray(arr, dtype=float).tobytes())
    return h.hexdigest()


def study_from_dict(raw: Any, source: str | None = None, here: str | Path = ".") -> Study:
    """Validate a study given as data (the parsed YAML); ``here`` is the folder that relative
    file names (``base``, the trajectory) start from.

    The base description is loaded and built once here, so a bad base, a path that names no
    field, a bad range or an unknown metric is an error before any candidate is evaluated.

    Raises:
        StudyError: a bad field of the study (naming it).
        SpecError (or a subclass): the base description itself is invalid.
    """
    here = Path(here)
    raw = _keys(raw, {"name", "base", "parameters", "sampling", "evaluation", "metrics",
                      "constraints", "chunk_size"}, "study", ("base", "parameters", "evaluation"))
    name = check_name(raw.get("name", "study"), "name")
    base_raw, base_source = raw["base"], None
    if isinstance(raw["base"], str):
        base_path = (here / raw["base"]).resolve()
        if base_path.suffix not in (".yaml", ".yml"):
            raise StudyError("base", raw["base"], "a YAML arm description (.yaml/.yml): a "
                             "study varies fields of the description by path")
        base_raw, base_source = read_yaml_file(base_path), str(base_path)
    elif not isinstance(base_raw, dict):
        raise StudyError("base", base_raw, "a description file name or an inline description")
    base = plain_copy(base_raw)
    robot = build_robot(spec_from_dict(plain_copy(base), source=base_source or "base"))
    params = raw["parameters"]
    if not isinstance(params, list) or not 1 <= len(params) <= 64:
        raise StudyError("parameters", params, "a list of 1 to 64 parameters")
    parameters = tuple(_parameter(p, i, base) for i, p in enumerate(params))
    names = [p.name for p in parameters]
    dup = sorted({n for n in names if names.count(n) > 1})
    if dup:
        raise StudyError("parameters", dup, "unique parameter names")
    has_ws = isinstance(raw["evaluation"], dict) and "workspace" in raw["evaluation"]
    metrics, cons = _metrics_and_constraints(raw, has_ws)
    evaluation = _evaluation(raw["evaluation"], robot, here, metrics)
    sampling = Sampling.parse(raw.get("sampling", {"method": "grid"}), parameters)
    chunk = _integer(raw.get("chunk_size", 8), "chunk_size", 1, 10_000)
    study = Study(name=name, source=source, base=base, base_source=base_source,
                  parameters=parameters, sampling=sampling, evaluation=evaluation,
                  metrics=metrics, constraints=cons, chunk_size=chunk,
                  u_names=tuple(robot.u_names), digest="")
    reserved = {"index", "key", "status", "violations", "error_type", "error_message",
                "seconds", *study.metric_columns()}
    clash = sorted(set(names) & reserved)
    if clash:
        raise StudyError("parameters", clash, f"parameter names other than the result "
                         f"columns {sorted(reserved)}")
    digest = _digest(base, parameters, evaluation, metrics, cons)
    return Study(**{**study.__dict__, "digest": digest})


def load_study(path: str | Path) -> Study:
    """Read and validate a study file (bounded like a description; see
    :func:`study_from_dict`)."""
    path = Path(path)
    return study_from_dict(read_yaml_file(path), source=str(path), here=path.resolve().parent)


def candidate_key(study: Study, values: tuple[float, ...]) -> str:
    """The resume key of a candidate: sha256 of the study's digest and its exact values."""
    text = study.digest + "|" + ",".join(float(v).hex() for v in values)
    return hashlib.sha256(text.encode()).hexdigest()[:32]


def candidates(study: Study) -> list[Candidate]:
    """The study's candidates in sampling order (:mod:`hybrid_pin.study.sampling`)."""
    table = sample_values(study.sampling, study.parameters)
    return [Candidate(index=i, key=candidate_key(study, tuple(map(float, row))),
                      values=tuple(map(float, row))) for i, row in enumerate(table)]

