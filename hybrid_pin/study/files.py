"""The files a study names (its base description, its trajectory): confined, read bounded.

A trajectory file is confined like a description's meshes: a relative path from the study's
folder to a file inside the study's folder or its base description's folder, every symlink and
``..`` resolved (:func:`confined_file`); it is read as a bounded CSV of at most
:data:`MAX_TRAJECTORY_SAMPLES` rows, counted before anything is parsed
(:func:`load_trajectory`), and checked as the ``dynamics`` command checks its
``--trajectory``. An error names the study field and the file name as written, never the
file's text: a refused file may be anyone's.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

from hybrid_pin.exceptions import InputLimitError, MissingReferenceError, SpecError, StudyError
from hybrid_pin.reports import differentiate_samples, load_trajectory_table
from hybrid_pin.robot import HybridRobot

__all__ = ["MAX_TRAJECTORY_SAMPLES", "file_name", "confined_file", "load_trajectory"]

#: samples (rows) of a study's trajectory at most: every candidate assembles each sample and
#: computes its inverse dynamics, sigma_min(J_z) and transmission angles, and the samples travel
#: to every worker (100 s at 1 kHz; 3 x 100,000 x 4 floats = 9.6 MB for the excavator). Refused
#: from the row count, before the CSV is parsed.
MAX_TRAJECTORY_SAMPLES = 100_000


def file_name(value: Any, fld: str, here: Path) -> Path:
    """A file named in the study: a string without NUL, relative to the study's folder."""
    if not isinstance(value, str) or not value or "\0" in value or len(value) > 4096:
        raise StudyError(fld, value, "a file name (text without NUL, at most 4096 characters)")
    try:
        return (here / value).resolve()
    except (OSError, ValueError, RuntimeError) as exc:
        raise StudyError(fld, value, f"a file name that resolves ({exc})") from None


def confined_file(value: Any, fld: str, roots: tuple[Path, ...]) -> Path:
    """A data file named in the study, confined like a description's meshes: a relative path
    (from the study's folder, ``roots[0]``) to a file inside one of the folders ``roots`` once
    every symlink and ``..`` is resolved. Nothing is read here.

    Raises:
        StudyError: naming ``fld``: an absolute path, or a path that leaves the folders.
    """
    given = file_name(value, fld, roots[0])
    folders = " or ".join(f"{str(r)[:200]!r}" for r in roots)
    if Path(value).is_absolute() or "\\" in value:
        raise StudyError(fld, value, f"a relative path (POSIX separators) from the study's "
                         f"folder to a file inside {folders} (no absolute path)")
    for root in roots:
        try:
            given.relative_to(root.resolve())
            return given
        except (ValueError, OSError):
            continue
    raise StudyError(fld, value, f"a file inside {folders}: the path (its symlinks and '..' "
                     "resolved) leaves them")


#: words of the trajectory checks that quote nothing of the file (a refused file may be
#: anyone's: its content is never echoed)
_TRAJECTORY_COLUMNS = "t [s], every actuated joint by name, optionally d_<joint> and dd_<joint>"


def load_trajectory(path: Path, robot: HybridRobot, fld: str, given: str
                     ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(U, dU, ddU) of a study's trajectory CSV, read bounded (at most
    :data:`MAX_TRAJECTORY_SAMPLES` rows, counted before parsing) and checked as the
    ``dynamics`` command checks its ``--trajectory`` (times, magnitudes); velocities and
    accelerations differentiated where the file has none.

    Raises:
        StudyError: naming ``fld`` and the file name as written in the study; the message
            quotes no text of the file (a header cell or a value that is not a number).
    """
    names = list(robot.u_names)
    try:
        t, U, dU, ddU = load_trajectory_table(path, robot, fld, MAX_TRAJECTORY_SAMPLES)
        if dU is None or ddU is None:
            dU_f, ddU_f = differentiate_samples(t, U)
            dU = dU_f if dU is None else dU
            ddU = ddU_f if ddU is None else ddU
    except MissingReferenceError:  # its value is the header cell: not quoted
        raise StudyError(f"{fld} header", given, f"a header of the columns "
                         f"{_TRAJECTORY_COLUMNS} (actuated joints: {names}); the file has "
                         "another column") from None
    except SpecError as exc:
        where = exc.field
        if where.endswith((" values", " header")) and not isinstance(exc, InputLimitError):
            # the reader's words quote the cells
            what = ("numbers, one per header column, in every row" if where.endswith(
                " values") else "each column named once")
            raise StudyError(where, given, what) from None
        value = exc.value if isinstance(exc.value, float) else given  # a number, or the name
        raise StudyError(where, value, exc.expected) from None  # counts, limits, kinds, UTF-8
    return U, dU, ddU
