"""The error tree of hybrid_pin.

Every error derives from :class:`HybridPinError` and carries the offending item as attributes,
so that a caller can react programmatically and a user reads the name of the loop, joint, link or
field, the value that was given and what was expected.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

__all__ = [
    "HybridPinError",
    "SpecError",
    "UnknownLoopTypeError",
    "MissingReferenceError",
    "InertiaError",
    "LoopGeometryError",
    "UrdfLoopError",
    "LoopClosureError",
    "SingularConfigurationError",
    "AssemblyModeError",
    "NotAssembledError",
    "IncompatibleVelocityError",
    "UnreachableTargetError",
    "MissingDependencyError",
    "InputLimitError",
    "UnitError",
    "SolverBudgetError",
    "OutputFileError",
    "JointLimitError",
    "StudyError",
    "ConcurrentUseError",
    "short_repr",
]

#: longest quoted value in an error message [characters]; longer ones are cut (a hostile
#: YAML alias bomb or a 100k-character name must not make the message itself huge)
MAX_QUOTED = 200


def short_repr(value: Any, limit: int = MAX_QUOTED) -> str:
    """``repr(value)`` cut to ``limit`` characters, without building a huge repr first.

    Containers are summarised by type and length before any element is formatted, so a
    deeply aliased YAML structure costs O(limit), not its expanded size.
    """
    if isinstance(value, (list, tuple, dict, set, frozenset)) and len(value) > 8:
        return f"<{type(value).__name__} of {len(value)} items>"
    if isinstance(value, str) and len(value) > limit:
        return repr(value[:limit]) + f"... ({len(value)} characters)"
    if isinstance(value, int) and not isinstance(value, bool) and value.bit_length() > 600:
        return f"<int of {value.bit_length()} bits>"
    try:
        text = repr(_shallow(value, 3))
    except Exception:  # a repr that fails must not hide the real error
        text = f"<{type(value).__name__}>"
    return text if len(text) <= limit else text[:limit] + "..."


def vector_text(v: Any) -> str:
    """``[0, 0.25, -1.5]``: plain numbers for messages (not ``np.float64(...)``)."""
    return "[" + ", ".join(f"{float(x):.6g}" for x in v) + "]"


def _shallow(value: Any, depth: int) -> Any:
    """A copy of nested lists/dicts cut at ``depth`` levels (for :func:`short_repr`)."""
    if isinstance(value, (list, tuple)):
        if depth <= 0:
            return Ellipsis
        return type(value)(_shallow(v, depth - 1) for v in list(value)[:8])
    if isinstance(value, dict):
        if depth <= 0:
            return Ellipsis
        return {k if isinstance(k, (str, int, float)) else "?": _shallow(v, depth - 1)
                for k, v in list(value.items())[:8]}
    if isinstance(value, str) and len(value) > MAX_QUOTED:
        return value[:MAX_QUOTED] + "..."
    return value


class HybridPinError(Exception):
    """Base class of every error raised by hybrid_pin."""


class SpecError(HybridPinError, ValueError):
    """A field of an arm description has a bad value.

    Attributes:
        field: dotted path of the field in the description, e.g. ``links[l2].inertial.mass``.
        value: the value that was given.
        expected: what a valid value looks like.
    """

    def __init__(self, field: str, value: Any, expected: str, source: str | None = None) -> None:
        self.field = field
        self.value = value
        self.expected = expected
        self.source = source
        where = f" in {source}" if source else ""
        super().__init__(f"{field}{where}: got {short_repr(value)}; expected {expected}")


class UnknownLoopTypeError(SpecError):
    """A loop names a type other than the paper's A, B, C or D."""


class MissingReferenceError(SpecError):
    """A loop, an actuated joint or the end effector names a link or joint that does not exist."""

    def __init__(self, field: str, value: Any, valid: Sequence[str], source: str | None = None):
        self.valid = list(valid)
        shown = ", ".join(repr(v) for v in self.valid[:30])
        super().__init__(field, value, f"one of [{shown}]", source)


class InertiaError(SpecError):
    """A mass or inertia tensor that no physical body can have."""


class UnitError(SpecError):
    """A value right in another unit (degrees, millimetres) than the description's SI one: an
    angle beyond a turn, a length beyond 100 m (:mod:`hybrid_pin.spec.units`); the message
    gives the conversion that was probably meant."""


class LoopGeometryError(SpecError):
    """A loop whose member lengths can never close (violates the four-bar closure condition)."""


class UrdfLoopError(HybridPinError, ValueError):
    """A malformed loop record in a URDF (unknown element or attribute, missing field).

    Attributes:
        path: the URDF file.
        line: line number of the offending element (1-based), if known.
        element: tag of the offending element.
    """

    def __init__(self, path: str, line: int | None, element: str, message: str) -> None:
        self.path = path
        self.line = line
        self.element = element
        at = f"{path}:{line}" if line is not None else path
        super().__init__(f"{at}: <{element}>: {message}")


