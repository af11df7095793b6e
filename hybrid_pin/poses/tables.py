"""CSV poses and trajectories in the designer's terms: columns of any tree joints with a unit in
the header (``q2[deg]``, ``boom_stroke[mm]``; a bare name is rad or m), or a tool point
``tool_x,tool_y,tool_z`` [m] (with actuated joints held by their own columns).

:func:`read_pose_columns` reads and converts the columns (the bounded reader of
:mod:`hybrid_pin._tables`); :func:`convert_pose_rows` turns them into u, row after row warm-
started from the previous row's state (:func:`hybrid_pin.poses.pose_to_u`,
:func:`hybrid_pin.poses.tool_to_u`), or takes them as they are when they are the actuated joints.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from pathlib import Path

import numpy as np

from hybrid_pin._tables import MAX_CSV_ROWS, read_table
from hybrid_pin.exceptions import HybridPinError, MissingReferenceError, SpecError
from hybrid_pin.poses.convert import pose_to_u, tool_to_u
from hybrid_pin.poses.values import UNITS, joint_indices
from hybrid_pin.robot import HybridRobot

__all__ = ["TOOL_COLUMNS", "convert_pose_rows", "read_pose_columns", "split_header"]

#: the columns of a tool-point target [m, world] (the end-effector frame's origin)
TOOL_COLUMNS = ("tool_x", "tool_y", "tool_z")


def split_header(cell: str) -> tuple[str, str | None]:
    """``"q2[deg]"`` -> ``("q2", "deg")``, ``"q2 [deg]"`` too, ``"q2"`` -> ``("q2", None)``."""
    name, sep, rest = cell.partition("[")
    if not sep:
        return cell.strip(), None
    rest = rest.strip()
    return name.strip(), rest[:-1].strip() if rest.endswith("]") else "[" + rest  # (refused)


def read_pose_columns(path: str | Path, robot: HybridRobot, field: str, *,
                      extra: Sequence[str] = (), max_rows: int = MAX_CSV_ROWS
                      ) -> tuple[dict[str, np.ndarray], dict[str, np.ndarray]]:
    """(the ``extra`` columns as written, the pose columns in SI [rad, m]) of a CSV whose
    columns are ``extra`` names, tree joints of ``robot`` and the tool point, each once.

    Raises:
        MissingReferenceError: a column of no joint, tool coordinate or ``extra`` name (listing
            the valid ones).
        SpecError: naming ``field``: a unit that does not fit its column (listing the ones that
            do), a column given twice, or the reader's refusals (:func:`read_table`).
    """
    header, table = read_table(path, field, max_rows=max_rows)
    joints = list(joint_indices(robot))
    valid = [*extra, *joints, *TOOL_COLUMNS]
    kept: dict[str, np.ndarray] = {}
    poses: dict[str, np.ndarray] = {}
    for k, cell in enumerate(header):
        name, unit = split_header(cell)
        if name not in valid:
            raise MissingReferenceError(f"{field} column", cell, valid, source=str(path))
        if name in kept or name in poses:
            raise SpecError(f"{field} header", header, f"each column once ({name!r} twice)",
                            source=str(path))
        if name in extra:
            kept[name] = table[:, k]
            continue
        kind = "prismatic" if name in TOOL_COLUMNS else robot.joint_types[name]
        if unit is not None and (unit not in UNITS or UNITS[unit][0] != kind):
            fits = [u for u, (j, _) in UNITS.items() if j == kind]
            raise SpecError(f"{field} column {cell}", unit, f"a unit of {fits} (or none: "
                            f"{'rad' if kind == 'revolute' else 'm'})", source=str(path))
        poses[name] = np.asarray(UNITS[unit][1](table[:, k]) if unit else table[:, k], float)
    return kept, poses


def convert_pose_rows(robot: HybridRobot, poses: Mapping[str, np.ndarray], field: str,
                      source: str | None = None) -> tuple[np.ndarray, np.ndarray | None]:
    """(U (N, n_u) [rad, m], their states (N, nq) or None) of the pose columns.

    Columns that are exactly the actuated joints are u as they are (no state: the caller
    assembles). Otherwise every row is converted (:func:`pose_to_u`, or :func:`tool_to_u` with
    the tool columns, the joint columns then held), each from the previous row's state.

    Raises:
        SpecError: naming ``field``: a missing actuated column (a table of u), a partial tool
            point, or a row that does not convert (``field row K: why``, the cause chained).
    """
    tool = [c for c in TOOL_COLUMNS if c in poses]
    joints = [c for c in poses if c not in TOOL_COLUMNS]
    if tool and len(tool) != len(TOOL_COLUMNS):
        raise SpecError(f"{field} columns", sorted(poses), f"all of {list(TOOL_COLUMNS)} or none",
                        source=source)
    if not tool and all(c in robot.u_names for c in joints):
        missing = [n for n in robot.u_names if n not in poses]
        if missing:
            raise SpecError(f"{field} columns", sorted(poses), f"a column for each of "
                            f"{list(robot.u_names)} (missing {missing}), or dependent joints "
                            f"or {list(TOOL_COLUMNS)} in their place", source=source)
        return np.column_stack([poses[n] for n in robot.u_names]), None
    n = len(next(iter(poses.values())))
    U, S = np.empty((n, robot.n_u)), np.empty((n, robot.nq))
    prev = None
    for k in range(n):
        values = {c: float(poses[c][k]) for c in joints}
        try:
            res = (tool_to_u(robot, [poses[c][k] for c in TOOL_COLUMNS], guess=prev, fix=values)
                   if tool else pose_to_u(robot, values, guess=prev))
        except HybridPinError as exc:
            raise SpecError(f"{field} row {k + 1}", values if not tool else
                            [float(poses[c][k]) for c in TOOL_COLUMNS],
                            f"a pose that converts to u ({exc})", source=source) from exc
        U[k], S[k], prev = res.u, res.s, res.s
    return U, S
