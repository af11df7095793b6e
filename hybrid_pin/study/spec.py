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
              min_transmission_deg, "min_transmission_deg:boom_cyl",
              "peak_effort_ratio:boom_stroke"]        # per loop / actuator: study.metrics
    constraints: {strokes_closable: true, force_limits: true, min_sigma_jz: 0.02,
                  min_transmission_deg: {boom_cyl: 20.0}}
    chunk_size: 8                       # candidates per task

A parameter may follow others by a formula (``expr``: :mod:`hybrid_pin.study.derived`), and
the evaluation may hold a load chart whose rated capacities are metrics and constraints
(``evaluation.load_chart``, ``rated_capacity:<radius>``, ``min_rated_capacity``:
:mod:`hybrid_pin.study.capacity`).

Everything a worker needs travels inside :class:`Study` (the base description as plain data,
the trajectory as arrays), so workers on other hosts need no files. The study's
``Study.digest`` hashes everything but the name and chunk size (base, parameters with their
ranges, sampling, evaluation, metrics, constraints, the installed hybrid_pin version): a changed
study is another study. A candidate's key hashes the digest, its index and its values (resume
skips keys already in the results).
"""

from __future__ import annotations

import hashlib
import importlib.metadata
import json
import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from hybrid_pin.exceptions import SpecError, StudyError
from hybrid_pin.hydraulics import cylinders
from hybrid_pin.poses import parse_value
from hybrid_pin.robot import HybridRobot, build_robot
from hybrid_pin.spec import check_name, spec_from_dict
from hybrid_pin.spec.io import read_yaml_file
from hybrid_pin.study.capacity import ChartEvaluation, parse_load_chart
from hybrid_pin.study.derived import derived_values, split_derived
from hybrid_pin.study.files import MAX_TRAJECTORY_SAMPLES, confined_file, file_name, load_trajectory
from hybrid_pin.study.metrics import (
    METRICS,
    Constraints,
    metric_columns,
    parse_metrics_and_constraints,
)
from hybrid_pin.study.parameters import (
    Parameter,
    check_fields,
    integer_field,
    number_field,
    parse_parameter,
)
from hybrid_pin.study.paths import field_text, plain_copy, resolved_field
from hybrid_pin.study.sampling import Sampling, grid_count, sample_values

__all__ = ["Evaluation", "Constraints", "Study", "Candidate", "METRICS",
           "MAX_WORKSPACE_POINTS", "MAX_TRAJECTORY_SAMPLES", "load_study", "study_from_dict",
           "candidates", "candidate_count", "candidate_key"]

#: workspace grid points per candidate at most (grid ** swept coordinates)
MAX_WORKSPACE_POINTS = 10_000
#: the study file format's version (part of the digest)
FORMAT_VERSION = 1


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
    load_chart: ChartEvaluation | None = None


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
    derived: tuple[Parameter, ...] = ()  # formulas of the others, in dependency order
    derived_fields: tuple[str, ...] = ()  # their fields, ``parameters[k].expr``

    @property
    def param_names(self) -> tuple[str, ...]:
        """The sampled parameters' names, then the derived ones' (the candidates' values)."""
        return tuple(p.name for p in self.parameters + self.derived)

    def metric_columns(self) -> tuple[str, ...]:
        """The metric columns of the results, in order."""
        return metric_columns(self.metrics, self.u_names)

    def columns(self) -> tuple[str, ...]:
        """Every column of a result row, in order."""
        return ("index", "key", *self.param_names, *self.metric_columns(), "status",
                "violations", "error_type", "error_message", "seconds")


def _fix_value(robot: HybridRobot, joint: str, value: Any, fld: str) -> float:
    """A fixed joint's value: a number [rad or m] or text with a unit (``"30deg"``,
    ``"300mm"``; :func:`hybrid_pin.poses.parse_value`)."""
    if not isinstance(value, str):
        return number_field(value, fld)
    try:
        return parse_value(value, joint_type=robot.joint_types[joint], field=fld)
    except SpecError as exc:
        raise StudyError(fld, value, exc.expected) from None


def _evaluation(raw: Any, robot: HybridRobot, roots: tuple[Path, ...]) -> Evaluation:
    """The evaluation; a trajectory file must lie inside one of the folders ``roots``."""
    fld = "evaluation"
    raw = check_fields(raw, {"workspace", "trajectory", "payload", "tool_force", "load_chart"},
                       fld)
    if "workspace" not in raw and "trajectory" not in raw and "load_chart" not in raw:
        raise StudyError(fld, sorted(raw), "a workspace and/or a trajectory (or a load_chart) "
                         "to evaluate")
    grid, fix = None, {}
    swept: tuple[str, ...] = ()
    if "workspace" in raw:
        ws = check_fields(raw["workspace"], {"grid", "fix"}, f"{fld}.workspace")
        grid = integer_field(ws.get("grid", 7), f"{fld}.workspace.grid", 2, 1000)
        fx = check_fields(ws.get("fix", {}), set(robot.u_names), f"{fld}.workspace.fix")
        fix = {k: _fix_value(robot, k, v, f"{fld}.workspace.fix.{k}") for k, v in fx.items()}
        model = robot.model
        for k, v in fix.items():  # within the base's limits (as a pose of the workspace)
            iq = model.joints[model.getJointId(k)].idx_q
            lo, hi = float(model.lowerPositionLimit[iq]), float(model.upperPositionLimit[iq])
            if not lo <= v <= hi:
                raise StudyError(f"{fld}.workspace.fix.{k}", v, f"a value within the joint's "
                                 f"limits [{lo:.6g}, {hi:.6g}] of the base description")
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
        tr = check_fields(raw["trajectory"], {"file"}, f"{fld}.trajectory", ("file",))
        path = confined_file(tr["file"], f"{fld}.trajectory.file", roots)
        traj, tfile = load_trajectory(path, robot, f"{fld}.trajectory.file", tr["file"]), str(path)
    payload = None
    if raw.get("payload") is not None:
        payload = number_field(raw["payload"], f"{fld}.payload", 0.0)
    tool = raw.get("tool_force")
    if tool is not None:
        if not isinstance(tool, list) or len(tool) != 3:
            raise StudyError(f"{fld}.tool_force", tool, "[fx, fy, fz] in N (world axes)")
        tool = tuple(number_field(v, f"{fld}.tool_force[{k}]") for k, v in enumerate(tool))
    if (payload is not None or tool is not None) and robot.ee_name is None:
        raise StudyError(f"{fld}.payload", payload, "an end effector in the base description "
                         "for payload and tool force")
    chart = parse_load_chart(raw["load_chart"], robot) if "load_chart" in raw else None
    return Evaluation(grid, fix, swept, tfile, traj, payload, tool,  # type: ignore[arg-type]
                      chart)


def _package_version() -> str:
    """The installed hybrid_pin's version (part of the digest: results of another release are
    not reused by a resumed run)."""
    try:
        return importlib.metadata.version("hybrid_pin")
    except importlib.metadata.PackageNotFoundError:
        return "unknown"


def _digest(base: dict, parameters: tuple[Parameter, ...], sampling: Sampling,
            ev: Evaluation, metrics: tuple[str, ...], cons: Constraints) -> str:
    h = hashlib.sha256()
    doc = {"version": FORMAT_VERSION, "hybrid_pin": _package_version(), "base": base,
           "parameters": [[p.name, p.path, p.low, p.high, p.count, p.values, p.distribution,
                           p.expr] for p in parameters],
           "sampling": [sampling.method, sampling.samples, sampling.seed],
           "evaluation": [ev.grid, sorted(ev.fix.items()), ev.payload, ev.tool_force,
                          ev.load_chart.digest_items() if ev.load_chart else None],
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
        SpecError: the base description itself is invalid (or a subclass of it).
    """
    here = Path(here)
    raw = check_fields(raw, {"name", "base", "parameters", "sampling", "evaluation", "metrics",
                      "constraints", "chunk_size"}, "study", ("base", "parameters", "evaluation"))
    name = check_name(raw.get("name", "study"), "name")
    base_raw, base_source = raw["base"], None
    if isinstance(raw["base"], str):
        base_path = file_name(raw["base"], "base", here)
        if Path(raw["base"]).suffix not in (".yaml", ".yml"):
            raise StudyError("base", raw["base"], "a YAML arm description (.yaml/.yml): a "
                             "study varies fields of the description by path")
        base_raw, base_source = read_yaml_file(base_path), str(base_path)
        if not isinstance(base_raw, dict):  # (its text is never quoted: any file may be named)
            raise StudyError("base", raw["base"], "an arm description: a YAML mapping of "
                             f"name, main_links, loops (the file holds a {type(base_raw).__name__})")
    elif not isinstance(base_raw, dict):
        raise StudyError("base", base_raw, "a description file name or an inline description")
    base = plain_copy(base_raw)
    robot = build_robot(spec_from_dict(plain_copy(base), source=base_source or "base"))
    params = raw["parameters"]
    if not isinstance(params, list) or not 1 <= len(params) <= 64:
        raise StudyError("parameters", params, "a list of 1 to 64 parameters")
    parameters = tuple(parse_parameter(p, i, base) for i, p in enumerate(params))
    names = [p.name for p in parameters]
    dup = sorted({n for n in names if names.count(n) > 1})
    if dup:
        raise StudyError("parameters", dup, "unique parameter names")
    _check_distinct_fields(parameters, base)
    sampled, derived, derived_fields = split_derived(parameters)
    roots = (here.resolve(),) + ((Path(base_source).parent,) if base_source else ())
    evaluation = _evaluation(raw["evaluation"], robot, tuple(dict.fromkeys(roots)))
    metrics, cons = parse_metrics_and_constraints(
        raw, evaluation, [lp.name for lp in robot.loops], robot.u_names,
        evaluation.load_chart.radius if evaluation.load_chart else (),
        [c.name for c in cylinders(robot) if c.u_index is not None])
    sampling = Sampling.parse(raw.get("sampling", {"method": "grid"}), sampled)
    chunk = integer_field(raw.get("chunk_size", 8), "chunk_size", 1, 10_000)
    study = Study(name=name, source=source, base=base, base_source=base_source,
                  parameters=sampled, sampling=sampling, evaluation=evaluation,
                  metrics=metrics, constraints=cons, chunk_size=chunk,
                  u_names=tuple(robot.u_names), digest="", derived=derived,
                  derived_fields=derived_fields)
    reserved = {"index", "key", "status", "violations", "error_type", "error_message",
                "seconds", *study.metric_columns()}
    clash = sorted(set(names) & reserved)
    if clash:
        raise StudyError("parameters", clash, f"parameter names other than the result "
                         f"columns {sorted(reserved)}")
    digest = _digest(base, parameters, sampling, evaluation, metrics, cons)
    return Study(**{**study.__dict__, "digest": digest})


def _check_distinct_fields(parameters: tuple[Parameter, ...], base: dict[str, Any]) -> None:
    """Each field of the description is varied by one parameter, however its path is spelled
    (``xyz[0]`` and ``xyz[-3]``, ``loops[boom_cyl]`` and ``loops[0]`` are one field).

    Raises:
        StudyError: naming ``parameters``, the two paths and the field they share.
    """
    seen: dict[tuple, Parameter] = {}
    for k, p in enumerate(parameters):
        fld = resolved_field(base, p.steps, p.path, f"parameters[{k}].path")
        first = seen.setdefault(fld, p)
        if first is not p:
            raise StudyError("parameters", [first.path, p.path], f"each field varied by one "
                             f"parameter: {first.name!r} and {p.name!r} both vary "
                             f"{field_text(fld)} (the later one would override the earlier)")


def load_study(path: str | Path) -> Study:
    """Read and validate a study file (bounded like a description; see
    :func:`study_from_dict`)."""
    path = Path(path)
    return study_from_dict(read_yaml_file(path), source=str(path), here=path.resolve().parent)


def candidate_key(study: Study, index: int, values: tuple[float, ...]) -> str:
    """The resume key of a candidate: sha256 of the study's digest, its index and its exact
    values (two candidates of equal values, as LHS over a list draws, are two rows)."""
    text = f"{study.digest}|{index}|" + ",".join(float(v).hex() for v in values)
    return hashlib.sha256(text.encode()).hexdigest()[:32]


def candidates(study: Study) -> list[Candidate]:
    """The study's candidates in sampling order (:mod:`hybrid_pin.study.sampling`)."""
    table = sample_values(study.sampling, study.parameters)
    out = []
    for i, row in enumerate(table):
        values = tuple(map(float, row)) + derived_values(
            study.parameters, study.derived, study.derived_fields, row, f"candidate {i}")
        out.append(Candidate(index=i, key=candidate_key(study, i, values), values=values))
    return out


def candidate_count(study: Study) -> int:
    """How many candidates :func:`candidates` gives, without sampling them."""
    if study.sampling.method == "grid":
        return math.prod(grid_count(p) or 1 for p in study.parameters)
    return int(study.sampling.samples or 0)
