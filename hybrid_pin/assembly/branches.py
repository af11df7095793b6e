"""Loops whose branch is not yet known: chosen by the state an assembly starts from.

A loop read from a URDF+ file without ``hp:assembly_mode`` takes its branch (assembly mode,
see :mod:`hybrid_pin.assembly.robust`) from the file's zero configuration. Where that
configuration is a dead centre of the loop (the triangle AMB flat: grbda's four-bar and
six-bar are drawn so), the branch is undefined there and the loop is loaded with
``assembly_mode`` 0, *unknown*. It becomes known

* from ``hybrid_pin.load(path, assembly_modes={loop: +1 or -1})`` or the CLI option
  ``--assembly-mode LOOP=±1`` (nothing is left unknown then), or
* from the first assembly that is given a state: :func:`resolve_branches` measures the mode of
  every unknown loop at the given state (``guess``) and the assembly closes each loop in that
  branch (the robot with these modes is kept in the robot's data, so later calls with a
  state in the same branches cost nothing more).

An assembly that needs a branch that is not known (no state given, or a state that is itself
at the loop's dead centre) raises :class:`BranchUnknownError`, naming the loop and the three
ways to give it. Every kernel, stepper and solver below this module works on a model whose
branches are all known (+1 or -1).
"""

from __future__ import annotations

import dataclasses
from collections.abc import Mapping
from typing import Any

import numpy as np

from hybrid_pin.closures import compute_assembly_modes
from hybrid_pin.exceptions import MissingReferenceError, SpecError, short_repr
from hybrid_pin.model_data import ModelData

__all__ = ["BranchUnknownError", "MAX_BRANCH_VARIANTS", "check_assembly_modes",
           "resolve_branches", "unknown_branches", "with_assembly_modes"]

#: robots with chosen branches kept per robot (2 per unknown loop in practice; bounded so that
#: a caller cycling through many branch combinations cannot grow the robot's data without end)
MAX_BRANCH_VARIANTS = 8
_VARIANTS = "branch_variants"  # key of the cache in the hybrid data's kernel dict


class BranchUnknownError(SpecError):
    """A loop's branch (assembly mode) is needed and not known: the loop is at a dead centre at
    its URDF's zero configuration, the file states no ``hp:assembly_mode``, none was given to
    :func:`hybrid_pin.load` and no state in one branch was given to the assembly.

    Attributes (besides SpecError's): ``loop``, the loop's name.
    """

    def __init__(self, loop: str, reason: str, source: str | None = None) -> None:
        self.loop = loop
        super().__init__(
            f"assembly_modes[{loop}]", None,
            f"+1 or -1: loop {short_repr(loop)} {reason}, so its branch (assembly mode) is "
            f"not known; give it with hybrid_pin.load(..., assembly_modes={{{loop!r}: 1}}) "
            f"(or -1), the option --assembly-mode {loop}=1 (or -1), or assemble from a state "
            "in the wanted branch (guess=...)", source)


def unknown_branches(robot: ModelData) -> tuple[str, ...]:
    """Names of the loops of ``robot`` whose branch is not known (``assembly_mode`` 0; the
    model's ``unknown_branches``, formed once)."""
    return robot.unknown_branches


def check_assembly_modes(modes: Any, loops: tuple[str, ...], source: str | None = None,
                         field: str = "assembly_modes") -> dict[str, int]:
    """``modes`` as ``{loop: +1 or -1}``, every key a loop of ``loops``.

    Raises:
        SpecError: not a mapping, or a value other than +1 or -1 (naming ``field[loop]``).
        MissingReferenceError: a key that names no loop (listing the loops).
    """
    if modes is None:
        return {}
    if not isinstance(modes, Mapping):
        raise SpecError(field, modes, "a mapping {loop name: +1 or -1}", source)
    out: dict[str, int] = {}
    for name, mode in modes.items():
        if not isinstance(name, str) or name not in loops:
            raise MissingReferenceError(field, name, list(loops), source)
        if isinstance(mode, bool) or not isinstance(mode, (int, np.integer)) \
                or int(mode) not in (1, -1):
            raise SpecError(f"{field}[{name}]", mode, "+1 or -1 (the loop's branch)", source)
        out[name] = int(mode)
    return out


def with_assembly_modes(robot: ModelData, modes: Mapping[str, int]) -> ModelData:
    """A robot like ``robot`` (same tree, spec and URDF; the same class) whose loops named in
    ``modes`` close in the given branch (+1 or -1); the others keep theirs."""
    recs = tuple(dataclasses.replace(rec, assembly_mode=modes[rec.loop], mode_source="option")
                 if rec.loop in modes else rec for rec in robot.records.loops)
    return type(robot)(robot.hybrid_model.copy(dataclasses.replace(robot.records, loops=recs)))


def resolve_branches(robot: ModelData, state: np.ndarray | None) -> ModelData:
    """``robot`` itself when every loop's branch is known; else the robot whose unknown loops
    close in the branches measured at ``state`` (the configuration an assembly starts from).

    Args:
        robot: the robot.
        state: (nq,) the given state [rad, m], or None (no state given).

    Raises:
        BranchUnknownError: a loop's branch is unknown and no state is given, or the state is
            at that loop's dead centre (naming the loop).
    """
    pending = unknown_branches(robot)
    if not pending:
        return robot
    source = str(robot.urdf_path) if robot.urdf_path is not None else None
    if state is None:
        raise BranchUnknownError(pending[0], "is at a dead centre at the URDF's zero "
                                 "configuration and no state was given to start from", source)
    state = np.asarray(state, dtype=float)
    if state.shape != (robot.nq,) or not np.all(np.isfinite(state)):
        return robot  # the solver reports the bad state itself
    measured = compute_assembly_modes(robot, state)
    modes = {name: measured[name] for name in pending}
    flat = [name for name, mode in modes.items() if mode == 0]
    if flat:
        raise BranchUnknownError(flat[0], "is at a dead centre at the URDF's zero "
                                 "configuration and also at the state given to start from",
                                 source)
    variants = robot.hybrid_data.kernels.setdefault(_VARIANTS, {})
    key = tuple(modes[name] for name in pending)
    variant = variants.get(key)
    if variant is None:
        if len(variants) >= MAX_BRANCH_VARIANTS:
            variants.clear()
        variant = variants[key] = with_assembly_modes(robot, modes)
    return variant