class LoopClosureError(HybridPinError, RuntimeError):
    """A loop could not be closed for the given actuated coordinates.

    Attributes:
        loop: the loop's spec name.
        residual: norm of the closure residual reached [m or rad].
        u: the actuated coordinates that were asked for.
        closable_range: for a loop driven by a cylinder, ``(joint, lower, upper)`` of the stroke
            range over which the loop can close at this configuration, else ``None``.
    """

    def __init__(
        self,
        loop: str,
        residual: float,
        u: Any,
        closable_range: tuple[str, float, float] | None = None,
        detail: str = "",
    ) -> None:
        self.loop = loop
        self.residual = residual
        self.u = u
        self.closable_range = closable_range
        msg = f"loop {loop!r} cannot close: residual {residual:.3e} reached at u={vector_text(u)}"
        if closable_range is not None:
            j, lo, hi = closable_range
            msg += (f"; joint {j!r} closes for a stroke in [{lo:.6g}, {hi:.6g}] m (rod tip "
                    "beyond the barrel pivot)")
        if detail:
            msg += f" ({detail})"
        super().__init__(msg)


class SingularConfigurationError(HybridPinError, RuntimeError):
    """J_z is not invertible: the loop is at a dead centre (paper Eq. 25 undefined).

    Attributes:
        loop: the loop's spec name whose block is singular.
        sigma_min: smallest singular value of that loop's J_z block.
        sample: index of the offending state in a batch, else None.
    """

    def __init__(self, loop: str, sigma_min: float, tolerance: float,
                 sample: int | None = None) -> None:
        self.loop = loop
        self.sigma_min = sigma_min
        self.tolerance = tolerance
        self.sample = sample
        where = "" if sample is None else f" in state {sample}"
        super().__init__(
            f"J_z is singular at loop {loop!r}{where}: smallest singular value "
            f"{sigma_min:.3e} below {tolerance:.1e} (dead centre of the four-bar)"
        )

    def at_sample(self, sample: int) -> SingularConfigurationError:
        """The same error, for state ``sample`` of a batch."""
        return SingularConfigurationError(self.loop, self.sigma_min, self.tolerance, sample)


class _StateError(HybridPinError, ValueError):
    """A state given to a dynamics function is off the constraint manifold.

    Attributes:
        loop: the loop with the largest violation.
        residual: that violation.
        tolerance: the largest value accepted.
        sample: index of the offending state in a batch, else None.
    """

    def _message(self, where: str) -> str:
        raise NotImplementedError

    def __init__(self, loop: str, residual: float, tolerance: float,
                 sample: int | None = None) -> None:
        self.loop = loop
        self.residual = residual
        self.tolerance = tolerance
        self.sample = sample
        super().__init__(self._message("" if sample is None else f" (state {sample})"))

    def at_sample(self, sample: int) -> _StateError:
        """The same error, for state ``sample`` of a batch."""
        return type(self)(self.loop, self.residual, self.tolerance, sample)


class NotAssembledError(_StateError):
    """A configuration given to a dynamics function does not satisfy the loop closures (the
    velocity map R and the minimal form hold on the constraint manifold only); ``residual``
    is the closure residual [m or rad]."""

    def _message(self, where: str) -> str:
        return (f"the configuration{where} is not assembled: loop {self.loop!r} has closure "
                f"residual {self.residual:.3e} above {self.tolerance:.1e}; assemble it first "
                "(robot.assemble(u))")


class IncompatibleVelocityError(_StateError):
    """A velocity ṡ given to a dynamics function violates the closures at velocity level
    (J ṡ ≠ 0): it is not R u̇ for any u̇; ``residual`` is |J ṡ| [m/s or rad/s]."""

    def _message(self, where: str) -> str:
        return (f"the velocity{where} violates the closure of loop {self.loop!r}: |J ds| = "
                f"{self.residual:.3e} above {self.tolerance:.1e}; use ds = R du "
                "(robot.velocity(s, du))")


class AssemblyModeError(HybridPinError, RuntimeError):
    """A loop closed in the mirror branch of the one the description asks for, or (``got`` =
    ``expected``) a motion left its branch for another solution in the same mode."""

    def __init__(self, loop: str, expected: int, got: int, detail: str = "") -> None:
        self.loop = loop
        self.expected = expected
        self.got = got
        msg = (f"loop {loop!r} closed in assembly mode {got:+d}; "
               f"the description asks for {expected:+d}") if got != expected else \
            f"loop {loop!r} left the motion's branch in its assembly mode {got:+d}"
        super().__init__(msg + (f" ({detail})" if detail else ""))


class UnreachableTargetError(HybridPinError, RuntimeError):
    """Inverse kinematics found no u that puts the frame on the target.

    Attributes:
        target: the target point [m, world]; error: the closest distance found [m];
        frame: the frame's name; nearest: the closest point found [m, world], else None.
    """

    def __init__(self, target: Any, error: float, frame: str, nearest: Any = None) -> None:
        self.target = target
        self.error = error
        self.frame = frame
        self.nearest = None if nearest is None else [float(x) for x in nearest]
        at = "" if nearest is None else f" at the nearest reachable point {vector_text(nearest)} m"
        super().__init__(
            f"target {vector_text(target)} m is out of reach of frame {frame!r}: "
            f"closest distance {error:.3e} m{at}"
        )


class MissingDependencyError(HybridPinError, ImportError):
    """An optional dependency is not installed; the message says how to install it."""


class InputLimitError(SpecError):
    """An input exceeds a size limit (file size, YAML nodes, list length, name length, links).

    Attributes (besides SpecError's):
        limit: the limit that was exceeded, in the unit the message states.
    """

    def __init__(self, field: str, value: Any, limit: Any, unit: str,
                 source: str | None = None) -> None:
        self.limit = limit
        super().__init__(field, value, f"at most {limit} {unit}", source)


class SolverBudgetError(HybridPinError, RuntimeError):
    """An iterative solver ran past its safety cap without an answer.

    Seeds and iterations decide every outcome of the assembly and the inverse kinematics
    (exhausting them is a :class:`LoopClosureError` or :class:`UnreachableTargetError`, the same
    on an idle and on a busy machine). This error is raised only by the safety cap
    :data:`hybrid_pin.tolerances.ASSEMBLY_TIME_BUDGET` on the CPU time of one group's search
    (the calling thread's, which a busy machine does not advance), set over ten times above
    what the counts allow: it signals a pathological model, never a loaded machine.

    Attributes:
        loop: name of the loop (or loops, comma-separated) the solver was working on.
        budget: a short description of the budget that was exhausted, e.g. ``"60 s of CPU time"``.
    """

    def __init__(self, loop: str, budget: str, detail: str = "") -> None:
        self.loop = loop
        self.budget = budget
        msg = f"assembly of loop {loop!r} gave up after {budget}"
        super().__init__(msg + (f": {detail}" if detail else ""))


class OutputFileError(HybridPinError, OSError):
    """An output file cannot or must not be written (it is an input, a symlink, a directory,
    a file this tool did not write, or the folder is not writable); nothing was changed.

    Attributes:
        path: the output path, as given.
        reason: why it was refused.
    """

    def __init__(self, path: Any, reason: str) -> None:
        self.path = str(path)
        self.reason = reason
        super().__init__(f"refusing to write {short_repr(self.path)}: {reason}")


class JointLimitError(HybridPinError, ValueError):
    """An actuated joint leaves its position limits (a stroke or angle end stop).

    Attributes:
        joint: the actuated joint's name.
        sample: index of the offending sample (trajectory) or step (simulation), else None.
        value: the joint's value there [rad or m].
        limits: ``(lower, upper)`` of the joint [rad or m].
        time: the simulated time of the step [s] (a simulation), else None.
        result: what was computed before the limit (a simulation's partial
            :class:`~hybrid_pin.simulation.SimulationResult`), else None.
    """

    def __init__(self, joint: str, sample: int | None, value: float,
                 limits: tuple[float, float], time: float | None = None,
                 result: Any = None) -> None:
        self.joint = joint
        self.sample = sample
        self.value = float(value)
        self.limits = (float(limits[0]), float(limits[1]))
        self.time = None if time is None else float(time)
        self.result = result
        where = "" if sample is None else f" at sample {sample}"
        if time is not None:
            where = f" at t = {time:.6g} s (step {sample})"
        lo, hi = self.limits
        side = "below its lower" if self.value < lo else "above its upper"
        super().__init__(f"actuated joint {joint!r} leaves its limits{where}: value "
                         f"{self.value:.6g} is {side} limit (limits [{lo:.6g}, {hi:.6g}])")


class StudyError(SpecError):
    """A field of a design-study file (``hybrid-pin study``) has a bad value: a parameter path
    that names no field of the base description, an unknown metric or sampling, a range
    without a count on a grid. Raised before any candidate is evaluated.

    Attributes: as :class:`SpecError` (``field`` is the path in the study file, e.g.
    ``parameters[0].path``).
    """


class ConcurrentUseError(HybridPinError, RuntimeError):
    """A ReducedDynamics (or one of its trackers) was called from a second thread while a call
    was running: they share one set of buffers, so the answer would be wrong.

    Attributes:
        owner: the class of the object (``ReducedDynamics``, ``Tracker``).
        method: the method called.
    """

    def __init__(self, owner: str, method: str) -> None:
        self.owner = owner
        self.method = method
        super().__init__(
            f"{owner}.{method} was called from a second thread while another call was running; "
            "a ReducedDynamics and its trackers share one set of buffers and are not thread-safe: "
            "give each thread its own robot (HybridRobot(robot.hybrid_model) or robot.copy()), "
            "ReducedDynamics and tracker")
